# an empty scripted target file
@write t.txt # nothing\n
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/t.txt --no-pictures --out {tmp}/o
