# --map names nothing
synth reach {specs}/tiny_room.surv --map {tmp}/nope.txt
