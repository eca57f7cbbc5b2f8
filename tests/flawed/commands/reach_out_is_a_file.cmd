# -o names a file
@file out
synth reach {specs}/tiny_room.surv -o {tmp}/out
