"""``report.md`` of the main job: one table of the stages, then every checked claim and how it was
checked (certified, exhaustive, sampled or not checked), so the report claims only what ran."""

from __future__ import annotations

from pathlib import Path

from synth.check.claims import ClaimResult
from synth.cli.simulate import fine_summary


def check_cell(c: dict) -> str:
    """The check's row: the verdict and what it rests on."""
    claims = c.get("claims", [])
    n = len(claims)
    if c["sound"] is True:
        return f"sound: all {n} claims proved (certified or exhaustive) and held"
    if c["sound"] is False:
        return f"**UNSOUND**: {c['violations']} violations (counter-plays in check.json)"
    sampled = sum(x["status"] == "sampled" for x in claims)
    unchecked = sum(x["status"] == "not checked" for x in claims)
    return (f"unchecked: {n - sampled - unchecked} of {n} claims proved (certified or "
            f"exhaustive), {sampled} sampled, {unchecked} not checked; no violation found, "
            "not a proof")


def _sensors_words(s: dict) -> str:
    """", cameras at (r, c), ...; N alarm cells" for a team with static sensors."""
    cams, alarms = s.get("cameras") or [], s.get("alarm_cells") or 0
    words = []
    if cams:
        where = ", ".join(f"({r}, {c})" for r, c in cams)
        words.append(f"{len(cams)} camera{'s' if len(cams) > 1 else ''} at {where}")
    if alarms:
        words.append(f"{alarms} alarm cell{'s' if alarms > 1 else ''}")
    return "".join(f", {w}" for w in words)


def report_markdown(s: dict, sections: list[str] | tuple[str, ...] = ()) -> str:
    """The report of a main-job summary (the dict written to ``summary.json``); ``sections``
    (the explanation and the refinement of an unrealizable spec) follow the stages' table."""
    team = s.get("agents") or []
    lines = [f"# {s['spec']}", "",
             f"map {s['map']}, {s['locations']} locations, {s['states']:,} states"
             + (f" (a team of {len(team)}: {', '.join(team)})" if len(team) > 1 else "") + ", "
             f"objective {s['objective']} p_{s['k']}"
             + (f", {s['abstraction']}" if s.get("abstraction", "none") != "none"
                else "") + _sensors_words(s), ""]
    o = s.get("original")
    if o is not None:
        lines += [f"**The spec as written is unrealizable** (`{o['spec']}`: {o['locations']:,} "
                  f"locations, {o['winning_states']:,} of {o['states']:,} states winning, not "
                  "every initial one). Why, and how the refinement made it realizable, follows "
                  f"the table; every stage in the table ran on the refined spec `{s['spec']}` "
                  f"({s['locations']:,} locations).", ""]
    if not s.get("realizable", True):
        lines += [f"**Unrealizable**: from the initial state the target can keep the objective "
                  f"{s['objective']} p_{s['k']} from holding, whatever the agent does (the "
                  f"winning region holds {s['winning_states']:,} of {s['states']:,} states, "
                  "not every initial one), so no patrol was simulated. A larger k, a faster "
                  "agent, a finer abstraction (smaller block) or another start can change "
                  "that.", ""]
    lines += ["| stage | result | seconds |", "|---|---|---|",
              f"| build IR | {s['values']} knowledge values | {s['build_seconds']:.2f} |",
              "| compile | " + ", ".join(f"{k} {v / 1e6:.2f} MB"
                                         for k, v in s["compile"]["bytes"].items())
              + f" | {s['compile']['seconds']:.2f} |"]
    for b, r in s["solve"].items():
        if r.get("ran") is False:  # the explicit oracle over its size
            lines.append(f"| solve ({b}) | not run: {r.get('reason', '')} | |")
            continue
        compared = r.get("agrees_with_explicit")
        agree = ("" if b == "explicit" else ", not compared (no explicit W)" if compared is None
                 else ", agrees with explicit" if compared else ", DISAGREES")
        lines.append(f"| solve ({b}) | {'realizable' if r['realizable'] else 'unrealizable'}, "
                     f"{r['winning_states']:,} winning states{agree} | {r['seconds']:.2f} |")
    if s["reach"].get("size") is None:
        lines.append(f"| R* from the start | {s['reach'].get('note', 'not computed')} | |")
    else:
        lines.append(f"| R* from the start | {s['reach']['size']} locations, depth "
                     f"{s['reach']['depth']} | |")
    c = s["check"]
    cons = "" if c["conservatism"] is None else f"; conservatism {c['conservatism']:.3f}"
    served = {k: v for k, v in (s.get("cache") or {}).items() if v.get("served_from_cache")}
    check_secs = "stored" if "check" in served else f"{c['seconds']:.2f}"
    lines.append(f"| check ({s.get('check_mode', 'full')}) | {check_cell(c)}{cons} | "
                 f"{check_secs} |")
    for label, r in s["simulation"].items():
        lines.append(f"| simulate {label} ({r['gain']}) | {r['steps']} steps, receding gain sum "
                     f"{r['receding_gain_sum']:.2f}, guard violations {r['guard_violations']}, "
                     f"decision median {r['decision_seconds_median']:.3f} s | |")
    if s["simulation"]:
        lines += ["", "## The runs on the fine map", ""]
        lines += [f"* {label}: {fine_summary(r['fine_map'])}"
                  for label, r in s["simulation"].items() if "fine_map" in r]
    if c.get("claims"):
        lines += ["", "## What was checked", ""]
        lines += [f"* {ClaimResult.from_json(x).summary()}" for x in c["claims"]]
    lines += [""] + [sec.rstrip() + "\n" for sec in sections]
    pictures = ["map.png"] + (["winning_region.png"] if "winning_region_picture" not in s
                              else []) + (["reach.png"] if s["reach"].get("size") is not None
                                          else [])
    pictures += [f"{label}.gif" for label in s["simulation"]]
    for stage in ("explanation", "refinement"):
        pictures += [Path(p).name for p in (s.get(stage) or {}).get("pictures", [])]
    if served:
        lines += ["", "Served from the stage store (the same inputs, code and solver, stored by "
                  "content: docs/architecture.md): " + "; ".join(
                      f"{k} (computed {v['computed_at']} in {v['computed_seconds']:.1f} s)"
                      for k, v in served.items())
                  + ". `synth main --no-cache` recomputes them; `synth check --verify "
                  "DIR/certificate` re-checks the saved certificate."]
    lines += ["", f"total {s['seconds']:.1f} s; pictures: {', '.join(pictures)}"]
    return "\n".join(lines) + "\n"
