# --map names a folder
synth reach {specs}/tiny_room.surv --map {tmp}
