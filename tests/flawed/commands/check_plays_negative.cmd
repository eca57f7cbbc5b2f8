# --plays=-3
synth check {specs}/tiny_room.surv --plays=-3
