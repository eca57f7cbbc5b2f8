# -o names a file
@file out
synth solve {specs}/tiny_room.surv --backend explicit -o {tmp}/out
