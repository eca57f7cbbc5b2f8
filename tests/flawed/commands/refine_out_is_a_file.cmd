# --out names an existing file
@file out
synth refine {specs}/case_study.surv --out {tmp}/out
