# --slugs names a folder
synth solve {specs}/tiny_room.surv --backend slugs --slugs {tmp}
