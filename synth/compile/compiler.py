"""Compile a problem to the three files: ``NAME.structuredslugs``, ``NAME.slugsin``,
``NAME.encoding.json`` -- built in memory first, then written atomically (no partial output)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from synth.compile.encoding import Encoding, manifest
from synth.compile.problem import Problem
from synth.compile.relations import Relations, factors
from synth.compile.to_slugsin import lower_slugsin
from synth.compile.to_structured import lower_structured
from synth.model.grid import atomic_write_bytes

SUFFIXES = {"structured": ".structuredslugs", "slugsin": ".slugsin", "manifest": ".encoding.json"}


@dataclass
class Compiled:
    """The texts of one compile, with timings (seconds) and BDD sizes."""

    problem: Problem
    encoding: Encoding
    structured: str
    slugsin: str
    manifest: dict
    bdd_nodes: int
    seconds: dict[str, float] = field(default_factory=dict)

    def manifest_text(self) -> str:
        return json.dumps(self.manifest, indent=1) + "\n"

    def texts(self) -> dict[str, str]:
        return {"structured": self.structured, "slugsin": self.slugsin,
                "manifest": self.manifest_text()}

    def paths(self, out_dir: str | Path) -> dict[str, Path]:
        d = Path(out_dir)
        return {k: d / (self.problem.name + s) for k, s in SUFFIXES.items()}

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the three files (each via a temporary file and a rename)."""
        paths = self.paths(out_dir)
        data = {k: v.encode("utf-8") for k, v in self.texts().items()}
        for k, p in paths.items():
            atomic_write_bytes(p, data[k])
        return paths


def compile_problem(problem: Problem, structured: bool = True, order: str = "target-first",
                    labels: list | None = None) -> Compiled:
    """Lower ``problem`` to both slugs formats and the manifest (the factors are built once,
    :mod:`synth.compile.relations`); ``labels`` replace the objective
    (:func:`~synth.compile.relations.factors`; only the ``.slugsin`` is then written)."""
    enc = Encoding.of(problem, order)
    seconds = dict(problem.seconds)
    t0 = time.perf_counter()
    rel = Relations(problem, enc)
    fac = factors(problem, rel, labels)
    structured = structured and labels is None
    seconds["relations"] = time.perf_counter() - t0
    low = lower_slugsin(problem, enc, fac, rel)
    seconds["slugsin"] = low.seconds
    text_s = ""
    if structured:
        st = lower_structured(problem, enc, fac, rel)
        seconds["structured"] = st.seconds
        text_s = st.text
    t0 = time.perf_counter()
    man = manifest(problem, enc)
    man["bdd_nodes"] = low.nodes
    seconds["manifest"] = time.perf_counter() - t0
    return Compiled(problem, enc, text_s, low.text, man, low.nodes, seconds)
