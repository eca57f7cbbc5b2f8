# a subcommand that does not exist
synth verify {specs}/tiny_room.surv
