# --agent is not ROW,COL
synth reach {specs}/tiny_room.surv --agent zero
