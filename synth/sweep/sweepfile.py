"""The sweep file (TOML): which specs on which maps, the grid of parameters, the tasks, limits.

::

    specs = ["../tiny_*.surv"]             # files, folders (every .surv) or globs
    maps = ["../maps/tiny_*.txt"]          # optional: each spec on each map instead of its own
    tasks = ["solve", "reach"]             # default ["solve"]; also "check", "simulate"
    backend = "explicit"                   # default: native when built, else explicit

    [[generate]]                           # generated maps, added to `maps`
    family = "city"                        # city | rooms | clutter | oblique | caves
    size = 32                              # or a list of sizes
    seeds = [1, 2]                         # or count = N (seeds 0..N-1)

    [grid]                                 # each key optional; the product of the lists
    k = [1, 2, 4]
    block = [2, 4]

    [limits]                               # per task
    seconds = 600
    memory = "4 GiB"

    [check]                                # options of the check task (synth check's flags)
    full = "auto"
    plays = 8

Paths are relative to the sweep file's folder.  Every error is one line ``FILE:LINE:COL:
message`` at the key it is about (the TOML reader's own errors at their position), exit 2
(docs/sweeps.md, "The sweep file").
"""

from __future__ import annotations

import difflib
import glob
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from synth.errors import SynthError
from synth.sweep.params import PARAMETERS, ParameterError, is_cell, normalize

TASKS = ("solve", "reach", "check", "simulate")
# tasks of the CLI contract that a sweep will run once their commands exist (issue 16)
LATER_TASKS = {"explain": "synth explain", "refine": "synth refine"}
FAMILIES = ("city", "rooms", "clutter", "oblique", "caves")
TOP_KEYS = ("specs", "maps", "generate", "tasks", "backend", "grid", "limits", "check")
LIMIT_KEYS = ("seconds", "memory")
CHECK_KEYS = ("full", "plays", "steps", "seed", "memory")
GENERATE_KEYS = ("family", "size", "seeds", "count")
MAP_SUFFIXES = (".txt", ".png")
MAX_POINTS = 1_000_000


class SweepFileError(SynthError):
    """A malformed sweep file (exit 2, one line at the offending key)."""


@dataclass(frozen=True)
class Limits:
    """Per-task limits: wall-clock seconds and memory in bytes (``None``: no limit)."""

    seconds: float | None = 3600.0
    memory: int | None = None


@dataclass(frozen=True)
class GeneratedMap:
    """A map of a generator family (:mod:`synth.model.generators`) at one size and seed."""

    family: str
    size: int
    seed: int

    @property
    def name(self) -> str:
        return f"{self.family}_{self.size}_s{self.seed}"


@dataclass
class SweepFile:
    """A checked sweep file (module docstring); ``grid`` maps each key to its checked values,
    in the file's order."""

    path: Path
    text: str
    specs: list[Path]
    maps: list[Path] = field(default_factory=list)
    generate: list[GeneratedMap] = field(default_factory=list)
    tasks: tuple[str, ...] = ("solve",)
    backend: str | None = None
    grid: dict[str, list] = field(default_factory=dict)
    limits: Limits = field(default_factory=Limits)
    check: dict[str, object] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def base_dir(self) -> Path:
        return self.path.resolve().parent

    def error(self, message: str, table: str = "", key: str | None = None) -> SweepFileError:
        return error_at(self.path, self.text, message, table, key)


# positions --------------------------------------------------------------------------------------
def key_position(text: str, table: str, key: str | None, index: int = 0
                 ) -> tuple[int, int] | None:
    """(line, column) of ``key = ...`` in ``[table]`` (the ``index``-th ``[[table]]``), or of
    the table's header when ``key`` is None; ``None`` when not found (tomllib keeps no
    positions, so this reads the text again)."""
    current, seen = "", -1
    header = re.compile(r"^\s*\[\[?\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\]?\s*(#.*)?$")
    for n, line in enumerate(text.splitlines(), start=1):
        m = header.match(line)
        if m:
            current = m.group(1).strip().strip("\"'")
            if current == table:
                seen += 1
                if key is None and seen == index:
                    return n, line.index("[") + 1
            continue
        if key is not None and current == table and (table == "" or seen == index):
            m = re.match(rf"^(\s*)[\"']?{re.escape(key)}[\"']?\s*=", line)
            if m:
                return n, len(m.group(1)) + 1
    return None


def error_at(path: Path, text: str, message: str, table: str = "", key: str | None = None,
             index: int = 0) -> SweepFileError:
    where = key_position(text, table, key, index) if (table or key) else None
    if where is None and not table and key is not None:  # a table named by the top-level key
        where = key_position(text, key, None)
    name = f"{table}.{key}" if table and key else (key or (f"[{table}]" if table else ""))
    msg = f"{name}: {message}" if name else message
    if where is None:
        return SweepFileError(msg, file=str(path))
    return SweepFileError(msg, file=str(path), line=where[0], col=where[1])


def _unknown(path: Path, text: str, keys: object, known: tuple[str, ...], table: str,
             what: str, index: int = 0) -> None:
    for key in keys:  # type: ignore[attr-defined]
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else \
                f" (known: {', '.join(known)})"
            raise error_at(path, text, f"unknown {what}{hint}", table, str(key), index)


# reading ----------------------------------------------------------------------------------------
def read_text(path: Path) -> str:
    """The sweep file's text (UTF-8, an optional byte-order mark); one-line errors otherwise."""
    from synth.inputs import input_problem

    why = input_problem(path, 64 << 20)
    if why is not None and why.kind not in ("missing", "folder"):
        raise SweepFileError(f"cannot read the sweep file: {why}", file=str(path))
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SweepFileError("sweep file not found", file=str(path)) from None
    except IsADirectoryError:
        raise SweepFileError("the sweep path is a folder, not a sweep file",
                             file=str(path)) from None
    except OSError as exc:
        raise SweepFileError(f"cannot read the sweep file: {exc.strerror or exc}",
                             file=str(path)) from None
    if b"\x00" in data[:4096]:
        raise SweepFileError("binary data, not a sweep file (TOML)", file=str(path))
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise SweepFileError("not UTF-8 text", file=str(path), line=line, col=col) from None


def parse_toml(path: Path, text: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\s*\(at line (\d+), column (\d+)\)$", msg)
        if m:
            raise SweepFileError(f"not valid TOML: {msg[:m.start()]}", file=str(path),
                                 line=int(m.group(1)), col=int(m.group(2))) from None
        lines = text.splitlines() or [""]
        msg = re.sub(r"\s*\(at end of document\)$", "", msg)
        raise SweepFileError(f"not valid TOML: {msg} (at the end of the file)", file=str(path),
                             line=len(lines), col=len(lines[-1]) + 1) from None


def _strings(sf: SweepFile, raw: dict, key: str) -> list[str]:
    v = raw.get(key)
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) and x.strip() for x in v):
        raise sf.error("expected a path or a list of paths (strings)", "", key)
    return v


def _paths(sf: SweepFile, patterns: list[str], key: str, suffixes: tuple[str, ...],
           what: str) -> list[Path]:
    """Files, folders (their files ending in ``suffixes``) and globs, relative to the sweep
    file, in the order given (each glob sorted), without repeats."""
    out: list[Path] = []
    for pat in patterns:
        full = sf.base_dir / pat
        if glob.has_magic(pat):
            found = sorted(Path(p) for p in glob.glob(str(full), recursive=True))
            found = [p for p in found if p.is_file()]
            if not found:
                raise sf.error(f"{pat!r} matches no file", "", key)
        elif full.is_dir():
            found = sorted(p for p in full.iterdir()
                           if p.is_file() and p.suffix.lower() in suffixes)
            if not found:
                raise sf.error(f"the folder {pat!r} holds no {what} "
                               f"({' or '.join(suffixes)})", "", key)
        elif full.exists():
            found = [full]
        else:
            raise sf.error(f"{pat!r}: no such file or folder (paths are relative to the "
                           "sweep file's folder)", "", key)
        for p in found:
            p = p.resolve()
            if p not in out:
                out.append(p)
    return out


def _generate(sf: SweepFile, raw: object) -> list[GeneratedMap]:
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise sf.error("expected [[generate]] tables (family, size, seeds or count)", "",
                       "generate")
    out: list[GeneratedMap] = []
    for i, t in enumerate(raw):
        def err(msg: str, key: str | None, i: int = i) -> SweepFileError:
            return error_at(sf.path, sf.text, msg, "generate", key, i)

        _unknown(sf.path, sf.text, t, GENERATE_KEYS, "generate", "key of [[generate]]", i)
        fam = t.get("family")
        if fam not in FAMILIES:
            close = difflib.get_close_matches(str(fam), FAMILIES, n=1, cutoff=0.6)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise err(f"expected one of {', '.join(FAMILIES)}, got {fam!r}{hint}", "family")
        sizes = t.get("size")
        sizes = [sizes] if not isinstance(sizes, list) else sizes
        if not sizes or not all(isinstance(s, int) and not isinstance(s, bool)
                                and 8 <= s <= 4096 for s in sizes):
            raise err(f"expected a size (8..4,096 cells) or a list of sizes, got "
                      f"{t.get('size')!r}", "size")
        if ("seeds" in t) == ("count" in t):
            raise err("give either seeds = [...] or count = N", None)
        if "seeds" in t:
            seeds = t["seeds"]
            if not isinstance(seeds, list) or not seeds or not all(
                    isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**32
                    for s in seeds):
                raise err("expected a list of seeds (integers 0..2^32-1)", "seeds")
        else:
            count = t["count"]
            if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10**5:
                raise err(f"expected a count between 1 and 100,000, got {count!r}", "count")
            seeds = list(range(count))
        for size in sizes:
            for seed in seeds:
                g = GeneratedMap(str(fam), int(size), int(seed))
                if g not in out:
                    out.append(g)
    return out


def _as_list(key: str, values: object) -> list:
    """A grid key's values: a list, or one value; for the starts ``[r, c]`` (two integers) is
    one cell, a list of cells or words is a list; for ``cameras`` a list of cells is one camera
    set, a list of such lists (``[]`` among them) is a list of sets."""
    if key in ("agent_start", "target_start") and isinstance(values, list) \
            and len(values) == 2 and all(isinstance(x, int) for x in values):
        return [values]
    if key in ("cameras", "agents") and isinstance(values, list) and values and all(
            is_cell(c) for c in values):
        return [values]  # one camera set (or the agents' starts), not a list of sets
    return values if isinstance(values, list) else [values]


def _grid(sf: SweepFile, raw: object) -> dict[str, list]:
    if not isinstance(raw, dict):
        raise sf.error("expected a table: [grid]", "", "grid")
    _unknown(sf.path, sf.text, raw, tuple(PARAMETERS), "grid", "parameter")
    out: dict[str, list] = {}
    for key, values in raw.items():
        values = _as_list(key, values)
        if not values:
            raise sf.error("an empty list: give at least one value", "grid", key)
        checked = []
        for v in values:
            try:
                nv = normalize(key, v)
            except ParameterError as exc:
                raise sf.error(str(exc), "grid", key) from None
            if nv in checked:
                raise sf.error(f"{v!r} is listed twice", "grid", key)
            checked.append(nv)
        out[key] = checked
    return out


def parse_memory(text: object) -> int:
    """Bytes of ``"4 GiB"``, ``"512 MB"``, ``"2G"`` or a plain number of bytes."""
    units = {"": 1, "b": 1, "k": 10**3, "kb": 10**3, "m": 10**6, "mb": 10**6, "g": 10**9,
             "gb": 10**9, "t": 10**12, "tb": 10**12, "kib": 2**10, "mib": 2**20,
             "gib": 2**30, "tib": 2**40}
    if isinstance(text, int) and not isinstance(text, bool):
        value: float = text
    else:
        m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([A-Za-z]*)\s*", str(text))
        if m is None or m.group(2).lower() not in units:
            raise ParameterError(f"expected a size such as \"4 GiB\" or \"512 MB\", got "
                                 f"{text!r}")
        value = float(m.group(1)) * units[m.group(2).lower()]
    if not 2**24 <= value <= 2**50:
        raise ParameterError(f"must be between 16 MiB and 1 PiB, got {text!r}")
    return int(value)


def _limits(sf: SweepFile, raw: object) -> Limits:
    if not isinstance(raw, dict):
        raise sf.error("expected a table: [limits]", "", "limits")
    _unknown(sf.path, sf.text, raw, LIMIT_KEYS, "limits", "limit")
    seconds: float | None = Limits.seconds
    memory: int | None = None
    if "seconds" in raw:
        s = raw["seconds"]
        if s == "none":
            seconds = None
        elif isinstance(s, bool) or not isinstance(s, int | float) or not math.isfinite(s) \
                or not 0 < s <= 10**7:
            raise sf.error(f"expected seconds between 0 and 10,000,000 or \"none\", got {s!r}",
                           "limits", "seconds")
        else:
            seconds = float(s)
    if "memory" in raw:
        if raw["memory"] != "none":
            try:
                memory = parse_memory(raw["memory"])
            except ParameterError as exc:
                raise sf.error(str(exc), "limits", "memory") from None
    return Limits(seconds, memory)


def _check(sf: SweepFile, raw: object) -> dict[str, object]:
    if not isinstance(raw, dict):
        raise sf.error("expected a table: [check]", "", "check")
    _unknown(sf.path, sf.text, raw, CHECK_KEYS, "check", "option of the check task")
    bounds = {"plays": (0, 100_000), "steps": (1, 1_000_000), "seed": (0, 2**63 - 1)}
    out: dict[str, object] = {}
    for key, v in raw.items():
        if key == "full":
            if v not in ("auto", "yes", "no"):
                raise sf.error(f"expected 'auto', 'yes' or 'no', got {v!r}", "check", key)
        elif key == "memory":
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or not 0.01 <= v <= 4096:
                raise sf.error(f"expected GiB between 0.01 and 4,096, got {v!r}", "check", key)
        else:
            lo, hi = bounds[key]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise sf.error(f"expected an integer between {lo:,} and {hi:,}, got {v!r}",
                               "check", key)
        out[key] = v
    return out


def load_sweep(path: str | Path) -> SweepFile:
    """Read and check a sweep file (module docstring); :class:`SweepFileError` otherwise."""
    path = Path(path)
    text = read_text(path)
    raw = parse_toml(path, text)
    sf = SweepFile(path=path, text=text, specs=[])
    _unknown(path, text, raw, TOP_KEYS, "", "key")
    if "specs" not in raw:
        raise SweepFileError("the sweep names no specs: add specs = [\"PATH\", ...]",
                             file=str(path), line=1, col=1)
    sf.specs = _paths(sf, _strings(sf, raw, "specs"), "specs", (".surv",), "spec")
    if not sf.specs:
        raise sf.error("the sweep names no specs: the list is empty (add specs = [\"PATH\", "
                       "...])", "", "specs")
    if "maps" in raw:
        sf.maps = _paths(sf, _strings(sf, raw, "maps"), "maps", MAP_SUFFIXES, "map")
    if "generate" in raw:
        sf.generate = _generate(sf, raw["generate"])
    if "tasks" in raw:
        tasks = raw["tasks"]
        if isinstance(tasks, str):
            tasks = [tasks]
        if not isinstance(tasks, list) or not tasks:
            raise sf.error(f"expected a list of tasks ({', '.join(TASKS)})", "", "tasks")
        for t in tasks:
            if t in LATER_TASKS:
                raise sf.error(f"the task {t!r} is not a sweep task: run `{LATER_TASKS[t]} SPEC` "
                               f"on a spec (sweep tasks: {', '.join(TASKS)})", "", "tasks")
            if t not in TASKS:
                close = difflib.get_close_matches(str(t), TASKS, n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else \
                    f" (known: {', '.join(TASKS)})"
                raise sf.error(f"unknown task {t!r}{hint}", "", "tasks")
        sf.tasks = tuple(["solve"] + [t for t in TASKS[1:] if t in tasks])
    if "backend" in raw:
        try:
            sf.backend = str(normalize("backend", raw["backend"]))
        except ParameterError as exc:
            raise sf.error(str(exc), "", "backend") from None
    if "grid" in raw:
        sf.grid = _grid(sf, raw["grid"])
    if "limits" in raw:
        sf.limits = _limits(sf, raw["limits"])
    if "check" in raw:
        sf.check = _check(sf, raw["check"])
    if "check" in raw and "check" not in sf.tasks:
        raise sf.error("options of the check task, but tasks has no \"check\"", "", "check")
    n = len(sf.specs) * max(1, len(sf.maps) + len(sf.generate))
    for values in sf.grid.values():
        n *= len(values)
    if n > MAX_POINTS:
        raise sf.error(f"{n:,} points; at most {MAX_POINTS:,} in one sweep", "", "grid"
                       if "grid" in raw else "specs")
    return sf
