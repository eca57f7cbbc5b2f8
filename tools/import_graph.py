"""The import graph of ``synth/`` and ``gain_model/``, the house rules it keeps, and its picture.

    .venv/bin/python tools/import_graph.py                 # check the rules, print the table
    .venv/bin/python tools/import_graph.py --png docs/img/architecture.png

Every ``import`` statement counts, wherever it stands (module level, inside functions, under
``TYPE_CHECKING``): a lazy import is still a dependency.  ``from a.b import c`` is an edge to the
module ``a.b.c`` when that module exists, else to ``a.b``.  ``tests/unit/test_architecture.py``
holds the rules; ``docs/architecture.md`` shows the picture this script draws.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("synth", "gain_model")

# Each stage of the data flow and the stages it may import (besides itself and the modules of
# UNIVERSAL, which every stage may import).
UNIVERSAL = ("synth.errors", "synth.inputs")
# Dependencies point one way, down the data flow (docs/architecture.md).
ALLOWED: dict[str, set[str]] = {
    "synth.errors": set(),
    "synth.inputs": set(),
    "synth": set(),
    "synth.model": set(),
    "synth.slugs": set(),
    "synth.compile": {"synth.model", "synth.slugs"},
    "synth.region": {"synth.model", "synth.slugs"},
    "synth.solve": {"synth.model", "synth.slugs", "synth.compile", "synth.region"},
    "synth.check": {"synth.model", "synth.slugs", "synth.compile", "synth.solve", "synth.region"},
    "synth.plan": {"synth.model", "synth.region", "synth.solve"},
    "synth.play": {"synth.model", "synth.region", "synth.solve", "synth.plan"},
    "synth.render": {"synth.model", "synth.region"},
    "synth.explain": {"synth.model", "synth.slugs", "synth.compile", "synth.solve",
                      "synth.region"},
    "synth.refine": {"synth.model", "synth.slugs", "synth.compile", "synth.solve",
                     "synth.region", "synth.check", "synth.explain"},
    "synth.sweep": {"synth.model", "synth.slugs", "synth.compile", "synth.solve",
                    "synth.region", "synth.check", "synth.explain", "synth.refine"},
    "synth.cli": {"synth", "synth.model", "synth.slugs", "synth.compile", "synth.solve",
                  "synth.region", "synth.check", "synth.plan", "synth.play", "synth.render",
                  "synth.sweep", "synth.explain", "synth.refine", "gain_model"},
    "synth.__main__": {"synth.cli"},
    "gain_model": {"synth.model", "synth.sweep"},
}
# the one module allowed to import each of these external libraries
SOLE_USER = {"tcod": "synth.model.visibility", "dask": "synth.sweep.engine",
             "distributed": "synth.sweep.engine"}
# where the drawing puts each stage: (x, layer), layers top to bottom down the data flow
PLACES = {"synth.__main__": (0.5, 0), "synth.cli": (0.5, 1), "synth.render": (0.12, 2),
          "synth.play": (0.8, 1.55), "synth.plan": (0.42, 2), "gain_model": (0.88, 2),
          "synth.sweep": (0.88, 3.6),
          "synth.check": (0.68, 3), "synth.refine": (0.3, 3), "synth.explain": (0.12, 3.5),
          "synth.solve": (0.62, 4), "synth.compile": (0.38, 5), "synth.region": (0.3, 6),
          "synth.slugs": (0.18, 7), "synth.model": (0.72, 7)}


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the packages, by dotted name."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The longest prefix of ``name`` that is a module of the packages."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in known:
            return candidate
        parts.pop()
    return None


def imports(root: Path = ROOT) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """``(internal, external)``: for every module the internal modules it imports and the
    top-level names of the external libraries it imports."""
    known = modules(root)
    internal: dict[str, set[str]] = {m: set() for m in known}
    external: dict[str, set[str]] = {m: set() for m in known}
    for mod, path in known.items():
        is_pkg = path.name == "__init__.py"
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    pkg = pkg[: len(pkg) - node.level + 1]
                    base = ".".join(pkg + ([base] if base else []))
                names = [f"{base}.{a.name}" for a in node.names] + [base]
                names = [n for n in names if _resolve(n, known) or n == base]
            for name in names:
                top = name.split(".")[0]
                if top in PACKAGES:
                    target = _resolve(name, known)
                    if target and target != mod:
                        internal[mod].add(target)
                elif top and top != "__future__":
                    external[mod].add(top)
    # "from a import b" adds both a.b and a; keep a only when nothing more precise was named
    for mod, targets in internal.items():
        internal[mod] = {t for t in targets
                         if not any(u.startswith(t + ".") for u in targets) or t == "synth"}
    return internal, external


def stage(module: str) -> str:
    """The stage of a module: ``synth.X`` for the packages and top modules of ``synth``,
    ``gain_model`` for all of gain_model."""
    parts = module.split(".")
    if parts[0] == "gain_model":
        return "gain_model"
    return ".".join(parts[:2])


def stage_edges(internal: dict[str, set[str]]) -> dict[tuple[str, str], int]:
    """Module-level imports counted per (stage, imported stage), self-imports left out."""
    out: dict[tuple[str, str], int] = defaultdict(int)
    for mod, targets in internal.items():
        for t in targets:
            a, b = stage(mod), stage(t)
            if a != b:
                out[(a, b)] += 1
    return dict(out)


def cycles(internal: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]
    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(internal.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(internal):
        if v not in index:
            visit(v)
    return out


def violations(root: Path = ROOT) -> list[str]:
    """Every broken house rule, as a sentence (empty: the layout holds)."""
    internal, external = imports(root)
    out = []
    for comp in cycles(internal):
        out.append("import cycle: " + " -> ".join(comp))
    for a, b in sorted(stage_edges(internal)):
        if b in UNIVERSAL:
            continue
        allowed = ALLOWED.get(a)
        if allowed is None:
            out.append(f"{a} is a stage without rules (add it to ALLOWED)")
        elif b not in allowed:
            who = sorted(m for m, ts in internal.items()
                         if stage(m) == a and any(stage(t) == b for t in ts))
            out.append(f"{a} must not import {b} ({', '.join(who)})")
    for lib, sole in SOLE_USER.items():
        users = sorted(m for m, libs in external.items() if lib in libs)
        if users != [sole]:
            out.append(f"{lib} must be imported by {sole} only, not by {users}")
    return out


def draw(path: Path, root: Path = ROOT) -> None:
    """The stage graph as a PNG: one box per stage, layered down the data flow, an arrow per
    imported stage labelled with the number of module imports."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    internal, _ = imports(root)
    edges = stage_edges(internal)
    depth = max(layer for _, layer in PLACES.values())
    pos = {name: (x, 1 - layer / depth) for name, (x, layer) in PLACES.items()}
    fig, ax = plt.subplots(figsize=(9, 10))
    ax.set_axis_off()
    for (a, b), count in sorted(edges.items()):
        if a not in pos or b not in pos or b in UNIVERSAL:
            continue
        (x0, y0), (x1, y1) = pos[a], pos[b]
        ax.annotate("", xy=(x1, y1 + 0.025), xytext=(x0, y0 - 0.025),
                    arrowprops={"arrowstyle": "->", "color": "0.45", "lw": 0.8,
                                "connectionstyle": "arc3,rad=0.08"})
        ax.text(x0 + 0.55 * (x1 - x0), y0 + 0.55 * (y1 - y0), str(count), fontsize=7,
                color="0.3")
    counts = defaultdict(int)
    for m in internal:
        counts[stage(m)] += 1
    for name, (x, y) in pos.items():
        ax.text(x, y, f"{name}\n({counts.get(name, 0)} modules)", ha="center", va="center",
                fontsize=9, bbox={"boxstyle": "round", "fc": "#e8f0fa", "ec": "#4a6fa5"})
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.06, 1.06)
    ax.set_title("Imports between the stages of synth/ and gain_model/\n(arrow: imports, number: "
                 "module imports; every stage may import synth.errors, not drawn)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--png", type=Path, help="draw the stage graph here")
    args = ap.parse_args(argv)
    internal, _ = imports()
    edges = stage_edges(internal)
    print("| stage | imports (module imports) |")
    print("|---|---|")
    for a in sorted({a for a, _ in edges} | set(ALLOWED)):
        outs = sorted((b, c) for (x, b), c in edges.items() if x == a)
        print(f"| {a} | " + ", ".join(f"{b} ({c})" for b, c in outs) + " |")
    if args.png:
        draw(args.png)
        print(f"wrote {args.png}")
    bad = violations()
    for v in bad:
        print("RULE BROKEN:", v, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
