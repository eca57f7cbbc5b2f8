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
"""

from __future__ import annotations

from dd import cudd


def bdd_line(bdd: cudd.BDD, f: cudd.Function) -> str:
    """``f`` as one slugsin formula line."""
    if f == bdd.true:
        return "1"
    if f == bdd.false:
        return "0"
    index: dict[int, int] = {}
    literal: dict[int, str] = {}
    elements: list[str] = []
    true = bdd.true
    false = bdd.false

    def regular(u: cudd.Function) -> cudd.Function:
        return ~u if u.negated else u

    def ref(u: cudd.Function) -> str:
        if u == true:
            return "1"
        if u == false:
            return "0"
        r = regular(u)
        key = int(r)
        tok = literal.get(key)
        if tok is None:
            tok = f"? {index[key]}"
        return ("! " + tok) if u.negated else tok

    # iterative post-order over regular nodes
    root = regular(f)
    stack: list[tuple[cudd.Function, bool]] = [(root, False)]
    seen: set[int] = set()
    while stack:
        node, expanded = stack.pop()
        key = int(node)
        if not expanded:
            if key in seen:
                continue
            seen.add(key)
            stack.append((node, True))
            for child in (node.low, node.high):
                if child != true and child != false:
                    c = regular(child)
                    if int(c) not in seen:
                        stack.append((c, False))
            continue
        x = node.var
        hi, lo = node.high, node.low
        if hi == true and lo == false:
            literal[key] = x
            continue
        if hi == false and lo == true:  # only reachable for complemented regular forms
            literal[key] = f"! {x}"
            continue
        h, ell = ref(hi), ref(lo)
        if hi == true:
            el = f"| {x} {ell}"
        elif lo == false:
            el = f"& {x} {h}"
        elif hi == false:
            el = f"& ! {x} {ell}"
        elif lo == true:
            el = f"| ! {x} {h}"
        elif hi == ~lo:
            el = f"^ {x} {ell}"
        else:
            el = f"| & {x} {h} & ! {x} {ell}"
        index[key] = len(elements)
        elements.append(el)
    top = ref(f)
    if not elements:
        return top
    if top != f"? {len(elements) - 1}":
        elements.append(top)
    return f"$ {len(elements)} " + " ".join(elements)
