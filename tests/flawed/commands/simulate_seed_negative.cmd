# --seed -5
synth simulate {specs}/tiny_room.surv --seed -5
