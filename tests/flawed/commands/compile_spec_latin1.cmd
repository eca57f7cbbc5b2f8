# a Latin-1 spec
@write s.surv # caf\xe9\nmap "x.txt"
synth compile {tmp}/s.surv
