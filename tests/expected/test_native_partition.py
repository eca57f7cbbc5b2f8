"""Partitioned transition relations in the native solver (docs/native-solver.md, "Partitioned
transition relations"): the schedule and the clusters it reports, W equal to the monolithic
relations, and the run reports (--json keys, --progress lines).

The games are members of ``bench/families/pursuit.py``, which have the layout of the compiled
surveillance games (target block above the agent block, one line per relation): with the
view constraint on the agent's next position ``S(a', t')`` shares the agent's next bits with
the move relation ``AM(a, a')``, and the schedule must put ``S`` first; with ``VIS(a, t')``
(no next agent bit) ``AM`` comes first and eliminates a' at once.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "tools" / "slugs" / "build" / "slugs"
sys.path.insert(0, str(ROOT / "bench"))
from families import factory, pursuit  # noqa: E402


def same_region(a: Path, b: Path) -> bool:
    """Two DDDMP files of W denote the same set (loaded into one manager by name)."""
    from dd import cudd

    names = [ln.split()[1:] for ln in a.read_text().splitlines()
             if ln.startswith(".orderedvarnames")][0]
    m = cudd.BDD()
    for n in names:
        m.declare(n)
    return m.load(str(a))[0] == m.load(str(b))[0]


@pytest.fixture(scope="module")
def slugs() -> Path:
    subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True,
                   capture_output=True)
    return BINARY


def run(slugs: Path, spec: Path, flags: list[str], w_file: Path | None = None
        ) -> tuple[dict, str]:
    extra = ["--winning-region", str(w_file)] if w_file else []
    p = subprocess.run([str(slugs), "--json", *extra, *flags, str(spec)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1]), p.stderr


def lines_of(spec: Path, section: str) -> list[int]:
    """Line numbers of the formulas of one section (comments skipped)."""
    out, inside = [], False
    for k, line in enumerate(spec.read_text().splitlines(), start=1):
        if line.startswith("["):
            inside = line.strip() == f"[{section}]"
        elif inside and line.strip() and not line.startswith("#"):
            out.append(k)
    return out


@pytest.mark.parametrize("after", [True, False])
def test_schedule_order(slugs, tmp_path, after):
    spec = tmp_path / "p.slugsin"
    spec.write_text(pursuit.generate(16, 1, 2, 4, after))
    am, view = lines_of(spec, "SYS_TRANS")  # the generator writes AM, then the view line
    r, _ = run(slugs, spec, ["--clusterNodes", "0", "--staticOrder"])
    p = r["partition"]
    assert p["enabled"] and p["sys_conjuncts"] == 2 and p["cluster_nodes"] == 0
    # S(a', t') before AM(a, a'); AM before VIS(a, t')
    assert p["sys_lines"] == ([[view], [am]] if after else [[am], [view]])
    assert p["env_lines"] == [lines_of(spec, "ENV_TRANS")]
    assert len(p["sys_clusters"]) == 2 and all(n > 0 for n in p["sys_clusters"])
    # a budget that holds both conjuncts merges them into one cluster
    r, _ = run(slugs, spec, ["--clusterNodes", "1000000", "--staticOrder"])
    assert len(r["partition"]["sys_lines"]) == 1
    assert sorted(r["partition"]["sys_lines"][0]) == [am, view]


GAMES = [(pursuit, (16, 1, 2, 4, True)), (pursuit, (16, 1, 2, 4, False)),
         (pursuit, (32, 2, 3, 8, True)), (factory, (4, 3, 2, 1))]


@pytest.mark.parametrize("game", GAMES, ids=[m.name(*a) for m, a in GAMES])
def test_partitioned_equals_monolithic(slugs, tmp_path, game):
    module, params = game
    spec = tmp_path / "g.slugsin"
    spec.write_text(module.generate(*params))
    ref, _ = run(slugs, spec, ["--monolithic"], tmp_path / "mono.dddmp")
    assert ref["partition"] == {"enabled": False}
    for k, flags in enumerate([[], ["--clusterNodes", "0"], ["--clusterNodes", "1"],
                               ["--clusterNodes", "0", "--staticOrder"]]):
        w = tmp_path / f"p{k}.dddmp"
        r, _ = run(slugs, spec, flags, w)
        for key in ("realizable", "winning_all_encodings", "winning_valid_range"):
            assert r[key] == ref[key], (flags, key)
        assert same_region(tmp_path / "mono.dddmp", w), flags


def test_partition_and_run_reports(slugs, tmp_path):
    spec = tmp_path / "p.slugsin"
    spec.write_text(pursuit.generate(32, 2, 3, 8, True))
    r, err = run(slugs, spec, ["--progress"])
    rounds = [ln for ln in err.splitlines() if ln.startswith("progress: fixpoint round")]
    assert len(rounds) == r["iterations"]["z"] > 1
    assert "RESULT: Specification is" in err
    assert set(r["phase_cpu_seconds"]) == set(r["phase_seconds"])
    assert r["gc"]["count"] >= 0 and r["gc"]["seconds"] >= 0
    assert r["cox_seconds"]["exists_sys"] >= 0 and r["cox_seconds"]["forall_env"] >= 0
    p = r["partition"]
    assert p["sys_conjuncts"] == sum(len(c) for c in p["sys_lines"])
    assert p["env_conjuncts"] == sum(len(c) for c in p["env_lines"])
    assert r["bdd_nodes"]["sys_trans"] <= sum(p["sys_clusters"])
    quiet, err = run(slugs, spec, [])
    assert "progress" not in err and quiet["winning_all_encodings"] == r["winning_all_encodings"]


def test_recluster_after_reordering(slugs, tmp_path):
    """Clusters formed in the declaration order are merged once sifting has shrunk them; W
    stays the monolithic W."""
    from families import cinderella

    spec = tmp_path / "c.slugsin"
    spec.write_text(cinderella.generate(5, 3, 12, 9))
    ref, _ = run(slugs, spec, ["--monolithic", "--staticOrder"], tmp_path / "ref.dddmp")
    r, _ = run(slugs, spec, [], tmp_path / "w.dddmp")  # sifts once, after the clusters formed
    p = r["partition"]
    assert r["reorder"]["count"] > 0 and p["reclusters"] >= 1
    assert sorted(x for c in p["sys_lines"] for x in c) == lines_of(spec, "SYS_TRANS")
    assert r["winning_all_encodings"] == ref["winning_all_encodings"]
    assert same_region(tmp_path / "ref.dddmp", tmp_path / "w.dddmp")
    s, _ = run(slugs, spec, ["--staticOrder"])
    assert s["partition"]["reclusters"] == 0


def test_shared_inputs_get_the_larger_env_budget(slugs, tmp_path):
    """A primed input in most ENV_TRANS lines (a factory line's error inputs) clusters
    ENV_TRANS with --sharedClusterNodes (default 20000); other specs and SYS_TRANS keep
    --clusterNodes; the budget changes the clusters, never W."""
    spec = tmp_path / "f.slugsin"
    spec.write_text(factory.generate(4, 3, 2, 1))
    r, _ = run(slugs, spec, [], tmp_path / "shared.dddmp")
    p = r["partition"]
    # err (1 bit), errpos (2 bits) and errtask (2 bits) occur in every task line
    assert p["shared_inputs"] == 5
    assert p["env_cluster_nodes"] == 20000 and p["cluster_nodes"] == 2000
    assert len(p["env_clusters"]) < p["env_conjuncts"]
    off, _ = run(slugs, spec, ["--sharedClusterNodes", "0"], tmp_path / "off.dddmp")
    assert off["partition"]["env_cluster_nodes"] == 2000
    assert off["partition"]["shared_inputs"] == 5
    assert len(off["partition"]["env_clusters"]) > len(p["env_clusters"])
    for key in ("realizable", "winning_all_encodings", "winning_valid_range"):
        assert r[key] == off[key], key
    assert same_region(tmp_path / "shared.dddmp", tmp_path / "off.dddmp")
    seven, _ = run(slugs, spec, ["--sharedClusterNodes", "7"])
    assert seven["partition"]["env_cluster_nodes"] == 7
    # --clusterNodes alone holds for both relations; with --sharedClusterNodes each its own
    alone, _ = run(slugs, spec, ["--clusterNodes", "0"])
    assert alone["partition"]["env_cluster_nodes"] == 0
    assert len(alone["partition"]["env_clusters"]) == alone["partition"]["env_conjuncts"]
    both, _ = run(slugs, spec, ["--clusterNodes", "0", "--sharedClusterNodes", "30000"])
    assert both["partition"]["env_cluster_nodes"] == 30000
    assert both["partition"]["cluster_nodes"] == 0

    plain = tmp_path / "p.slugsin"
    plain.write_text(factory.generate(4, 3, 2, 0))  # no errors: no shared input
    q, _ = run(slugs, plain, [])
    assert q["partition"]["shared_inputs"] == 0
    assert q["partition"]["env_cluster_nodes"] == 2000
