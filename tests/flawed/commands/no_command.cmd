# no subcommand
synth
