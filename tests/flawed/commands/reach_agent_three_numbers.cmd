# --agent with three numbers
synth reach {specs}/tiny_room.surv --agent 1,2,3
