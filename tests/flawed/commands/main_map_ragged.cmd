# --map names a ragged map
synth main --spec {specs}/tiny_room.surv --map {flawed}/maps/ragged.txt
