# -o inside a file
@file f
synth compile {specs}/tiny_room.surv -o {tmp}/f/sub
