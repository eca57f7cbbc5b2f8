"""``synth main`` as a pipeline of stages stored by content (synth.cli.stage_store): a rerun is
served, a changed input or a damaged entry is recomputed, ``--no-cache`` and ``--check quick``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import ROOT

from synth.model.generators import city_map
from synth.model.grid import save_ascii

SPEC = """map "map.txt"
abstraction block 2
agent speed 2 start ({a})
target speed 1 start (0, 5)
belief partition one
always belief <= 1
collision allowed
"""


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    """A realizable block-2 spec on a 24 x 24 city, and a fresh stage store for it."""
    d = tmp_path_factory.mktemp("pipeline")
    grid = city_map(24, seed=0)
    save_ascii(grid, d / "map.txt")
    a = np.argwhere(grid.free)[0]
    (d / "s.surv").write_text(SPEC.format(a=f"{a[0]}, {a[1]}"))
    return d


def main(job: Path, out: str, *extra: str) -> dict:
    env = {**os.environ, "SYNTH_CACHE": str(job / "cache")}
    r = subprocess.run([sys.executable, "-m", "synth", "main", "--spec", str(job / "s.surv"),
                        "--out", str(job / out), "--steps", "6", "--json", *extra],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def served(summary: dict) -> dict[str, bool]:
    return {k: v["served_from_cache"] for k, v in summary["cache"].items()}


def test_a_rerun_is_served_from_the_store_and_says_so(job):
    first = main(job, "one")
    assert served(first) == {"compile": False, "check": False, "simulation": False}
    assert first["check"]["sound"] is True
    again = main(job, "two")
    assert served(again) == {"compile": True, "check": True, "simulation": True}
    assert again["check"]["claims"] == first["check"]["claims"]
    assert again["simulation"]["run"]["receding_gain_sum"] == \
        first["simulation"]["run"]["receding_gain_sum"]
    assert again["simulation"]["run"]["fine_map"] == first["simulation"]["run"]["fine_map"]
    names = {p.relative_to(job / "one").as_posix() for p in (job / "one").rglob("*")}
    assert names == {p.relative_to(job / "two").as_posix() for p in (job / "two").rglob("*")}
    assert Path(again["simulation"]["run"]["files"]["gif"]).parent == job / "two"
    check = json.loads((job / "two" / "check.json").read_text())
    assert check["certificate"] == str(job / "two" / "certificate")
    assert check["cache"]["served_from_cache"] is True
    assert "Served from the stage store" in (job / "two" / "report.md").read_text()
    verify = subprocess.run([sys.executable, "-m", "synth", "check", "--verify",
                             str(job / "two" / "certificate")], capture_output=True, text=True,
                            cwd=ROOT, timeout=600)
    assert verify.returncode == 0, verify.stderr


def test_a_damaged_entry_or_no_cache_is_recomputed(job):
    main(job, "warm")
    stored = sorted((job / "cache" / "stages").glob("check-*"))
    assert stored
    for entry in stored:
        for f in entry.rglob("*.dddmp"):
            f.write_text(f.read_text() + "\n")  # one byte more: its digest no longer matches
    damaged = main(job, "damaged")
    assert served(damaged) == {"compile": True, "check": False, "simulation": True}
    fresh = main(job, "fresh", "--no-cache")
    assert not any(served(fresh).values())


def test_a_changed_input_is_another_key(job, tmp_path):
    main(job, "base")
    text = (job / "s.surv").read_text()
    try:
        (job / "s.surv").write_text(text.replace("always belief <= 1", "always belief <= 2"))
        changed = main(job, "changed")
        assert not any(served(changed).values())
    finally:
        (job / "s.surv").write_text(text)


def test_the_quick_check_samples_the_soundness_claim(job):
    quick = main(job, "quick", "--check", "quick")
    assert quick["check_mode"] == "quick" and served(quick)["check"] is False
    claims = {c["claim"]: c for c in quick["check"]["claims"]}
    assert claims["abstraction soundness: G p_1"]["status"] == "sampled"
    assert quick["check"]["sound"] is None
    assert "check (quick)" in (job / "quick" / "report.md").read_text()


def test_a_camera_is_a_new_key_and_the_whole_job_runs_with_it(job):
    """A spec with a camera: another key for every stage; the main job certifies it on the
    concrete game with the same camera, tracks its runs on the fine map, and the map picture
    is drawn with the sensors."""
    text = (job / "s.surv").read_text()
    try:
        (job / "s.surv").write_text(text.replace("always belief <= 1",
                                                 "camera at (12, 12)\nalways belief <= 1"))
        out = main(job, "camera")
        assert not any(served(out).values())
        assert out["check"]["sound"] is True, out["check"]
        assert out["simulation"]["run"]["fine_map"]["held"] is True
        assert (job / "camera" / "map.png").read_bytes()[:4] == b"\x89PNG"
        assert out["cameras"] == [[12, 12]] and out["alarm_cells"] == 0
        assert "1 camera at (12, 12)" in (job / "camera" / "report.md").read_text()
    finally:
        (job / "s.surv").write_text(text)
