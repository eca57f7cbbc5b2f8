# --out where nothing can be created
synth simulate {specs}/tiny_room.surv --out /proc/sim --no-pictures
