# no such spec
synth compile {tmp}/nope.surv
