# refinement covers the allowed collision rule only (the theorem does not hold under forbidden)
synth refine {specs}/tiny_room.surv --out {tmp}/out
