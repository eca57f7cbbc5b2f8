"""Pictures of a sweep a person would look at (``OUT/img/``):

* ``realizability.png``: per spec and map, a cell for each (k, block size): the share of the
  points there that are realizable from their start (the other grid keys vary inside a cell),
  grey with the failure kind where no point finished;
* ``conservatism.png``: the least realizable k per block size and map (a coarser abstraction
  needs a larger k: its cost), and, where the check ran, the check's conservatism (the share of
  concrete winning states the abstraction does not certify, paper section VI);
* ``solve_time.png``: the solver's time against the number of game states, per map.
"""

from __future__ import annotations

import io
from collections import defaultdict
from pathlib import Path

from synth.model.grid import atomic_write_bytes

MAX_PANELS = 24


def _value(rec: dict, key: str):
    figs = rec.get("figures") or {}
    if key in figs and figs[key] is not None:
        return figs[key]
    return (rec.get("params") or {}).get(key)


def _block_order(b) -> tuple:
    return (0, 0) if b in (None, "none") else (1, b) if isinstance(b, int) else (2, str(b))


def _panels(records: list[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for rec in records:
        out[(str(rec.get("spec")), str(rec.get("map")))].append(rec)
    return dict(sorted(out.items()))


def _title(spec: str, map_label: str) -> str:
    name = Path(map_label).stem if map_label != "(the spec's)" else Path(spec).stem
    return name if map_label == "(the spec's)" else f"{Path(spec).stem} on {name}"


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported on first use: a sweep without
    pictures never loads it)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    """Write ``fig`` to ``path`` as a PNG (whole or not at all) and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())
    _pyplot().close(fig)
    return path


def realizability(records: list[dict], path: Path) -> Path | None:
    plt = _pyplot()
    import numpy as np

    panels = list(_panels(records).items())[:MAX_PANELS]
    panels = [(key, recs) for key, recs in panels
              if any(_value(r, "k") is not None for r in recs)]
    if not panels:
        return None
    cols = min(4, len(panels))
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.9 * rows), squeeze=False)
    cmap = plt.get_cmap("RdYlGn")
    for ax, ((spec, map_label), recs) in zip(axes.flat, panels, strict=False):
        ks = sorted({_value(r, "k") for r in recs if _value(r, "k") is not None})
        bs = sorted({_value(r, "block") for r in recs}, key=_block_order)
        grid = np.full((len(bs), len(ks)), np.nan)
        for i, b in enumerate(bs):
            for j, k in enumerate(ks):
                here = [r for r in recs if _value(r, "k") == k and _value(r, "block") == b]
                done = [r for r in here if r["status"] == "done"]
                failed = [r for r in here if r["status"] != "done"]
                if done:
                    real = sum(bool(r["figures"].get("realizable")) for r in done)
                    grid[i, j] = real / len(done)
                    text = f"{real}/{len(done)}" + (f"\n+{len(failed)} failed" if failed else "")
                elif failed:
                    text = "\n".join(sorted({str(r.get("kind")) for r in failed}))
                else:
                    text = ""
                ax.text(j, i, text, ha="center", va="center", fontsize=7)
        ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=-0.4, vmax=1.4, aspect="auto")
        ax.set_facecolor("#cccccc")
        ax.set_xticks(range(len(ks)), [str(k) for k in ks])
        ax.set_yticks(range(len(bs)), [str(b) for b in bs])
        ax.set_xlabel("k (belief <= k)")
        ax.set_ylabel("block size")
        ax.set_title(_title(spec, map_label), fontsize=9)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle("realizable from the start: realizable / finished points per (k, block); "
                 "grey: no point finished", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def conservatism(records: list[dict], path: Path) -> Path | None:
    plt = _pyplot()

    done = [r for r in records if r["status"] == "done"]
    if not done:
        return None
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    colors = plt.get_cmap("tab20").colors
    for ax in (left, right):
        ax.set_prop_cycle(color=colors)
    blocks = sorted({_value(r, "block") for r in done}, key=_block_order)
    x = {b: i for i, b in enumerate(blocks)}
    top = 2 * max((_value(r, "k") or 1) for r in done)  # where "no k realizable" is drawn
    for (spec, map_label), recs in list(_panels(done).items())[:MAX_PANELS]:
        least, none = {}, []
        for b in blocks:
            here = [r for r in recs if _value(r, "block") == b]
            ks = [_value(r, "k") for r in here if r["figures"].get("realizable")]
            if ks:
                least[b] = min(ks)
            elif here:
                none.append(b)
        pts = sorted(least.items(), key=lambda kv: _block_order(kv[0]))
        (line,) = left.plot([x[b] for b, _ in pts], [k for _, k in pts], marker="o",
                            label=_title(spec, map_label), alpha=0.8)
        if none:
            left.plot([x[b] for b in none], [top] * len(none), marker="x", linestyle="",
                      color=line.get_color())
    left.set_xticks(range(len(blocks)), [str(b) for b in blocks])
    left.set_xlabel("block size")
    left.set_ylabel("least realizable k in the sweep")
    left.set_yscale("log", base=2)
    left.set_title("the abstraction's cost: least k with a realizable point\n(x at the top: "
                   "no k of the sweep realizable)", fontsize=9)
    handles = [ln for ln in left.lines if not ln.get_label().startswith("_")]
    if handles:
        fig.legend(handles=handles, fontsize=6, ncol=1, loc="center left",
                   bbox_to_anchor=(1.0, 0.5))
    measured = [r for r in done if r["figures"].get("check_conservatism") is not None]
    if measured:
        for (spec, map_label), recs in _panels(measured).items():
            pts = sorted(((x[_value(r, "block")], r["figures"]["check_conservatism"])
                          for r in recs), key=lambda p: p[0])
            right.plot(*zip(*pts, strict=True), marker="s", linestyle="",
                       label=_title(spec, map_label))
        right.set_xticks(range(len(blocks)), [str(b) for b in blocks])
        right.set_xlabel("block size")
        right.set_ylabel("conservatism (synth check)")
        right.set_title("share of concrete winning states not certified", fontsize=9)
    else:
        k_top = max((_value(r, "k") or 0) for r in done)
        for (spec, map_label), recs in list(_panels(done).items())[:MAX_PANELS]:
            pts = sorted(((x[_value(r, "block")], r["figures"]["winning_share"]) for r in recs
                          if _value(r, "k") == k_top), key=lambda p: p[0])
            xs, ys = zip(*pts, strict=True) if pts else ((), ())
            right.plot(xs, ys, marker="s", label=_title(spec, map_label))  # colours as left
        right.set_xticks(range(len(blocks)), [str(b) for b in blocks])
        right.set_xlabel("block size")
        right.set_ylabel(f"share of the game's states in W (k = {k_top})")
        right.set_title("conservatism not measured (add \"check\" to tasks);\nthe winning "
                        "share of the abstract game instead", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def solve_time(records: list[dict], path: Path) -> Path | None:
    plt = _pyplot()

    done = [r for r in records if r["status"] == "done" and r["figures"].get("solve_seconds")]
    if not done:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.set_prop_cycle(color=plt.get_cmap("tab20").colors)
    by_map: dict[str, list] = defaultdict(list)
    for r in done:
        by_map[_title(str(r.get("spec")), str(r.get("map")))].append(r)
    for label, recs in sorted(by_map.items()):
        ax.scatter([r["figures"]["states"] for r in recs],
                   [r["figures"]["solve_seconds"] for r in recs], s=14, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("game states (locations x values)")
    ax.set_ylabel("solve seconds")
    backends = sorted({str(r["figures"].get("backend")) for r in done})
    ax.set_title(f"solve time against states ({', '.join(backends)})", fontsize=9)
    if len(by_map) <= 20:
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return _save(fig, path)


NAMES = ("realizability.png", "conservatism.png", "solve_time.png")


def draw_all(records: list[dict], folder: Path) -> list[Path]:
    """Every picture that has something to show, into ``folder``."""
    out = []
    for fn, name in zip((realizability, conservatism, solve_time), NAMES, strict=True):
        p = fn(records, folder / name)
        if p is not None:
            out.append(p)
    return out
