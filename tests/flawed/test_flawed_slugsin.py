"""Bad ``.slugsin`` input to the native solver (``tools/slugs/build/slugs``): each case is
refused with one ``Error: ...`` line and exit 1, never a verdict.

The cases are data files in ``slugsin/``: ``NAME.slugsin`` (a file, or a folder standing where
a file is expected) beside ``NAME.expected``, a substring of the expected message.  Two more
come from outside the folder (``/dev/null``) or are generated here because they are large:
formulas nested 50,000 and 300,000 deep must be solved (or refused with a clear message),
never crash the solver, whatever the depth.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "tools" / "slugs" / "build" / "slugs"
DATA = Path(__file__).resolve().parent / "slugsin"
CASES = sorted(p.with_suffix("") for p in DATA.glob("*.expected"))


@pytest.fixture(scope="module")
def slugs() -> Path:
    subprocess.run(["make", "-s", "-C", str(ROOT / "tools" / "slugs")], check=True,
                   capture_output=True)
    assert BINARY.exists()
    return BINARY


def refused(slugs: Path, spec: str, expected: str) -> None:
    for flags in ([], ["--distinctExitCodes"]):
        p = subprocess.run([str(slugs), *flags, spec], capture_output=True, text=True,
                           timeout=60)
        assert p.returncode == 1, (p.returncode, p.stderr)
        assert "RESULT" not in p.stderr and "RESULT" not in p.stdout
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("Error: "), p.stderr
        assert expected in lines[0], (expected, lines[0])


def test_data_folder_has_cases():
    assert len(CASES) >= 5
    for case in CASES:
        assert case.with_suffix(".slugsin").exists(), case


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_refused(slugs, case):
    expected = case.with_suffix(".expected").read_text().strip()
    refused(slugs, str(case.with_suffix(".slugsin")), expected)


def test_devices_are_not_read(slugs):
    """/dev/null and /dev/zero are devices: refused before reading (/dev/zero never ends)."""
    refused(slugs, "/dev/null", "not a regular file")
    refused(slugs, "/dev/zero", "not a regular file")


def test_missing_file(slugs, tmp_path):
    refused(slugs, str(tmp_path / "absent.slugsin"), "cannot open")


def test_empty_file_with_json(slugs):
    """--json must not turn an empty spec into a summary."""
    p = subprocess.run([str(slugs), "--json", str(DATA / "empty.slugsin")], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 1 and p.stdout == ""


def solve(slugs: Path, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(slugs), "--distinctExitCodes", str(path)], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("depth", [50_000, 1_000_000])
def test_deeply_nested_negation(slugs, tmp_path, depth):
    """``! ! ... ! y'`` (even depth: y') as the system's transition: realizable."""
    f = tmp_path / "nots.slugsin"
    f.write_text("[INPUT]\nx\n[OUTPUT]\ny\n[SYS_TRANS]\n" + "! " * depth + "y'\n")
    p = solve(slugs, f)
    assert p.returncode == 10, p.stderr[-500:]
    assert "Specification is realizable" in p.stderr


@pytest.mark.parametrize("depth", [300_000])
def test_deeply_nested_conjunction(slugs, tmp_path, depth):
    """``& & ... & y' y' ... y' !x'`` nested ``depth`` deep in ENV_TRANS's sibling SYS_TRANS:
    the system must make y' true and x' false, which it cannot control: unrealizable."""
    f = tmp_path / "ands.slugsin"
    f.write_text("[INPUT]\nx\n[OUTPUT]\ny\n[SYS_TRANS]\n" + "& " * depth + "y' " * depth
                 + "! x'\n")
    p = solve(slugs, f)
    assert p.returncode == 20, p.stderr[-500:]
    assert "Specification is unrealizable" in p.stderr


def test_deeply_nested_buffers(slugs, tmp_path):
    """``$ 1 $ 1 ... y'`` nested 200,000 deep."""
    f = tmp_path / "buffers.slugsin"
    f.write_text("[INPUT]\nx\n[OUTPUT]\ny\n[SYS_TRANS]\n" + "$ 1 " * 200_000 + "y'\n")
    p = solve(slugs, f)
    assert p.returncode == 10, p.stderr[-500:]
