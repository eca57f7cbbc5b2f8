# --slugs names nothing
synth solve {specs}/tiny_room.surv --backend native --slugs {tmp}/none
