# --steps -1
synth simulate {specs}/tiny_room.surv --steps -1
