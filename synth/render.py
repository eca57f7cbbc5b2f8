"""Pictures a person would rather look at than read: maps, winning regions, R*, runs (PNG/GIF).

All images are written atomically (rendered to memory, then temporary file and rename).  Colours:
obstacles dark grey, free cells white, seen cells light yellow, agent blue, target orange, R* and
witness paths green, the winning share of each agent location in a blue scale.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from synth.model.game import BeliefGame  # noqa: E402
from synth.model.grid import GridMap, atomic_write_bytes  # noqa: E402
from synth.region.winning import WinningRegion, as_region  # noqa: E402

OBSTACLE = (0.25, 0.25, 0.28)
FREE = (1.0, 1.0, 1.0)
SEEN = (1.0, 0.96, 0.70)
AGENT = "#1f5fbf"
TARGET = "#f07f1a"
REACH = "#2ca02c"
WATCHED = (0.80, 0.91, 0.97)  # cells the static sensors see at every step
CAMERA = "#6a3d9a"
ALARM = "#d62728"


def _save(fig, path: str | Path, fmt: str = "png") -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def _base(ax, free: np.ndarray, seen: np.ndarray | None = None, sensors=None) -> None:
    """The map (obstacles dark), ``seen`` cells yellow, and with ``sensors`` (a
    :class:`SensorOverlay`) the cells they watch light blue, cameras and alarms marked."""
    img = np.where(free, 1, 0)
    if sensors is not None:
        img = np.where(free & sensors.watched, 3, img)
    if seen is not None:
        img = np.where(free & seen, 2, img)
    ax.imshow(img, cmap=ListedColormap([OBSTACLE, FREE, SEEN, WATCHED]), vmin=0, vmax=3,
              interpolation="nearest")
    if sensors is not None:
        sensors.mark(ax)
    ax.set_xticks([])
    ax.set_yticks([])


class SensorOverlay:
    """The static sensors on a picture: what they watch, the cameras (triangles) and the alarm
    cells (small squares), on the map's cells."""

    def __init__(self, free: np.ndarray, visibility) -> None:
        from synth.model.visibility import watched_cells

        sensors = visibility.sensors if visibility is not None else None
        self.watched = watched_cells(free, visibility)
        self.cameras = np.array([c.cell for c in sensors.cameras] if sensors else [],
                                dtype=np.int64).reshape(-1, 2)
        self.alarms = np.array(list(sensors.alarms) if sensors else [],
                               dtype=np.int64).reshape(-1, 2)

    @classmethod
    def of(cls, free: np.ndarray, visibility) -> SensorOverlay | None:
        """The overlay, or None when the spec has no sensors."""
        return cls(free, visibility) if visibility is not None and visibility.sensed else None

    def mark(self, ax) -> None:
        if len(self.alarms):
            ax.plot(self.alarms[:, 1], self.alarms[:, 0], "s", color=ALARM, ms=2.5, lw=0)
        if len(self.cameras):
            ax.plot(self.cameras[:, 1], self.cameras[:, 0], "^", color=CAMERA, ms=9, mec="k",
                    lw=0)


def render_map(grid: GridMap, path: str | Path, title: str | None = None,
               visibility=None) -> Path:
    """The map, with the static sensors of ``visibility`` (a VisibilityModel) when it has any."""
    fig, ax = plt.subplots(figsize=(5, 5))
    sensors = SensorOverlay.of(grid.free, visibility)
    _base(ax, grid.free, sensors=sensors)
    words = f"{grid.name} ({grid.height}x{grid.width}, {grid.n_free} free)"
    if sensors is not None:
        words += f"\n{len(sensors.cameras)} cameras, {len(sensors.alarms)} alarm cells"
    ax.set_title(title or words)
    return _save(fig, path)


def winning_share(game: BeliefGame, winning: WinningRegion | np.ndarray) -> np.ndarray:
    """Per game-grid cell: the share of "target seen at c" values from which the agent wins."""
    share = as_region(winning).share_seen()
    out = np.full(game.arena.shape, np.nan)
    out[game.arena.coords[:, 0], game.arena.coords[:, 1]] = share
    return out


def render_winning_region(game: BeliefGame, winning: WinningRegion | np.ndarray,
                          path: str | Path, title: str = "winning region") -> Path:
    """Two panels: the share of "target seen at c" values winning from each agent location, and
    the agent locations that win with the target's initial knowledge."""
    winning = as_region(winning)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    share = winning_share(game, winning)
    ax = axes[0]
    _base(ax, game.arena.free_grid())
    top = float(np.nanmax(share)) if np.isfinite(share).any() else 1.0
    im = ax.imshow(share, cmap="Blues", vmin=0, vmax=max(top, 1e-9), interpolation="nearest")
    fig.colorbar(im, ax=ax, fraction=0.046, label="share of target cells winning")
    ax.set_title(title)
    ax = axes[1]
    _base(ax, game.arena.free_grid())
    v0 = int(game.init_values[0])
    grid = np.full(game.arena.shape, np.nan)
    grid[game.arena.coords[:, 0], game.arena.coords[:, 1]] = winning.column(v0)
    ax.imshow(grid, cmap=ListedColormap(["#f4cccc", "#3d85c6"]), vmin=0, vmax=1,
              interpolation="nearest")
    a = game.init_agent
    ax.plot(*game.arena.coords[a][::-1], "o", color=AGENT, ms=8, mec="k", label="agent start")
    ts = game.arena.coords[game.target_start]
    ax.plot(ts[:, 1], ts[:, 0], "o", color=TARGET, ms=6, mec="k", label="target start")
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"winning agent locations (blue) given: {game.describe_value(v0)}")
    return _save(fig, path)


def render_reach(game: BeliefGame, reach, agent: int, target: int | None, path: str | Path,
                 title: str = "maximal reach set R*") -> Path:
    fig, ax = plt.subplots(figsize=(5, 5))
    _base(ax, game.arena.free_grid())
    coords = game.arena.coords
    cells = coords[reach.cells] if len(reach.cells) else np.zeros((0, 2))
    ax.scatter(cells[:, 1], cells[:, 0], s=30, c=REACH, marker="s", alpha=0.5, label="R*")
    for j, layer in enumerate(reach.layers, start=1):
        for loc in layer.tolist():
            p = [agent] + reach.path_to(loc, layer=j)
            xy = coords[p]
            ax.plot(xy[:, 1], xy[:, 0], "-", color=REACH, lw=0.6, alpha=0.6)
    ax.plot(coords[agent][1], coords[agent][0], "o", color=AGENT, ms=9, mec="k", label="agent")
    if target is not None and target < game.n:
        ax.plot(coords[target][1], coords[target][0], "o", color=TARGET, ms=8, mec="k",
                label="target")
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"{title}: {len(reach.cells)} cells, depth {reach.depth}")
    return _save(fig, path)


def _run_frame(ax, vantage_map: GridMap, result, step: int, K: int, seen_fn,
               sensors: SensorOverlay | None = None) -> None:
    ax.clear()
    hist = result.agent[max(0, step - K + 1) : step + 1]
    seen = seen_fn(hist)
    _base(ax, vantage_map.free, seen, sensors)
    cells = result.cells
    trail = cells[result.agent[: step + 1]]
    ax.plot(trail[:, 1], trail[:, 0], "-", color=AGENT, lw=0.8, alpha=0.5)
    for s, d in result.decisions:
        if s <= step < s + max(1, len(d.path)) and d.path:
            p = cells[[result.agent[s]] + d.path]
            ax.plot(p[:, 1], p[:, 0], "-", color=REACH, lw=2)
            ax.plot(p[-1, 1], p[-1, 0], "s", color=REACH, ms=7)
    a, t = cells[result.agent[step]], cells[result.target[step]]
    lost = result.values[step] >= len(cells)
    ax.plot(t[1], t[0], "o", color=TARGET, ms=11, mec="k", alpha=0.4 if lost else 1.0)
    ax.plot(a[1], a[0], "o", color=AGENT, ms=7, mec="k")
    ax.set_title(f"step {step}  receding gain {result.receding[step]:.3f}"
                 + ("  (target hidden)" if lost else ""))


def render_run(vantage_map: GridMap, result, out_dir: str | Path, K: int, seen_fn,
               name: str = "run", gif: bool = True, max_frames: int = 120,
               sensors: SensorOverlay | None = None) -> dict[str, Path]:
    """The last frame as PNG, every frame as a GIF, and the receding gain plot (``sensors``:
    the static sensors drawn on every frame)."""
    def frame(ax, step: int) -> None:
        _run_frame(ax, vantage_map, result, step, K, seen_fn, sensors)

    return _run_pictures(frame, result.steps, result.receding, Path(out_dir), name, gif,
                         max_frames, "receding gain", AGENT)


def _run_pictures(frame, steps: int, receding: np.ndarray, out_dir: Path, name: str, gif: bool,
                  max_frames: int, ylabel: str, colour: str) -> dict[str, Path]:
    """A run's pictures from ``frame(ax, step)``: the last frame as ``NAME.png``, every frame
    (at most ``max_frames``) as ``NAME.gif``, and the gain per step as ``NAME_gain.png``."""
    import imageio.v2 as imageio

    files: dict[str, Path] = {}
    fig, ax = plt.subplots(figsize=(5, 5))
    frame(ax, steps)
    files["png"] = _save(fig, out_dir / f"{name}.png")
    if gif:
        frames = []
        fig, ax = plt.subplots(figsize=(4, 4))
        for s in np.linspace(0, steps, min(max_frames, steps + 1)).astype(int):
            frame(ax, int(s))
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=70)
            buf.seek(0)
            frames.append(imageio.imread(buf))
        plt.close(fig)
        gbuf = io.BytesIO()
        imageio.mimsave(gbuf, frames, format="GIF", duration=0.2, loop=0)
        atomic_write_bytes(out_dir / f"{name}.gif", gbuf.getvalue())
        files["gif"] = out_dir / f"{name}.gif"
    fig, ax = plt.subplots(figsize=(6, 2.5))
    ax.plot(receding, color=colour)
    ax.set_xlabel("time step")
    ax.set_ylabel(ylabel)
    ax.set_title(f"sum {receding.sum():.2f}")
    files["gain"] = _save(fig, out_dir / f"{name}_gain.png")
    return files


TEAM_COLORS = ("#1f5fbf", "#2ca02c", "#9467bd", "#8c564b")  # one per agent, then repeated


def _team_frame(ax, vantage_map: GridMap, cells: np.ndarray, run, step: int, K: int,
                seen_fn, sensors: SensorOverlay | None) -> None:
    ax.clear()
    window = run.positions[max(0, step - K + 1): step + 1]
    _base(ax, vantage_map.free, seen_fn(window.ravel().tolist()), sensors)
    for i, name in enumerate(run.names):
        color = TEAM_COLORS[i % len(TEAM_COLORS)]
        trail = cells[run.positions[: step + 1, i]]
        ax.plot(trail[:, 1], trail[:, 0], "-", color=color, lw=0.8, alpha=0.5)
        ax.plot(trail[-1, 1], trail[-1, 0], "o", color=color, ms=7, mec="k", label=name)
    t = cells[run.targets[step]]
    lost = run.values[step] >= len(cells)
    ax.plot(t[1], t[0], "o", color=TARGET, ms=11, mec="k", alpha=0.4 if lost else 1.0)
    ax.legend(loc="lower right", fontsize=6, framealpha=0.7)
    ax.set_title(f"step {step}  team gain {run.receding[step]:.3f}"
                 + ("  (target hidden)" if lost else ""))


def render_team_run(vantage_map: GridMap, cells: np.ndarray, run, out_dir: str | Path, K: int,
                    seen_fn, name: str = "team_run", gif: bool = True, max_frames: int = 120,
                    sensors: SensorOverlay | None = None) -> dict[str, Path]:
    """A team's run (:class:`synth.plan.team_patrol.TeamRun`): the last frame as PNG with every
    agent's trail in its colour, the frames as a GIF, and the team's receding gain plot."""
    def frame(ax, step: int) -> None:
        _team_frame(ax, vantage_map, cells, run, step, K, seen_fn, sensors)

    return _run_pictures(frame, len(run.targets) - 1, run.receding, Path(out_dir), name, gif,
                         max_frames, "team receding gain", TEAM_COLORS[0])


def render_team_winning_region(game: BeliefGame, winning: WinningRegion | np.ndarray,
                               path: str | Path, title: str = "winning region") -> Path:
    """A team's W, one panel per agent: at each location l of the game grid, the share of the
    states ("target seen at c" values, every joint position with that agent at l) that win."""
    team = game.team
    matrix = as_region(winning).to_matrix()
    rows = matrix[:, : game.n].mean(axis=1)  # per joint position
    fig, axes = plt.subplots(1, team.m, figsize=(5 * team.m, 4.8), squeeze=False)
    for i, name in enumerate(team.names):
        at = team.positions[:, i]
        share_loc = (np.bincount(at, weights=rows, minlength=game.n)
                     / np.maximum(1, np.bincount(at, minlength=game.n)))
        grid = np.full(game.arena.shape, np.nan)
        grid[game.arena.coords[:, 0], game.arena.coords[:, 1]] = share_loc
        ax = axes[0, i]
        _base(ax, game.arena.free_grid())
        im = ax.imshow(grid, cmap="Blues", vmin=0, vmax=max(float(np.nanmax(grid)), 1e-9),
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, fraction=0.046, label="share of states winning")
        start = game.arena.coords[team.positions[game.init_agent, i]]
        ax.plot(start[1], start[0], "o", color=TEAM_COLORS[i % len(TEAM_COLORS)], ms=8,
                mec="k", label=f"{name}'s start")
        ax.legend(loc="lower right", fontsize=7)
        ax.set_title(f"{title}\nagent {name} at each location, the others anywhere"
                     if i == 0 else f"agent {name} at each location, the others anywhere")
    return _save(fig, path)
