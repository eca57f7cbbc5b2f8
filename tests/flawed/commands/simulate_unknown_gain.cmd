# a gain that does not exist
synth simulate {specs}/tiny_room.surv --gain magic
