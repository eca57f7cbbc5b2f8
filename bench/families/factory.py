"""A factory assembly line with two robot arms and transient errors (a safety game).

The game (written for this project from its description, not from any generator):

* A conveyor belt has ``length`` positions; the item at each position needs ``tasks``
  operations.  The input bit ``d{i}_{j}`` says that task ``j`` of the item at position ``i``
  is done.  The line starts empty (every bit set: nothing to do).
* The belt advances every ``period`` steps (the input counter ``belt`` counts 0..period-1
  and wraps): then every item moves one position on, a fresh item with no task done enters
  at position 0, and the item at the last position leaves.
* Two arms (the system) stand at distinct positions ``arm1``, ``arm2`` (``0..length-1``),
  each moving at most one position per step; each performs one operation per step, ``op``
  in ``0..tasks`` (0 idle, ``t`` = task ``t-1``) on the item at its position.  An operation
  chosen in a step takes effect in the environment's next move (on the item that then moves
  on, when the belt advances).
* Errors: up to ``errors`` times in a play the environment may undo one finished task
  (``errtask``) of the item at one position (``errpos``), both inputs; the input counter
  ``err`` counts the errors.
* Safety: an item must be complete when it leaves: when the belt is about to advance, every
  task of the last item is done or is being done by an arm standing there.

The number of steps between belt moves and the two arms bound what the system can keep up
with; errors make it harder.  The task bits of neighbouring positions interact through the
belt shift, the arm positions with all of them.
"""

from __future__ import annotations

from .slugsin import Spec


def generate(length: int, tasks: int, period: int, errors: int) -> str:
    """The ``.slugsin`` text of a line with ``length`` positions and ``tasks`` tasks."""
    if length < 2 or tasks < 1 or period < 1 or errors < 0:
        raise ValueError("need length >= 2, tasks >= 1, period >= 1, errors >= 0")
    s = Spec()
    belt = s.int_var("INPUT", "belt", 0, period - 1) if period > 1 else None
    err = s.int_var("INPUT", "err", 0, errors) if errors > 0 else None
    errpos = s.int_var("INPUT", "errpos", 0, length - 1) if errors > 0 else None
    errtask = s.int_var("INPUT", "errtask", 0, tasks - 1) if errors > 0 else None
    d = [[s.bool_var("INPUT", f"d{i}_{j}") for j in range(tasks)] for i in range(length)]
    arms = [s.int_var("OUTPUT", f"arm{k}", 0, length - 1) for k in (1, 2)]
    ops = [s.int_var("OUTPUT", f"arm{k}op", 0, tasks) for k in (1, 2)]

    def moving(k, primed: bool = False):
        if belt is None:
            return "1"
        b = belt.next() if primed else belt
        return k.eq_const(b.bits(), period - 1)

    def works(k, i: int, j: int, primed: bool = False):
        """Some arm stands at position i performing task j."""
        return k.or_(*(k.and_(k.eq_const((a.next() if primed else a).bits(), i),
                              k.eq_const((o.next() if primed else o).bits(), j + 1))
                       for a, o in zip(arms, ops, strict=True)))

    s.add("ENV_INIT", lambda k: k.and_(*(x for row in d for x in row),
                                       *([k.eq_const(belt.bits(), 0)] if belt else []),
                                       *([k.eq_const(err.bits(), 0)] if err else [])))
    s.add("SYS_INIT", lambda k: k.and_(k.eq_const(arms[0].bits(), 0),
                                       k.eq_const(arms[1].bits(), length - 1),
                                       k.eq_const(ops[0].bits(), 0), k.eq_const(ops[1].bits(), 0)))
    if belt is not None:
        s.add("ENV_TRANS", lambda k: k.or_(
            k.and_(moving(k), k.eq_const(belt.next().bits(), 0)),
            k.and_(k.not_(moving(k)), k.succ(belt.next().bits(), belt.bits()))))
    if err is not None:
        s.add("ENV_TRANS", lambda k: k.or_(k.eq(err.next().bits(), err.bits()),
                                           k.and_(k.succ(err.next().bits(), err.bits()),
                                                  k.le_const(err.next().bits(), errors))))
    for i in range(length):
        for j in range(tasks):
            def task(k, i=i, j=j):
                stay = k.or_(d[i][j], works(k, i, j))
                shifted = "0" if i == 0 else k.or_(d[i - 1][j], works(k, i - 1, j))
                normal = k.or_(k.and_(moving(k), shifted), k.and_(k.not_(moving(k)), stay))
                nxt = d[i][j] + "'"
                exact = k.iff(nxt, normal)
                if err is None:
                    return exact
                # an error step may clear task errtask' of the item at position errpos'
                erring = k.and_(k.succ(err.next().bits(), err.bits()),
                                k.eq_const(errpos.next().bits(), i),
                                k.eq_const(errtask.next().bits(), j))
                return k.or_(exact, k.and_(erring, k.not_(nxt)))
            s.add("ENV_TRANS", task)

    s.add("SYS_TRANS", lambda k: k.not_(k.eq(arms[0].next().bits(), arms[1].next().bits())))
    for a, o in zip(arms, ops, strict=True):
        s.add("SYS_TRANS", lambda k, a=a: k.within_one(a.next().bits(), a.bits()))
        s.add("SYS_TRANS", lambda k, o=o: k.le_const(o.next().bits(), tasks))
    last = length - 1
    s.add("SYS_TRANS", lambda k: k.implies(
        moving(k, primed=True),
        k.and_(*(k.or_(d[last][j] + "'", works(k, last, j, primed=True)) for j in range(tasks)))))
    return s.text()


def name(length: int, tasks: int, period: int, errors: int) -> str:
    return f"factory_{length}x{tasks}_{period}_{errors}errors"
