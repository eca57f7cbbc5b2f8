# --slugs runs but prints no verdict; -o keeps nothing
@exec fake #!/bin/sh\necho hello >&2
synth solve {specs}/tiny_room.surv --backend slugs --slugs {tmp}/fake -o {tmp}/out
