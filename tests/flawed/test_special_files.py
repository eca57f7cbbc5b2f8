"""Inputs that are not regular files (issue 26): a FIFO blocks the open until a writer comes, a
device such as /dev/zero never ends.  Every input kind is refused before it is opened, with the
error contract (one line naming the file, exit 2; the native solver: ``Error:``, exit 1), in
well under the time limit, and no output folder or ``.partial`` folder is left."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from support import MAPS, SPECS

from synth.solve.slugs_backend import NATIVE_BINARY

LIMIT = 30  # seconds: a hang fails the test instead of blocking the suite


def synth(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synth", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=LIMIT)


@pytest.fixture
def fifo(tmp_path) -> Path:
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


def _contract(r: subprocess.CompletedProcess, path: str, code: int = 2) -> None:
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and path in lines[0], r.stderr
    assert "not a regular file" in lines[0] or "device" in lines[0], lines[0]


def _spec(tmp_path: Path, **names: str) -> Path:
    text = (SPECS / "tiny_room.surv").read_text().replace('"maps/', f'"{MAPS}/')
    for old, new in names.items():
        text = text.replace(old, new)
    path = tmp_path / "s.surv"
    path.write_text(text)
    return path


@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
def test_spec_map_and_sweep_inputs(tmp_path, fifo, special) -> None:
    target = str(fifo) if special == "fifo" else special
    _contract(synth("solve", target, cwd=tmp_path), target)
    spec = _spec(tmp_path)
    _contract(synth("reach", str(spec), "--map", target, cwd=tmp_path), target)
    _contract(synth("sweep", target, "--out", str(tmp_path / "out"), cwd=tmp_path), target)
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_a_png_map_and_a_label_image_that_are_fifos(tmp_path) -> None:
    png = tmp_path / "map.png"
    os.mkfifo(png)
    spec = _spec(tmp_path)
    _contract(synth("reach", str(spec), "--map", str(png), cwd=tmp_path), str(png))
    labels = tmp_path / "labels.png"
    os.mkfifo(labels)
    spec = _spec(tmp_path, **{"always belief": 'belief partition image "labels.png"\n'
                                                 "always belief"})
    r = synth("solve", str(spec), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "labels.png" in r.stderr, \
        r.stderr


def test_a_scripted_target_that_is_a_fifo(tmp_path, fifo) -> None:
    spec = _spec(tmp_path)
    r = synth("simulate", str(spec), "--target", f"scripted:{fifo}", "--no-pictures",
              "--out", str(tmp_path / "sim"), cwd=tmp_path)
    _contract(r, str(fifo))
    assert not (tmp_path / "sim").exists()


@pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")
def test_the_native_solver_refuses_a_fifo(fifo) -> None:
    r = subprocess.run([str(NATIVE_BINARY), str(fifo)], capture_output=True, text=True,
                       timeout=LIMIT)
    assert r.returncode == 1 and r.stderr.startswith("Error: ") and "FIFO" in r.stderr


def test_sigterm_during_the_main_job_leaves_nothing_behind(tmp_path) -> None:
    """SIGTERM unwinds like SIGINT: the temporary output folder is removed, exit 143."""
    import signal
    import time

    spec = tmp_path / "s.surv"
    spec.write_text(f'map "{MAPS}/city_32.txt"\nabstraction block 2\n'
                    "agent speed 2 start (0, 0)\ntarget speed 1 start (0, 2)\n"
                    "always belief <= 3\nplanner steps 400\n")
    dest = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "synth", "main", "--spec", str(spec),
                             "--out", str(dest)], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + LIMIT
    while not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=LIMIT)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "terminated" in err
    assert not dest.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_a_solver_binary_that_never_answers_is_stopped(tmp_path) -> None:
    """An upstream ``--slugs`` binary gets a time limit (SYNTH_SOLVER_TIMEOUT) and is killed
    at it: exit 2 with one line, not a hang."""
    sleeper = tmp_path / "slugs"
    sleeper.write_text("#!/bin/sh\nsleep 100\n")
    sleeper.chmod(0o755)
    env = {**os.environ, "SYNTH_SOLVER_TIMEOUT": "1"}
    r = subprocess.run([sys.executable, "-m", "synth", "solve", str(SPECS / "tiny_room.surv"),
                        "--backend", "slugs", "--slugs", str(sleeper)], capture_output=True,
                       text=True, timeout=LIMIT, env=env)
    assert r.returncode == 2 and "gave no answer within 1 s" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_result_log_that_is_a_folder_or_holds_foreign_records(tmp_path) -> None:
    """``results.jsonl`` as a folder is one line, exit 2; records without a string ``point``
    and ``status`` (or not objects) are skipped when the log is read, not a KeyError."""
    from synth.sweep.results import read_records

    sweep = tmp_path / "s.toml"
    sweep.write_text(f'specs = ["{(SPECS / "tiny_room.surv").as_posix()}"]\n')
    out = tmp_path / "out"
    (out / "results.jsonl").mkdir(parents=True)
    r = synth("sweep", str(sweep), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "result log" in r.stderr
    log = tmp_path / "log.jsonl"
    log.write_text('{"point": "a"}\n{"status": "done"}\n[1, 2]\n{"point": 3, "status": "x"}\n'
                   '{"point": "b", "status": "done"}\n')
    assert [rec["point"] for rec in read_records(log)] == ["b"]


def test_long_names(tmp_path) -> None:
    """A 250-character output folder is a valid destination (its temporary name is kept under
    255 bytes); a 300-character map name is the map's error, not a traceback or -o's."""
    spec = _spec(tmp_path)
    out = tmp_path / ("a" * 250)
    r = synth("compile", str(spec), "-o", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (out / "tiny_room.slugsin").exists() or list(out.glob("*.slugsin"))
    long_map = tmp_path / ("m" * 300 + ".txt")
    r = synth("reach", str(spec), "--map", str(long_map), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "too long" in r.stderr
    assert r.stderr.startswith(str(long_map)) and "the map" in r.stderr
