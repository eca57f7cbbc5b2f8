# --slugs with the explicit solver
synth solve {specs}/tiny_room.surv --backend explicit --slugs {tmp}/x
