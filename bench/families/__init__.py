"""Parametric GR(1) benchmark families, written for this project from each game's description.

Each module has ``generate(...) -> str`` (the ``.slugsin`` text) and ``name(...) -> str``:

* ``moving_obstacle``: a robot evading a 2 x 2 obstacle with glitches on an n x n grid;
* ``cinderella``: the Cinderella-stepmother bucket game;
* ``factory``: an assembly line with two robot arms and transient errors;
* ``pursuit``: keeping a moving target in view on a grid, with the variable layout and the
  one-line-per-relation structure of the compiled surveillance games (issue 14);
* ``surveillance``: the project's own surveillance game (rooms maps of growing size),
  compiled by ``synth compile``.

``PRESETS`` lists the members the benchmark runs (``small``: seconds each; ``large``: the
instances that push a solver, up to minutes).
"""

from __future__ import annotations

from . import cinderella, factory, moving_obstacle, pursuit

PRESETS: dict[str, dict[str, list[tuple]]] = {
    "small": {
        "moving_obstacle": [(8, 2), (16, 4), (24, 6), (32, 8)],
        "cinderella": [(5, 1, 6, 2), (5, 3, 12, 9), (6, 1, 14, 5), (6, 2, 14, 6)],
        "factory": [(5, 4, 2, 0), (5, 4, 2, 1), (5, 4, 3, 1), (5, 5, 3, 2)],
        "pursuit": [(32, 1, 2, 6, 1), (64, 3, 4, 16, 1), (64, 1, 2, 8, 0)],
        "surveillance": [(16,), (32,)],
    },
    "large": {
        "moving_obstacle": [(48, 12), (64, 16), (96, 24), (128, 32)],
        "cinderella": [(7, 2, 14, 6), (7, 3, 14, 9), (7, 1, 16, 4)],
        "factory": [(6, 4, 2, 1), (7, 5, 3, 2), (7, 5, 3, 6), (7, 5, 4, 10)],
        "pursuit": [(128, 6, 8, 32, 1), (256, 12, 16, 64, 1)],
        "surveillance": [(64,), (96,)],
    },
}

GENERATORS = {
    "moving_obstacle": moving_obstacle,
    "cinderella": cinderella,
    "factory": factory,
    "pursuit": pursuit,
}
