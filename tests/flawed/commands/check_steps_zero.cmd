# --steps 0
synth check {specs}/tiny_room.surv --steps 0
