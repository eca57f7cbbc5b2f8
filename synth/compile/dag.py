"""Writing a BDD as one slugsin formula line: a shared DAG in a ``$``/``?`` memo buffer.

Every internal node R = ite(x, H, L) of the BDD (in post-order, children first) becomes one
buffer element; ``? i`` refers to element i, ``! ? i`` to its complement (complemented edges).
A node's element is the cheapest of

    x            (H = 1, L = 0)          | x l   (H = 1)        & x h   (L = 0)
    ! x          (H = 0, L = 1)          & ! x l (H = 0)        | ! x h (L = 1)
    ^ x l        (H = !L)                | & x h & ! x l        (otherwise)

with h, l the references of H and L (``0``, ``1``, a variable literal, or ``? i``).  Nodes that are
single literals are written inline and take no element.  The line evaluates to its last
element, the root; there are no forward references and never ``$ 0``.  Written in the order in
which the solver declares its variables, each element is one constant-time ``ite`` for it.

The nodes are read from CUDD's own DDDMP dump of ``f`` (dd.cudd's ``dump``: node lines
``id variable index then else``, children first, a complemented else edge negative), which
walks the diagram in C: no Python object per node.
"""

from __future__ import annotations

import os
import tempfile

from dd import cudd


def bdd_line(bdd: cudd.BDD, f: cudd.Function) -> str:
    """``f`` as one slugsin formula line."""
    if f == bdd.true:
        return "1"
    if f == bdd.false:
        return "0"
    fd, path = tempfile.mkstemp(suffix=".dddmp", prefix="synth-dag-")
    os.close(fd)
    try:
        bdd.dump(path, [f])
        with open(path) as fh:
            text = fh.read()
    finally:
        os.unlink(path)
    head, _, body = text.partition(".nodes\n")
    root = int(head.split(".rootids", 1)[1].split()[0])
    rows = [line.split() for line in body.split(".end", 1)[0].splitlines() if line]
    literal: dict[int, str] = {}
    index: dict[int, int] = {}
    elements: list[str] = []

    def ref(e: int) -> str:
        node = abs(e)
        if node == 1:  # the terminal: TRUE, complemented FALSE
            return "1" if e > 0 else "0"
        tok = literal.get(node)
        if tok is None:
            tok = f"? {index[node]}"
        return tok if e > 0 else "! " + tok

    for row in rows:
        node = int(row[0])
        if row[1] == "T":
            continue
        x, hi, lo = row[1], int(row[3]), int(row[4])
        if hi == 1 and lo == -1:
            literal[node] = x
            continue
        h, ell = ref(hi), ref(lo)
        if hi == 1:
            el = f"| {x} {ell}"
        elif lo == -1:
            el = f"& {x} {h}"
        elif lo == 1:
            el = f"| ! {x} {h}"
        elif hi == -lo:
            el = f"^ {x} {ell}"
        else:
            el = f"| & {x} {h} & ! {x} {ell}"
        index[node] = len(elements)
        elements.append(el)
    top = ref(root)
    if not elements:
        return top
    if top != f"? {len(elements) - 1}":
        elements.append(top)
    return f"$ {len(elements)} " + " ".join(elements)
