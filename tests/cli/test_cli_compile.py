"""The ``synth compile`` and ``synth solve`` commands (DESIGN.md section 7)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from support import ROOT, SPECS

from synth.cli import SUBCOMMANDS, build_parser, main
from synth.solve.slugs_backend import NATIVE_BINARY


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_every_subcommand_is_listed_once_and_parses() -> None:
    names = [cmd.NAME for cmd in SUBCOMMANDS]
    assert names == ["compile", "solve", "reach", "check", "explain", "simulate", "play", "sweep",
                     "refine", "main"]
    for cmd in SUBCOMMANDS:
        assert callable(cmd.add_arguments) and callable(cmd.run)
    args = build_parser().parse_args(["solve", "x.surv", "--backend", "explicit"])
    assert args._run is SUBCOMMANDS[1].run


def test_compile_writes_three_files(tmp_path, capsys) -> None:
    rc, out, _ = _run(capsys, "compile", str(SPECS / "tiny_corridor.surv"), "-o", str(tmp_path))
    assert rc == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["tiny_corridor.encoding.json", "tiny_corridor.slugsin",
                     "tiny_corridor.structuredslugs"]
    assert "tiny_corridor.slugsin" in out and "BDD nodes" in out and " s" in out
    man = json.loads((tmp_path / "tiny_corridor.encoding.json").read_text())
    assert man["variables"][0]["bits"][0] == "tr@0.0.4"  # 4 map rows and a row of beliefs
    assert [v["kind"] for v in man["target"]["values"]].count("belief") == 3
    slugsin = (tmp_path / "tiny_corridor.slugsin").read_text()
    assert "[INPUT]\ntr@2\ntr@1\ntr@0.0.4\ntc@2\ntc@1\ntc@0.0.6\n" in slugsin  # msb first
    assert "## Variable limits: 0<=tr'<=4" in slugsin


def test_compile_json(tmp_path, capsys) -> None:
    rc, out, _ = _run(capsys, "compile", str(SPECS / "tiny_room.surv"), "-o", str(tmp_path),
                      "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["bytes"]["slugsin"] == (tmp_path / "tiny_room.slugsin").stat().st_size
    assert d["locations"] == 12 and d["objective"] == "G"


def test_solve_explicit_json(capsys) -> None:
    rc, out, _ = _run(capsys, "solve", str(SPECS / "tiny_room.surv"), "--backend", "explicit",
                      "--json")
    assert rc == 0
    d = json.loads(out)
    for key in ("realizable", "winning_states", "seconds", "backend"):
        assert key in d
    assert d["realizable"] is True and d["backend"] == "explicit"
    assert d["winning_states"] == 132 and d["states"] == 144


def test_solve_unrealizable_still_exits_0(capsys) -> None:
    rc, out, _ = _run(capsys, "solve", str(SPECS / "tiny_ring.surv"), "--backend", "explicit")
    assert rc == 0 and "unrealizable" in out


@pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")
@pytest.mark.parametrize("name", ["tiny_ring.surv", "tiny_corridor.surv"])
def test_solve_native_agrees_with_explicit(name: str, tmp_path, capsys) -> None:
    _, out_e, _ = _run(capsys, "solve", str(SPECS / name), "--backend", "explicit", "--json")
    rc, out_n, _ = _run(capsys, "solve", str(SPECS / name), "--backend", "native", "--json",
                        "-o", str(tmp_path))
    assert rc == 0
    e, n = json.loads(out_e), json.loads(out_n)
    assert n["backend"] == "native"
    assert (n["realizable"], n["winning_states"]) == (e["realizable"], e["winning_states"])
    assert n["winning_states_slugs"] >= n["winning_states"]
    stem = name.removesuffix(".surv")
    assert (tmp_path / f"{stem}.solve.json").exists()
    assert (tmp_path / f"{stem}.slugsin").exists()


def test_errors_exit_2_with_caret_and_no_output(tmp_path, capsys) -> None:
    spec = tmp_path / "bad.surv"
    spec.write_text('map "m.txt"\nagnet speed 1\n')
    out_dir = tmp_path / "out"
    rc, out, err = _run(capsys, "compile", str(spec), "-o", str(out_dir))
    assert rc == 2
    lines = err.splitlines()
    assert lines[0] == f"{spec}:2:1: unknown keyword 'agnet' (did you mean 'agent'?)"
    assert lines[1].strip() == "agnet speed 1" and lines[2].strip() == "^"
    assert "Traceback" not in err
    assert not out_dir.exists()


def test_error_after_parsing_writes_nothing(tmp_path, capsys) -> None:
    (tmp_path / "m.txt").write_text("...\n.#.\n...\n")
    spec = tmp_path / "s.surv"
    spec.write_text('map "m.txt"\nagent speed 1 start (1, 1)\ntarget speed 1 start (0, 0)\n'
                    "always belief <= 1\n")
    rc, _, err = _run(capsys, "solve", str(spec), "--backend", "explicit", "-o",
                      str(tmp_path / "o"))
    assert rc == 2 and err.startswith(f"{spec}:2:21: cell (1, 1) is an obstacle")
    assert not (tmp_path / "o").exists()


def test_missing_spec_and_bad_usage(capsys) -> None:
    rc, _, err = _run(capsys, "compile", "nope.surv")
    assert rc == 2 and err.startswith("nope.surv: spec file not found")
    with pytest.raises(SystemExit) as info:
        main(["solve", str(SPECS / "tiny_room.surv"), "--backend", "fast"])
    assert info.value.code == 2


def test_python_dash_m_entry_point(tmp_path) -> None:
    r = subprocess.run([sys.executable, "-m", "synth", "compile",
                        str(SPECS / "tiny_room.surv"), "-o", str(tmp_path), "--json"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["name"] == "tiny_room"


@pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")
def test_solve_slugs_backend_with_an_upstream_compatible_binary(capsys) -> None:
    """``--backend slugs`` takes any upstream-compatible binary (here the native one, which
    prints upstream's RESULT lines); W is then recovered by the dd fixpoint."""
    rc, out, _ = _run(capsys, "solve", str(SPECS / "tiny_corridor.surv"), "--backend", "slugs",
                      "--slugs", str(NATIVE_BINARY), "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["backend"] == "slugs" and d["realizable"] is True and d["winning_states"] == 70
