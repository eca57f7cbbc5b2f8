# --steps 0
synth main --spec {specs}/tiny_room.surv --steps 0
