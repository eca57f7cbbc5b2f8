"""Benchmark: the receding-horizon planner, the paper's planner (R*, paper V-B) and the
surveillance-only baseline, side by side with the paper's Fig. 4 (section VII-A).

For every map, target and seed: one simulation of ``--steps`` rounds (60 for the random target,
as the paper's plot; 200 for the adversary and the flee heuristic), the exact gain, K = 5.

Maps (each with the case study's settings: agent speed 4, target speed 1, one belief region,
G p_1, collision allowed, K = 5; starts at fine cells (0, 0) and (0, 4)):
  case_study   specs/case_study.surv: arena_128 on 4 x 4 blocks (the paper's setting)
  chicago128   the authors' 128 x 128 building footprints (../shared/reference/maps/) on 2 x 2
               blocks: on 4 x 4 blocks the case-study settings are unrealizable there
  chicago32    the authors' own 32 x 32 grid of the same crop, concrete (no abstraction)
  city64       specs/maps/city_64.txt (generated) on 2 x 2 blocks
Targets: random (uniform on succ_t), evasive (the adversary of synth.plan.targets), flee (the
heuristic that prefers hidden moves, then far ones).
Planners: receding (docs/planner.md), paper (R* and its witness paths), still (the baseline),
and, for the random target, two references that are not planners: oracle, the receding search
told the target's future moves instead of forecasting them (what target uncertainty costs this
search), and clairvoyant, one beam search over whole plays of ``--steps`` rounds told the
target's whole future (beam ``--clairvoyant-beam``, at most one play per last three locations):
a lower bound of the best sum any agent could collect on that seed under the shield, so an
estimate from below of what no planner can exceed.

Columns: receding-gain sum per run (median, quartiles, min-max over the seeds), the median ratio
to the baseline, guard violations (all runs), the fine map (violations of the spec's requirement
in the steps tracked there, synth.plan.fine_track: the guard's count holds by construction, this
one is measured), steps, decision time (one re-plan; median and 95th
percentile over all decisions).  The table is printed; ``--json FILE`` writes every run, ``--png
FILE`` redraws Fig. 4: the paper's two curves (read from the paper's source) beside ours for the
case study's median seed, and the sums of all seeds against the paper's 2.07 and 0.52.

``python bench/bench_planner.py [--seeds 20] [--maps case_study chicago128 ...] [--targets
random evasive flee] [--planners receding paper still oracle clairvoyant] [--clairvoyant-beam
1000] [--png docs/img/planner_fig4.png] [--json out/bench_planner.json]``
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.cli.simulate import fine_run  # noqa: E402
from synth.compile.problem import build_problem  # noqa: E402
from synth.compile.spec import load_spec  # noqa: E402
from synth.model.gain import exact_gain  # noqa: E402
from synth.plan.episode import (  # noqa: E402
    PaperController,
    RecedingController,
    StillController,
)
from synth.plan.planner import PatrolPlanner, vantage_cells  # noqa: E402
from synth.plan.receding import RecedingPlanner  # noqa: E402
from synth.plan.shield import Shield, observe, target_moves  # noqa: E402
from synth.plan.simulate import simulate  # noqa: E402
from synth.plan.targets import make_target_policy  # noqa: E402
from synth.plan.views import ViewTable  # noqa: E402
from synth.solve.explicit import solve_problem  # noqa: E402

SHARED_MAPS = ROOT.parent / "shared" / "reference" / "maps"
PAPER_TEX = ROOT.parent / "shared" / "reference" / "surveillance-evasion-paper.tex"
PAPER_SUMS = {"patrol": 2.07, "still": 0.52}
MAPS = {
    "case_study": (None, None),
    "chicago128": (SHARED_MAPS / "chicago4_45_2454_5673_128.png", 2),
    "chicago32": (SHARED_MAPS / "chicago4_45_2454_5673_32.png", 1),
    "city64": (ROOT / "specs" / "maps" / "city_64.txt", 2),
}
STEPS = {"random": 60, "evasive": 200, "flee": 200}
PLANNERS = ("receding", "paper", "still")
REFERENCES = ("oracle", "clairvoyant")  # the random target only; not planners


def say(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def spec_for(name: str, tmp: Path) -> Path:
    """The case study's spec, on another map and block size."""
    case = ROOT / "specs" / "case_study.surv"
    path, block = MAPS[name]
    if path is None:
        return case
    text = case.read_text().replace('map "maps/arena_128.txt"', f'map "{path.as_posix()}"')
    text = text.replace("abstraction block 4", f"abstraction block {block}" if block > 1 else "")
    out = tmp / f"{name}.surv"
    out.write_text(text)
    return out


class Oracle(RecedingController):
    """The receding search told the random target's future: F_j(l) = [(l, seen at t_(i+j)) in
    W] for the target's true future locations t (the random target's choices do not depend on
    the agent, so they are replayed from the seed)."""

    name = "oracle"

    def __init__(self, planner: RecedingPlanner, solution, future: list[int]) -> None:
        super().__init__(planner, solution)
        self.future = future

    def move(self, ep, value_next):
        i = ep.steps + 1  # value_next is the observation of future[i]
        H = self.planner.settings.horizon
        later = self.future[i + 1 : i + H]
        region = self.planner.shield.region
        forecast = [region.column(t).astype(float) for t in later]
        forecast += [forecast[-1] if forecast else region.column(self.future[i]).astype(float)
                     ] * (H - 1 - len(forecast))
        d = self.planner.plan(ep.agent, value_next, ep.agents, forecast=forecast,
                              value=ep.value)
        return d.path[0], d


def random_future(game, seed: int, steps: int) -> list[int]:
    """The random target's locations t_0 .. t_steps for ``seed`` (Episode's own draws)."""
    rng = np.random.default_rng(seed)
    t = int(rng.choice(game.target_start))
    out = [t]
    for _ in range(steps):
        t = int(rng.choice(target_moves(game, t)))
        out.append(t)
    return out + [t] * 16


def clairvoyant_sum(s: Setup, seed: int, steps: int, beam: int) -> float:
    """The best receding-gain sum found by one beam search over whole plays told the random
    target's future t_1 .. t_steps: a play is a sequence of agent moves each inside the shield
    of the value it observes (the runtime guard's rule), scored by the receding gain; per round
    every extension of the kept plays is scored and the ``beam`` best kept, one per last three
    locations.  A lower bound of the best sum under the shield for this seed."""
    game = s.problem.game
    shield = Shield(game, s.solution.winning)
    K = s.problem.patrol_window
    future = random_future(game, seed, steps)
    agent, value = game.init_agent, int(game.init_values[0])
    plays = [(0.0, (agent,), value)]
    for i in range(1, steps + 1):
        windows, cand, owner, nexts = [], [], [], []
        for j, (_, path, v) in enumerate(plays):
            w = observe(game, path[-1], v, future[i])
            moves = shield.moves(path[-1], w)
            h = list(path[-K:])
            windows.append([h[0]] * (K - len(h)) + h)
            cand.append(moves)
            owner.append(np.full(len(moves), j))
            nexts.append(w)
        cand_a, owner_a = np.concatenate(cand), np.concatenate(owner)
        gain = s.views.batch(np.array(windows), cand_a, owner_a)
        total = np.array([plays[o][0] for o in owner_a.tolist()]) + gain
        kept, seen = [], set()
        for k in np.argsort(-total, kind="stable").tolist():
            path = plays[owner_a[k]][1] + (int(cand_a[k]),)
            if path[-3:] in seen:
                continue
            seen.add(path[-3:])
            kept.append((float(total[k]), path, nexts[owner_a[k]]))
            if len(kept) == beam:
                break
        plays = kept
    return plays[0][0] / s.views.n_free


@dataclass
class Setup:
    name: str
    problem: object
    solution: object
    views: ViewTable
    seconds: dict


def setup(name: str, tmp: Path) -> Setup:
    t0 = time.perf_counter()
    problem = build_problem(load_spec(spec_for(name, tmp)))
    t1 = time.perf_counter()
    sol = solve_problem(problem)
    t2 = time.perf_counter()
    if not sol.realizable:
        raise SystemExit(f"{name}: unrealizable with the case-study settings")
    views = ViewTable(problem.grid, vantage_cells(problem.game, problem.grid), problem.visibility)
    views.fill()
    t3 = time.perf_counter()
    return Setup(name, problem, sol, views, {"build": t1 - t0, "solve": t2 - t1,
                                             "views": t3 - t2})


def controller(kind: str, s: Setup, seed: int, steps: int):
    p, sol = s.problem, s.solution
    K = p.patrol_window
    if kind == "still":
        return StillController(sol)
    if kind == "paper":
        planner = PatrolPlanner(p.game, sol.winning, p.grid, lambda f, o, c: exact_gain(f, o, c),
                                K=K)
        return PaperController(planner, sol)
    planner = RecedingPlanner(p.game, sol.winning, p.grid, None, K=K,
                              visibility=p.visibility, views=s.views)
    if kind == "oracle":
        return Oracle(planner, sol, random_future(p.game, seed, steps))
    return RecedingController(planner, sol)


def run_all(s: Setup, targets: list[str], seeds: list[int], planners: list[str],
            beam: int) -> list[dict]:
    rows = []
    p, sol = s.problem, s.solution
    for target in targets:
        kinds = [k for k in PLANNERS + (REFERENCES if target == "random" else ())
                 if k in planners]
        for kind in kinds:
            t0 = time.perf_counter()
            for seed in seeds:
                if kind == "clairvoyant":
                    total = clairvoyant_sum(s, seed, STEPS[target], beam)
                    rows.append({"map": s.name, "target": target, "planner": kind,
                                 "seed": seed, "steps": STEPS[target], "sum": total,
                                 "guard": None, "escapes": None, "decision_seconds": [],
                                 "beam": beam})
                    continue
                policy = make_target_policy(target, sol, s.views)
                # the oracle is told the abstract random target's future: no concrete target
                fine = None if kind == "oracle" else fine_run(p, s.views.cells, seed=seed)
                res = simulate(p.game, sol, p.grid, STEPS[target], policy,
                               controller(kind, s, seed, STEPS[target]), K=p.patrol_window,
                               seed=seed, visibility=p.visibility, views=s.views, fine=fine)
                rows.append({"map": s.name, "target": target, "planner": kind, "seed": seed,
                             "steps": res.steps, "sum": float(res.receding.sum()),
                             "guard": res.guard_violations, "escapes": res.escapes,
                             "fine_steps": res.fine.steps if res.fine else None,
                             "fine_violations": res.fine.violations if res.fine else None,
                             "decision_seconds": [d.seconds for _, d in res.decisions],
                             "receding": res.receding.tolist()})
            say(f"  {s.name} {target} {kind}: {len(seeds)} runs, "
                f"{time.perf_counter() - t0:.1f} s")
    return rows


def quartiles(xs: list[float]) -> tuple[float, float, float]:
    q = np.percentile(xs, [25, 50, 75])
    return float(q[0]), float(q[1]), float(q[2])


def table(rows: list[dict]) -> str:
    out = ["| map | target | planner | runs | steps | sum median | quartiles | min - max | "
           "x still | guard | fine map | decision median | decision p95 |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["map"], r["target"]) for r in rows},
                  key=lambda k: (list(MAPS).index(k[0]), list(STEPS).index(k[1])))
    for m, t in keys:
        group = [r for r in rows if r["map"] == m and r["target"] == t]
        base = [r["sum"] for r in group if r["planner"] == "still"]
        still = statistics.median(base) if base else float("nan")
        for kind in PLANNERS + REFERENCES:
            runs = [r for r in group if r["planner"] == kind]
            if not runs:
                continue
            sums = [r["sum"] for r in runs]
            q1, med, q3 = quartiles(sums)
            secs = [x for r in runs for x in r["decision_seconds"]]
            dmed = f"{1e3 * statistics.median(secs):.1f} ms" if secs else "-"
            dp95 = f"{1e3 * float(np.percentile(secs, 95)):.1f} ms" if secs else "-"
            ratio = f"{med / still:.1f}" if still > 0 else ("-" if still != still else "inf")
            played = [r["guard"] for r in runs if r["guard"] is not None]
            guard = sum(played) if played else "-"
            tracked = [r for r in runs if r.get("fine_steps") is not None]
            fine = (f"{sum(r['fine_violations'] for r in tracked)} in "
                    f"{sum(r['fine_steps'] for r in tracked)}" if tracked else "-")
            out.append(f"| {m} | {t} | {kind} | {len(runs)} | {sum(r['steps'] for r in runs)} "
                       f"| {med:.3f} | {q1:.3f} - {q3:.3f} | {min(sums):.3f} - {max(sums):.3f} "
                       f"| {ratio} | {guard} | {fine} | {dmed} | {dp95} |")
    return "\n".join(out)


def paper_curves() -> dict[str, list[float]]:
    """The two curves of the paper's Fig. 4, read from the pgfplots tables of its source."""
    text = PAPER_TEX.read_text()
    tables = re.findall(r"table\[row sep=crcr\]\{%(.*?)\};", text, flags=re.S)
    curves = []
    for tab in tables[:2]:
        pts = re.findall(r"(\d+)\s+([0-9.eE-]+)\\\\", tab)
        curves.append([float(v) for _, v in pts])
    return {"patrol": curves[0], "still": curves[1]}


def draw(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from synth.model.grid import atomic_write_bytes

    case = [r for r in rows if r["map"] == "case_study" and r["target"] == "random"]
    rec = sorted((r for r in case if r["planner"] == "receding"), key=lambda r: r["sum"])
    seed = rec[len(rec) // 2]["seed"]
    paper = paper_curves()
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), gridspec_kw={"width_ratios": [3, 3, 2]})
    ax = axes[0]
    ax.plot(range(1, len(paper["patrol"]) + 1), paper["patrol"], color="#0072bd",
            label=f"Patrol + Surveillance (sum {sum(paper['patrol']):.2f})")
    ax.plot(range(1, len(paper["still"]) + 1), paper["still"], color="#d95319",
            label=f"Surveillance Only (sum {sum(paper['still']):.2f})")
    ax.set_title("the paper's Fig. 4 (their map, a person moves the target)")
    colours = {"receding": "#0072bd", "paper": "#7e2f8e", "still": "#d95319"}
    labels = {"receding": "receding planner", "paper": "paper's planner (R*)",
              "still": "surveillance only"}
    ax = axes[1]
    for kind in PLANNERS:
        r = next(x for x in case if x["planner"] == kind and x["seed"] == seed)
        ax.plot(range(len(r["receding"])), r["receding"], color=colours[kind],
                label=f"{labels[kind]} (sum {r['sum']:.2f})")
    ax.set_title(f"ours: case study, random target, seed {seed} (the receding median)")
    for ax in axes[:2]:
        ax.set_xlim(0, 60)
        ax.set_ylim(0, 0.2)
        ax.set_xlabel("time step")
        ax.set_ylabel("receding gain")
        ax.legend(fontsize=7, loc="upper right")
    ax = axes[2]
    data = [[r["sum"] for r in case if r["planner"] == k] for k in PLANNERS]
    ax.boxplot(data, tick_labels=["receding", "paper", "still"])
    for k, y in PAPER_SUMS.items():
        ax.axhline(y, color=colours["receding" if k == "patrol" else "still"], ls="--", lw=1)
        ax.text(0.55, y + 0.03, f"paper {k}: {y}", fontsize=7)
    ax.set_ylabel("receding-gain sum, 60 steps")
    ax.set_title(f"{len(data[0])} seeds, case study, random target")
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--maps", nargs="+", default=list(MAPS), choices=list(MAPS))
    ap.add_argument("--targets", nargs="+", default=list(STEPS), choices=list(STEPS))
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS + REFERENCES),
                    choices=list(PLANNERS + REFERENCES))
    ap.add_argument("--clairvoyant-beam", type=int, default=1000)
    ap.add_argument("--png", type=Path, default=None, help="redraw Fig. 4 here")
    ap.add_argument("--json", type=Path, default=None, help="write every run here")
    args = ap.parse_args(argv)
    import tempfile

    seeds = list(range(args.seeds))
    rows: list[dict] = []
    setups = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.maps:
            say(f"[{name}] building and solving")
            s = setup(name, Path(tmp))
            setups[name] = {"locations": s.problem.game.n, "states": s.problem.game.n_states,
                            "winning": s.solution.winning_states, **s.seconds}
            say(f"  {s.problem.game.n} locations, {s.solution.winning_states} winning states "
                f"(build {s.seconds['build']:.1f} s, solve {s.seconds['solve']:.1f} s)")
            rows += run_all(s, args.targets, seeds, args.planners, args.clairvoyant_beam)
    print(table(rows))
    played = [r for r in rows if r["guard"] is not None]  # the clairvoyant search plays nothing
    total = sum(r["steps"] for r in played)
    guard = sum(r["guard"] for r in played)
    tracked = [r for r in played if r.get("fine_steps") is not None]
    print(f"\n{total} steps played in all, {guard} guard violations, "
          f"{sum(r['escapes'] for r in played)} escapes; on the fine map "
          f"{sum(r['fine_steps'] for r in tracked)} steps tracked, "
          f"{sum(r['fine_violations'] for r in tracked)} violations of the requirement")
    if args.json:
        from synth.model.grid import atomic_write_bytes

        atomic_write_bytes(args.json, json.dumps({"setups": setups, "runs": rows}).encode())
    if args.png and {"receding", "paper", "still"} <= {
            r["planner"] for r in rows if r["map"] == "case_study" and r["target"] == "random"}:
        draw(rows, args.png)
        print(f"Fig. 4 redrawn: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
