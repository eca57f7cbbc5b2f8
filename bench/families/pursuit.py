"""Keeping a moving target in view on an n x n grid (a safety game with the structure of the
compiled surveillance games of issue 14).

The game (written for this project; a stand-in for ``synth compile``'s grid encoding, not
its output):

* Locations are (row, column) pairs of ``b``-bit vectors, ``2^b >= n``, declared most
  significant bit first: the target's ``tr``, ``tc`` (inputs) above the agent's ``ar``,
  ``ac`` (outputs), so the solver's order is the target block (t, t') on top of the agent
  block (a, a'), each bit next to its primed copy.
* Obstacles: square 4 x 4 pillars, the cells with ``r mod 8`` and ``c mod 8`` both in 2..5.
* The target (environment) moves by at most ``vt`` cells along each axis to a free cell:
  ``TM(t, t')``, one ENV_TRANS line.
* The agent (system), having seen the target's move, moves by at most ``va`` along each axis
  to a free cell: ``AM(a, a')``, one SYS_TRANS line.
* View: the target must stay within Chebyshev distance ``radius`` of the agent.  With
  ``after=False`` (the default) of the agent's position before its move, ``VIS(a, t')``, as in
  the prototype files of issue 14; with ``after=True`` of its position after the move,
  ``S(a', t')``, which shares the agent's next bits with ``AM`` (the schedule must then put
  ``S`` first, so that no product over (a, a', t') is built).

Each relation is one line, built arithmetically (comparators on the bit vectors), so the
files stay small at any n; the solver keeps them as separate conjuncts.
"""

from __future__ import annotations

from .slugsin import Circuit, Spec


def _bits(n: int) -> int:
    return max(1, (n - 1).bit_length())


def generate(n: int, va: int, vt: int, radius: int, after: bool = False) -> str:
    """The ``.slugsin`` text of the game on an ``n x n`` grid."""
    if n < 4 or va < 1 or vt < 1 or radius < 0:
        raise ValueError("need n >= 4, va >= 1, vt >= 1, radius >= 0")
    b = _bits(n)
    s = Spec()
    names = {}
    for who, section in (("t", "INPUT"), ("a", "OUTPUT")):
        for axis in "rc":
            # declared most significant first; vectors below are least significant first
            bits = [s.bool_var(section, f"{who}{axis}{k}") for k in reversed(range(b))]
            names[who + axis] = list(reversed(bits))

    def vec(key: str, primed: bool = False) -> list[str]:
        return [x + ("'" if primed else "") for x in names[key]]

    def free(c: Circuit, r: list[str], col: list[str]) -> str:
        inside = c.and_(c.le_const(r, n - 1), c.le_const(col, n - 1))
        # r mod 8 in 2..5: bits 1 and 2 differ
        def pillar(v: list[str]) -> str:
            lo = (v + ["0", "0", "0"])[:3]
            return c.xor(lo[1], lo[2])
        return c.and_(inside, c.not_(c.and_(pillar(r), pillar(col))))

    def near(c: Circuit, x: list[str], y: list[str], k: int) -> str:
        """|x - y| <= k."""
        kk = Circuit.const(k, _bits(k + 1))
        return c.and_(c.le(x, c.add(y, kk)), c.le(y, c.add(x, kk)))

    def move(c: Circuit, who: str, v: int) -> str:
        r, col, r2, c2 = vec(who + "r"), vec(who + "c"), vec(who + "r", True), vec(who + "c", True)
        return c.and_(near(c, r2, r, v), near(c, c2, col, v), free(c, r2, c2))

    def view(c: Circuit, agent_next: bool) -> str:
        ar, ac = vec("ar", agent_next), vec("ac", agent_next)
        return c.and_(near(c, ar, vec("tr", True), radius), near(c, ac, vec("tc", True), radius))

    s.add("ENV_INIT", lambda c: free(c, vec("tr"), vec("tc")))
    s.add("SYS_INIT", lambda c: c.and_(free(c, vec("ar"), vec("ac")),
                                       near(c, vec("ar"), vec("tr"), radius),
                                       near(c, vec("ac"), vec("tc"), radius)))
    s.add("ENV_TRANS", lambda c: move(c, "t", vt))
    s.add("SYS_TRANS", lambda c: move(c, "a", va))
    s.add("SYS_TRANS", lambda c: view(c, after))
    return s.text()


def name(n: int, va: int, vt: int, radius: int, after: bool = False) -> str:
    return f"pursuit_{n}x{n}_a{va}_t{vt}_r{radius}" + ("_after" if after else "")
