"""Benchmark: the team's patrol against one agent's on the case-study arena (issue: teams).

    .venv/bin/python bench/bench_team_patrol.py              # about 3 minutes
    .venv/bin/python bench/bench_team_patrol.py --seeds 5 --long 0

Per spec (``specs/case_study.surv``, one agent; ``specs/case_study_two_agents.surv``, two):

* W once, by the native solver (``winning_region(..., "native", dense=False)``: the two agents'
  joint game is 5.7 x 10^8 states, kept as a BDD);
* ``--seeds`` patrols of ``--steps`` rounds against the random target, each with its own seed,
  by the team planner of :mod:`synth.plan.team_patrol` (a single agent is the team of one, so
  both rows use the same planner): the median over seeds of the mean receding gain per step,
  guard violations, escapes, the decision median;
* one patrol of ``--long`` rounds against the evasive target (guard violations, escapes).

For reference the single agent's own receding planner (``synth simulate``, look-ahead H and the
closed-loop stage, docs/planner.md) is run on the same seeds (``--receding``).  A benchmark, not
a test: it prints a table and asserts nothing.  The goals (issue: teams): the team's median
receding gain >= 1.6 x one agent's; 0 guard violations in >= 10,000 steps against the evasive
target.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SPECS = {"one agent": ROOT / "specs" / "case_study.surv",
         "two agents": ROOT / "specs" / "case_study_two_agents.surv"}


def main() -> None:
    from synth.compile.problem import build_problem
    from synth.compile.spec import load_spec
    from synth.plan.team_patrol import TeamPatrol, patrol
    from synth.solve.backends import winning_region

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--long", type=int, default=10_000)
    ap.add_argument("--receding", action="store_true",
                    help="also the single agent's receding planner on the same seeds")
    args = ap.parse_args()
    rows, medians = [], {}
    for label, path in SPECS.items():
        t0 = time.perf_counter()
        problem = build_problem(load_spec(path), command="solve")
        res = winning_region(problem, "native", dense=False)
        tp = TeamPatrol(problem, res.region)
        setup = time.perf_counter() - t0
        gains, viol, esc, dec = [], 0, 0, []
        for seed in range(args.seeds):
            run = patrol(problem, res.region, args.steps, target="random", seed=seed, team=tp)
            j = run.to_json()
            gains.append(j["receding_gain_mean"])
            viol += j["guard_violations"]
            esc += j["escapes"]
            dec.append(j["decision_seconds_median"])
        medians[label] = statistics.median(gains)
        rows.append((f"{label}, team planner, random target, {args.seeds} seeds x "
                     f"{args.steps} steps", f"{100 * medians[label]:.2f} %", viol, esc,
                     f"{1000 * statistics.median(dec):.1f}", f"{setup:.0f}"))
        if args.long:
            run = patrol(problem, res.region, args.long, target="evasive", seed=0, team=tp)
            j = run.to_json()
            rows.append((f"{label}, team planner, evasive target, {args.long} steps",
                         f"{100 * j['receding_gain_mean']:.2f} %", j["guard_violations"],
                         j["escapes"], f"{1000 * j['decision_seconds_median']:.1f}", ""))
        if args.receding and label == "one agent":
            from synth.cli.simulate import simulate_problem

            sol = winning_region(problem, "explicit").solution
            g = []
            for seed in range(args.seeds):
                r, _ = simulate_problem(problem, sol, steps=args.steps, target="random",
                                        gain="auto", baseline=False, seed=seed)
                g.append(r.to_json()["receding_gain_mean"])
            medians["one agent, receding"] = statistics.median(g)
            rows.append((f"one agent, receding planner (synth simulate), {args.seeds} seeds",
                         f"{100 * medians['one agent, receding']:.2f} %", "", "", "", ""))
    print("| run | median receding gain per step | guard violations | escapes | decision "
          "median ms | setup s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")
    ratio = medians["two agents"] / medians["one agent"]
    print(f"\nteam / one agent (same planner): {ratio:.2f} (goal >= 1.6)")
    if "one agent, receding" in medians:
        print(f"team / one agent's receding planner: "
              f"{medians['two agents'] / medians['one agent, receding']:.2f}")


if __name__ == "__main__":
    main()
