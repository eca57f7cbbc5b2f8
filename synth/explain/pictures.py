"""The counter-play on the map: a PNG of the whole play and a GIF of it round by round.

Colours follow :mod:`synth.render`: obstacles dark grey, free cells white, what the agent sees
light yellow, the agent blue, the target orange.  Added here: the unseen part of the belief
gamma(v) minus V(l) in red (the cells p_k counts), the part of the belief the agent sees in
light orange, the escape (the locations the target may occupy unseen right after its last
escape, :mod:`synth.explain.reason`) outlined in dark red.  Each GIF frame is the state after a
round: the agent's location, what it sees from there, and its knowledge of the target (a seen
target's location, or the belief), with a red title where p_k breaks.

Drawn with Pillow alone, one pixel block per map cell (matplotlib's import alone costs more than
a whole explanation of a small spec).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from synth.compile.problem import Problem
from synth.explain.cells import MapCells
from synth.explain.counterplay import CounterPlay
from synth.explain.reason import Reason
from synth.model.grid import atomic_write_bytes

OBSTACLE = (64, 64, 71)
FREE = (255, 255, 255)
SEEN = (255, 245, 179)
UNSEEN_BELIEF = (237, 115, 115)
SEEN_BELIEF = (255, 217, 158)
AGENT = (31, 95, 191)
TARGET = (240, 127, 26)
ESCAPE = (139, 0, 0)
TEXT = (20, 20, 20)
BROKEN = (176, 0, 0)
WATCHED = (204, 232, 247)  # what the static sensors see, as in synth.render
CAMERA = (106, 61, 154)
MAX_FRAMES = 120
SIDE = 512  # pixels of the map's longer side (at least one per cell)
BAND = 22  # pixels of the title band


def _unseen(problem: Problem, agent: int, value: int) -> int:
    game = problem.game
    if value >= game.n:
        return int(game.belief_hidden[agent, value - game.n])
    return int(not game.agent_vis[agent, value])


def p_holds(problem: Problem, agent: int, value: int) -> bool:
    """p_k at (agent, value) (synth.model.game): at most k unseen, and no known collision
    under the ``forbidden`` rule."""
    return problem.game.holds(agent, value, problem.k)


def state_image(problem: Problem, cells: MapCells, agent: int, value: int) -> np.ndarray:
    """The map as an (h, w, 3) uint8 image for the state (agent, value) (module docstring)."""
    game = problem.game
    img = np.empty(cells.shape + (3,), dtype=np.uint8)
    img[:] = OBSTACLE
    img[cells.free] = FREE
    seen = cells.mask(game.agent_vis[agent])
    img[seen] = SEEN
    if value >= game.n:
        belief = cells.mask(game.gamma(value))
        img[belief & seen] = SEEN_BELIEF
        img[belief & ~seen] = UNSEEN_BELIEF
    return img


class _Canvas:
    """The map scaled to :data:`SIDE` pixels with a title band above and a legend below."""

    def __init__(self, cells: MapCells, side: int = SIDE, legend: bool = False) -> None:
        h, w = cells.shape
        self.s = max(1, side // max(h, w))
        self.h, self.w = h * self.s, w * self.s
        self.width = max(self.w, 260)
        self.top = BAND
        self.height = BAND + self.h + (BAND if legend else 0)
        self.font = ImageFont.load_default(size=12)

    def new(self, img: np.ndarray) -> tuple[Image.Image, ImageDraw.ImageDraw]:
        big = np.repeat(np.repeat(img, self.s, axis=0), self.s, axis=1)
        out = Image.new("RGB", (self.width, self.height), (255, 255, 255))
        out.paste(Image.fromarray(big), (0, self.top))
        return out, ImageDraw.Draw(out)

    def xy(self, cell) -> tuple[float, float]:
        r, c = cell
        return (c + 0.5) * self.s, self.top + (r + 0.5) * self.s

    def dot(self, draw, cell, colour, radius: float, square: bool = False) -> None:
        x, y = self.xy(cell)
        rad = max(4.0, radius * self.s)
        box = (x - rad, y - rad, x + rad, y + rad)
        (draw.rectangle if square else draw.ellipse)(box, fill=colour, outline=(0, 0, 0))

    def track(self, draw, pts, colour) -> None:
        if len(pts) > 1:
            draw.line([self.xy(p) for p in pts], fill=colour, width=max(2, self.s // 3))

    def outline(self, img: Image.Image, mask: np.ndarray, colour) -> None:
        """A border of the cells of ``mask`` (map cells), two pixels wide inside them."""
        if not mask.any():
            return
        big = np.repeat(np.repeat(mask, self.s, axis=0), self.s, axis=1)
        inner = big.copy()
        for _ in range(min(2, max(1, self.s // 3))):
            pad = np.pad(inner, 1, constant_values=False)
            inner = (pad[1:-1, 1:-1] & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2]
                     & pad[1:-1, 2:])
        edge = big & ~inner
        px = np.asarray(img).copy()
        rows, cols = np.nonzero(edge)
        px[rows + self.top, cols] = colour
        img.paste(Image.fromarray(px))

    def title(self, draw, text: str, colour=TEXT) -> None:
        draw.text((4, 4), text, fill=colour, font=self.font)

    def legend(self, draw, items: list[tuple[str, tuple[int, int, int]]]) -> None:
        x, y = 4, self.top + self.h + 5
        for label, colour in items:
            draw.rectangle((x, y + 2, x + 10, y + 12), fill=colour, outline=(0, 0, 0))
            draw.text((x + 14, y), label, fill=TEXT, font=self.font)
            x += 22 + int(draw.textlength(label, font=self.font))


def _draw_state(canvas: _Canvas, problem: Problem, cells: MapCells, agent: int, value: int):
    img, draw = canvas.new(state_image(problem, cells, agent, value))
    if value < problem.game.n:
        canvas.dot(draw, cells.rep[value], TARGET, 0.55)
    for loc in cells.agent_locations(agent):
        canvas.dot(draw, cells.rep[loc], AGENT, 0.5)
    return img, draw


def _png(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def render_counterplay(problem: Problem, cells: MapCells, play: CounterPlay, reason: Reason,
                       path: Path) -> Path:
    """The last state of the counter-play, the agent's and the target's tracks and the escape."""
    game, k = problem.game, problem.k
    canvas = _Canvas(cells, legend=True)
    a_end, v_end = play.end
    img, draw = canvas.new(state_image(problem, cells, a_end, v_end))
    if reason.escape:
        canvas.outline(img, cells.mask(np.asarray(reason.escape, dtype=np.int64)), ESCAPE)
        draw = ImageDraw.Draw(img)
    states = play.states
    tracks = np.array([cells.agent_locations(a) for a, _ in states])  # (states, agents)
    for j in range(tracks.shape[1]):  # every agent's track (a team's: one each)
        canvas.track(draw, cells.rep[tracks[:, j]], AGENT)
    seen = [v for _, v in states if v < game.n]
    canvas.track(draw, cells.rep[seen] if seen else [], TARGET)
    for loc in cells.agent_locations(play.start[0]):
        canvas.dot(draw, cells.rep[loc], AGENT, 0.45, square=True)
    if v_end < game.n:
        canvas.dot(draw, cells.rep[v_end], TARGET, 0.55)
    for loc in cells.agent_locations(a_end):
        canvas.dot(draw, cells.rep[loc], AGENT, 0.5)
    if play.ends == "violation" and reason.unseen is not None:
        head = (f"p_{k} breaks after round {len(play.rounds)}: {reason.unseen} unseen "
                f"{cells.unit} > k = {k}")
    elif play.ends == "loop":
        head = f"a lasso from round {reason.loop_from}: never '{reason.goal}'"
    else:
        head = f"counter-play, {len(play.rounds)} rounds ({play.ends})"
    canvas.title(draw, head)
    canvas.legend(draw, [("agent", AGENT), ("target (seen)", TARGET), ("seen", SEEN),
                         ("belief, unseen", UNSEEN_BELIEF), ("escape", ESCAPE)])
    atomic_write_bytes(path, _png(img))
    return path


def render_counterplay_gif(problem: Problem, cells: MapCells, play: CounterPlay, path: Path,
                           duration_ms: int = 600) -> Path:
    """One frame per state of the counter-play (at most :data:`MAX_FRAMES`), the last held
    four times as long."""
    game, k = problem.game, problem.k
    canvas = _Canvas(cells, side=min(SIDE, 384))
    states = play.states
    idx = np.unique(np.linspace(0, len(states) - 1, min(MAX_FRAMES, len(states))).astype(int))
    frames = []
    for i in idx.tolist():
        a, v = states[i]
        img, draw = _draw_state(canvas, problem, cells, a, v)
        m = _unseen(problem, a, v)
        broken = not p_holds(problem, a, v)
        what = "target seen" if v < game.n else f"belief: {m} unseen {cells.unit}"
        canvas.title(draw, f"round {i}: {what}" + (f"  p_{k} breaks" if broken else ""),
                     BROKEN if broken else TEXT)
        frames.append(img.convert("P", palette=Image.Palette.ADAPTIVE, colors=32))
    durations = [duration_ms] * (len(frames) - 1) + [4 * duration_ms]  # the last held
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:],
                   duration=durations, loop=0)
    atomic_write_bytes(path, buf.getvalue())
    return path


def render_team(problem: Problem, cells: MapCells, watched: np.ndarray,
                cameras: list[tuple[int, int]], title: str, path: Path,
                agents: list[tuple[int, int]] | None = None) -> Path:
    """``team.png``: the map with the cells the team's additions watch (``watched``, a grid of
    the map) light blue, the cameras (map cells) as triangles and the start cells of
    ``agents`` (one more agent) as discs, under ``title``."""
    canvas = _Canvas(cells, legend=True)
    img = np.empty(cells.shape + (3,), dtype=np.uint8)
    img[:] = OBSTACLE
    img[cells.free] = FREE
    img[watched & cells.free] = WATCHED
    out, draw = canvas.new(img)
    for cell in cameras:
        x, y = canvas.xy(cell)
        h = max(6.0, min(14.0, 0.45 * canvas.s))
        draw.polygon([(x, y - h), (x - h, y + h), (x + h, y + h)], fill=CAMERA,
                     outline=(0, 0, 0))
    for cell in agents or []:
        x, y = canvas.xy(cell)
        h = max(6.0, min(14.0, 0.45 * canvas.s))
        draw.ellipse([x - h, y - h, x + h, y + h], fill=AGENT, outline=(0, 0, 0))
    canvas.title(draw, title)
    keys = [("camera", CAMERA)] if cameras else []
    keys += [("agent's start", AGENT)] if agents else []
    canvas.legend(draw, keys + [("watched", WATCHED)])
    atomic_write_bytes(path, _png(out))
    return path
