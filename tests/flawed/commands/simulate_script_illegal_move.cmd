# a scripted target that jumps
@write t.txt 0 3\n2 0
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/t.txt --no-pictures --out {tmp}/o
