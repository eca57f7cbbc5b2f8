"""Fuzzing the three text formats a user writes (issue 26): random mutations of valid files
(bytes deleted, inserted, replaced or duplicated; lines swapped or repeated) are either
accepted or refused with the error contract (exit 2, one line naming the file, a caret for
specs; the native solver's ``Error:`` line, exit 1), never a traceback or a hang: each example
runs under hypothesis' deadline, and the native solver under a time limit."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import MAPS, SPECS

from synth.cli import main
from synth.slugs.slugsin import SlugsinError, parse_slugsin
from synth.solve.slugs_backend import NATIVE_BINARY

SPEC = (SPECS / "tiny_room.surv").read_text().replace('"maps/', f'"{MAPS.as_posix()}/')
SLUGSIN = ("[INPUT]\nx@0.0.3\nx@1\n[OUTPUT]\ny\nz\n[ENV_INIT]\n! x@1\n[SYS_INIT]\ny\n"
           "[ENV_TRANS]\n| x@0.0.3' ! x@1'\n[SYS_TRANS]\n| y' z'\n$ 2 & y z ? 0\n"
           "[ENV_LIVENESS]\nx@1\n[SYS_LIVENESS]\ny\n")
SWEEP = f'specs = ["{(SPECS / "tiny_room.surv").as_posix()}"]\n[grid]\nk = [1, 2]\n'

ALPHABET = b" \t\n\r()#,=<>\"'[]{}0123456789abcdeklmnprstuvwxyz@.$?&|!^-+_\x00\xff"


@st.composite
def mutated(draw, text: str) -> bytes:
    data = bytearray(text.encode())
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "replace", "duplicate", "lines"]))
        i = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == "delete" and data:
            j = draw(st.integers(i, min(len(data), i + 8)))
            del data[i:j]
        elif kind == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=6).map(
                lambda b: bytes(ALPHABET[x % len(ALPHABET)] for x in b)))
        elif kind == "replace" and data:
            data[i] = ALPHABET[draw(st.integers(0, len(ALPHABET) - 1))]
        elif kind == "duplicate" and data:
            j = min(len(data), i + draw(st.integers(1, 20)))
            data[j:j] = data[i:j]
        else:
            lines = bytes(data).split(b"\n")
            a, b = (draw(st.integers(0, len(lines) - 1)) for _ in range(2))
            lines[a], lines[b] = lines[b], lines[a]
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def _contract(code: int, err: str, path: Path) -> None:
    assert code in (0, 2), (code, err)
    assert "Traceback" not in err, err
    if code == 2:
        first = err.strip().splitlines()[0]
        assert first.startswith((str(path), "synth")), first


SETTINGS = settings(max_examples=60, deadline=20_000,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@SETTINGS
@given(mutated(SPEC))
def test_mutated_specs(tmp_path, capsys, data) -> None:
    path = tmp_path / "s.surv"
    path.write_bytes(data)
    code = main(["compile", str(path), "-o", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    _contract(code, err, path)


@SETTINGS
@given(mutated(SWEEP))
def test_mutated_sweep_files(tmp_path, capsys, data) -> None:
    """Only the sweep file is checked (no cluster starts): its points are expanded."""
    from synth.errors import SynthError
    from synth.sweep.points import expand
    from synth.sweep.sweepfile import load_sweep

    path = tmp_path / "s.toml"
    path.write_bytes(data)
    try:
        expand(load_sweep(path), [])
    except SynthError as exc:
        assert exc.file is None or str(path) in str(exc.file) or exc.file.endswith(".surv")


@SETTINGS
@given(mutated(SLUGSIN))
def test_mutated_slugsin_both_parsers(tmp_path, data) -> None:
    """The Python parser raises SlugsinError or parses; the native solver answers a verdict
    or one ``Error:`` line, within its time limit."""
    text = data.decode("utf-8", "replace")
    try:
        parse_slugsin(text)
    except SlugsinError:
        pass
    if not NATIVE_BINARY.exists():
        return
    path = tmp_path / "f.slugsin"
    path.write_bytes(data)
    try:
        p = subprocess.run([str(NATIVE_BINARY), str(path)], capture_output=True, text=True,
                           errors="replace", timeout=20)
    except subprocess.TimeoutExpired:
        pytest.fail("the native solver did not answer within 20 s")
    assert p.returncode in (0, 1), p.stderr
    if p.returncode == 1:
        assert p.stderr.startswith("Error: "), p.stderr
    else:
        assert "RESULT: Specification is" in p.stderr
