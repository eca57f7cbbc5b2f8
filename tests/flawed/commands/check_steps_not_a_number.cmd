# --steps abc
synth check {specs}/tiny_room.surv --steps abc
