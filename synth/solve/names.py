"""The names of the solver backends (no imports: the command line builds its parser from
them without loading any solver)."""

BACKENDS = ("native", "explicit", "slugs")
