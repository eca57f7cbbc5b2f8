"""The main job's stage results, stored by content: a rerun on the same inputs is served, not
recomputed.

A stage's key is the SHA-256 of everything its result depends on: the digests of the spec text
and of every file it names (:func:`synth.check.provenance.inputs`), the digest of the toolkit's
Python sources, the native solver binary's digest, and the stage's own options.  Any change to
one of them is another key, so an entry is never served for other inputs, other code or another
solver.  An entry is a folder ``$SYNTH_CACHE/stages/STAGE-KEY/`` holding the stage's output
files and ``record.json`` (the stage's JSON result, the SHA-256 of each file, when and how long
it was computed).  It is written to a temporary folder and renamed, so a half-written entry is
never seen; on loading, every file's digest is compared with the record, and an entry that does
not match for any reason (a file edited, truncated or missing, a record that does not parse) is
a miss: the stage runs again and replaces it.  The newest :data:`KEEP` entries of each stage are
kept.  ``SYNTH_CACHE=off`` (or ``synth main --no-cache``) turns the store off.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from synth.check.provenance import file_digest
from synth.model.cache import cache_dir, least_recent

KEEP = 8  # entries kept per stage
STORE_VERSION = 1


@dataclass
class Entry:
    """A stage result read back: its record and the folder holding its files."""

    folder: Path
    record: dict

    @property
    def result(self) -> dict:
        return self.record["result"]

    def copy_into(self, dest: Path) -> list[Path]:
        """Copy the entry's files into ``dest`` (sub-folders kept); returns the copies."""
        out = []
        for rel in self.record["files"]:
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(self.folder / rel, target)
            out.append(target)
        return out

    def served(self) -> dict:
        """What the job says about a result served from the store."""
        return {"served_from_cache": True, "key": self.record["key"],
                "computed_at": self.record["computed_at"],
                "computed_seconds": self.record["seconds"]}


def stage_key(stage: str, inputs: dict, code: str, solver: str | None, **options: object) -> str:
    """The key of ``stage`` (module docstring): the input files' digests (not their paths),
    the source and solver digests and the stage's options."""
    digests = {role: entry.get("sha256") for role, entry in sorted(inputs.items())}
    payload = json.dumps({"v": STORE_VERSION, "stage": stage, "inputs": digests, "code": code,
                          "solver": solver, "options": options}, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:32]


def _root() -> Path | None:
    base = cache_dir()
    return None if base is None else base / "stages"


def load(stage: str, key: str) -> Entry | None:
    """The entry of ``stage`` under ``key`` when it is whole (every file matches its digest),
    else None.  A hit refreshes the entry's time, for :func:`prune`."""
    root = _root()
    if root is None:
        return None
    folder = root / f"{stage}-{key}"
    try:
        record = json.loads((folder / "record.json").read_text())
        files = record["files"]
        if record.get("key") != key or not isinstance(files, dict):
            return None
        for rel, digest in files.items():
            if Path(rel).is_absolute() or ".." in Path(rel).parts or \
                    file_digest(folder / rel) != digest:
                return None
        os.utime(folder)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return Entry(folder, record)


def store(stage: str, key: str, base: Path, files: list[Path], result: dict,
          seconds: float) -> None:
    """Keep ``files`` (paths under ``base``, stored by their path relative to it) and the
    stage's JSON ``result`` under ``key``.  A store that cannot be written is not an error."""
    root = _root()
    if root is None:
        return
    final = root / f"{stage}-{key}"
    tmp = root / f".{stage}-{key}.{os.getpid()}.tmp"
    try:
        root.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        digests = {}
        for path in files:
            rel = path.relative_to(base).as_posix()
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, tmp / rel)
            digests[rel] = file_digest(tmp / rel)
        record = {"key": key, "stage": stage, "files": digests, "result": result,
                  "seconds": seconds,
                  "computed_at": time.strftime("%Y-%m-%d %H:%M:%S %Z", time.localtime())}
        (tmp / "record.json").write_text(json.dumps(record))
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        return
    prune(stage)


def prune(stage: str, keep: int = KEEP) -> None:
    """Remove all but the ``keep`` most recently used entries of ``stage``."""
    root = _root()
    if root is None:
        return
    for old in least_recent((p for p in root.glob(f"{stage}-*") if p.is_dir()), keep):
        shutil.rmtree(old, ignore_errors=True)
