"""Evaluate the gain U-Net on held-out maps: ``python -m gain_model.evaluate`` (paper VII-C).

Held-out maps, in two groups:

* **other seeds** of the training families: ``city``, ``rooms``, ``clutter`` and ``oblique`` maps
  128x128 with seeds 90000 and 90001 (training uses crops of maps seeded 0..4499 and
  10000..12399);
* **held-out families**, never used in training: ``caves`` maps 128x128 (seeds 90000, 90001) and
  the authors' real 128x128 and 32x32 Chicago building footprints (``../shared/reference/maps``,
  read in place).

Metrics, per map and start:

* **residual decay** (paper VII-C): greedy exploration with l_i = argmax of the exact gain, of the
  CNN prediction and of the frontier heuristic below (for the last two previous vantage points are
  excluded, so a wrong prediction cannot repeat itself forever; at most 200 steps), coverage
  ``|Omega| / |L|`` (K = infinity) after each vantage point, and the number of vantage points
  needed for 90 %, 95 %, 99 % coverage;
* **rank correlation**: Spearman's rho between the predicted and the exact gain over the free cells,
  at the states of the exact exploration, for the CNN and for the frontier-density heuristic
  (number of shadow-boundary cells in a 17x17 box around l);
* **argmax quality**: exact gain at the predicted argmax divided by the maximal exact gain.

The same residual decay and argmax quality are measured for the **hybrid** ``GainModel.refined``
(the CNN proposes the ``k`` cells it rates highest, the exact gain at those cells picks one;
``--k``, default 16; ``--spacing``), which the planner uses on large maps.

Writes ``OUT/results.json`` (with every run's coverage curves), a PNG per map (map, seen set, exact
gain, predicted gain) and ``gain_eval_residual_decay.png`` (the decay curves per map family).
"""

from __future__ import annotations

import argparse
import io
import json
import time
from pathlib import Path

import numpy as np
from scipy import ndimage, stats

from synth.model.gain import GainField, visible_window
from synth.model.generators import (
    caves_map,
    city_map,
    clutter_map,
    oblique_city_map,
    rooms_map,
)
from synth.model.grid import atomic_write_bytes, load_map

from .features import shadow_boundary
from .model import PROPOSALS, SPACING, SYMMETRIES, refine

REFERENCE_MAPS = Path(__file__).resolve().parents[1] / ".." / "shared" / "reference" / "maps"
THRESHOLDS = (0.90, 0.95, 0.99)


SEEN_FAMILY, HELD_OUT_FAMILY = "other seeds", "held-out family"


def heldout_maps(reference_dir: Path | None = None, quick: bool = False
                 ) -> list[tuple[str, str, np.ndarray]]:
    """``(name, group, free)`` of every evaluation map (module docstring)."""
    trained = (("city", city_map), ("rooms", rooms_map), ("clutter", clutter_map),
               ("oblique", oblique_city_map))
    maps = [(f"{fam}_128_s{s}", SEEN_FAMILY, gen(128, seed=s).free)
            for fam, gen in trained for s in (90000, 90001)]
    maps += [(f"caves_128_s{s}", HELD_OUT_FAMILY, caves_map(128, seed=s).free)
             for s in (90000, 90001)]
    ref = reference_dir or REFERENCE_MAPS
    for name in ("chicago4_45_2454_5673_128.png", "chicago4_45_2454_5673_32.png"):
        if (ref / name).exists():
            maps.append((Path(name).stem, HELD_OUT_FAMILY, load_map(ref / name).free))
    if quick:
        maps = maps[::2]
    return maps


def frontier_heuristic(free: np.ndarray, seen: np.ndarray, radius: int = 8) -> np.ndarray:
    """Baseline: shadow-boundary cells within a (2r+1)^2 box around each free cell."""
    band = shadow_boundary(free, seen).astype(np.float64)
    h = ndimage.uniform_filter(band, size=2 * radius + 1, mode="constant")
    return np.where(free, h, 0.0)


def steps_to(coverage: list[float], threshold: float) -> int | None:
    for i, c in enumerate(coverage):
        if c >= threshold - 1e-12:
            return i + 1
    return None


def exact_run(free: np.ndarray, start: tuple[int, int], max_steps: int):
    """Greedy exact exploration; returns (path, coverage list, [(seen, gain)] states)."""
    field = GainField(free)
    path, cov, states = [], [], []
    cell = start
    for _ in range(max_steps):
        field.visit(cell)
        path.append(cell)
        cov.append(field.coverage)
        gain = field.gain
        if gain.max() <= 0 or field.coverage >= THRESHOLDS[-1]:
            break
        states.append((field.seen, gain))
        cell = tuple(int(v) for v in np.unravel_index(int(np.argmax(gain)), gain.shape))
    return path, cov, states


def predicted_run(free: np.ndarray, start: tuple[int, int], predict, max_steps: int):
    """Greedy exploration on a predicted gain (visited vantage points excluded)."""
    seen = np.zeros(free.shape, dtype=bool)
    n = int(free.sum())
    visited = np.zeros(free.shape, dtype=bool)
    cov, cell = [], start
    for _ in range(max_steps):
        win, sub = visible_window(free, cell)
        seen[win] |= sub
        visited[cell] = True
        cov.append(float(seen.sum()) / n)
        if cov[-1] >= THRESHOLDS[-1]:
            break
        score = np.where(free & ~visited, predict(free, seen), -1.0)
        cell = tuple(int(v) for v in np.unravel_index(int(np.argmax(score)), score.shape))
    return cov


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    if np.all(a == a[0]) or np.all(b == b[0]):
        return float("nan")
    return float(stats.spearmanr(a, b).statistic)


def picture(path: Path, name: str, free: np.ndarray, seen: np.ndarray, exact: np.ndarray,
            pred: np.ndarray, refined: np.ndarray | None = None) -> None:
    """Map, seen set, exact gain, CNN prediction (red +: argmax); with ``refined`` (the hybrid's
    exact gain at the CNN's proposals) the proposals are white dots and its choice a cyan x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(13, 3.6), dpi=100)
    seen_img = np.where(free, np.where(seen, 1.0, 0.55), 0.0)
    ex = np.ma.masked_where(~free, exact / max(exact.max(), 1e-9))
    pr = np.ma.masked_where(~free, pred / max(pred.max(), 1e-9))
    panels = [(free.astype(float), "map (white = free)", "gray"),
              (seen_img, "seen set (white), unseen (grey)", "gray"),
              (ex, "exact gain (normalized)", "viridis"), (pr, "CNN prediction", "viridis")]
    for ax, (img, title, cmap) in zip(axes, panels, strict=True):
        cm = matplotlib.colormaps[cmap].with_extremes(bad="black")  # obstacles
        ax.imshow(img, cmap=cm, vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax, g in ((axes[2], exact), (axes[3], pred)):
        r, c = np.unravel_index(int(np.argmax(g)), g.shape)
        ax.plot(c, r, "r+", ms=10, mew=2)
    if refined is not None and refined.max() > 0:
        rows, cols = np.nonzero(refined)
        axes[3].plot(cols, rows, "o", ms=3, mfc="white", mec="black", mew=0.5)
        r, c = np.unravel_index(int(np.argmax(refined)), refined.shape)
        axes[3].plot(c, r, "cx", ms=9, mew=2)
        axes[3].set_title("CNN prediction (dots: proposals, x: hybrid)", fontsize=9)
    fig.suptitle(name, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def evaluate(model, maps, *, starts: int = 2, seed: int = 0, max_steps: int = 200,
             img_dir: Path | None = None, k: int = PROPOSALS, spacing: int = SPACING) -> dict:
    def refined(f: np.ndarray, o: np.ndarray) -> np.ndarray:
        return model.refined(f, o, k=k, spacing=spacing)

    rng = np.random.default_rng(seed)
    per_map = []
    for name, group, free in maps:
        cells = np.argwhere(free)
        runs = []
        for s in range(starts):
            start = tuple(int(v) for v in cells[rng.integers(len(cells))])
            t0 = time.perf_counter()
            _, cov_e, states = exact_run(free, start, max_steps)
            t1 = time.perf_counter()
            cov_c = predicted_run(free, start, model.predict, max_steps)
            t2 = time.perf_counter()
            cov_h = predicted_run(free, start, frontier_heuristic, max_steps)
            cov_r = predicted_run(free, start, refined, max_steps)
            rho_c, rho_h, quality, quality_r = [], [], [], []
            shown = min(2, len(states) - 1)  # the state of the picture, the third if there is one
            shown_pred = None
            for i, (seen, gain) in enumerate(states):
                m = free
                pred = model.predict(free, seen)
                if i == shown:
                    shown_pred = pred
                rho_c.append(spearman(pred[m], gain[m]))
                rho_h.append(spearman(frontier_heuristic(free, seen)[m], gain[m]))
                quality.append(float(gain.flat[int(np.argmax(pred))] / gain.max()))
                best = int(np.argmax(refine(pred, free, seen, free, k, spacing)))
                quality_r.append(float(gain.flat[best] / gain.max()))
            runs.append({
                "start": list(start),
                "exact_steps": {f"{t:.2f}": steps_to(cov_e, t) for t in THRESHOLDS},
                "cnn_steps": {f"{t:.2f}": steps_to(cov_c, t) for t in THRESHOLDS},
                "frontier_steps": {f"{t:.2f}": steps_to(cov_h, t) for t in THRESHOLDS},
                "hybrid_steps": {f"{t:.2f}": steps_to(cov_r, t) for t in THRESHOLDS},
                "final_coverage": {"exact": cov_e[-1], "cnn": cov_c[-1], "frontier": cov_h[-1],
                                   "hybrid": cov_r[-1]},
                "steps_taken": {"exact": len(cov_e), "cnn": len(cov_c), "frontier": len(cov_h),
                                "hybrid": len(cov_r)},
                "spearman_cnn": float(np.nanmean(rho_c)) if rho_c else None,
                "spearman_frontier": float(np.nanmean(rho_h)) if rho_h else None,
                "argmax_quality": float(np.mean(quality)) if quality else None,
                "hybrid_quality": float(np.mean(quality_r)) if quality_r else None,
                "exact_seconds": t1 - t0, "cnn_seconds": t2 - t1,
                "coverage": {"exact": cov_e, "cnn": cov_c, "hybrid": cov_r, "frontier": cov_h},
            })
            if s == 0 and img_dir is not None and states:
                seen, gain = states[shown]
                picture(img_dir / f"gain_eval_{name}.png", f"{name}: state after "
                        f"{shown + 1} exact greedy vantage points", free, seen, gain,
                        shown_pred, refine(shown_pred, free, seen, free, k, spacing))
        per_map.append({"map": name, "group": group, "shape": list(free.shape),
                        "free": int(free.sum()), "runs": runs})
    groups = sorted({m["group"] for m in per_map})
    families = sorted({family_of(m["map"]) for m in per_map})
    if img_dir is not None and per_map:
        decay_picture(img_dir / "gain_eval_residual_decay.png", per_map)
    return {"maps": per_map, "summary": summarize(per_map), "k": k, "spacing": spacing,
            "groups": {g: summarize([m for m in per_map if m["group"] == g]) for g in groups},
            "families": {f: summarize([m for m in per_map if family_of(m["map"]) == f])
                         for f in families}}


DECAY_STYLE = {"exact": ("black", "exact gain"), "cnn": ("tab:blue", "CNN"),
               "hybrid": ("tab:orange", "hybrid"), "frontier": ("tab:gray", "frontier heuristic")}


def decay_picture(path: Path, per_map: list[dict]) -> None:
    """Residual decay (paper VII-C): the unseen fraction 1 - |Omega| / |L| after each greedy
    vantage point, one panel per map family, one line per run and gain (log scale; the dotted
    lines are the 90 / 95 / 99 % coverage thresholds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = sorted({family_of(m["map"]) for m in per_map})
    cols = min(3, len(families))
    rows = -(-len(families) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), dpi=100,
                             squeeze=False)
    for ax, fam in zip(axes.flat, families, strict=False):
        runs = [r for m in per_map if family_of(m["map"]) == fam for r in m["runs"]]
        longest = 0
        for key, (color, label) in DECAY_STYLE.items():
            for i, r in enumerate(runs):
                cov = np.asarray(r["coverage"][key])
                residual = np.maximum(1.0 - cov, 1e-4)
                ax.plot(np.arange(1, len(cov) + 1), residual, color=color, lw=1, alpha=0.8,
                        label=label if i == 0 else None)
                if key != "frontier":
                    longest = max(longest, len(cov))
        for t in THRESHOLDS:
            ax.axhline(1 - t, color="gray", lw=0.6, ls=":")
        ax.set_yscale("log")
        ax.set_ylim(5e-3, 1.0)
        ax.set_xlim(0, max(5, int(longest * 1.3)))
        ax.set_title(f"{fam} ({len(runs)} runs)", fontsize=9)
        ax.set_xlabel("greedy vantage points", fontsize=8)
        ax.set_ylabel("unseen fraction", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(families):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("residual decay: greedy exploration on the exact gain, the CNN, the hybrid and "
                 "the frontier heuristic", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def family_of(name: str) -> str:
    """``city_128_s90000`` -> ``city``; the authors' Chicago maps -> ``real``."""
    return "real" if name.startswith("chicago") else name.split("_")[0]


def summarize(per_map: list[dict]) -> dict:
    runs = [r for m in per_map for r in m["runs"]]
    out: dict = {"runs": len(runs)}
    for t in THRESHOLDS:
        key = f"{t:.2f}"
        ex = [r["exact_steps"][key] for r in runs]
        cn = [r["cnn_steps"][key] for r in runs]
        ok = [(e, c) for e, c in zip(ex, cn, strict=True) if e is not None and c is not None]
        fr = [r["frontier_steps"][key] for r in runs]
        okf = [(e, f) for e, f in zip(ex, fr, strict=True) if e is not None and f is not None]
        hy = [r["hybrid_steps"][key] for r in runs]
        okh = [(e, h) for e, h in zip(ex, hy, strict=True) if e is not None and h is not None]
        out[f"steps_{key}"] = {
            "exact_total": sum(e for e, _ in ok), "cnn_total": sum(c for _, c in ok),
            "ratio": (sum(c for _, c in ok) / sum(e for e, _ in ok)) if ok else None,
            "cnn_failed": sum(1 for e, c in zip(ex, cn, strict=True) if e and c is None),
            "frontier_ratio": (sum(f for _, f in okf) / sum(e for e, _ in okf)) if okf else None,
            "frontier_failed": sum(1 for e, f in zip(ex, fr, strict=True) if e and f is None),
            "hybrid_total": sum(h for _, h in okh),
            "hybrid_ratio": (sum(h for _, h in okh) / sum(e for e, _ in okh)) if okh else None,
            "hybrid_failed": sum(1 for e, h in zip(ex, hy, strict=True) if e and h is None),
        }
    for k in ("spearman_cnn", "spearman_frontier", "argmax_quality", "hybrid_quality"):
        vals = [r[k] for r in runs if r[k] is not None]
        out[k] = float(np.mean(vals)) if vals else None
    return out


def main(argv: list[str] | None = None) -> None:
    from .model import GainModel

    ap = argparse.ArgumentParser(prog="python -m gain_model.evaluate", description=__doc__.split(
        "\n")[0])
    ap.add_argument("--weights", default=None, help="weights file (default: shipped)")
    ap.add_argument("--out", default="out/gain_eval")
    ap.add_argument("--img-dir", default="docs/img", help="where the PNGs go ('' = --out)")
    ap.add_argument("--starts", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer maps")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--markdown", action="store_true", help="also print the tables as Markdown")
    ap.add_argument("--k", type=int, default=PROPOSALS,
                    help="proposals of the hybrid (CNN proposes, exact gain decides)")
    ap.add_argument("--symmetries", type=int, default=1,
                    help="average the CNN over the first N symmetries of the square (N passes)")
    ap.add_argument("--spacing", type=int, default=SPACING,
                    help="the hybrid's proposals are local maxima over 2 S + 1 cells")
    args = ap.parse_args(argv)
    if not 1 <= args.symmetries <= len(SYMMETRIES):
        ap.error(f"--symmetries must be 1..{len(SYMMETRIES)}, got {args.symmetries}")
    if args.k < 1 or args.spacing < 0:
        ap.error(f"--k must be at least 1 and --spacing at least 0, got {args.k}, "
                 f"{args.spacing}")
    model = GainModel.load(args.weights, threads=args.threads, symmetries=args.symmetries)
    out = Path(args.out)
    img = Path(args.img_dir) if args.img_dir else out
    res = evaluate(model, heldout_maps(quick=args.quick), starts=args.starts, seed=args.seed,
                   img_dir=img, k=args.k, spacing=args.spacing)
    res["backend"] = model.backend
    res["symmetries"] = model.symmetries
    atomic_write_bytes(out / "results.json", json.dumps(res, indent=1).encode())
    print_table(res)
    if args.markdown:
        print_markdown(res)


def print_markdown(res: dict) -> None:
    """The per-run table and the per-group totals as Markdown (for docs/gain-model.md)."""
    def steps(r: dict, key: str) -> str:
        return " / ".join("–" if r[key][f"{t:.2f}"] is None else str(r[key][f"{t:.2f}"])
                          for t in THRESHOLDS)

    print("| map | group | start | exact | CNN | hybrid | frontier | ρ CNN | ρ frontier | "
          "argmax quality CNN | hybrid |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for m in res["maps"]:
        for r in m["runs"]:
            print(f"| {m['map']} | {m['group']} | {tuple(r['start'])} | "
                  f"{steps(r, 'exact_steps')} | {steps(r, 'cnn_steps')} | "
                  f"{steps(r, 'hybrid_steps')} | "
                  f"{steps(r, 'frontier_steps')} | {r['spearman_cnn']:.3f} | "
                  f"{r['spearman_frontier']:.3f} | {r['argmax_quality']:.3f} | "
                  f"{r['hybrid_quality']:.3f} |")
    print()
    print("| maps | runs | exact 90 / 95 / 99 % | CNN | CNN vs exact | CNN never reached | "
          "hybrid vs exact | ρ CNN | ρ frontier |")
    print("|---|---|---|---|---|---|---|---|---|")
    for title, s in [("all", res["summary"])] + sorted(res.get("groups", {}).items()):
        keys = [f"steps_{t:.2f}" for t in THRESHOLDS]
        ex = " / ".join(str(s[k]["exact_total"]) for k in keys)
        cn = " / ".join(str(s[k]["cnn_total"]) for k in keys)
        ratio = " / ".join("–" if s[k]["ratio"] is None else f"{100 * (s[k]['ratio'] - 1):+.1f} %"
                           for k in keys)
        failed = " / ".join(str(s[k]["cnn_failed"]) for k in keys)
        hyb = " / ".join("–" if s[k]["hybrid_ratio"] is None
                         else f"{100 * (s[k]['hybrid_ratio'] - 1):+.1f} %" for k in keys)
        print(f"| {title} | {s['runs']} | {ex} | {cn} | {ratio} | {failed} | {hyb} | "
              f"{s['spearman_cnn']:.3f} | {s['spearman_frontier']:.3f} |")


def print_table(res: dict) -> None:
    print(f"{'map':28s} {'start':>10s} | exact 90/95/99 | cnn 90/95/99 | hybrid 90/95/99 | "
          "frontier 90/95/99 | rho cnn | rho frontier | argmax q cnn hybrid")
    for m in res["maps"]:
        for r in m["runs"]:
            e = "/".join(str(r["exact_steps"][f"{t:.2f}"]) for t in THRESHOLDS)
            c = "/".join(str(r["cnn_steps"][f"{t:.2f}"]) for t in THRESHOLDS)
            f = "/".join(str(r["frontier_steps"][f"{t:.2f}"]) for t in THRESHOLDS)
            h = "/".join(str(r["hybrid_steps"][f"{t:.2f}"]) for t in THRESHOLDS)
            print(f"{m['map'][:28]:28s} {str(tuple(r['start'])):>10s} | {e:>14s} | {c:>12s} | "
                  f"{h:>15s} | {f:>17s} | "
                  f"{_f(r['spearman_cnn'])} | {_f(r['spearman_frontier']):>12s} | "
                  f"{_f(r['argmax_quality'])} {_f(r['hybrid_quality'])}")
        for r in m["runs"]:
            if r["cnn_steps"]["0.90"] is None or r["frontier_steps"]["0.90"] is None:
                fc, st = r["final_coverage"], r["steps_taken"]
                print(f"  {m['map']} {tuple(r['start'])}: coverage after {st['cnn']} cnn steps "
                      f"{fc['cnn']:.3f}, after {st['frontier']} frontier steps "
                      f"{fc['frontier']:.3f} (exact: {fc['exact']:.3f} after {st['exact']})")
    for title, s in [("all maps", res["summary"])] + sorted(res.get("groups", {}).items()):
        print(f"-- {title} ({s['runs']} runs)")
        for t in THRESHOLDS:
            k = f"steps_{t:.2f}"
            print(f"{int(t * 100)} % coverage: exact {s[k]['exact_total']} steps, cnn "
                  f"{s[k]['cnn_total']} steps, ratio {_f(s[k]['ratio'])}, cnn never reached: "
                  f"{s[k]['cnn_failed']}; hybrid {s[k]['hybrid_total']} steps, ratio "
                  f"{_f(s[k]['hybrid_ratio'])}, never reached: {s[k]['hybrid_failed']}; frontier "
                  f"ratio {_f(s[k]['frontier_ratio'])}, never reached: {s[k]['frontier_failed']}")
        print(f"mean Spearman rho: cnn {_f(s['spearman_cnn'])}, frontier heuristic "
              f"{_f(s['spearman_frontier'])}; mean argmax quality: cnn {_f(s['argmax_quality'])}, "
              f"hybrid {_f(s['hybrid_quality'])}")
    print("-- per family: extra greedy steps against the exact gain at 90 / 95 / 99 %")
    for fam, s in res.get("families", {}).items():
        def pct(key: str, s: dict = s) -> str:
            return " / ".join("-" if s[f"steps_{t:.2f}"][key] is None
                              else f"{100 * (s[f'steps_{t:.2f}'][key] - 1):+.1f}"
                              for t in THRESHOLDS)
        print(f"{fam:>8s} ({s['runs']} runs): cnn {pct('ratio')} %, hybrid {pct('hybrid_ratio')} "
              f"%; rho cnn {_f(s['spearman_cnn'])}")


def _f(v) -> str:
    return "   -   " if v is None else f"{v:7.3f}"


if __name__ == "__main__":
    main()
