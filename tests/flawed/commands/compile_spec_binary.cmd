# binary data as a spec
@write s.surv \x00\x01\x02map
synth compile {tmp}/s.surv
