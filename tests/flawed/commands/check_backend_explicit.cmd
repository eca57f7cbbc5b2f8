# check compares slugs backends only
synth check {specs}/tiny_room.surv --backend explicit
