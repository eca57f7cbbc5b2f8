"""Evasion of a moving obstacle with glitches on an n x n grid (a safety game).

The game (written for this project from its description, not from any generator):

* A robot (the system) occupies one cell ``(rx, ry)`` of an ``n x n`` grid and starts in the
  corner ``(0, 0)``; each step it moves by at most one cell along each axis (diagonal moves and
  staying allowed).
* An obstacle (the environment) covers the ``2 x 2`` block with top-left cell ``(ox, oy)``,
  ``0 <= ox, oy <= n - 2``, starting in the opposite corner.  It moves at most one cell along
  each axis per step, but normally only on every second step: an input bit ``phase``
  alternates, and the obstacle may move only when ``phase`` is set.  Up to ``g`` times in a
  play it may "glitch" and move on an off step as well; the input counter ``glitches``
  (0..g) counts them.
* The system moves after seeing the obstacle's move (slugs' Mealy semantics) and must never
  share a cell with the obstacle.
* ``liveness=True`` (the default) adds two goals: reach the left column ``rx = 0`` and the
  right column ``rx = n - 1`` infinitely often, so that the robot must keep crossing the
  grid past the obstacle (a GR(1) game whose fixpoint iterations grow with ``n``);
  ``liveness=False`` leaves the pure safety game.

Variables are declared in the natural order (obstacle, phase, glitch counter, robot), which
is far from a good BDD order: the x bits of robot and obstacle interact, but are declared
apart.  That is what makes the family a test of dynamic reordering.
"""

from __future__ import annotations

from .slugsin import Spec


def generate(n: int, glitches: int, liveness: bool = True) -> str:
    """The ``.slugsin`` text of the game on an ``n x n`` grid with ``glitches`` glitches."""
    if n < 3 or glitches < 0:
        raise ValueError("need n >= 3 and glitches >= 0")
    s = Spec()
    ox = s.int_var("INPUT", "obsx", 0, n - 2)
    oy = s.int_var("INPUT", "obsy", 0, n - 2)
    phase = s.bool_var("INPUT", "phase")
    gl = s.int_var("INPUT", "glitches", 0, glitches)
    rx = s.int_var("OUTPUT", "robx", 0, n - 1)
    ry = s.int_var("OUTPUT", "roby", 0, n - 1)

    s.add("ENV_INIT", lambda c: c.and_(c.eq_const(ox.bits(), n - 2), c.eq_const(oy.bits(), n - 2),
                                       c.eq_const(gl.bits(), 0), c.not_(phase)))
    s.add("SYS_INIT", lambda c: c.and_(c.eq_const(rx.bits(), 0), c.eq_const(ry.bits(), 0)))

    s.add("ENV_TRANS", lambda c: c.xor(phase, phase + "'"))

    def obstacle(c):
        stay = c.and_(c.eq(ox.next().bits(), ox.bits()), c.eq(oy.next().bits(), oy.bits()))
        step = c.and_(c.within_one(ox.next().bits(), ox.bits()),
                      c.within_one(oy.next().bits(), oy.bits()))
        same = c.eq(gl.next().bits(), gl.bits())
        glitch = c.and_(c.succ(gl.next().bits(), gl.bits()),
                        c.le_const(gl.next().bits(), glitches))
        return c.or_(c.and_(stay, same), c.and_(phase, step, same),
                     c.and_(c.not_(phase), step, glitch))
    s.add("ENV_TRANS", obstacle)

    s.add("SYS_TRANS", lambda c: c.and_(c.within_one(rx.next().bits(), rx.bits()),
                                        c.within_one(ry.next().bits(), ry.bits())))

    def apart(c):
        # overlap iff rx' in {ox', ox'+1} and ry' in {oy', oy'+1}
        inx = c.or_(c.eq(rx.next().bits(), ox.next().bits()),
                    c.succ(rx.next().bits(), ox.next().bits()))
        iny = c.or_(c.eq(ry.next().bits(), oy.next().bits()),
                    c.succ(ry.next().bits(), oy.next().bits()))
        return c.not_(c.and_(inx, iny))
    s.add("SYS_TRANS", apart)

    if liveness:
        s.add("SYS_LIVENESS", lambda c: c.eq_const(rx.bits(), 0))
        s.add("SYS_LIVENESS", lambda c: c.eq_const(rx.bits(), n - 1))
    return s.text()


def name(n: int, glitches: int, liveness: bool = True) -> str:
    return f"moving_obstacle_{n}x{n}_{glitches}glitches" + ("" if liveness else "_safety")
