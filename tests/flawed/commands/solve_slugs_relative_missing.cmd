# --slugs ./x stays a path (and does not exist)
synth solve {specs}/tiny_room.surv --backend slugs --slugs ./myslugs
