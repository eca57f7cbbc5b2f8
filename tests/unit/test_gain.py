"""The exact gain of paper eq. 1 (synth.model.gain) against brute force and across its methods."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth.model.gain import (
    GainField,
    exact_gain,
    receding_gain,
    seen_from,
    visibility_counts,
    visible_window,
    window_seen,
)
from synth.model.generators import city_map, clutter_map, rooms_map
from synth.model.visibility import VisibilityModel, visible_from


def brute_gain(free: np.ndarray, seen: np.ndarray, model=None) -> np.ndarray:
    """g(l) = |V(l) u Omega| - |Omega| with Python sets, Omega over free cells."""
    omega = {tuple(c) for c in np.argwhere(seen & free)}
    out = np.zeros(free.shape)
    for r, c in np.argwhere(free):
        v = {tuple(x) for x in np.argwhere(visible_from(free, (int(r), int(c)), model))}
        out[r, c] = len(v | omega) - len(omega)
    return out


@st.composite
def map_and_seen(draw):
    h, w = draw(st.integers(3, 11)), draw(st.integers(3, 11))
    seed = draw(st.integers(0, 10**6))
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) > draw(st.sampled_from([0.0, 0.2, 0.4]))
    free[0, 0] = True
    seen = rng.random((h, w)) < draw(st.sampled_from([0.0, 0.3, 0.7, 1.0]))
    return free, seen


@settings(max_examples=40, deadline=None)
@given(map_and_seen())
def test_exact_gain_matches_brute_force(case):
    free, seen = case
    ref = brute_gain(free, seen)
    counts = visibility_counts(free)
    for method in ("auto", "symmetric", "direct"):
        assert np.array_equal(exact_gain(free, seen, method=method), ref), method
    assert np.array_equal(exact_gain(free, seen, counts=counts, method="complement"), ref)
    assert np.all(exact_gain(free, seen)[~free] == 0)


def test_exact_gain_with_range_and_los_models():
    free = rooms_map(14, seed=3).free
    rng = np.random.default_rng(1)
    seen = rng.random(free.shape) < 0.4
    for model in (VisibilityModel(radius=4.0), VisibilityModel("los")):
        assert np.array_equal(exact_gain(free, seen, model=model), brute_gain(free, seen, model))


def test_candidates_restrict_the_result():
    free = city_map(40, seed=2).free
    seen = seen_from(free, [tuple(np.argwhere(free)[0])])
    full = exact_gain(free, seen)
    cells = [tuple(c) for c in np.argwhere(free)[::7]]
    part = exact_gain(free, seen, cells)
    mask = np.zeros(free.shape, dtype=bool)
    mask[tuple(np.array(cells).T)] = True
    assert np.array_equal(part[mask], full[mask])
    assert np.all(part[~mask] == 0)
    assert np.array_equal(exact_gain(free, seen, mask, method="symmetric"), part)


@pytest.mark.parametrize("family", ["city", "rooms", "clutter"])
def test_windowed_field_of_view_equals_whole_map(family):
    gen = {"city": city_map, "rooms": rooms_map, "clutter": clutter_map}[family]
    free = gen(260, seed=5).free  # above the size where windows are used
    cells = np.argwhere(free)
    rng = np.random.default_rng(0)
    for k in rng.choice(len(cells), 60, replace=False):
        cell = (int(cells[k][0]), int(cells[k][1]))
        win, sub = visible_window(free, cell)
        full = np.zeros(free.shape, dtype=bool)
        full[win] = sub
        assert np.array_equal(full, visible_from(free, cell)), cell


@pytest.mark.parametrize("K", [None, 1, 3])
def test_gain_field_incremental_matches_recomputation(K):
    free = city_map(36, seed=4).free
    counts = visibility_counts(free)
    field = GainField(free, K, counts=counts)
    assert np.array_equal(field.gain, counts)
    rng = np.random.default_rng(2)
    cells = np.argwhere(free)
    history = []
    for _ in range(7):
        cell = tuple(int(v) for v in cells[rng.integers(len(cells))])
        expected_new = exact_gain(free, window_seen(free, history, K))[cell]
        assert field.visit(cell) == expected_new
        history.append(cell)
        omega = window_seen(free, history, K)
        assert np.array_equal(field.seen, omega)
        assert np.array_equal(field.gain, exact_gain(free, omega))


def test_receding_gain_metric():
    free = np.ones((3, 9), dtype=bool)
    free[:, 4] = False  # a wall: two rooms of 3 x 4 cells
    left, right = (1, 0), (1, 8)
    n = 24
    r = receding_gain(free, [left, right, left, left, right], K=1)
    # step 0 is 0 by convention; each switch sees its whole side anew with K = 1
    assert np.allclose(r, [0, 12 / n, 12 / n, 0, 12 / n])
    r5 = receding_gain(free, [left, right, left, right], K=5)
    assert np.allclose(r5, [0, 12 / n, 0, 0])
    # standing still for K steps: the other side counts as unseen again
    path = [right] + [left] * 6 + [right]
    assert receding_gain(free, path, K=5)[-1] == pytest.approx(12 / n)


@pytest.mark.parametrize(
    "grid, seen, exc",
    [
        (np.ones((4, 4)), np.zeros((4, 4), bool), TypeError),
        (np.full((4, 4), np.nan), np.zeros((4, 4), bool), ValueError),
        (np.ones(4, bool), np.zeros(4, bool), ValueError),
        (np.ones((4, 4), bool), np.zeros((4, 5), bool), ValueError),
        (np.ones((4, 4), bool), np.zeros((4, 4), np.int64), TypeError),
        (np.ones((4, 4), bool), np.full((4, 4), np.nan), ValueError),
    ],
)
def test_bad_input_is_rejected(grid, seen, exc):
    with pytest.raises(exc):
        exact_gain(grid, seen)


def test_bad_method_and_field_arguments():
    free = np.ones((3, 3), bool)
    with pytest.raises(ValueError, match="unknown method"):
        exact_gain(free, free, method="magic")
    with pytest.raises(ValueError, match="needs counts"):
        exact_gain(free, free, method="complement")
    with pytest.raises(ValueError, match="outside"):
        exact_gain(free, free, [(5, 5)])
    with pytest.raises(ValueError, match="K"):
        GainField(free, 0)
    free[1, 1] = False
    with pytest.raises(ValueError, match="not a free cell"):
        GainField(free).visit((1, 1))


def test_reused_fov_structure_equals_visible_from():
    from synth.model.visibility import FovKernel

    free = city_map(48, seed=8).free
    fov = FovKernel(free)
    cells = np.argwhere(free)
    for k in np.random.default_rng(3).permutation(len(cells))[:150]:
        cell = (int(cells[k][0]), int(cells[k][1]))
        assert np.array_equal(fov(*cell), visible_from(free, cell)), cell


@pytest.mark.parametrize("shape", [(1, 6), (6, 1), (1, 1), (2, 5)])
def test_every_gain_method_sees_what_visible_from_sees_on_thin_maps(shape):
    """One visibility everywhere: on maps one cell high, tcod alone sees only the source cell,
    so every road into it must pad (the gain once counted 1 where ``visible_from`` saw 6)."""
    free = np.ones(shape, dtype=bool)
    seen = np.zeros(shape, dtype=bool)
    want = brute_gain(free, seen)
    assert want.max() == free.size
    counts = visibility_counts(free)
    assert np.array_equal(counts, want)
    for method in ("symmetric", "direct", "complement"):
        got = exact_gain(free, seen, method=method, counts=counts)
        assert np.array_equal(got, want), method


def test_windowed_sum_with_neighbour_starts_equals_whole_map_sum():
    from synth.model.gain import _accumulate

    free = city_map(260, seed=6).free
    cells = np.argwhere(free)[5000:5300]  # raster order: neighbours, as in exact_gain
    total = np.zeros(free.shape, dtype=np.int32)
    _accumulate(total, free, cells, +1, VisibilityModel())
    ref = np.zeros(free.shape, dtype=np.int32)
    for r, c in cells:
        ref += visible_from(free, (int(r), int(c)))
    assert np.array_equal(total, ref)


def test_process_pool_sums_equal_one_process(monkeypatch):
    import synth.model.gain as gain_mod
    from synth.model.pool import is_started

    monkeypatch.setattr(gain_mod, "_PARALLEL_MIN_CELLS", 50)  # a small map takes the pool path
    free = rooms_map(40, seed=4).free
    seen = seen_from(free, [tuple(int(v) for v in np.argwhere(free)[7])])
    counts = visibility_counts(free, workers=1)
    assert np.array_equal(visibility_counts(free, workers=2), counts)
    for method in ("symmetric", "complement"):
        one = exact_gain(free, seen, method=method, counts=counts, workers=1)
        two = exact_gain(free, seen, method=method, counts=counts, workers=2)
        assert np.array_equal(one, two), method
    assert np.array_equal(exact_gain(free, seen, workers=2), brute_gain(free, seen))
    monkeypatch.setenv("SYNTH_WORKERS", "2")
    assert np.array_equal(exact_gain(free, seen), one)
    with pytest.raises(ValueError, match="workers"):
        exact_gain(free, seen, workers=0)
    assert gain_mod.warm_pool(2) == 2 and is_started(2)  # started, and kept for reuse
    assert gain_mod.warm_pool(1) == 1
