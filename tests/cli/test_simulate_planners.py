"""``synth simulate``: both planners and the baseline in one command, every target behaviour,
the keyboard target on standard input, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from support import SPECS

SPEC = str(SPECS / "city_blocks.surv")


def simulate(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synth", "simulate", SPEC, "--no-pictures",
                           "--json", *args], capture_output=True, text=True, input=stdin)


def simulate_here(capsys, *args: str) -> tuple[int, str, str]:
    """The same command in this process (``synth.cli.main``): exit code, stdout, stderr."""
    from synth.cli import main

    try:
        code = main(["simulate", SPEC, "--no-pictures", "--json", *args])
    except SystemExit as exc:  # argparse's usage errors
        code = int(exc.code)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("args", [("--planner", "receding", "--target", "evasive"),
                                  ("--planner", "paper", "--target", "flee"),
                                  ("--baseline", "still", "--target", "random")])
def test_planners_and_targets(tmp_path, capsys, args):
    code, stdout, stderr = simulate_here(capsys, "--steps", "6", "--out", str(tmp_path / "o"),
                                         *args)
    assert code == 0, stderr
    out = json.loads(stdout)
    assert out["steps"] == 6 and out["guard_violations"] == 0 and out["escapes"] == 0
    assert out["planner"] == {"receding": "receding", "paper": "paper"}.get(args[1], "still")
    assert json.loads((tmp_path / "o" / ("baseline.json" if "--baseline" in args
                                         else "run.json")).read_text())["steps"] == 6


def test_keyboard_target_reads_standard_input(tmp_path):
    """Four keys then the end of the input: into a building (the target stays), right, right,
    left, then nothing more (it stays); the prompts go to standard error, the JSON alone to
    standard output."""
    r = simulate("--steps", "6", "--target", "keyboard", "--out", str(tmp_path / "k"),
                 stdin="s\nd\nd\na\n")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("move [w/a/s/d") == 6
    positions = [line.split("target at ")[1].split(")")[0] + ")"
                 for line in r.stderr.split("move [w/a/s/d, Enter stays]: ") if "target at" in line]
    assert positions == ["(1, 1)", "(1, 1)", "(1, 2)", "(1, 3)", "(1, 2)", "(1, 2)"]
    assert json.loads(r.stdout)["steps"] == 6


def test_bad_planner_and_target_are_one_line_errors(tmp_path, capsys):
    code, _, err = simulate_here(capsys, "--planner", "magic")
    assert code == 2 and "Traceback" not in err and "--planner" in err
    code, _, err = simulate_here(capsys, "--target", "sneaky", "--out", str(tmp_path / "x"))
    assert code == 2 and "unknown target behaviour 'sneaky'" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x").exists()
    script = tmp_path / "t.txt"
    script.write_text("1 1\n9 9\n")
    code, _, err = simulate_here(capsys, "--target", f"scripted:{script}", "--steps", "3",
                                 "--out", str(tmp_path / "y"))
    assert code == 2 and f"{script}:2:1" in err and "Traceback" not in err
    assert not (tmp_path / "y").exists()
