"""Visibility: symmetry, the exact references (centre-to-centre los, and permissive against its
definition in tests/oracles/visibility.py), range behaviour, bitset tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import random_grid

from synth.model.grid import parse_ascii
from synth.model.visibility import (
    VisibilityModel,
    asymmetric_pairs,
    permissive_fov,
    segment_clear,
    visibility_table,
    visible_from,
)

seeds = st.integers(0, 10_000)
sizes = st.integers(3, 9)


@given(seeds, sizes, sizes)
def test_permissive_is_symmetric_without_help(seed, h, w):
    """tcod's FOV_PERMISSIVE_8 itself is symmetric on random maps (DESIGN section 5)."""
    g = random_grid(seed, h, w)
    assert asymmetric_pairs(g.free) == 0


@given(seeds, sizes, sizes)
def test_exact_los_is_contained_in_permissive(seed, h, w):
    """Where the models are meant to agree: a clear centre-to-centre segment is a permissive
    line."""
    g = random_grid(seed, h, w)
    los = visibility_table(g.free, VisibilityModel("los")).matrix()
    perm = visibility_table(g.free).matrix()
    assert not (los & ~perm).any()
    assert np.array_equal(los, los.T)


def test_convex_room_sees_everything():
    g = parse_ascii("....\n....\n....\n")
    for model in ("permissive", "los"):
        assert visibility_table(g.free, VisibilityModel(model)).matrix().all()


def test_wall_blocks_and_corner_touch_does_not():
    g = parse_ascii("...\n###\n...\n")
    m = visibility_table(g.free).matrix()
    assert not m[0, 3] and not m[0, 5]  # across the wall
    # the segment from (0,0) to (1,1) through the shared corner of two obstacles
    free = np.array([[True, False], [False, True]])
    assert segment_clear(free, (0, 0), (1, 1))


def test_segment_clear_by_hand():
    free = np.ones((3, 5), dtype=bool)
    free[1, 2] = False
    assert not segment_clear(free, (1, 0), (1, 4))  # straight through the obstacle
    assert segment_clear(free, (0, 0), (0, 4))
    # from (0,0) to (2,4): passes x=2.5 at y=1.5 -> the centre of (1,2): blocked
    assert not segment_clear(free, (0, 0), (2, 4))
    # from (0,1) to (2,4): at row 1 (y in [1,2]) x runs 1.5+(0.5)*3/2.. = 2.25..3.75: cols 2,3
    assert not segment_clear(free, (0, 1), (2, 4))
    assert segment_clear(free, (0, 3), (2, 4))


@pytest.mark.parametrize("model", ["permissive", "los"])
@pytest.mark.parametrize("radius", [0, 1, 1.5, 3])
def test_range_is_euclidean_and_symmetric(model, radius):
    g = parse_ascii("......\n......\n......\n......\n")
    vm = VisibilityModel(model, radius)
    m = visibility_table(g.free, vm).matrix()
    cells = np.argwhere(g.free)
    d2 = ((cells[:, None, :] - cells[None, :, :]) ** 2).sum(-1)
    assert np.array_equal(m, d2 <= radius * radius + 1e-9)


def test_obstacle_viewpoint_sees_nothing():
    g = parse_ascii(".#.\n")
    assert not visible_from(g.free, (0, 1)).any()


def test_table_bitsets_and_grids():
    g = random_grid(5, 7, 8)
    t = visibility_table(g.free)
    assert t.bits.dtype == np.uint8 and t.bits.shape == (t.n, (t.n + 7) // 8)
    m = t.matrix()
    for i in (0, t.n // 2, t.n - 1):
        assert np.array_equal(t.row(i), m[i])
        r, c = divmod(int(t.cells[i]), g.width)
        assert np.array_equal(t.grid_of(i), visible_from(g.free, (r, c)))
    assert np.array_equal(t.counts(), m.sum(1))


def test_one_cell_high_and_wide_maps_see_along_the_line():
    """tcod alone sees only the source on a 1 x N map; the padded call sees the whole corridor."""
    row = parse_ascii("......\n")
    col = parse_ascii(".\n.\n.\n.\n")
    assert visible_from(row.free, (0, 2)).all()
    assert visible_from(col.free, (1, 0)).all()
    assert not visible_from(parse_ascii("..#..\n").free, (0, 0))[0, 3]


@given(seeds, sizes, sizes)
def test_padding_changes_nothing_on_ordinary_maps(seed, h, w):
    import tcod

    g = random_grid(seed, h, w)
    for r, c in np.argwhere(g.free)[:4]:
        plain = tcod.map.compute_fov(g.free, (int(r), int(c)), light_walls=False,
                                     algorithm=tcod.constants.FOV_PERMISSIVE_8)
        padded = np.pad(g.free, 1, constant_values=False)
        via_pad = tcod.map.compute_fov(padded, (int(r) + 1, int(c) + 1), light_walls=False,
                                       algorithm=tcod.constants.FOV_PERMISSIVE_8)[1:-1, 1:-1]
        assert np.array_equal(plain & g.free, via_pad & g.free)


# permissive visibility against its definition -------------------------------------------------
@pytest.mark.parametrize("first", range(0, 240, 30))
def test_permissive_equals_its_definition(first):
    """tcod's FOV_PERMISSIVE_8 (each direction, before symmetrisation) equals the exact reference
    of tests/oracles/visibility.py ("some segment from the open square of a to the open square
    of t meets no open obstacle square") on 240 random small maps, and so does the table."""
    from oracles.visibility import compare, random_maps, visibility_matrix

    maps = list(random_maps(first, 30))
    n, pairs, differ = compare(maps, permissive_fov)
    assert n == 30 and pairs > 0 and not differ, [g.to_ascii() for g in differ[:3]]
    for g in maps[:5]:
        assert np.array_equal(visibility_table(g.free).matrix(), visibility_matrix(g.free))


@pytest.mark.parametrize("rows,a,t,visible", [
    ([".#", "#."], (0, 0), (1, 1), True),          # a one-point gap between obstacle corners
    ([".#..", "#...", "...."], (0, 0), (1, 2), True),  # through the gap, then sideways
    ([".#..", "#...", "...."], (0, 0), (2, 0), False),  # only along an edge: cells are open
    (["..#", "##."], (0, 0), (1, 2), True),         # the one-point gap at (1, 2)
    (["...", ".#.", "..."], (0, 0), (2, 2), False),  # the pillar's corner is the only way
    (["...", ".#.", "..."], (0, 0), (2, 1), True),   # past the pillar's corner
    (["....", ".##.", "...."], (0, 0), (2, 3), False),
    (["#.#", "###", "#.#"], (0, 1), (2, 1), False),
])
def test_the_reading_on_hand_made_maps(rows, a, t, visible):
    """Obstacles and cells are open squares: segments may pass a lattice point between two
    obstacles or run along an obstacle's edge, but must start and end inside the cells."""
    from oracles.visibility import sees

    g = parse_ascii("\n".join(rows) + "\n")
    assert sees(g.free, a, t) is visible
    assert bool(visible_from(g.free, a)[t]) is visible
    assert bool(visible_from(g.free, t)[a]) is visible


def test_small_maps_do_not_corrupt_memory():
    """libtcod's permissive FOV overflows its bump pool on small cluttered maps (a 2 x 2 map
    with one free cell among them); every call now has the border of fov_padding.  Run in a
    fresh interpreter with glibc's heap checks, which abort on corruption."""
    import os
    import subprocess
    import sys

    from synth.model.visibility import fov_padding

    assert all((h + 2 * fov_padding(h, w)) * (w + 2 * fov_padding(h, w))
               >= 2 * (h + 1) * (w + 1) for h in range(1, 40) for w in range(1, 40))
    code = ("import itertools, numpy as np\n"
            "from synth.model.visibility import FovKernel, permissive_fov\n"
            "for h, w in [(2, 2), (2, 3), (3, 2), (3, 3)]:\n"
            "    for bits in itertools.product([0, 1], repeat=h * w):\n"
            "        free = np.array(bits, dtype=bool).reshape(h, w)\n"
            "        k = FovKernel(free)\n"
            "        for r, c in np.argwhere(free):\n"
            "            for _ in range(10):\n"
            "                permissive_fov(free, r, c); k(int(r), int(c))\n"
            "print('ok')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "MALLOC_CHECK_": "3"}, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-500:]


@given(st.integers(0, 10_000), st.integers(2, 30), st.integers(2, 30),
       st.floats(0, 14), st.booleans())
def test_a_ranged_view_on_its_window_equals_the_whole_map_view(seed, h, w, radius, corner):
    """The ranged view is computed on the window of cells within range (O(range^2)); it equals
    tcod's view on the whole map with the same radius, masked to the range."""
    from synth.model.visibility import _range_mask, permissive_fov

    grid = random_grid(seed, h, w, 0.3)
    cells = np.argwhere(grid.free)
    r, c = (int(x) for x in (cells[0] if corner else cells[len(cells) // 2]))
    R = int(np.ceil(radius)) + 1
    full = permissive_fov(grid.free, r, c, R) & grid.free
    full &= _range_mask(grid.free.shape, (r, c), radius)
    assert (visible_from(grid.free, (r, c), VisibilityModel("permissive", radius)) == full).all()


def test_the_view_estimate_grows_with_the_map():
    """The arena's cost estimate (views_seconds): one view per free cell, each scanning the map;
    a 4096 x 4096 open map is days of work, a 128 x 128 one about a second."""
    from synth.model.visibility import views_seconds

    small, big = np.ones((128, 128), dtype=bool), np.ones((4096, 4096), dtype=bool)
    assert views_seconds(small, None, int(small.sum())) < 10
    assert views_seconds(big, None, int(big.sum())) > 86_400
    assert views_seconds(small, VisibilityModel("los"), 10) > \
        views_seconds(small, None, 10)
