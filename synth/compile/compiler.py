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


#: the modules whose code writes a .slugsin (with the relations' own, RELATION_MODULES)
SLUGSIN_MODULES = ("synth.compile.compiler", "synth.compile.to_slugsin", "synth.compile.dag")


def slugsin_key(problem: Problem) -> str:
    """A digest of everything the ``.slugsin`` of ``problem`` depends on: its game
    (:func:`~synth.compile.relations.relations_key`), its objective (kind, k, the live k, the
    agents' goal masks) and the code that writes it (:data:`SLUGSIN_MODULES`)."""
    import hashlib
    import importlib

    import numpy as np

    from synth.compile.relations import relations_key
    from synth.model.cache import source_digest

    h = hashlib.sha256()
    code = source_digest([Path(importlib.import_module(m).__file__ or "")
                          for m in SLUGSIN_MODULES])
    h.update(f"slugsin1|{relations_key(problem)}|{code}|{problem.objective}|{problem.k}|"
             f"{problem.k_live}|".encode())
    for g in problem.goals:
        h.update(np.packbits(np.asarray(g.mask, dtype=bool)).tobytes() + b"|")
    return h.hexdigest()[:32]


KEEP_SLUGSIN = 8  # cached .slugsin texts kept (the most recently used)


def _slugsin_entry(folder: Path, key: str) -> tuple[Path, Path]:
    """The cached text of key ``key`` and the file holding its SHA-256."""
    return folder / f"slugsin-{key}.slugsin", folder / f"slugsin-{key}.sha256"


def cached_slugsin(problem: Problem) -> tuple[str, Encoding, bool]:
    """The ``.slugsin`` text of ``problem`` (:func:`compile_problem` without the structured
    file) and its encoding; from the cache (``$SYNTH_CACHE``, keyed by :func:`slugsin_key`,
    the text's SHA-256 beside it and checked on reading) when an earlier run wrote it, so a
    second solve of the same game skips the compile.  Returns ``(text, encoding,
    from_cache)``.  Only for solving: comments in a cached text may name another spec's
    locations of the same game."""
    import hashlib
    import os

    from synth.model.cache import cache_dir

    enc = Encoding.of(problem)
    folder = cache_dir()
    key = "" if folder is None else slugsin_key(problem)
    if folder is not None:
        path, digest = _slugsin_entry(folder, key)
        try:
            data = path.read_bytes()
            if hashlib.sha256(data).hexdigest() == digest.read_text().strip():
                os.utime(path)  # most recently used
                return data.decode(), enc, True
        except (OSError, UnicodeDecodeError):
            pass
    text = compile_problem(problem, structured=False).slugsin
    if folder is not None:
        _store_slugsin(folder, key, text)
    return text, enc, False


def remember_slugsin(problem: Problem, text: str) -> None:
    """Put the ``.slugsin`` text of ``problem`` in the cache of :func:`cached_slugsin` (a
    caller that compiled the game anyway, such as ``synth main``'s compile stage, so that its
    solve does not compile it again)."""
    from synth.model.cache import cache_dir

    folder = cache_dir()
    if folder is not None:
        _store_slugsin(folder, slugsin_key(problem), text)


def _store_slugsin(folder: Path, key: str, text: str) -> None:
    """Write the text and its SHA-256, then prune to :data:`KEEP_SLUGSIN` texts.  A cache that
    cannot be written is not an error."""
    import hashlib

    from synth.model.cache import least_recent

    path, digest = _slugsin_entry(folder, key)
    try:
        data = text.encode()
        atomic_write_bytes(path, data)
        atomic_write_bytes(digest, hashlib.sha256(data).hexdigest().encode())
        for old in least_recent(folder.glob("slugsin-*.slugsin"), KEEP_SLUGSIN):
            old.unlink(missing_ok=True)
            old.with_suffix(".sha256").unlink(missing_ok=True)
    except OSError:
        pass  # a read-only cache is not an error
