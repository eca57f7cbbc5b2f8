# --full maybe
synth check {specs}/tiny_room.surv --full maybe
