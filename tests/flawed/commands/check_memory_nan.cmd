# --memory nan
synth check {specs}/tiny_room.surv --memory nan
