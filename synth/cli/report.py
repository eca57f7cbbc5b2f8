"""``report.md`` of the main job: one table of the stages and their results."""

from __future__ import annotations


def report_markdown(s: dict) -> str:
    """The report of a main-job summary (the dict written to ``summary.json``)."""
    lines = [f"# {s['spec']}", "",
             f"map {s['map']}, {s['locations']} locations, {s['states']:,} states, "
             f"objective {s['objective']} p_{s['k']}"
             + (f", {s['block']}x{s['block']} blocks" if s["block"] else ""), "",
             "| stage | result | seconds |", "|---|---|---|",
             f"| build IR | {s['values']} knowledge values | {s['build_seconds']:.2f} |",
             "| compile | " + ", ".join(f"{k} {v / 1e6:.2f} MB"
                                        for k, v in s["compile"]["bytes"].items())
             + f" | {s['compile']['seconds']:.2f} |"]
    for b, r in s["solve"].items():
        agree = "" if b == "explicit" else (", agrees with explicit" if
                                            r["agrees_with_explicit"] else ", DISAGREES")
        lines.append(f"| solve ({b}) | {'realizable' if r['realizable'] else 'unrealizable'}, "
                     f"{r['winning_states']:,} winning states{agree} | {r['seconds']:.2f} |")
    lines.append(f"| R* from the start | {s['reach']['size']} locations, depth "
                 f"{s['reach']['depth']} | |")
    c = s["check"]
    cons = "" if c["conservatism"] is None else f", conservatism {c['conservatism']:.3f}"
    lines.append(f"| abstraction check | {'sound' if c['sound'] else 'UNSOUND'} "
                 f"({c['violations']} violations{cons}) | {c['seconds']:.2f} |")
    for label, r in s["simulation"].items():
        lines.append(f"| simulate {label} ({r['gain']}) | {r['steps']} steps, receding gain sum "
                     f"{r['receding_gain_sum']:.2f}, guard violations {r['guard_violations']}, "
                     f"decision median {r['decision_seconds_median']:.3f} s | |")
    pictures = ["map.png", "winning_region.png", "reach.png"]
    pictures += [f"{label}.gif" for label in s["simulation"]]
    lines += ["", f"total {s['seconds']:.1f} s; pictures: {', '.join(pictures)}"]
    return "\n".join(lines) + "\n"
