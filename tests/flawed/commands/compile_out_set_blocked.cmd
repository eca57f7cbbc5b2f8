# a folder where an output file goes: nothing of the set is written
@dir D/tiny_room.slugsin
synth compile {specs}/tiny_room.surv -o {tmp}/D
