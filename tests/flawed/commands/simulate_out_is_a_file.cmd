# --out names a file
@file out
synth simulate {specs}/tiny_room.surv --out {tmp}/out --no-pictures
