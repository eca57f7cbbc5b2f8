"""A map whose arena would take hours is refused before the build, with the estimate, at the
spec's abstraction line (the 4096 x 4096 maximum map computes one field of view per cell)."""

from __future__ import annotations

import os
import subprocess
import sys

from support import ROOT


def _solve(env_extra: dict, tmp_path) -> subprocess.CompletedProcess:
    env = {**os.environ, "SYNTH_CACHE": str(tmp_path / "cache"), **env_extra}
    return subprocess.run([sys.executable, "-m", "synth", "solve", "specs/case_study.surv",
                           "-o", str(tmp_path / "out")], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=300)


def test_an_arena_over_the_view_budget_is_refused_with_its_estimate(tmp_path):
    r = _solve({"SYNTH_MAX_VIEW_SECONDS": "0.001"}, tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "specs/case_study.surv:7:19:" in r.stderr and "field of view" in r.stderr
    assert "13,264 cells" in r.stderr and "SYNTH_MAX_VIEW_SECONDS" in r.stderr
    assert not (tmp_path / "out").exists()


def test_a_bad_budget_is_an_error(tmp_path):
    r = _solve({"SYNTH_MAX_VIEW_SECONDS": "soon"}, tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "SYNTH_MAX_VIEW_SECONDS must be a positive number" in r.stderr


def test_a_cached_arena_is_not_weighed(tmp_path):
    """The estimate is for a build: once the arena is cached the limit does not apply."""
    assert _solve({}, tmp_path).returncode == 0
    assert _solve({"SYNTH_MAX_VIEW_SECONDS": "0.001"}, tmp_path).returncode == 0


def test_the_largest_map_is_refused_at_the_default_budget():
    """4096 x 4096 free cells: about 16 days of views, far over the default hour."""
    import numpy as np

    from synth.compile.problem import MAX_VIEW_SECONDS
    from synth.model.visibility import views_seconds

    free = np.ones((4096, 4096), dtype=bool)
    assert views_seconds(free, None, int(free.sum())) > 100 * MAX_VIEW_SECONDS
    small = np.ones((128, 128), dtype=bool)
    assert views_seconds(small, None, int(small.sum())) < MAX_VIEW_SECONDS / 100


def test_a_block_abstraction_is_weighed_with_its_windowed_views():
    """Under a block abstraction one view per block scans the map and the others a window:
    the estimate is lower than one whole-map view per cell, the same for a ranged model (no
    windows), and still refuses the largest map at block 32."""
    import numpy as np

    from synth.compile.problem import MAX_VIEW_SECONDS
    from synth.model.visibility import VisibilityModel, block_views_seconds, views_seconds

    free = np.ones((512, 512), dtype=bool)
    n = int(free.sum())
    assert block_views_seconds(free, None, n, 4096) < 0.5 * views_seconds(free, None, n)
    ranged = VisibilityModel(radius=10)
    assert block_views_seconds(free, ranged, n, 4096) == views_seconds(free, ranged, n)
    huge = np.ones((4096, 4096), dtype=bool)
    assert block_views_seconds(huge, None, int(huge.sum()), 128 * 128) > 100 * MAX_VIEW_SECONDS
