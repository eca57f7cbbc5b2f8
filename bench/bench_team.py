"""Benchmark: the team goal on the shared real map, measured as the user's commands.

    .venv/bin/python bench/bench_team.py                  # about 10 minutes
    .venv/bin/python bench/bench_team.py --steps 2000     # a shorter patrol

1. ``synth explain --budget 300 --json`` on the case study with the shared map (the agent
   alone: unrealizable at block 4): the team change it proposes, and when the search found it
   (the trials' seconds summed up to and including the first camera flip, the search's own
   clock; the wall time of the command beside it);
2. ``synth main --spec specs/case_study_team.surv --json`` (the spec with that camera): the
   verdict, ``sound`` and the claims' statuses, the wall time;
3. ``synth simulate specs/case_study_team.surv --steps N --target evasive --json``: guard
   violations, the fine-map claim (steps tracked, violations), the decision median;
4. with ``--agents``: ``synth solve specs/case_study_two_agents.surv --backend native --json``
   under ``/usr/bin/time -v`` (two agents on the case-study arena, the joint game): verdict,
   states, the solver's seconds, the wall time and the peak memory; and ``synth solve
   specs/case_study_decentralized.surv --decentralized`` (four agents, one local game each):
   the claim, the local verdicts, the premises, the wall time.  ``--agents-only`` runs these
   rows alone.

A benchmark, not a test: it prints a table and asserts nothing.  The goals (issue: teams):
the team found in <= 5 minutes; 0 guard violations in >= 10,000 steps against the evasive target;
two agents' joint W by the native solver in <= 10 min and <= 8 GB.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SYNTH = [sys.executable, "-m", "synth"]
CHICAGO = ROOT.parent / "shared" / "reference" / "maps" / "chicago4_45_2454_5673_128.png"
TEAM = ROOT / "specs" / "case_study_team.surv"
TWO_AGENTS = ROOT / "specs" / "case_study_two_agents.surv"


def run(args: list[str]) -> tuple[dict, float, int]:
    """One command in a fresh process: its JSON line, wall seconds and exit code."""
    t0 = time.perf_counter()
    out = subprocess.run([*SYNTH, *args], capture_output=True, text=True, cwd=ROOT)
    secs = time.perf_counter() - t0
    line = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else "{}"
    return json.loads(line), secs, out.returncode


def base_spec(work: Path) -> Path:
    """The case study on the shared map, the agent alone (the team spec without its camera)."""
    lines = [ln for ln in TEAM.read_text().splitlines() if not ln.startswith("camera at")]
    text = "\n".join(lines).replace('"../../shared/', f'"{ROOT.parent}/shared/')
    path = work / "case_study_shared_map.surv"
    path.write_text(text + "\n")
    return path


def found_after(explain: dict, kinds: tuple[str, ...] = ("camera", "cameras")
                ) -> tuple[str, float | None]:
    """The first team flip of ``kinds`` and the search seconds up to and including its trial."""
    flips = [f for f in explain.get("flips", []) if f["parameter"] in kinds]
    if not flips:
        return "none", None
    first = flips[0]
    total = 0.0
    for t in explain.get("tried", []):
        total += float(t["seconds"])
        if t["parameter"] == first["parameter"] and t["value"] == first["value"]:
            break
    words = {"camera": "one more camera at ", "cameras": "two more cameras at ",
             "agent": "one more agent starting at "}[first["parameter"]] + str(first["value"])
    return words, total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--agents", action="store_true", help="also the two agents' joint game")
    ap.add_argument("--agents-only", action="store_true", help="only the two agents' row")
    args = ap.parse_args()
    rows = []
    if args.agents or args.agents_only:
        rows.append(two_agents())
        rows.append(decentralized())
    if args.agents_only:
        return table(rows)
    with tempfile.TemporaryDirectory(prefix="bench-team-") as tmp:
        work = Path(tmp)
        ex, secs, rc = run(["explain", str(base_spec(work)), "--budget", str(args.budget),
                            "--out", str(work / "explain"), "--json"])
        words, after = found_after(ex)
        verdict = {False: "unrealizable", True: "realizable"}.get(ex.get("realizable"), "?")
        found = f", found {after:.0f} s into the search" if after is not None else ""
        rows.append(("synth explain (agent alone)", f"{verdict}; team: {words}{found}",
                     f"{secs:.1f}", rc, "team found <= 300 s"))
        words, after = found_after(ex, ("agent",))
        found = f", found {after:.0f} s into the search" if after is not None else ""
        rows.append(("synth explain (agent alone): the agent flip", f"team: {words}{found}",
                     "", rc, "team found <= 300 s"))
        main_out, secs, rc = run(["main", "--spec", str(TEAM), "--out", str(work / "main"),
                                  "--json"])
        check = main_out.get("check") or {}
        claims = check.get("claims") or []
        statuses = sorted({c.get("status", "?") for c in claims})
        rows.append(("synth main (the team spec)",
                     f"realizable {main_out.get('realizable')}, sound {check.get('sound')}"
                     + (f", claims {', '.join(statuses)}" if statuses else ""),
                     f"{secs:.1f}", rc, "sound"))
        sim, secs, rc = run(["simulate", str(TEAM), "--steps", str(args.steps), "--target",
                             "evasive", "--no-pictures", "--out", str(work / "sim"), "--json"])
        fine = sim.get("fine_map") or {}
        rows.append((f"synth simulate --steps {args.steps} --target evasive",
                     f"guard violations {sim.get('guard_violations')}, fine map held "
                     f"{fine.get('held')} ({fine.get('steps_tracked')} steps, "
                     f"{fine.get('violations')} violations), decision median "
                     f"{1000 * float(sim.get('decision_seconds_median') or 0):.0f} ms",
                     f"{secs:.1f}", rc, "0 violations in >= 10,000 steps"))
    table(rows)


def two_agents() -> tuple:
    """``synth solve`` of the two agents' case study under ``/usr/bin/time -v``."""
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-v", *SYNTH, "solve", str(TWO_AGENTS), "--backend",
                          "native", "--json"], capture_output=True, text=True, cwd=ROOT)
    secs = time.perf_counter() - t0
    line = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else "{}"
    res = json.loads(line)
    peak = [ln.split(":")[-1].strip() for ln in out.stderr.splitlines()
            if "Maximum resident set size" in ln]
    gb = int(peak[0]) / 1e6 if peak else float("nan")
    verdict = {False: "unrealizable", True: "realizable"}.get(res.get("realizable"), "?")
    return ("synth solve (two agents, native)",
            f"{verdict}; {res.get('winning_states', 0):,} of {res.get('states', 0):,} states "
            f"win; solver {float(res.get('seconds') or 0):.1f} s; peak {gb:.1f} GB",
            f"{secs:.1f}", out.returncode, "<= 10 min, <= 8 GB")


def decentralized() -> tuple:
    """``synth solve --decentralized`` of the four agents' case study (one per quadrant)."""
    t0 = time.perf_counter()
    out = subprocess.run([*SYNTH, "solve", str(ROOT / "specs" / "case_study_decentralized.surv"),
                          "--decentralized", "--json"], capture_output=True, text=True, cwd=ROOT)
    secs = time.perf_counter() - t0
    res = json.loads(out.stdout.strip().splitlines()[-1]) if out.stdout.strip() else {}
    won = sum(g["realizable"] for g in res.get("local_games", []))
    held = sum(p["holds"] for p in res.get("premises", []))
    return ("synth solve --decentralized (four agents)",
            f"claim {res.get('claim')}; {won} of {len(res.get('local_games', []))} local games "
            f"won; {held} of {len(res.get('premises', []))} premises hold",
            f"{secs:.1f}", out.returncode, "<= 0.1 x the two agents' wall time")


def table(rows: list[tuple]) -> None:
    print("| command | result | wall s | exit | goal |")
    print("|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(str(x) for x in r) + " |")


if __name__ == "__main__":
    main()
