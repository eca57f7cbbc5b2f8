# a scripted target line that is not 'row col'
@write t.txt 0 2\n5 5 5
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/t.txt --no-pictures --out {tmp}/o
