# --agent outside the map
synth reach {specs}/tiny_room.surv --agent 999,0
