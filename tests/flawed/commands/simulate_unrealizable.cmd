# nothing to simulate
synth simulate {specs}/tiny_ring.surv --no-pictures --out {tmp}/o
