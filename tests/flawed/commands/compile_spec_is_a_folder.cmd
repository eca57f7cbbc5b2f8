# the spec is a folder
synth compile {tmp}
