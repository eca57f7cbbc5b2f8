# a target behaviour that does not exist
synth simulate {specs}/tiny_room.surv --target sneaky --no-pictures --out {tmp}/o
