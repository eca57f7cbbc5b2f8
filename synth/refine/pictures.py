"""Pictures of a refinement: the refined blocks over the map, and the blocks round by round.

A block is drawn as its free cells in a pale colour of its own (:func:`block_image`), with a dark
line wherever two neighbouring free cells lie in different blocks; obstacles are dark grey.  The
blocks' sizes show where the refinement cut: the uniform blocks it started from stay large, the
split ones are small.  Every image is rendered in memory and written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from synth.model.grid import GridMap, atomic_write_bytes  # noqa: E402

OBSTACLE = np.array([64, 64, 71], dtype=np.uint8)
EDGE = np.array([40, 40, 40], dtype=np.uint8)
SPLIT = np.array([214, 39, 40], dtype=np.uint8)  # the blocks cut in a round
AGENT = "#1f5fbf"
TARGET = "#f07f1a"


def block_image(grid: GridMap, labels: np.ndarray, scale: int, mark: np.ndarray | None = None
                ) -> np.ndarray:
    """An RGB image, ``scale`` pixels per cell: every block (label >= 0) in a pale colour of its
    own, lines between blocks, obstacles grey; cells where ``mark`` is True outlined in red."""
    h, w = labels.shape
    code = ((labels.astype(np.int64) + 1) * 0x9E3779) % (1 << 24)
    rgb = np.stack([(code >> 16) & 255, (code >> 8) & 255, code & 255], axis=-1)
    rgb = (155 + rgb * 100 // 255).astype(np.uint8)  # pale: 155..255 per channel
    rgb[labels < 0] = OBSTACLE
    img = np.repeat(np.repeat(rgb, scale, axis=0), scale, axis=1)
    free = labels >= 0
    # a line on the cell edge between two free cells of different blocks
    right = free[:, :-1] & free[:, 1:] & (labels[:, :-1] != labels[:, 1:])
    down = free[:-1, :] & free[1:, :] & (labels[:-1, :] != labels[1:, :])
    for r, c in np.argwhere(right):
        img[r * scale:(r + 1) * scale, (c + 1) * scale - 1] = EDGE
    for r, c in np.argwhere(down):
        img[(r + 1) * scale - 1, c * scale:(c + 1) * scale] = EDGE
    if mark is not None:
        for r, c in np.argwhere(mark & free):
            img[r * scale:(r + 1) * scale, c * scale] = SPLIT
            img[r * scale, c * scale:(c + 1) * scale] = SPLIT
    _ = h, w
    return img


def _scale(grid: GridMap, target_px: int) -> int:
    return max(1, min(8, target_px // max(grid.height, grid.width)))


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def _starts(ax, scale: int, agent: tuple[int, int], target: np.ndarray | None) -> None:
    ax.plot([(agent[1] + 0.5) * scale], [(agent[0] + 0.5) * scale], "o", color=AGENT,
            markersize=7, markeredgecolor="white", label="agent start")
    if target is not None and target.any():
        rr, cc = np.nonzero(target)
        ax.plot((cc + 0.5) * scale, (rr + 0.5) * scale, "s", color=TARGET, markersize=4,
                linestyle="none", label="target start")


def render_blocks(grid: GridMap, labels: np.ndarray, path: Path, title: str,
                  agent: tuple[int, int], target: np.ndarray | None = None,
                  split: np.ndarray | None = None) -> Path:
    """The refined blocks over the map (module docstring), with the agent's and the target's
    start cells; cells where ``split`` is True (blocks the refinement cut) outlined in red."""
    s = _scale(grid, 640)
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.imshow(block_image(grid, labels, s, split), interpolation="nearest")
    _starts(ax, s, agent, target)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.8)
    return _save(fig, path)


def render_rounds(grid: GridMap, rounds: list[np.ndarray], captions: list[str], path: Path,
                  max_panels: int = 8) -> Path:
    """One panel per round (the first ``max_panels - 1`` and the last): the blocks of the
    round, the cells of the blocks the round then split outlined in red."""
    n = len(rounds)
    pick = list(range(n)) if n <= max_panels else list(range(max_panels - 1)) + [n - 1]
    cols = min(4, len(pick))
    rows = -(-len(pick) // cols)
    s = _scale(grid, 360)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.8 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, i in zip(axes.ravel(), pick, strict=False):
        mark = None
        if i + 1 < n:  # cells whose block changes in the next round
            nxt, cur = rounds[i + 1], rounds[i]
            mark = _changed(cur, nxt)
        ax.imshow(block_image(grid, rounds[i], s, mark), interpolation="nearest")
        ax.set_title(captions[i], fontsize=9)
    return _save(fig, path)


def render_counterplay(grid: GridMap, labels: np.ndarray, play, path: Path, title: str) -> Path:
    """The may game's counter-play on the fine map (:mod:`synth.refine.concrete`): the agent's
    cells (blue line), the target's (orange; hollow where it is hidden from the agent), and the
    final belief's cells hidden from the agent in red."""
    s = _scale(grid, 640)
    img = block_image(grid, labels, s).copy()
    if play.final_belief is not None:
        cells = grid.free_cells()
        mask = np.zeros(grid.height * grid.width, dtype=bool)
        mask[cells[play.final_belief]] = True
        for r, c in np.argwhere(mask.reshape(grid.shape)):
            img[r * s:(r + 1) * s, c * s:(c + 1) * s] = (img[r * s:(r + 1) * s,
                                                               c * s:(c + 1) * s] // 2
                                                           + np.array([120, 0, 0], np.uint8))
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.imshow(img, interpolation="nearest")
    agent = [r.agent for r in play.rounds] + ([play.rounds[-1].agent_next] if play.rounds else [])
    if play.start is not None and not agent:
        agent = [play.start[0]]
    if agent:
        ar = np.array(agent, dtype=float)
        ax.plot((ar[:, 1] + 0.5) * s, (ar[:, 0] + 0.5) * s, "-o", color=AGENT, markersize=4,
                label="agent")
    target = ([play.start[1]] if play.start is not None and play.start[1] is not None else []) \
        + [r.target_next for r in play.rounds]
    if target:
        tr = np.array(target, dtype=float)
        ax.plot((tr[:, 1] + 0.5) * s, (tr[:, 0] + 0.5) * s, "-", color=TARGET, label="target")
        seen = [True] + [r.seen_next for r in play.rounds] if play.start and play.start[1] \
            else [r.seen_next for r in play.rounds]
        for (r, c), vis in zip(target, seen, strict=False):
            ax.plot([(c + 0.5) * s], [(r + 0.5) * s], "o", color=TARGET, markersize=5,
                    markerfacecolor=TARGET if vis else "none")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.8)
    return _save(fig, path)


def _changed(cur: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Cells whose block of ``cur`` is not a block of ``nxt`` (it was split)."""
    free = cur >= 0
    out = np.zeros(cur.shape, dtype=bool)
    pairs = np.stack([cur[free], nxt[free]], axis=1)
    uniq = np.unique(pairs, axis=0)
    parts = np.bincount(uniq[:, 0], minlength=int(cur.max()) + 1)
    out[free] = parts[cur[free]] > 1
    return out


__all__ = ["block_image", "render_blocks", "render_counterplay", "render_rounds"]
