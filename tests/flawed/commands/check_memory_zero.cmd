# --memory 0
synth check {specs}/tiny_room.surv --memory 0
