# --spec names nothing
synth main --spec {tmp}/nope.surv
