# an empty -o
synth compile {specs}/tiny_room.surv -o ''
