# compile without a spec
synth compile
