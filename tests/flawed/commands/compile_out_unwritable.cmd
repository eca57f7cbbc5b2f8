# -o where nothing can be created
synth compile {specs}/tiny_room.surv -o /proc/synth-out/x
