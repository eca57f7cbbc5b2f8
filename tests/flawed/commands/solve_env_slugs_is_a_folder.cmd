# SLUGS names a folder
@env SLUGS={tmp}
synth solve {specs}/tiny_room.surv --backend slugs
