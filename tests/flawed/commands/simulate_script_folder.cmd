# a scripted target that is a folder
synth simulate {specs}/tiny_room.surv --target scripted:{tmp} --no-pictures --out {tmp}/o
