# --backend slugs with neither --slugs nor SLUGS
@unsetenv SLUGS
synth solve {specs}/tiny_room.surv --backend slugs
