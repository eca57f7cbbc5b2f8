# --mode that does not exist
synth reach {specs}/tiny_room.surv --mode exact
