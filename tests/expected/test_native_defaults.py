"""The native solver's default configuration (dynamic reordering, partitioned transition
relations) computes exactly what the static order with monolithic relations computes: same
verdict, same winning counts, the same winning region W.

Configurations of ``tools/slugs/build/slugs`` on every corpus spec (basicEvasion aside, for
time) and on small members of the generated benchmark families (``bench/families``):
``--staticOrder --monolithic`` (the reference: the pre-issue-13 defaults); the defaults;
``--reorderFirst 64``, which reorders early and often so that sifting runs on every spec,
small ones included; ``--monolithic`` (one BDD per relation); ``--clusterNodes 0`` (every
TRANS line its own cluster, the longest quantification schedules).  W is compared exactly:
each run writes it as DDDMP (``--winning-region``) and both files are loaded into one
dd.cudd manager by variable name, whatever order each was written in.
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
CONFIGS = {"static": ["--staticOrder", "--monolithic"], "default": [],
           "eager": ["--reorderFirst", "64"], "monolithic": ["--monolithic"],
           "singletons": ["--clusterNodes", "0"]}

sys.path.insert(0, str(ROOT / "bench"))
from families import cinderella, factory, moving_obstacle, pursuit  # noqa: E402

FAMILY_MEMBERS = [
    (moving_obstacle, (8, 2)),
    (moving_obstacle, (12, 3, False)),
    (cinderella, (4, 1, 4, 2)),
    (cinderella, (5, 3, 12, 9)),
    (factory, (4, 3, 2, 0)),
    (factory, (4, 2, 2, 1)),
    (pursuit, (16, 1, 2, 4, True)),
]


def corpus_specs() -> list[Path]:
    if not (CORPUS / "expected.json").exists():
        return []
    out = []
    for e in json.loads((CORPUS / "expected.json").read_text()):
        f = e["file"]
        if f.endswith(".structuredslugs"):
            f = f[: -len(".structuredslugs")] + ".compiled.slugsin"
        if "basicEvasion" not in f:
            out.append(CORPUS / f)
    return out


@pytest.fixture(scope="module")
def slugs() -> Path:
    subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True,
                   capture_output=True)
    return BINARY


def solve(slugs: Path, spec: Path, flags: list[str], w_file: Path) -> dict:
    p = subprocess.run([str(slugs), "--json", "--winning-region", str(w_file), *flags,
                        str(spec)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def var_names(dddmp: Path) -> list[str]:
    for line in dddmp.read_text().splitlines():
        if line.startswith(".orderedvarnames"):
            return line.split()[1:]
    raise AssertionError(f"no .orderedvarnames in {dddmp}")


def same_region(a: Path, b: Path) -> bool:
    from dd import cudd

    names = var_names(a)
    assert sorted(names) == sorted(var_names(b))
    m = cudd.BDD()
    for n in names:
        m.declare(n)
    return m.load(str(a))[0] == m.load(str(b))[0]


def check_all_configs(slugs: Path, spec: Path, tmp_path: Path) -> dict[str, dict]:
    runs = {c: solve(slugs, spec, flags, tmp_path / f"{c}.dddmp") for c, flags in CONFIGS.items()}
    keys = ("realizable", "winning_all_encodings", "winning_valid_range", "total_valid_range")
    for c in CONFIGS:
        if c == "static":
            continue
        for k in keys:
            assert runs[c][k] == runs["static"][k], (spec.name, c, k)
        assert same_region(tmp_path / "static.dddmp", tmp_path / f"{c}.dddmp"), (spec.name, c)
    assert runs["static"]["reorder"]["count"] == 0
    return runs


@pytest.mark.parametrize("spec", corpus_specs(), ids=lambda p: p.name)
def test_corpus_same_under_reordering(slugs, tmp_path, spec):
    check_all_configs(slugs, spec, tmp_path)


@pytest.mark.parametrize("member", FAMILY_MEMBERS,
                         ids=[m.name(*a) for m, a in FAMILY_MEMBERS])
def test_families_same_under_reordering(slugs, tmp_path, member):
    module, params = member
    spec = tmp_path / (module.name(*params) + ".slugsin")
    spec.write_text(module.generate(*params))
    runs = check_all_configs(slugs, spec, tmp_path)
    assert runs["eager"]["reorder"]["count"] > 0  # sifting really ran


def test_reordering_reported(slugs, tmp_path):
    """--json tells whether reordering was on and how often it ran."""
    spec = tmp_path / "m.slugsin"
    spec.write_text(moving_obstacle.generate(8, 2))
    r = solve(slugs, spec, ["--reorderFirst", "64"], tmp_path / "w.dddmp")
    assert r["reorder"]["enabled"] is True and r["reorder"]["count"] >= 1
    assert r["reorder"]["seconds"] >= 0
    s = solve(slugs, spec, ["--noReorder"], tmp_path / "w2.dddmp")
    assert s["reorder"] == {"enabled": False, "count": 0, "seconds": 0.0, "capped": False}


def reorderings(slugs: Path, spec: Path, flags: list[str]) -> tuple[list[str], dict]:
    p = subprocess.run([str(slugs), "--json", "--reorderVerbose", *flags, str(spec)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    # "reorder #k: LIVE -> AFTER nodes, SECONDS s ...": the node counts, not the seconds
    lines = [ln.split(",")[0] for ln in p.stderr.splitlines() if ln.startswith("reorder #")]
    return lines, json.loads(p.stdout.strip().splitlines()[-1])["reorder"]


def test_the_reordering_cap_counts_work(slugs, tmp_path):
    """The time cap is estimated from the work done, not read from a clock (docs/native-solver.md,
    "The cap counts work"): on a factory line where the cap binds, two runs of one spec make
    the same reorderings at the same node counts."""
    spec = tmp_path / "f.slugsin"
    spec.write_text(factory.generate(5, 5, 3, 2))
    flags: list[str] = []
    first, r1 = reorderings(slugs, spec, flags)
    second, r2 = reorderings(slugs, spec, flags)
    assert len(first) >= 3 and r1["capped"]
    assert first == second and r1["count"] == r2["count"] and r1["capped"] == r2["capped"]
