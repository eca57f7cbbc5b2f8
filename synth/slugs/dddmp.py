"""Loading single-root DDDMP text files (CUDD's DDDMP-2.0) into dd.cudd safely.

dd.cudd's ``BDD.load`` matches variables by name only when every name of the file is
declared; otherwise it warns and matches by position, silently giving a wrong function
(DESIGN section 5).  :func:`load_dddmp` therefore reads the header first and declares
exactly the file's variables (in the file's order) before loading.  Multi-root files are
rejected, since dd.cudd would silently return the first root.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dd import cudd


class DddmpError(ValueError):
    pass


@dataclass(frozen=True)
class DddmpHeader:
    varnames: list[str]        # .orderedvarnames (level order)
    support: list[str]         # .suppvarnames
    nroots: int
    nnodes: int
    comments: list[str]        # leading '#' lines (upstream strategies carry some)


def read_header(path: str | Path) -> DddmpHeader:
    fields: dict[str, list[str]] = {}
    comments: list[str] = []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                comments.append(line.rstrip("\n"))
                continue
            if line.startswith(".nodes"):
                break
            parts = line.split()
            if parts and parts[0].startswith("."):
                fields[parts[0]] = parts[1:]
    if ".ver" not in fields:
        raise DddmpError(f"{path}: not a DDDMP file (no .ver line)")
    try:
        return DddmpHeader(
            varnames=fields.get(".orderedvarnames", fields.get(".varnames", [])),
            support=fields.get(".suppvarnames", []),
            nroots=int(fields.get(".nroots", ["1"])[0]),
            nnodes=int(fields.get(".nnodes", ["0"])[0]),
            comments=comments,
        )
    except ValueError as e:
        raise DddmpError(f"{path}: malformed header: {e}") from None


def load_dddmp(path: str | Path, bdd: cudd.BDD | None = None) -> tuple[cudd.BDD, cudd.Function,
                                                                       list[str]]:
    """Load the single root of ``path``; returns ``(manager, root, header variable names)``.

    With ``bdd=None`` a fresh manager declaring exactly the header's names is made.  A given
    manager gets any missing names declared (names are then matched exactly).
    """
    hdr = read_header(path)
    if hdr.nroots != 1:
        raise DddmpError(f"{path}: {hdr.nroots} roots; only single-root files are supported")
    if hdr.comments:
        raise DddmpError(f"{path}: has '#' comment lines; strip them before loading")
    bdd = bdd if bdd is not None else cudd.BDD()
    missing = [v for v in hdr.varnames if v not in bdd.vars]
    if missing:
        bdd.declare(*missing)
    roots = bdd.load(str(path))
    if isinstance(roots, dict):
        roots = list(roots.values())
    if len(roots) != 1:
        raise DddmpError(f"{path}: expected one root, got {len(roots)}")
    return bdd, roots[0], list(hdr.varnames)
