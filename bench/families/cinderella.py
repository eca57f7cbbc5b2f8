"""A Cinderella-stepmother bucket game (a safety game).

The game (written for this project from the classical puzzle, not from any generator):

* ``n`` buckets stand in a circle, each holding ``0..capacity`` units of water, all empty at
  the start.
* Each round the stepmother (the environment) pours ``pour`` units in total, split as she
  likes: the inputs ``x0 .. x(n-1)`` (``0..pour`` each, sum at most ``pour``).
* Cinderella (the system) then sees the new water and empties ``c`` adjacent buckets: the
  output ``e`` (``0..n-1``) names the first bucket of the emptied block
  ``e, e+1, ..., e+c-1`` (mod ``n``).  The bucket levels ``y0 .. y(n-1)`` are outputs too,
  tied to the play by the transition rule: a bucket of the block becomes 0, any other holds
  ``y + x'``.
* Cinderella loses as soon as a bucket overflows: ``y + x' <= capacity`` must hold for every
  bucket, emptied or not (the stepmother's water lands before Cinderella acts).

Small ``capacity / pour`` ratios are unrealizable, larger ones realizable; the threshold
depends on ``n`` and ``c``.  Every transition constraint is an adder over bit vectors, and
the natural declaration order (all pours, then all levels) separates each ``x_i`` from its
``y_i``: a test of dynamic reordering.
"""

from __future__ import annotations

from .slugsin import Spec


def generate(n: int, c: int, capacity: int, pour: int) -> str:
    """The ``.slugsin`` text of the game with ``n`` buckets, ``c`` emptied per round."""
    if not (2 <= n and 1 <= c < n and capacity >= 1 and pour >= 1):
        raise ValueError("need n >= 2, 1 <= c < n, capacity >= 1, pour >= 1")
    s = Spec()
    xs = [s.int_var("INPUT", f"x{i}", 0, pour) for i in range(n)]
    ys = [s.int_var("OUTPUT", f"y{i}", 0, capacity) for i in range(n)]
    e = s.int_var("OUTPUT", "e", 0, n - 1)

    s.add("ENV_INIT", lambda k: k.and_(*(k.eq_const(x.bits(), 0) for x in xs)))
    s.add("SYS_INIT", lambda k: k.and_(*(k.eq_const(y.bits(), 0) for y in ys)))

    def total(k):
        acc = xs[0].next().bits()
        for x in xs[1:]:
            acc = k.add(acc, x.next().bits())
        return k.le_const(acc, pour)
    s.add("ENV_TRANS", total)

    for i in range(n):
        def bucket(k, i=i):
            filled = k.add(ys[i].bits(), xs[i].next().bits())
            ok = k.le_const(filled, capacity)
            emptied = k.or_(*(k.eq_const(e.next().bits(), (i - d) % n) for d in range(c)))
            nxt = ys[i].next().bits()
            rule = k.or_(k.and_(emptied, k.eq_const(nxt, 0)),
                         k.and_(k.not_(emptied), k.eq(nxt, filled)))
            return k.and_(ok, rule)
        s.add("SYS_TRANS", bucket)
    return s.text()


def name(n: int, c: int, capacity: int, pour: int) -> str:
    return f"cinderella_n{n}c{c}_{capacity}_by_{pour}"
