# a scripted target file that does not exist
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/moves.txt --no-pictures --out {tmp}/o
