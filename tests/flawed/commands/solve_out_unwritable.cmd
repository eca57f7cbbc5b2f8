# -o where nothing can be created
synth solve {specs}/tiny_room.surv --backend explicit -o /proc/out
