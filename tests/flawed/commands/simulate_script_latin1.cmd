# a Latin-1 scripted target file
@write t.txt # d\xe9but\n0 2
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/t.txt --no-pictures --out {tmp}/o
