# --seed=-5
synth check {specs}/tiny_room.surv --seed=-5
