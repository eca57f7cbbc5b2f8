# an unknown option
synth compile {specs}/tiny_room.surv --fast
