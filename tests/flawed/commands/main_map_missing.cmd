# --map names nothing
synth main --spec {specs}/tiny_room.surv --map {tmp}/nope.txt
