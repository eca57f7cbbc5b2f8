# --target on an obstacle
synth reach {specs}/tiny_ring.surv --target 2,2
