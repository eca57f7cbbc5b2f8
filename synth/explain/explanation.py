"""Why a spec is unrealizable, on the map: the counter-play, its reason, the least k and the flips.

:func:`explain` is the library entry of ``synth explain`` (and of the main job): it solves the
problem, and when an initial state is losing it follows the target's counter-strategy
(:mod:`synth.explain.counterplay`) from that state against the agent's best defence, reads the
reason off the play (:mod:`synth.explain.reason`), draws it (:mod:`synth.explain.pictures`) and
runs the budgeted searches for the least k and the single changes that flip the verdict
(:mod:`synth.explain.search`).  The readings are in docs/explanation.md.

The target's strategy comes from the explicit solver's ranks, so a counter-play is drawn only for
games the explicit solver takes (:func:`synth.solve.backends.choose_backend`); on larger games the
verdict comes from the native solver and the explanation says that no counter-play was drawn and
why (claim only what ran).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from synth.compile.problem import Problem
from synth.errors import SolverError
from synth.explain.cells import MapCells
from synth.explain.counterplay import (
    CounterPlay,
    TargetStrategy,
    counter_play,
    losing_initial_state,
)
from synth.explain.reason import Reason, explain_play
from synth.explain.search import Search, search_flips
from synth.solve.backends import EXPLICIT_PREFERRED, choose_backend, winning_region
from synth.solve.explicit import Solution, solve_problem

DEFAULT_BUDGET = 6.0  # seconds for the searches (the least k and the flips)
MAX_ROUNDS = 1000


@dataclass
class Explanation:
    """What :func:`explain` found; ``pictures`` are the files it wrote (``counterplay.png``,
    ``counterplay.gif``, and ``team.png`` when a camera flips the verdict)."""

    problem: Problem
    realizable: bool
    backend: str
    solve_seconds: float
    cells: MapCells
    play: CounterPlay | None = None
    reason: Reason | None = None
    words: str = ""
    search: Search | None = None
    pictures: list[Path] = field(default_factory=list)
    not_drawn: str = ""
    seconds: float = 0.0

    @property
    def least_k(self) -> int | None:
        return None if self.search is None else self.search.least_k

    def rounds_json(self) -> list[dict]:
        """The counter-play state by state in map cells (state 0 is the initial state)."""
        if self.play is None:
            return []
        from synth.explain.pictures import p_holds

        game, cells = self.problem.game, self.cells
        out = []
        for i, (a, v) in enumerate(self.play.states):
            seen = v < game.n
            unseen = (int(not game.agent_vis[a, v]) if seen
                      else int(game.belief_hidden[a, v - game.n]))
            out.append({"round": i, "agent": cells.agent_cells(a)[0],
                        **({"agents": cells.agent_cells(a)} if cells.team is not None else {}),
                        "target": cells.cell(v) if seen else None,
                        "belief": None if seen else int(game.gamma(v).sum()),
                        "unseen": unseen, "p_k": p_holds(self.problem, a, v)})
        return out

    def to_json(self, path_of: Callable[[Path], Path] | None = None) -> dict:
        """The JSON of ``synth explain --json``; ``path_of`` maps a written picture to where it
        will be (the CLI's output folder is moved into place at the end)."""
        p, game = self.problem, self.problem.game
        path_of = path_of or (lambda x: x)
        out = {
            "realizable": self.realizable,
            "least_k": self.least_k,
            "escape": self.cells.cells(self.reason.escape) if self.reason else [],
            "reason": self.words,
            "pictures": [str(path_of(x)) for x in self.pictures],
            "spec": p.spec.file, "name": p.name, "map": str(p.grid.source or p.grid.name),
            "abstraction": p.abstraction, "objective": p.objective, "k": p.k,
            "k_live": p.k_live, "locations": game.n, "regions": int(game.n_regions),
            "states": game.n_states, "backend": self.backend,
            "solve_seconds": self.solve_seconds,
            "initial_state": None, "counterplay": self.rounds_json(),
            "counterplay_drawn": self.play is not None, "not_drawn": self.not_drawn,
            "seconds": self.seconds,
        }
        if self.play is not None:
            a, v = self.play.start
            out["initial_state"] = {"agent": self.cells.agent_cells(a)[0],
                                    **({"agents": self.cells.agent_cells(a)}
                                       if self.cells.team is not None else {}),
                                    "knowledge": game.describe_value(v)}
        if self.reason is not None:
            out.update({f"reason_{k}": val for k, val in self.reason.to_json(self.cells).items()
                        if k not in ("reason", "escape")})
        if self.search is not None:
            out.update(self.search.to_json())
        else:
            out.update({"least_k_status": "not searched", "flips": [], "tried": [],
                        "not_tried": ["every search: " + (self.not_drawn or "not run")]})
        return out

    def markdown(self) -> str:
        """The report's section (pictures named relative to the report's folder)."""
        p = self.problem
        lines = ["## Why the spec is unrealizable" if not self.realizable
                 else "## Explanation: the spec is realizable", ""]
        lines.append(self.words)
        lines.append("")
        for pic in self.pictures:
            if pic.name == "team.png":
                lines += [f"![the team change that makes the spec realizable]({pic.name})", ""]
            elif pic.suffix == ".png":
                lines += [f"![the counter-play]({pic.name})", ""]
            else:
                lines.append(f"Round by round: [{pic.name}]({pic.name})")
        if self.pictures:
            lines.append("")
        s = self.search
        if s is not None:
            status = {"found": f"**{s.least_k}**", "none": "none (at "
                      f"k = {s.least_k_bounds[0]}, the largest hidden count, p_k already holds "
                      "wherever it can, and the spec is still unrealizable)",
                      "unfinished": "not found within the budget (realizable at "
                      f"{s.least_k_bounds[1]}, unrealizable at {s.least_k_bounds[0]})"
                      if s.least_k_bounds[1] is not None else
                      "not found within the budget", "not searched": "not searched"}
            lines.append(f"Least k for this partition: {status[s.least_k_status]} "
                         f"(the spec's k = {p.k}).")
            if s.least_k_live_status != "not searched":
                lines.append(f"Least k_live: {s.least_k_live} ({s.least_k_live_status}).")
            lines.append("")
            if s.flips:
                lines += ["| change | flips to realizable | note |", "|---|---|---|"]
                lines += [f"| {f.change()} | yes | {f.note} |"
                          for f in s.flips]
                lines.append("")
            elif not self.realizable:
                lines += ["No single change tried flips the verdict.", ""]
            if s.trials:
                lines += ["Tried (each solved by the explicit solver):", "",
                          "| parameter | value | verdict | locations | states | seconds |",
                          "|---|---|---|---|---|---|"]
                for t in s.trials:
                    v = {True: "realizable", False: "unrealizable", None: t.note}[t.realizable]
                    lines.append(f"| {t.parameter} | {t.value} | {v} | {t.locations or ''} | "
                                 f"{t.states or ''} | {t.seconds:.2f} |")
                lines.append("")
            if s.no_flip:
                lines += ["No flip: " + "; ".join(s.no_flip) + ".", ""]
            if s.not_tried:
                lines += ["Not tried: " + "; ".join(s.not_tried) + ".", ""]
            lines.append(f"Searches: {s.seconds:.1f} s of a {s.budget:g} s budget.")
        elif self.not_drawn:
            lines.append(f"No counter-play drawn, nothing searched: {self.not_drawn}.")
        return "\n".join(lines).rstrip() + "\n"


def explain(problem: Problem, out_dir: Path | None, log: Callable[[str], None] | None = None,
            budget: float = DEFAULT_BUDGET, backend: str | None = None,
            solution: Solution | None = None) -> Explanation:
    """Solve ``problem`` and explain its verdict (module docstring); the pictures go to
    ``out_dir`` (none when it is None).  ``backend`` None: the explicit solver on games of at
    most 5,000,000 states, else the native solver (no counter-play then).  ``solution``: the
    problem's explicit solution when the caller has solved it already (not solved again)."""
    log = log or (lambda _msg: None)
    t0 = time.perf_counter()
    cells = MapCells(problem)
    game = problem.game
    chosen = choose_backend(problem, backend)
    log(f"explain: solving {problem.name} ({game.n:,} locations, {game.n_states:,} states, "
        f"{chosen})")
    if chosen != "explicit":
        res = winning_region(problem, chosen)
        ex = Explanation(problem, res.realizable, chosen, float(res.info["seconds"]), cells)
        why = (f"the game has {game.n_states:,} states, over the {EXPLICIT_PREFERRED:,} up to "
               "which the explicit solver runs; the target's strategy is read from the explicit "
               "solver's ranks (the native solver's --counterStrategy is not read back), and "
               "each search step would be a native solve of this size")
        ex.not_drawn = why
        ex.words = ("The spec is realizable (native solver)." if ex.realizable else
                    f"The spec is unrealizable (native solver). No counter-play was drawn: {why}.")
        ex.seconds = time.perf_counter() - t0
        return ex
    if game.n_states > 4 * EXPLICIT_PREFERRED and backend is None:
        raise SolverError(f"the game has {game.n_states:,} states, too many for the explicit "
                          "solver, and the native solver is not built (make test builds it)",
                          file=problem.spec.file)
    sol = solution if isinstance(solution, Solution) else solve_problem(problem)
    ex = Explanation(problem, bool(sol.realizable), "explicit", sol.seconds, cells)
    log(f"explain: {'realizable' if ex.realizable else 'unrealizable'} "
        f"({sol.seconds:.2f} s)")
    if ex.realizable:
        ex.words = (f"The spec is realizable: every initial state is winning for the agent "
                    f"({sol.winning_states:,} winning states); there is no counter-play.")
    else:
        strategy = TargetStrategy(sol)
        start = losing_initial_state(strategy)
        assert start is not None
        ex.play = counter_play(strategy, start, max_rounds=MAX_ROUNDS)
        ex.reason = explain_play(problem, strategy, ex.play, cells)
        ex.words = ex.reason.words
        n = len(ex.play.rounds)
        log(f"explain: a counter-play of {n} round{'' if n == 1 else 's'} ({ex.play.ends})")
        if out_dir is not None:
            from synth.explain.pictures import render_counterplay, render_counterplay_gif

            out_dir = Path(out_dir)
            ex.pictures = [
                render_counterplay(problem, cells, ex.play, ex.reason,
                                   out_dir / "counterplay.png"),
                render_counterplay_gif(problem, cells, ex.play, out_dir / "counterplay.gif"),
            ]
    ex.search = search_flips(problem, ex.realizable, max(0.0, budget), log)
    if out_dir is not None:
        team = _team_picture(problem, ex.search, Path(out_dir))
        if team is not None:
            ex.pictures.append(team)
    ex.seconds = time.perf_counter() - t0
    return ex


def _team_picture(problem: Problem, search: Search, out_dir: Path) -> Path | None:
    """``team.png``: the map with the cameras of the first team flip added to the spec's (what
    they watch light blue), when the search found one; else the second agent of an agent flip
    and its view from its start."""
    import dataclasses

    from synth.explain.pictures import render_team
    from synth.model.visibility import Camera, Sensors, visible_from, watched_cells

    flip = next((f for f in search.flips if f.parameter in ("camera", "cameras")), None)
    flip = flip or next((f for f in search.flips if f.parameter == "agent"), None)
    if flip is None:
        return None
    cells = [tuple(int(x) for x in c.strip("() ").split(","))
             for c in str(flip.value).split(" + ")]
    vis = problem.visibility
    if flip.parameter == "agent":
        own = dataclasses.replace(vis, sensors=None)
        seen = visible_from(problem.grid.free, cells[0], own)  # type: ignore[arg-type]
        return render_team(problem, MapCells(problem), seen, [],
                           f"{flip.change()} makes the spec realizable", out_dir / "team.png",
                           agents=cells)  # type: ignore[arg-type]
    old = vis.sensors or Sensors()
    added = tuple(Camera(c, vis.radius) for c in cells)  # type: ignore[arg-type]
    team = dataclasses.replace(vis, sensors=Sensors(old.cameras + added, old.alarms))
    return render_team(problem, MapCells(problem), watched_cells(problem.grid.free, team),
                       [c.cell for c in team.sensors.cameras],  # type: ignore[union-attr]
                       f"{flip.change()} makes the spec realizable", out_dir / "team.png")
