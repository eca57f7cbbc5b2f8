"""The counter-play on the map: a PNG of the whole play and a GIF of it round by round.

Colours follow :mod:`synth.render`: obstacles dark grey, free cells white, what the agent sees
light yellow, the agent blue, the target orange.  Added here: the unseen part of the belief
gamma(v) minus V(l) in red (the cells p_k counts), the escape (the locations the target may
occupy unseen right after its last escape, :mod:`synth.explain.reason`) outlined in dark red.
Each frame is the state after a round: the agent's location, what it sees from there, and the
agent's knowledge of the target (a seen target's location, or the belief).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from synth.compile.problem import Problem
from synth.explain.cells import MapCells
from synth.explain.counterplay import CounterPlay
from synth.explain.reason import Reason
from synth.model.grid import atomic_write_bytes

OBSTACLE = (0.25, 0.25, 0.28)
FREE = (1.0, 1.0, 1.0)
SEEN = (1.0, 0.96, 0.70)
UNSEEN_BELIEF = (0.93, 0.45, 0.45)
SEEN_BELIEF = (1.0, 0.85, 0.62)
AGENT = "#1f5fbf"
TARGET = "#f07f1a"
ESCAPE = "#8b0000"
MAX_FRAMES = 120


def state_image(problem: Problem, cells: MapCells, agent: int, value: int) -> np.ndarray:
    """The map as RGB for the state (agent, value) (module docstring)."""
    game = problem.game
    img = np.empty(cells.shape + (3,))
    img[:] = OBSTACLE
    img[cells.free] = FREE
    seen = cells.mask(game.arena.vis[agent])
    img[seen] = SEEN
    if value >= game.n:
        belief = cells.mask(game.gamma(value))
        img[belief & seen] = SEEN_BELIEF
        img[belief & ~seen] = UNSEEN_BELIEF
    return img


def _unseen(problem: Problem, agent: int, value: int) -> int:
    game = problem.game
    if value >= game.n:
        return int(game.belief_hidden[agent, value - game.n])
    return int(not game.arena.vis[agent, value])


def p_holds(problem: Problem, agent: int, value: int) -> bool:
    """p_k at (agent, value) (synth.model.game): at most k unseen, and no known collision
    under the ``forbidden`` rule."""
    game = problem.game
    if _unseen(problem, agent, value) > problem.k:
        return False
    if game.collision == "forbidden":
        return int(game.singleton_location()[value]) != agent
    return True


def _draw_state(ax, problem: Problem, cells: MapCells, agent: int, value: int) -> None:
    ax.imshow(state_image(problem, cells, agent, value), interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    a = cells.rep[agent]
    if value < problem.game.n:
        t = cells.rep[value]
        ax.plot(t[1], t[0], "o", color=TARGET, ms=9, mec="k")
    ax.plot(a[1], a[0], "o", color=AGENT, ms=8, mec="k")


def _outline(ax, cells: MapCells, locs: list[int]) -> None:
    if not locs:
        return
    m = cells.mask(np.asarray(locs, dtype=np.int64)).astype(float)
    ax.contour(m, levels=[0.5], colors=[ESCAPE], linewidths=1.2)


def _save(fig, path: Path, dpi: int = 110) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def render_counterplay(problem: Problem, cells: MapCells, play: CounterPlay, reason: Reason,
                       path: Path) -> Path:
    """The last state of the counter-play, the agent's and the target's tracks and the escape."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    game = problem.game
    fig, ax = plt.subplots(figsize=(6, 6))
    a_end, v_end = play.end
    _draw_state(ax, problem, cells, a_end, v_end)
    states = play.states
    ag = cells.rep[[a for a, _ in states]]
    ax.plot(ag[:, 1], ag[:, 0], "-", color=AGENT, lw=1.2, alpha=0.8, label="agent")
    seen = [v for _, v in states if v < game.n]
    if seen:
        tg = cells.rep[seen]
        ax.plot(tg[:, 1], tg[:, 0], "-", color=TARGET, lw=1.2, alpha=0.9,
                label="target (while seen)")
    a0 = cells.rep[play.start[0]]
    ax.plot(a0[1], a0[0], "s", color=AGENT, ms=7, mec="k", label="agent start")
    _outline(ax, cells, reason.escape)
    if reason.escape:
        ax.plot([], [], "-", color=ESCAPE, label="escape")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=4, fontsize=7,
              frameon=False)
    k = problem.k
    if play.ends == "violation" and reason.unseen is not None:
        head = (f"p_{k} breaks after round {len(play.rounds)}: {reason.unseen} unseen "
                f"{cells.unit} > k = {k}")
    elif play.ends == "loop":
        head = f"a lasso from round {reason.loop_from}: never '{reason.goal}'"
    else:
        head = f"counter-play, {len(play.rounds)} rounds ({play.ends})"
    ax.set_title(head, fontsize=9)
    _save(fig, path)
    return path


def render_counterplay_gif(problem: Problem, cells: MapCells, play: CounterPlay, path: Path,
                           duration: float = 0.6) -> Path:
    """One frame per state of the counter-play (at most :data:`MAX_FRAMES`), the last held."""
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    game, k = problem.game, problem.k
    states = play.states
    idx = np.unique(np.linspace(0, len(states) - 1, min(MAX_FRAMES, len(states))).astype(int))
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    frames = []
    for i in idx.tolist():
        a, v = states[i]
        ax.clear()
        _draw_state(ax, problem, cells, a, v)
        m = _unseen(problem, a, v)
        broken = not p_holds(problem, a, v)
        what = "target seen" if v < game.n else f"belief: {m} unseen {cells.unit}"
        ax.set_title(f"round {i}: {what}" + (f"  p_{k} breaks" if broken else ""),
                     fontsize=9, color="#b00000" if broken else "black")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=70)
        buf.seek(0)
        frames.append(imageio.imread(buf))
    plt.close(fig)
    frames += [frames[-1]] * 3
    gbuf = io.BytesIO()
    imageio.mimsave(gbuf, frames, format="GIF", duration=duration, loop=0)
    atomic_write_bytes(path, gbuf.getvalue())
    return path
