# --steps 0
synth simulate {specs}/tiny_room.surv --steps 0
