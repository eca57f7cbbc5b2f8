# --slugs names a folder
synth check {specs}/tiny_room.surv --backend slugs --slugs {tmp}
