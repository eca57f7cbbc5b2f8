# --max-rounds must be at least 1
synth refine {specs}/case_study.surv --max-rounds 0 --out {tmp}/out
