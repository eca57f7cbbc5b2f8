# a blocks image that is not the rectangles of a quadtree
@write b.txt abbb\naabb\nbbbb\n
@write s.surv map "{specs}/maps/tiny_room.txt"\nabstraction blocks "b.txt"\nagent speed 1 start (0, 0)\ntarget speed 1 start (2, 3)\nalways belief <= 1\n
synth refine {tmp}/s.surv --out {tmp}/out
