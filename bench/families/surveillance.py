"""The project's surveillance game on rooms maps of growing size (a safety game).

An ``n x n`` map of square rooms (walls every ``room`` cells, one door in the middle of each
wall segment), an agent of speed 2 starting in the top-left free cell, a target of speed 1
that may start anywhere, the coarsest belief partition (one region) and the requirement
``always belief <= 2`` (at most two unseen cells of the belief).  The map and the spec are
written here; the game is compiled by the project's own command line, ``synth compile``
(DESIGN section 7), so this module depends on nothing inside ``synth/``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def rooms_map(n: int, room: int = 8) -> str:
    """ASCII map (``.`` free, ``#`` wall): rooms of ``room x room`` cells with doors."""
    rows = []
    for r in range(n):
        row = []
        for c in range(n):
            wall_r = r % room == room - 1 and r != n - 1
            wall_c = c % room == room - 1 and c != n - 1
            door_r = wall_r and c % room == room // 2
            door_c = wall_c and r % room == room // 2
            row.append("#" if (wall_r or wall_c) and not (door_r or door_c) else ".")
        rows.append("".join(row))
    return "\n".join(rows) + "\n"


def generate(n: int, out_dir: Path) -> Path:
    """Write the map and spec under ``out_dir`` and compile them; returns the ``.slugsin``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "map.txt").write_text(rooms_map(n))
    spec = out_dir / f"{name(n)}.surv"
    spec.write_text('map "map.txt"\nagent speed 2 start (0, 0)\n'
                    "target speed 1 start anywhere\nbelief partition one\n"
                    "always belief <= 2\n")
    synth = Path(sys.executable).parent / "synth"
    cmd = [str(synth)] if synth.exists() else [sys.executable, "-m", "synth"]
    subprocess.run([*cmd, "compile", str(spec), "-o", str(out_dir)], check=True,
                   capture_output=True, text=True, cwd=ROOT)
    return out_dir / f"{name(n)}.slugsin"


def name(n: int) -> str:
    return f"surveillance_rooms_{n}x{n}"
