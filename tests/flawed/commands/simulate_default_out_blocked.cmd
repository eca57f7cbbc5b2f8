# the default folder out/NAME is a file
@file out
synth simulate {specs}/tiny_room.surv --no-pictures
