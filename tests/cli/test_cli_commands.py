"""The composing subcommands (reach, check, simulate, main) end to end on small specs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import MAPS, ROOT

SMALL = """
map "{map}"
{abstraction}
agent speed 2 start (0, 0)
target speed 1 start (0, 2)
visibility permissive
belief partition one
always belief <= 1
collision allowed
patrol window 5
planner steps 12 gain exact target random seed 3
"""


def write_spec(tmp_path: Path, map_name: str, block: int | None = None) -> Path:
    text = SMALL.format(map=(MAPS / map_name).as_posix(),
                        abstraction=f"abstraction block {block}" if block else "")
    p = tmp_path / "small.surv"
    p.write_text(text)
    return p


def synth(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synth", *args], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def arena_spec(tmp_path_factory) -> Path:
    """The case-study configuration on a 16x16 arena (the 64x64 generator, 4x4 blocks)."""
    from synth.model.generators import arena_map
    from synth.model.grid import save_ascii
    from synth.model.mapset import coarse

    d = tmp_path_factory.mktemp("spec")
    save_ascii(coarse(arena_map(64, seed=1), 4), d / "arena_16.txt")
    text = SMALL.format(map=(d / "arena_16.txt").as_posix(), abstraction="")
    (d / "small.surv").write_text(text)
    return d / "small.surv"


def test_reach_json(arena_spec, tmp_path):
    r = synth("reach", str(arena_spec), "--json", "-o", str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("reach_set", "paths", "seconds", "layers", "winning"):
        assert key in out
    assert out["winning"] and len(out["reach_set"]) == sum(1 for _ in out["paths"])
    for cell, path in out["paths"].items():
        assert path[-1] == [int(x) for x in cell.split(",")]
    assert (tmp_path / "reach.png").stat().st_size > 0


def test_reach_bad_cells_are_one_line_errors(arena_spec):
    r = synth("reach", str(arena_spec), "--agent", "999,0")
    assert r.returncode == 2 and "outside" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = synth("reach", str(arena_spec), "--agent", "zero")
    assert r.returncode == 2 and "ROW,COL" in r.stderr


def test_check_concrete_grid(arena_spec):
    r = synth("check", str(arena_spec), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["sound"] and out["violations"] == 0 and out["backends_agree"]
    assert {"sound", "violations", "conservatism", "seconds"} <= set(out)


def test_check_abstraction_full_and_plays(tmp_path):
    spec = write_spec(tmp_path, "clutter_32.txt", block=2)
    r = synth("check", str(spec), "--json", "--plays", "2", "--steps", "10",
              "--cross-check", "concrete")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["sound"] is True
    assert all(c["status"] in ("certified", "exhaustive") for c in out["claims"])
    for c in out["claims"]:  # a nonempty abstract W is certified; an empty one exhaustive
        if c["claim"].startswith("abstraction soundness") and "cross-check" not in c["claim"]:
            assert c["status"] == "certified" or c["winning_pairs"] == 0, c
    assert 0.0 <= out["conservatism"] <= 1.0


def test_simulate_patrol_and_baseline(arena_spec, tmp_path):
    r = synth("simulate", str(arena_spec), "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["steps"] == 12 and out["guard_violations"] == 0
    assert {"receding_gain_sum", "decision_seconds_median", "decision_seconds_p95"} <= set(out)
    med, p95 = out["decision_seconds_median"], out["decision_seconds_p95"]
    assert med <= p95 <= out["decision_seconds_max"]
    assert (tmp_path / "run.gif").stat().st_size > 0
    r = synth("simulate", str(arena_spec), "--json", "--baseline", "still", "--no-pictures",
              "--target", "evasive", "--out", str(tmp_path))
    assert r.returncode == 0 and json.loads(r.stdout)["decisions"] == 0


def test_simulate_scripted_target_errors(arena_spec, tmp_path):
    script = tmp_path / "t.txt"
    script.write_text("0 2\n5 5 5\n")
    r = synth("simulate", str(arena_spec), "--target", f"scripted:{script}", "--no-pictures",
              "--out", str(tmp_path))
    assert r.returncode == 2 and f"{script}:2:1:" in r.stderr


def test_main_job_writes_everything(arena_spec, tmp_path):
    r = synth("main", "--spec", str(arena_spec), "--out", str(tmp_path), "--steps", "8")
    assert r.returncode == 0, r.stderr
    for f in ("summary.json", "report.md", "map.png", "winning_region.png", "reach.png",
              "run.gif", "baseline.gif", "small.slugsin", "small.structuredslugs",
              "small.encoding.json", "check.json"):
        assert (tmp_path / f).exists(), f
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["realizable"] and summary["check"]["sound"]
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert not leftovers


def test_simulate_with_the_hybrid_gain(arena_spec, tmp_path):
    from synth.cli.gains import gain_function
    from synth.model.gain import exact_gain

    r = synth("simulate", str(arena_spec), "--json", "--gain", "hybrid", "--planner", "paper",
              "--no-pictures", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["gain"] == "hybrid" and out["guard_violations"] == 0
    # the hybrid is the exact gain at the CNN's proposals among the candidates (R*)
    fn, used = gain_function("hybrid", 100)
    assert used == "hybrid"
    free = np.ones((20, 20), dtype=bool)
    free[5:15, 9] = False
    seen = np.zeros_like(free)
    seen[:, :9] = True
    cand = np.zeros_like(free)
    cand[:, 5:12] = True
    g = fn(free, seen, cand)
    assert g.max() > 0 and not (g * ~cand).any()
    assert np.array_equal(g[g > 0], exact_gain(free, seen)[g > 0])
    assert gain_function("auto", 100)[1] == "exact"
    assert gain_function("auto", 512 * 512)[1] == "hybrid"


@pytest.mark.parametrize("backend", ["native", "explicit"])
def test_a_large_games_solve_says_its_phases(tmp_path, monkeypatch, capsys, backend) -> None:
    """From LARGE_GAME states on, solve says each phase on stderr as it starts (compile, solve,
    import for the native path); below it, nothing; stdout stays one JSON line."""
    import synth.cli.common as common
    from synth.cli import main

    spec = write_spec(tmp_path, "arena_32.txt", block=4)
    assert main(["solve", str(spec), "--backend", backend, "--json"]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == ""
    monkeypatch.setattr(common, "LARGE_GAME", 0)
    assert main(["solve", str(spec), "--backend", backend, "--json"]) == 0
    loud = capsys.readouterr()
    assert json.loads(loud.out)["realizable"] == json.loads(quiet.out)["realizable"]
    phases = ["compiling", "solving with the native solver", "importing W"] \
        if backend == "native" else ["solving"]
    lines = loud.err.splitlines()
    assert len(lines) == len(phases)
    assert all(p in line for p, line in zip(phases, lines, strict=True))


def test_main_explains_an_unrealizable_spec_and_runs_on_its_refinement(tmp_path) -> None:
    """make synth on an unrealizable spec: the explanation and the refinement in the summary
    and the report, the original's compiled files kept apart, every later stage on the refined
    spec it wrote (which solve reads back as realizable).  The map: a 12 x 12 random map where
    block 2 is unrealizable and the refinement proves the spec realizable."""
    from support import random_grid

    from synth.model.grid import save_ascii

    grid = random_grid(51, 12, 12, 0.25)
    cells = np.argwhere(grid.free)
    save_ascii(grid, tmp_path / "map.txt")
    spec = tmp_path / "small.surv"
    spec.write_text(f'map "map.txt"\nabstraction block 2\nagent speed 2 start ({cells[0][0]}, '
                    f'{cells[0][1]})\ntarget speed 1 start ({cells[-1][0]}, {cells[-1][1]})\n'
                    "belief partition one\nalways belief <= 1\n")
    out = tmp_path / "small"
    p = synth("main", "--spec", str(spec), "--out", str(out), "--steps", "5", "--json",
              cwd=ROOT)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["original"]["realizable"] is False and s["original"]["spec"] == str(spec)
    assert s["explanation"]["realizable"] is False
    assert s["refinement"]["realizable"] is True and s["realizable"] is True
    assert s["refinement"]["ending"] == "realizable"
    assert s["spec"] == s["refinement"]["spec"] == str(out / "refined.surv")
    assert s["simulation"]["run"]["guard_violations"] == 0
    for f in ("counterplay.png", "refined.surv", "refine_blocks.png",
              "original/small.slugsin", "report.md", "run.gif"):
        assert (out / f).is_file(), f
    report = (out / "report.md").read_text()
    assert "The spec as written is unrealizable" in report
    assert "## Why the spec is unrealizable" in report and "## Refinement (CEGAR)" in report
    again = synth("solve", str(out / "refined.surv"), "--json", cwd=ROOT)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["realizable"] is True


def test_main_on_a_spec_the_refinement_proves_unrealizable(tmp_path) -> None:
    """tiny_ring (no spatial abstraction, one belief region, k = 6): the refinement proves it
    unrealizable (the fine map's game itself; regions are not split by default), the job says
    so and simulates nothing."""
    out = tmp_path / "ring"
    p = synth("main", "--spec", "specs/tiny_ring.surv", "--out", str(out), "--steps", "5",
              "--json", cwd=ROOT)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["realizable"] is False and "original" not in s
    assert s["explanation"]["least_k"] == 7
    assert s["refinement"]["ending"] == "unrealizable" and s["refinement"]["realizable"] is False
    assert s["refinement"]["counterplay_validated"] is True
    assert Path(s["refinement"]["counterplay"]).is_file()
    assert "unrealizable (proved by the may game)" in (out / "report.md").read_text()


def test_main_says_why_an_unrealizable_spec_was_not_refined(tmp_path) -> None:
    """Under the forbidden collision rule the theorem behind the refinement does not hold: the
    job explains the spec, says the refinement was not run and why, and simulates nothing."""
    text = (ROOT / "specs" / "tiny_ring.surv").read_text()
    text = text.replace('"maps/tiny_ring.txt"', f'"{(MAPS / "tiny_ring.txt").as_posix()}"')
    spec = tmp_path / "ring_forbidden.surv"
    spec.write_text(text + "\ncollision forbidden\n")
    out = tmp_path / "out"
    p = synth("main", "--spec", str(spec), "--out", str(out), "--json", cwd=ROOT)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["realizable"] is False and "original" not in s and s["simulation"] == {}
    assert s["explanation"]["realizable"] is False
    assert s["refinement"]["realizable"] is None and "forbidden" in s["refinement"]["skipped"]
    report = (out / "report.md").read_text()
    assert "## Why the spec is unrealizable" in report and "Not run:" in report
