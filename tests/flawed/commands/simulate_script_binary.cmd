# a binary file as the scripted target
@write t.bin \x00\x01\x02\x03
synth simulate {specs}/tiny_room.surv --target scripted:{tmp}/t.bin --no-pictures --out {tmp}/o
