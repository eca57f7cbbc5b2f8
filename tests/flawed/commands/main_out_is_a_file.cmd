# --out names a file
@file out
synth main --spec {specs}/tiny_room.surv --out {tmp}/out
