# the native solver fails; -o keeps nothing
@exec bad #!/bin/sh\necho 'Error: out of memory' >&2\nexit 1
synth solve {specs}/tiny_room.surv --backend native --slugs {tmp}/bad -o {tmp}/out
