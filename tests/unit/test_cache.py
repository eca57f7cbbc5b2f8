"""The arena cache: its key follows the code, the versions and the request; every unreadable
entry is rebuilt; an unwritable cache is not an error (the round trip and the version keys are in
tests/semantics/test_game.py)."""

from __future__ import annotations

import numpy as np
from support import random_grid

import synth.model.cache as cache
from synth.model.abstraction import block_arena


def test_the_key_follows_the_code(tmp_path, monkeypatch) -> None:
    grid = random_grid(3, 8, 8)
    key = cache.arena_key(grid, "block", 2)
    monkeypatch.setattr(cache, "code_digest", lambda: "changed")
    assert cache.arena_key(grid, "block", 2) != key
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    before = cache.source_digest([a, b])
    a.write_text("x = 1  # a comment\n")
    assert cache.source_digest([a, b]) != before
    assert cache.source_digest([tmp_path / "missing.py"]) == cache.source_digest(
        [tmp_path / "also_missing.py"])


def test_every_unreadable_entry_is_rebuilt(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("SYNTH_CACHE", str(tmp_path))
    grid = random_grid(4, 8, 8)
    calls = []

    def build():
        calls.append(1)
        return block_arena(grid, 2, 1, 1)

    first = cache.cached_arena(grid, build, "block", 2, 1, 1, name="g/2")
    entry = next(tmp_path.glob("arena-*.npz"))
    good = entry.read_bytes()
    # arrays that load but do not make an arena (an asymmetric visibility matrix)
    with np.load(entry) as f:
        d = {k: f[k] for k in f.files}
    d["arena_vis"] = np.packbits(np.triu(np.ones((first.n, first.n), dtype=bool)), axis=1)
    bad = tmp_path / "bad.npz"
    np.savez(bad, **d)
    for damage in ("folder", bad.read_bytes(), good[:100]):
        entry.unlink() if entry.is_file() else entry.rmdir()
        if damage == "folder":
            entry.mkdir()
        else:
            entry.write_bytes(damage)
        before = len(calls)
        again = cache.cached_arena(grid, build, "block", 2, 1, 1, name="g/2")
        assert len(calls) == before + 1, damage if isinstance(damage, str) else len(damage)
        assert np.array_equal(again.vis, first.vis)


def test_an_unwritable_cache_is_not_an_error(tmp_path, monkeypatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("SYNTH_CACHE", str(blocker / "cache"))
    grid = random_grid(5, 6, 6)
    arena = cache.cached_arena(grid, lambda: block_arena(grid, 2, 1, 1), "block", 2, 1, 1,
                               name="g/2")
    assert arena.n > 0 and arena.name == "g/2"


def _small_problem(tmp_path, k: int = 1):
    from synth.compile.problem import load_problem
    from synth.model.grid import save_ascii

    grid = random_grid(7, 8, 10, 0.25)
    cells = np.argwhere(grid.free)
    save_ascii(grid, tmp_path / "map.txt")
    (tmp_path / "s.surv").write_text(
        f'map "map.txt"\nabstraction block 2\nagent speed 1 start ({cells[0][0]}, '
        f'{cells[0][1]})\ntarget speed 1 start ({cells[-1][0]}, {cells[-1][1]})\n'
        f"always belief <= {k}\n")
    return load_problem(tmp_path / "s.surv")


def test_the_slugsin_for_a_solve_is_cached_by_the_game_and_checked(tmp_path, monkeypatch):
    """A second solve of the same game reads its .slugsin from the cache (the same text as the
    compiler's); a damaged entry is compiled again; another objective is another key."""
    from synth.compile import compile_problem
    from synth.compile.compiler import cached_slugsin, slugsin_key

    monkeypatch.setenv("SYNTH_CACHE", str(tmp_path / "cache"))
    problem = _small_problem(tmp_path)
    text, _, hit = cached_slugsin(problem)
    assert not hit and text == compile_problem(problem, structured=False).slugsin
    again, _, hit = cached_slugsin(problem)
    assert hit and again == text
    (entry,) = (tmp_path / "cache").glob("slugsin-*.slugsin")
    entry.write_text(text.replace("[SYS_TRANS]", "[SYS_TRANS]\n0"))  # a damaged entry
    repaired, _, hit = cached_slugsin(problem)
    assert not hit and repaired == text
    (tmp_path / "k2").mkdir()
    other = _small_problem(tmp_path / "k2", k=2)
    assert slugsin_key(other) != slugsin_key(problem)
    monkeypatch.setenv("SYNTH_CACHE", "off")
    assert cached_slugsin(problem)[2] is False
