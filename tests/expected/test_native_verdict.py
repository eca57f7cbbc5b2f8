"""The verdict-only stop of the native solver (``--verdictOnly``; the default when no output
needs the winning region W; ``--fullFixpoint`` turns it off).

Every iterate Z of ``nu Z`` contains W and the realizability condition is monotone in W, so
an initial condition that fails on some Z fails on W: the solver may stop there with the
verdict "unrealizable" (docs/native-solver.md, "Verdict-only stop").  Checked here on the
corpus and on generated family members: the verdict of plain runs, of ``--verdictOnly`` and
of the full fixpoint agree in both semantics; a stopped run claims no winning counts; a
realizable spec (which never stops early) gives the full run's counts; outputs that need W
refuse the option.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "tools" / "slugs" / "build" / "slugs"
CORPUS = ROOT.parent / "shared" / "corpus" / "slugs-examples"

sys.path.insert(0, str(ROOT / "bench"))
from families import cinderella, factory, moving_obstacle  # noqa: E402

CORPUS_SPECS = [p for p in sorted(CORPUS.glob("*.slugsin"))
                if "basicEvasion" not in p.name] if CORPUS.exists() else []
# (4, 2, 1, 2): unrealizable, the initial condition fails one round before the fixpoint ends
MEMBERS = [(factory, (4, 2, 1, 2)), (factory, (4, 2, 2, 1)), (cinderella, (5, 3, 12, 9)),
           (moving_obstacle, (8, 2))]


@pytest.fixture(scope="module")
def binary() -> Path:
    subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True)
    return BINARY


def solve(binary: Path, spec: Path, *options: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), *options, str(spec)], capture_output=True, text=True,
                          timeout=60)


def summary(binary: Path, spec: Path, *options: str) -> dict:
    p = solve(binary, spec, "--json", *options)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def member_specs(tmp: Path) -> list[Path]:
    out = []
    for mod, params in MEMBERS:
        f = tmp / (mod.name(*params) + ".slugsin")
        f.write_text(mod.generate(*params))
        out.append(f)
    return out


def check_spec(binary: Path, spec: Path) -> bool:
    """Verdicts agree everywhere; returns whether the verdict-only run stopped early."""
    stopped = False
    for sem in ([], ["--sysInitRoboticsSemantics"]):
        full = summary(binary, spec, "--fullFixpoint", *sem)
        quick = summary(binary, spec, "--verdictOnly", *sem)
        assert quick["realizable"] == full["realizable"], (spec, sem)
        assert quick["verdict_only"] and not full["verdict_only"] and not full["stopped_early"]
        if quick["stopped_early"]:
            stopped = True
            assert not quick["realizable"]
            assert quick["winning_all_encodings"] is None
            assert quick["winning_valid_range"] is None
            assert quick["iterations"]["z"] < full["iterations"]["z"]
        else:
            for key in ("winning_all_encodings", "winning_valid_range"):
                assert quick[key] == full[key], (spec, sem, key)
        verdict = "realizable" if full["realizable"] else "unrealizable"
        plain = solve(binary, spec, *sem)
        assert plain.returncode == 0 and f"RESULT: Specification is {verdict}." in plain.stderr
        assert "Note:" not in plain.stderr  # stderr stays upstream's
        code = solve(binary, spec, "--distinctExitCodes", *sem).returncode
        assert code == (10 if full["realizable"] else 20)
    return stopped


def test_corpus_verdicts(binary):
    if not CORPUS_SPECS:
        pytest.skip("shared corpus not present")
    for spec in CORPUS_SPECS:
        check_spec(binary, spec)


def test_family_members_stop_early_with_the_same_verdict(binary, tmp_path):
    stops = {spec.name: check_spec(binary, spec) for spec in member_specs(tmp_path)}
    assert stops["factory_4x2_1_2errors.slugsin"]  # the stop is exercised, not only allowed
    assert not stops["factory_4x2_2_1errors.slugsin"]  # realizable: never stops early


def test_progress_says_where_it_stopped(binary, tmp_path):
    spec = member_specs(tmp_path)[0]
    p = solve(binary, spec, "--progress")
    assert "the initial condition fails on Z (a superset of W) after round" in p.stderr
    assert "W not computed" in p.stderr


@pytest.mark.parametrize("options", [["--winning-region", "-"], ["--counterStrategy"],
                                     ["--fullFixpoint"]])
def test_options_that_need_w_refuse_the_stop(binary, tmp_path, options):
    spec = member_specs(tmp_path)[0]
    p = solve(binary, spec, "--verdictOnly", *options)
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr.startswith("Error: --verdictOnly ")
    assert "RESULT" not in p.stderr


def test_outputs_that_need_w_compute_it_by_default(binary, tmp_path):
    spec = member_specs(tmp_path)[0]
    p = solve(binary, spec, "--counterStrategy", "--progress")
    assert p.returncode == 0 and "unrealizable" in p.stderr
    assert "fixpoint stops here" not in p.stderr and "State 0" in p.stdout
    s = summary(binary, spec)
    assert not s["stopped_early"] and s["winning_all_encodings"] is not None
