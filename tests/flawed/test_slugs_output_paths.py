"""The native solver's outputs (issue 26): every output path is checked before the solve, no
output may be the input or another output, every write is checked (a full disk or a closed
standard output is an error, exit 1), and a failed write leaves the target as it was."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from synth.solve.slugs_backend import ensure_native

SPEC = ("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\nb' \n[SYS_LIVENESS]\nb\n[ENV_LIVENESS]\na\n")


@pytest.fixture(scope="module")
def slugs() -> Path:
    return ensure_native()


@pytest.fixture
def spec(tmp_path) -> Path:
    f = tmp_path / "in.slugsin"
    f.write_text(SPEC)
    return f


def _run(slugs: Path, *args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(slugs), *args], capture_output=True, text=True, timeout=60, **kw)


def _refused_before_solving(p: subprocess.CompletedProcess, words: str) -> None:
    assert p.returncode == 1, p.stderr
    assert p.stderr.startswith("Error: ") and words in p.stderr, p.stderr
    assert "RESULT" not in p.stderr, "the outputs must be checked before the solve"


def test_an_output_that_is_the_input_is_refused_and_the_input_kept(slugs, spec) -> None:
    for args in (["--explicitStrategy", str(spec), str(spec)],
                 ["--winning-region", str(spec), str(spec)],
                 ["--symbolicStrategy", str(spec), str(spec)]):
        _refused_before_solving(_run(slugs, *args), "is the input file")
        assert spec.read_text() == SPEC
    link = spec.parent / "alias.slugsin"
    os.symlink(spec, link)
    _refused_before_solving(_run(slugs, "--winning-region", str(link), str(spec)),
                            "is the input file")
    assert spec.read_text() == SPEC


def test_two_outputs_naming_one_file_are_refused(slugs, spec, tmp_path) -> None:
    out = tmp_path / "x.dddmp"
    _refused_before_solving(_run(slugs, "--winning-region", str(out), "--symbolicStrategy",
                                 str(out), str(spec)), "same file as another output")
    assert not out.exists()


def test_a_bad_output_path_is_refused_before_the_solve(slugs, spec, tmp_path) -> None:
    _refused_before_solving(_run(slugs, "--winning-region", str(tmp_path / "no" / "w.dddmp"),
                                 str(spec)), "does not exist")
    _refused_before_solving(_run(slugs, "--winning-region", str(tmp_path), str(spec)),
                            "is a folder")
    _refused_before_solving(_run(slugs, "--explicitStrategy", str(spec), str(tmp_path)),
                            "is a folder")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full on this system")
def test_a_full_disk_is_an_error(slugs, spec) -> None:
    for args, kw in ((["--explicitStrategy", str(spec), "/dev/full"], {}),
                     (["--winning-region", "/dev/full", str(spec)], {}),
                     (["--symbolicStrategy", "/dev/full", str(spec)], {})):
        p = _run(slugs, *args, **kw)
        assert p.returncode == 1 and "could not write" in p.stderr, (args, p.stderr)
    with open("/dev/full", "w") as full:
        p = subprocess.run([str(slugs), "--json", str(spec)], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=60)
    assert p.returncode == 1 and "could not write the results to standard output" in p.stderr


def test_a_closed_standard_output_is_an_error_when_results_go_there(slugs, spec,
                                                                    tmp_path) -> None:
    p = subprocess.run(f"'{slugs}' --json '{spec}' >&-", shell=True, capture_output=False,
                       stderr=subprocess.PIPE, text=True, timeout=60)
    _refused_before_solving(p, "standard output is closed")
    # with stdout closed, a file output still goes to its file (not to descriptor 1)
    w = tmp_path / "w.dddmp"
    p = subprocess.run(f"'{slugs}' --winning-region '{w}' '{spec}' >&-", shell=True,
                       stderr=subprocess.PIPE, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert w.read_text().startswith(".ver DDDMP-2.0")


def test_outputs_replace_the_old_file_whole_and_leave_no_temporary(slugs, spec,
                                                                   tmp_path) -> None:
    strat, w = tmp_path / "strategy.txt", tmp_path / "w.dddmp"
    strat.write_text("old")
    os.chmod(strat, 0o640)
    p = _run(slugs, "--explicitStrategy", "--winning-region", str(w), str(spec), str(strat))
    assert p.returncode == 0, p.stderr
    assert strat.read_text().startswith("State 0 with rank")
    assert oct(strat.stat().st_mode & 0o777) == oct(0o640)
    assert w.read_text().startswith(".ver DDDMP-2.0")
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".slugs-out")]


def test_many_trivial_trans_lines_are_one_pass(slugs, tmp_path) -> None:
    """200,000 TRANS lines that are TRUE or repeat one another: dropped before the cluster
    schedule (which is quadratic in the lines), so the solver answers; the time limit is a
    hang guard, not a benchmark (bench/: 0.9 s on the 2-core machine)."""
    f = tmp_path / "many.slugsin"
    f.write_text("[INPUT]\na\n[OUTPUT]\nb\n[SYS_TRANS]\n" + "| b' ! b'\n" * 100_000
                 + "| b' a\n" * 100_000 + "[SYS_LIVENESS]\nb\n")
    p = _run(slugs, "--json", str(f))
    assert p.returncode == 0 and "realizable" in p.stderr, p.stderr


def test_a_hundred_thousand_declared_inputs(slugs, tmp_path) -> None:
    """100,000 input bits: the reordering blocks are inserted last pair first (ascending
    insertions walk BuDDy's sorted block list each time: minutes); a hang guard, no timing."""
    f = tmp_path / "inputs.slugsin"
    f.write_text("[INPUT]\n" + "".join(f"x{i}\n" for i in range(100_000))
                 + "[OUTPUT]\nb\n[SYS_TRANS]\nb'\n")
    p = _run(slugs, str(f))
    assert p.returncode == 0 and "realizable" in p.stderr, p.stderr
