"""Maps: ASCII/PNG I/O, bad input, generators (determinism, connectivity, shipped maps)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from support import MAPS, REFERENCE_MAPS

from synth.errors import MapError
from synth.model.generators import (
    GENERATORS,
    arena_map,
    city_map,
    generate,
    largest_component,
    oblique_city_map,
)
from synth.model.grid import GridMap, load_map, parse_ascii, save_ascii, save_png
from synth.model.mapset import shipped_maps


def test_ascii_round_trip(tmp_path):
    g = parse_ascii("..#\n#..\n")
    assert g.shape == (2, 3) and g.n_free == 4
    assert g.free[0, 2] == False and g.index(1, 2) == 5 and g.cell(5) == (1, 2)  # noqa: E712
    save_ascii(g, tmp_path / "m.txt")
    assert load_map(tmp_path / "m.txt") == g


def test_comments_and_trailing_blank_lines():
    g = parse_ascii("; a comment\n..\n.#\n\n\n")
    assert g.shape == (2, 2)


@pytest.mark.parametrize(
    "text, where, what",
    [
        ("..x\n", "m.txt:1:3", "unknown map character"),
        ("..\n...\n", "m.txt:2:3", "ragged row"),
        ("", "m.txt:1:1", "empty map"),
        ("##\n##\n", "m.txt:1:1", "no free cell"),
        ("..\n\n..\n", "m.txt:2:1", "blank line inside"),
    ],
)
def test_bad_ascii(text, where, what):
    with pytest.raises(MapError) as err:
        parse_ascii(text, source="m.txt")
    assert str(err.value).startswith(where + ": ") and what in str(err.value)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(MapError, match="not found"):
        load_map(tmp_path / "nope.txt")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(MapError, match="holds no PNG data"):
        load_map(bad)
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"broken")
    with pytest.raises(MapError, match="unreadable PNG image"):
        load_map(bad)


def test_png_round_trip_and_threshold(tmp_path):
    g = parse_ascii(".#.\n...\n")
    save_png(g, tmp_path / "m.png")
    assert load_map(tmp_path / "m.png") == g
    from PIL import Image

    Image.fromarray(np.array([[255, 253], [254, 0]], dtype=np.uint8)).save(tmp_path / "t.png")
    assert load_map(tmp_path / "t.png").free.tolist() == [[True, False], [True, False]]


def test_reference_maps_load():
    fine = load_map(REFERENCE_MAPS / "chicago4_45_2454_5673_128.png")
    coarse = load_map(REFERENCE_MAPS / "chicago4_45_2454_5673_32.png")
    assert fine.shape == (128, 128) and coarse.shape == (32, 32)
    assert 0 < fine.n_free < 128 * 128


def test_gridmap_is_immutable_and_checked():
    g = parse_ascii("..\n")
    with pytest.raises(ValueError):
        g.free[0, 0] = False
    with pytest.raises(MapError):
        GridMap(np.zeros((2, 2), dtype=np.int8))


@pytest.mark.parametrize("family", sorted(GENERATORS))
def test_generators_deterministic_and_connected(family):
    a, b = generate(family, 48, seed=3), generate(family, 48, seed=3)
    c = generate(family, 48, seed=4)
    assert a == b and a != c
    _, n_components = ndimage.label(a.free)
    assert n_components == 1
    assert 0.2 < a.n_free / a.free.size < 0.95


def test_oblique_city_is_a_turned_city():
    # 64x64 window of a turned 93x93 city (ceil(sqrt(2) 64) + 2); 0 and 90 degrees are exact
    big = city_map(93, seed=5).free
    window = (slice(14, 78), slice(14, 78))
    assert np.array_equal(oblique_city_map(64, seed=5, angle=0.0).free,
                          largest_component(big[window]))
    assert np.array_equal(oblique_city_map(64, seed=5, angle=90.0).free,
                          largest_component(np.rot90(big)[window]))
    # the default angle is drawn from the seed: oblique edges are staircases, so many more 2x2
    # windows hold an odd number of free cells (a corner) than in the axis-aligned city
    def corners(f: np.ndarray) -> int:
        n = f[1:, 1:].astype(int) + f[:-1, 1:] + f[1:, :-1] + f[:-1, :-1]
        return int((n % 2 == 1).sum())

    assert corners(oblique_city_map(64, seed=5).free) > 2 * corners(big[window])


def test_arena_is_block_aligned():
    g = arena_map(64, block=4, seed=1)
    blocks = g.free.reshape(16, 4, 16, 4)
    assert (blocks.all(axis=(1, 3)) == blocks.any(axis=(1, 3))).all()


def test_shipped_maps_match_generator():
    for name, grid in shipped_maps().items():
        assert load_map(MAPS / f"{name}.txt") == grid, name
