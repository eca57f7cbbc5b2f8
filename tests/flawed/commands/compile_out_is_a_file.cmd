# -o names an existing file
@file out
synth compile {specs}/tiny_room.surv -o {tmp}/out
