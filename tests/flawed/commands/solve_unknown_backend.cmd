# a backend that does not exist
synth solve {specs}/tiny_room.surv --backend cudd
