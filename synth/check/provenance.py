"""Provenance of a check: what produced the claims, so that a ``sound: true`` can be tied to it.

``check.json`` and ``summary.json`` carry, beside the claims: the code (the git commit and
whether the tree had uncommitted changes, where the toolkit runs from a checkout, and always a
SHA-256 of the toolkit's own Python sources), the native solver (its path, the SHA-256 of the
binary and the options the toolkit passes it), the versions of the libraries the claims rest on,
and the SHA-256 of the spec text and of every file it names (the map, label and block images).
"""

from __future__ import annotations

import hashlib
import platform
import subprocess
from importlib import metadata
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # synth/
REPO_ROOT = PACKAGE_ROOT.parent
LIBRARIES = ("numpy", "scipy", "dd", "lark", "pillow")
#: what synth.solve.slugs_backend passes the native solver besides the input file
SOLVER_OPTIONS = ["--json", "--winning-region FILE"]


def file_digest(path: str | Path) -> str | None:
    """SHA-256 of a file's bytes (None when it cannot be read)."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    except OSError:
        return None
    return h.hexdigest()


def source_digest() -> str:
    """SHA-256 over the toolkit's Python sources (relative path and bytes, sorted by path)."""
    h = hashlib.sha256()
    for p in sorted(PACKAGE_ROOT.rglob("*.py")):
        h.update(str(p.relative_to(PACKAGE_ROOT)).encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def code() -> dict:
    commit = _git("rev-parse", "HEAD") if (REPO_ROOT / ".git").exists() else None
    dirty = None
    if commit is not None:
        status = _git("status", "--porcelain", "--untracked-files=no")
        dirty = bool(status) if status is not None else None
    return {"commit": commit, "uncommitted_changes": dirty, "source_sha256": source_digest()}


def solver() -> dict:
    from synth.solve.slugs_backend import NATIVE_BINARY

    return {"binary": str(NATIVE_BINARY), "sha256": file_digest(NATIVE_BINARY),
            "options": SOLVER_OPTIONS}


def libraries() -> dict:
    out = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def spec_files(spec) -> dict[str, Path]:
    """The files a spec names, by role: its map, block image, region image, unit image and
    scripted target (those it names; paths resolved from the spec's folder)."""
    from synth.compile.spec import BlocksFile

    files = {"map": spec.base_dir / str(spec.map_path.value)}
    if spec.block is not None and isinstance(spec.block.value, BlocksFile):
        files["blocks"] = spec.base_dir / spec.block.value.path
    for key, value in (("partition", spec.partition), ("unit", spec.unit)):
        if value is not None and len(value.value) > 1 and isinstance(value.value[1], str):
            files[key] = spec.base_dir / value.value[1]
    target = str(spec.planner_defaults.get("target", ""))
    if target.startswith("scripted:"):
        files["target"] = Path(target.split(":", 1)[1])
    return files


def inputs(problem) -> dict:
    """The spec's text and the files it names, each with its SHA-256 (the map the problem was
    built on, which ``--map`` may have replaced)."""
    spec = problem.spec
    text = spec.source.text
    files = {"spec": {"path": spec.source.file,
                      "sha256": hashlib.sha256(text.encode()).hexdigest()}}
    named = spec_files(spec)
    if problem.grid.source:
        named["map"] = Path(problem.grid.source)
    for key, path in named.items():
        files[key] = {"path": str(path), "sha256": file_digest(path)}
    return files


def provenance(problem) -> dict:
    """Everything above, as one JSON-ready dict."""
    return {"code": code(), "solver": solver(), "libraries": libraries(),
            "inputs": inputs(problem)}
