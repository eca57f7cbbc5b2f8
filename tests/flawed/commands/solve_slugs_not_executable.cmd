# --slugs names a file that cannot run
@file slugs
synth solve {specs}/tiny_room.surv --backend slugs --slugs {tmp}/slugs
