# --map names a JPEG file called .png
synth check {specs}/tiny_room.surv --map {flawed}/maps/jpeg_named_png.png
