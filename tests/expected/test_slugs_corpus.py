"""Native solver on upstream slugs' example corpus: verdicts in both initial-state semantics,
winning-state counts (all encodings and valid integer ranges), and the exact recovery of W
for upstream binaries (exercised with the native binary standing in for upstream)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from support import CORPUS

from synth.solve.slugs_backend import ensure_native, solve_slugsin

EXPECTED = json.loads((CORPUS / "expected.json").read_text()) if CORPUS.exists() else []
# basicEvasion takes about a minute natively: benchmark only (bench/bench_slugs.py --all).
SMALL = [e for e in EXPECTED if "basicEvasion" not in e["file"]]

pytestmark = pytest.mark.skipif(not CORPUS.exists(), reason="shared corpus not present")


def spec_file(entry: dict) -> Path:
    f = entry["file"]
    if f.endswith(".structuredslugs"):
        f = f[: -len(".structuredslugs")] + ".compiled.slugsin"
    return CORPUS / f


@pytest.fixture(scope="session")
def slugs() -> Path:
    return ensure_native()


def run_json(slugs: Path, spec: Path, *args: str) -> tuple[dict, str]:
    p = subprocess.run([str(slugs), "--json", *args, str(spec)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1]), p.stderr


def test_corpus_present():
    assert len(SMALL) >= 25


@pytest.mark.parametrize("entry", SMALL, ids=[e["file"] for e in SMALL])
def test_verdicts_and_counts(slugs, entry):
    spec = spec_file(entry)
    summary, err = run_json(slugs, spec)
    verdict = "realizable" if entry["realizable_default"] else "unrealizable"
    assert f"RESULT: Specification is {verdict}." in err.splitlines()
    assert summary["realizable"] == entry["realizable_default"]
    assert summary["winning_all_encodings"] == entry["winning_all_encodings"]
    assert summary["total_all_encodings"] == entry["total_all_encodings"]
    assert summary["winning_valid_range"] == entry["winning_valid_range"]
    assert summary["total_valid_range"] == entry["total_valid_range"]
    if entry["realizable_robotics"] is not None:
        rob, _ = run_json(slugs, spec, "--sysInitRoboticsSemantics")
        assert rob["realizable"] == entry["realizable_robotics"]
        assert rob["winning_all_encodings"] == entry["winning_all_encodings"]


@pytest.mark.parametrize("entry", SMALL, ids=[e["file"] for e in SMALL])
def test_front_end_loads_w_and_upstream_recovery_matches(slugs, entry):
    spec = spec_file(entry)
    native = solve_slugsin(spec)
    assert native.realizable == entry["realizable_default"]
    assert native.winning_states == entry["winning_all_encodings"]
    assert native.winning_states_valid == entry["winning_valid_range"]
    assert native.total_states_valid == entry["total_valid_range"]
    # An "upstream" run: verdict from the binary's RESULT line, W recovered by the dd fixpoint.
    up = solve_slugsin(spec, backend="slugs", slugs_path=slugs, robotics=True)
    assert up.realizable == entry["realizable_robotics"]
    assert native.bdd.copy(native.winning, up.bdd) == up.winning
    assert up.winning_states_valid == entry["winning_valid_range"]


def test_water_reservoir_w_is_not_the_strategy_projection(slugs, tmp_path):
    """DESIGN section 4: W has 726 states on water_reservoir (a strategy projection, 728)."""
    res = solve_slugsin(CORPUS / "water_reservoir.compiled.slugsin")
    assert res.winning_states == 726
