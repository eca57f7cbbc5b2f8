"""The surveillance spec language: parsing (lark, ``spec.lark``) and the checks that need no map.

A spec declares one surveillance game and what to synthesise on it (docs/spec-language.md)::

    map "maps/arena_128.txt"          # path relative to the spec file
    abstraction block 4               # optional spatial abstraction (paper section VI)
    abstraction blocks "psi.png"      # or any blocks, one label per map cell (speeds in cells)
    agent speed 4 start (0, 0)        # speeds in game-grid cells (blocks) per step
    target speed 1 start (0, 4)       # or a set: "start anywhere", "start rect (0,0) to (9,9)"
    visibility permissive range 20    # permissive | los, optional range
    belief partition one              # one | grid R x C | image "labels.png"
    always belief <= 1                # G p_1
    always eventually belief <= 2     # GF p_2
    always eventually agent in depot  # a further GR(1) goal
    region depot = rect (0, 0) to (7, 7)
    collision allowed                 # allowed | forbidden
    patrol window 5                   # the paper's K
    planner steps 60 gain auto target random seed 0

:func:`parse_spec` returns a :class:`Spec`, a position-carrying AST; every value remembers the
line and column it came from so that later checks (on the map, in :mod:`synth.compile.problem`)
can point at it.  Errors are :class:`~synth.errors.SpecError` with ``FILE:LINE:COL``, and the
offending source line with a caret as ``detail``; unknown keywords get a "did you mean"
suggestion from :mod:`difflib`.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from synth.errors import SpecError, describe_char

DEFAULT_PATROL_WINDOW = 5
DEFAULT_PLANNER = {"steps": 60, "gain": "auto", "target": "random", "seed": 0}

# the largest value each number of the language may take (docs/spec-language.md, "Numbers")
LIMITS = {"block size": 4096, "speed": 1_000_000, "k": 1_000_000_000, "partition": 4096,
          "patrol window": 10_000, "planner steps": 1_000_000, "planner seed": 2**63 - 1,
          "visibility range": 1_000_000}


# positions and error reporting ----------------------------------------------------------------
@dataclass(frozen=True)
class Pos:
    line: int
    col: int


def caret_detail(text: str, pos: Pos) -> str:
    """The source line at ``pos`` and a caret under its column (the CLI prints it under the
    one-line message)."""
    # lines as the parser counts them: only "\n" ends a line (str.splitlines would also break
    # at U+2028, U+0085, form feeds ..., putting the caret under another line)
    lines = text.split("\n")
    if lines[-1] == "":  # the text ends with a line end (or is empty): no line after it
        lines.pop()
    if not 1 <= pos.line <= len(lines):
        return ""
    src = lines[pos.line - 1].rstrip("\r").expandtabs(1)
    return f"  {src}\n  {' ' * (max(pos.col, 1) - 1)}^"


class SourceText:
    """A spec's text and file name, for positioned errors."""

    def __init__(self, text: str, file: str | None) -> None:
        self.text = text
        self.file = file

    def error(self, message: str, pos: Pos | None) -> SpecError:
        if pos is None:
            return SpecError(message, file=self.file)
        return SpecError(message, file=self.file, line=pos.line, col=pos.col,
                         detail=caret_detail(self.text, pos) or None)


# the AST --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """``(r, c)``: a map cell; ``block (r, c)``: a cell of the game grid (``block=True``)."""

    row: int
    col: int
    pos: Pos
    block: bool = False


@dataclass(frozen=True)
class Rect:
    """``rect (r0, c0) to (r1, c1)``: the free map cells of the inclusive rectangle."""

    corner1: Cell
    corner2: Cell
    pos: Pos


@dataclass(frozen=True)
class Anywhere:
    pos: Pos


@dataclass(frozen=True)
class CellList:
    cells: tuple[Cell, ...]
    pos: Pos


@dataclass(frozen=True)
class RegionRef:
    name: str
    pos: Pos


SetTerm = Cell | Rect | Anywhere | CellList | RegionRef


@dataclass(frozen=True)
class CellSet:
    """A union of terms (``term + term + ...``); its text is kept for comments and messages."""

    terms: tuple[SetTerm, ...]
    pos: Pos
    text: str

    def single_cell(self) -> Cell | None:
        if len(self.terms) == 1 and isinstance(self.terms[0], Cell):
            return self.terms[0]
        return None


@dataclass(frozen=True)
class BlocksFile:
    """``abstraction blocks "FILE"``: a label image of the map, one block per label (the path as
    written, relative to the spec's folder, and its position)."""

    path: str
    pos: Pos | None


@dataclass(frozen=True)
class Value:
    """A scalar with the position it came from."""

    value: object
    pos: Pos


@dataclass(frozen=True)
class AgentSpec:
    """One agent: ``agent [NAME] speed S start (r, c) [range R]`` (its items may be spread over
    several statements of the same name).  ``name`` is None for the single unnamed agent;
    ``radius`` None: the spec's ``visibility ... range``."""

    name: str | None
    speed: Value
    start: CellSet
    radius: Value | None
    pos: Pos
    region: CellSet | None = None  # ``in SET``: its region of responsibility (docs/teams.md)


@dataclass(frozen=True)
class CameraStmt:
    """``camera at (r, c) [range R]``: a static camera on map cell (r, c)."""

    cell: Cell
    radius: float | None
    pos: Pos


@dataclass(frozen=True)
class Goal:
    cells: CellSet
    pos: Pos


@dataclass
class Spec:
    """A parsed spec.  Optional parts are ``None`` where the spec leaves them to the defaults
    (no abstraction, permissive unlimited visibility, one belief region, collisions allowed,
    patrol window 5, :data:`DEFAULT_PLANNER`)."""

    source: SourceText
    map_path: Value
    agent_speed: Value
    agent_start: CellSet
    target_speed: Value
    target_start: CellSet
    block: Value | None = None               # block size S, a BlocksFile, or value None (none)
    visibility: Value | None = None          # ("permissive" | "los", radius | None)
    partition: Value | None = None           # ("one",) | ("grid", r, c) | ("image", path)
    unit: Value | None = None                # ("block", S) | ("blocks", path) | ("cells",)
    safety_k: Value | None = None            # G p_k
    liveness_k: Value | None = None          # GF p_k
    goals: list[Goal] = field(default_factory=list)
    collision: Value | None = None
    patrol_window: Value | None = None
    planner: dict[str, Value] = field(default_factory=dict)
    regions: dict[str, CellSet] = field(default_factory=dict)
    cameras: list[CameraStmt] = field(default_factory=list)
    alarms: list[CellSet] = field(default_factory=list)
    agents: list[AgentSpec] = field(default_factory=list)

    @property
    def team(self) -> bool:
        """More than one agent (docs/spec-language.md, "Teams")."""
        return len(self.agents) > 1

    @property
    def file(self) -> str | None:
        return self.source.file

    @property
    def name(self) -> str:
        return Path(self.file).stem if self.file else "spec"

    @property
    def base_dir(self) -> Path:
        return Path(self.file).resolve().parent if self.file else Path.cwd()

    def error(self, message: str, pos: Pos | None) -> SpecError:
        return self.source.error(message, pos)

    # resolved defaults ---------------------------------------------------------------------------
    @property
    def objective(self) -> str:
        """``"G"`` (only ``always belief <= k``), ``"GF"`` (only ``always eventually``) or
        ``"G+GF"`` (both); agent goals are added as further GR(1) goals in every case."""
        if self.safety_k is not None and self.liveness_k is not None:
            return "G+GF"
        return "G" if self.safety_k is not None else "GF"

    @property
    def k(self) -> int:
        """The game's k: the safety bound, else the liveness bound."""
        v = self.safety_k if self.safety_k is not None else self.liveness_k
        assert v is not None
        return int(v.value)  # type: ignore[arg-type]

    @property
    def k_live(self) -> int | None:
        return None if self.liveness_k is None else int(self.liveness_k.value)  # type: ignore

    @property
    def planner_defaults(self) -> dict[str, object]:
        """The planner items over :data:`DEFAULT_PLANNER`; a scripted target's file is resolved
        from the spec's folder, like every path of a spec."""
        out = dict(DEFAULT_PLANNER)
        out.update({k: v.value for k, v in self.planner.items()})
        target = str(out["target"])
        if target.startswith("scripted:"):
            out["target"] = "scripted:" + str(self.base_dir / target.split(":", 1)[1])
        return out

    @property
    def patrol_k(self) -> int:
        if self.patrol_window is None:
            return DEFAULT_PATROL_WINDOW
        return int(self.patrol_window.value)  # type: ignore[arg-type]


# the parser ----------------------------------------------------------------------------------
_WORD = re.compile(r"[A-Za-z0-9_]")
_current_text: list[str] = [""]  # the text being lexed, for the keyword boundary check


class _GluedKeyword(Exception):
    """A keyword immediately followed by identifier characters (``mapp``, ``agent2``)."""

    def __init__(self, token: Token) -> None:
        super().__init__(str(token))
        self.token = token


def _keyword_boundary(tok: Token) -> Token:
    text = _current_text[0]
    end = tok.end_pos if tok.end_pos is not None else tok.start_pos + len(tok)
    if end < len(text) and _WORD.match(text[end]):
        raise _GluedKeyword(tok)
    return tok


def _grammar() -> str:
    return resources.files("synth.compile").joinpath("spec.lark").read_text(encoding="utf-8")


def _alternatives(pattern_value: str) -> list[str]:
    return re.findall(r"[A-Za-z]+", pattern_value)


@lru_cache(maxsize=1)
def _parser() -> Lark:
    plain = Lark(_grammar(), parser="lalr")
    words = [t.name for t in plain.terminals
             if (t.pattern.type == "str" and t.pattern.value.isalpha())
             or t.name in _KEYWORD_SETS]
    words = [w for w in words if w != "X"]  # "grid 3x3" stays legal
    callbacks = {name: _keyword_boundary for name in words}
    return Lark(_grammar(), parser="lalr", propagate_positions=True,
                maybe_placeholders=False, lexer_callbacks=callbacks)


_KEYWORD_SETS = ("VIS_MODEL", "COLLISION", "GAIN", "TARGET_POLICY")
_TERMINAL_WORDS = {
    "INT": "an integer", "NUMBER": "a number", "STRING": 'a quoted path ("...")',
    "NAME": "a name", "_NL": "end of line", "$END": "end of file",
}


def keywords() -> list[str]:
    """Every keyword and symbol of the language (for "did you mean" and the docs' test)."""
    out = set()
    for t in _parser().terminals:
        p = t.pattern
        if p.type == "str":
            out.add(p.value)
        elif t.name in _KEYWORD_SETS:
            out.update(_alternatives(p.value))
    return sorted(out)


def _expected_words(names: set[str]) -> list[str]:
    out = []
    parser = _parser()
    for name in names:
        if name in _TERMINAL_WORDS:
            out.append(_TERMINAL_WORDS[name])
            continue
        try:
            pat = parser.get_terminal(name).pattern
        except KeyError:
            continue
        if pat.type == "str":
            out.append(f"'{pat.value}'")
        elif name in _KEYWORD_SETS:
            out.extend(f"'{w}'" for w in _alternatives(pat.value))
    return sorted(set(out), key=lambda w: (w.startswith("a") or w.startswith("end"), w))


def _syntax_error(src: SourceText, exc: UnexpectedInput) -> SpecError:
    line, col = exc.line, exc.column
    if isinstance(exc, UnexpectedEOF) or line is None or line < 1:
        lines = src.text.rstrip("\n").split("\n") or [""]
        line, col = len(lines), len(lines[-1]) + 1
    pos = Pos(line, col)
    if isinstance(exc, UnexpectedToken):
        expected = set(exc.expected)
        tok = exc.token
        found = str(tok).strip() or ("end of line" if tok.type == "_NL" else tok.type)
    elif isinstance(exc, UnexpectedCharacters):
        expected = set(exc.allowed or ())
        found = ""
    else:
        expected, found = set(), ""
    all_lines = src.text.split("\n")  # as the parser counts lines (module: caret_detail)
    text_line = all_lines[line - 1] if line <= len(all_lines) else ""
    rest = text_line[col - 1:]
    odd = _odd_character(src, rest, Pos(line, col))
    if odd is not None:
        return odd
    m = re.match(r"[A-Za-z_][A-Za-z0-9_]*|\S+", rest)
    word = m.group(0) if m else found
    words = _expected_words(expected)
    literal = [w.strip("'") for w in words if w.startswith("'")]
    if word.startswith('"') and word.count('"') == 1 and rest.count('"') == 1:
        return src.error('unterminated quoted path: close it with " on the same line', pos)
    left = re.search(r"[+-]?[0-9]+$", text_line[:col - 1])
    fraction = re.match(r"\.[0-9]*", rest)
    if left and fraction:
        got = left.group(0) + fraction.group(0)
        return src.error(f"expected an integer, got '{got}'", Pos(line, col - len(left.group(0))))
    if word and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", word) and literal:
        close = difflib.get_close_matches(word, literal, n=1, cutoff=0.6)
        if word not in literal:
            known = word in set(keywords())
            if known and col == 1 and word not in STATEMENT_WORDS:
                return src.error(f"'{word}' cannot begin a statement (a statement is one "
                                 "line: does it belong to the line above?)", pos)
            hint = f" (did you mean '{close[0]}'?)" if close and not known else ""
            what = ("unexpected" if known or any(w == "a name" for w in words)
                    else "unknown keyword")
            msg = f"{what} '{word}'{hint}"
            if not hint:
                msg += "; expected " + _join(words)
            return src.error(msg, pos)
    if word in ("", "\n") or found == "end of line":
        return src.error("unexpected end of line; expected " + _join(words), pos)
    return src.error(f"unexpected '{word}'; expected " + _join(words), pos)


STATEMENT_WORDS = ("map", "abstraction", "agent", "target", "visibility", "belief", "always",
                   "collision", "patrol", "planner", "region", "camera", "alarm")


def _odd_character(src: SourceText, rest: str, pos: Pos) -> SpecError | None:
    """A non-ASCII character in the word at ``pos`` (outside quoted paths and comments), named
    by its code point so invisible ones can be found."""
    m = re.match(r"[^ \t]+", rest)
    if not m:
        return None
    for k, ch in enumerate(m.group(0)):
        if ord(ch) > 127:
            what = ("byte-order mark (U+FEFF) inside the file" if ch == "\ufeff"
                    else f"character {describe_char(ch)}")
            return src.error(f"unexpected {what}; only ASCII outside quoted paths and "
                             "comments", Pos(pos.line, pos.col + k))
    return None


def _join(words: list[str]) -> str:
    if not words:
        return "something else"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _pos(x: Token | Tree) -> Pos:
    if isinstance(x, Token):
        return Pos(x.line, x.column)
    return Pos(x.meta.line, x.meta.column)


class _ToAst(Transformer):
    """Tree -> lists of (statement kind, payload, position)."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    @v_args(tree=True)
    def cell(self, tree: Tree) -> Cell:
        r, c = tree.children
        return Cell(int(r), int(c), _pos(tree))

    camera_cell = cell

    @v_args(tree=True)
    def block_cell(self, tree: Tree) -> Cell:
        (c,) = tree.children
        return Cell(c.row, c.col, _pos(tree), block=True)

    @v_args(tree=True)
    def rect(self, tree: Tree) -> Rect:
        a, b = tree.children
        return Rect(a, b, _pos(tree))

    def anywhere(self, children: list[Token]) -> Anywhere:
        return Anywhere(_pos(children[0]))

    @v_args(tree=True)
    def cell_list(self, tree: Tree) -> CellList:
        return CellList(tuple(tree.children), _pos(tree))

    def region_ref(self, children: list[Token]) -> RegionRef:
        (tok,) = children
        return RegionRef(str(tok), _pos(tok))

    @v_args(tree=True)
    def cellset(self, tree: Tree) -> CellSet:
        m = tree.meta
        start, end = m.start_pos, m.end_pos
        return CellSet(tuple(tree.children), _pos(tree), " ".join(self.text[start:end].split()))


_PLAYER_ITEMS = ("speed", "start")


def parse_spec(text: str, file: str | None = None) -> Spec:
    """Parse and check a spec (checks that need the map are in :mod:`synth.compile.problem`)."""
    text = text.removeprefix("\ufeff")
    # Windows (CR LF) and classic Mac (CR alone) line ends read as "\n": one line per line
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    src = SourceText(text, file)
    if not text.endswith("\n"):
        text = text + "\n"
    _current_text[0] = text
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(src, exc) from None
    except _GluedKeyword as exc:
        tok = exc.token
        m = re.match(r"[A-Za-z0-9_]+", text[tok.start_pos:])
        word = m.group(0) if m else str(tok)
        close = difflib.get_close_matches(word, keywords(), n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise src.error(f"unknown keyword '{word}'{hint}", Pos(tok.line, tok.column)) from None
    finally:
        _current_text[0] = ""
    tree = _ToAst(text).transform(tree)
    return _build(src, tree)


MAX_SPEC_BYTES = 64 << 20  # a spec is text of a few lines; far more is not a spec


def load_spec(path: str | Path) -> Spec:
    """Read and parse a spec file (UTF-8; a leading byte-order mark is accepted)."""
    from synth.inputs import input_problem

    path = str(path)
    why = input_problem(path, MAX_SPEC_BYTES)
    if why is not None and why.kind == "missing":
        raise SpecError("spec file not found", file=path)
    if why is not None and why.kind != "folder":
        raise SpecError(f"cannot read spec: {why}", file=path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise SpecError("spec file not found", file=path) from None
    except IsADirectoryError:
        raise SpecError("the spec path is a folder, not a spec file", file=path) from None
    except OSError as exc:
        raise SpecError(f"cannot read spec: {exc.strerror or exc}", file=path) from None
    if b"\x00" in data[:4096]:
        raise SpecError("binary data, not a spec file", file=path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise SpecError("not UTF-8 text", file=path, line=line, col=col) from None
    return parse_spec(text, file=path)


class _Collector:
    """Builds a :class:`Spec` from the statements, checking duplicates and ranges."""

    def __init__(self, src: SourceText) -> None:
        self.src = src
        self.fields: dict[str, object] = {}
        self.first: dict[str, Pos] = {}
        self.goals: list[Goal] = []
        self.regions: dict[str, CellSet] = {}
        self.region_pos: dict[str, Pos] = {}
        self.planner: dict[str, Value] = {}
        self.later: dict[str, Pos] = {}  # every region definition, for "used before" messages
        self.cameras: list[CameraStmt] = []
        self.alarms: list[CellSet] = []
        self.agents: dict[str | None, dict[str, object]] = {}  # by name, in order

    def once(self, key: str, what: str, value: object, pos: Pos) -> None:
        if key in self.fields:
            first = self.first[key]
            raise self.src.error(f"{what} given twice (first on line {first.line})", pos)
        self.fields[key] = value
        self.first[key] = pos

    def at_least(self, v: Value, lo: int, what: str, limit: str | None = None) -> None:
        """``lo <= v``, and ``v <= LIMITS[limit]`` (default: ``what``) when there is a limit."""
        if int(v.value) < lo:  # type: ignore[arg-type]
            raise self.src.error(f"{what} must be >= {lo}, got {v.value}", v.pos)
        hi = LIMITS.get(limit or what)
        if hi is not None and int(v.value) > hi:  # type: ignore[arg-type]
            raise self.src.error(f"{what} must be <= {hi:,}, got {_short(v.value)}", v.pos)

    def check_refs(self, cs: CellSet) -> None:
        for term in cs.terms:
            if isinstance(term, RegionRef) and term.name not in self.later:
                known = sorted(self.later)
                close = difflib.get_close_matches(term.name, known, n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else (
                    " (define it first with `region NAME = ...`)" if not known else
                    f" (known: {', '.join(known)})")
                raise self.src.error(f"unknown region '{term.name}'{hint}", term.pos)

    # one method per statement of the grammar (spec.lark), each named after its rule ----------
    def map_stmt(self, ch: list, pos: Pos) -> None:
        tok = ch[0]
        self.once("map_path", "map", Value(str(tok)[1:-1], _pos(tok)), pos)

    def abstraction_block(self, ch: list, pos: Pos) -> None:
        v = Value(int(ch[0]), _pos(ch[0]))
        self.at_least(v, 1, "block size")
        self.once("block", "abstraction", v, pos)

    def abstraction_blocks(self, ch: list, pos: Pos) -> None:
        tok = ch[0]
        self.once("block", "abstraction", Value(BlocksFile(str(tok)[1:-1], _pos(tok)), pos),
                  pos)

    def abstraction_none(self, ch: list, pos: Pos) -> None:
        self.once("block", "abstraction", None, pos)

    def _player(self, who: str, ch: list, key: str | None = None) -> None:
        key = key or who
        for item in ch:
            ipos = _pos(item)
            if item.data == "speed":
                v = Value(int(item.children[0]), _pos(item.children[0]))
                self.at_least(v, 1, f"{who} speed", "speed")
                self.once(f"{key}_speed", f"{who} speed", v, ipos)
            else:
                cs = item.children[0]
                self.check_refs(cs)
                if who.startswith("agent") and cs.single_cell() is None:
                    raise self.src.error(f"the {who} starts on one cell: use "
                                         "`start (row, col)`", cs.pos)
                self.once(f"{key}_start", f"{who} start", cs, ipos)

    def agent_stmt(self, ch: list, pos: Pos) -> None:
        name = None
        if ch and isinstance(ch[0], Tree) and ch[0].data == "agent_name":
            name = str(ch[0].children[0])
            ch = ch[1:]
        named = [nm for nm in self.agents if nm is not None]
        if name is None and named:
            first = self.agents[named[0]]["pos"]
            raise self.src.error(f"this spec names its agents ('{named[0]}' on line "
                                 f"{first.line}): give this agent a name too, "  # type: ignore
                                 "`agent NAME speed ...`", pos)
        if name is not None and None in self.agents:
            first = self.agents[None]["pos"]
            raise self.src.error(f"an unnamed agent is given on line {first.line}; a team "  # type: ignore
                                 "names every agent (`agent a1 speed ...` on each)", pos)
        entry = self.agents.setdefault(name, {"pos": pos})
        label = "agent" if name is None else f"agent {name}"
        key = "agent" if name is None else f"agent {name}"
        rng = [item for item in ch if item.data == "agent_range"]
        for item in (item for item in ch if item.data == "agent_region"):
            if name is None:
                raise self.src.error("a region of responsibility belongs to a named agent of "
                                     "a team: `agent a1 ... in SET`", _pos(item))
            self.check_refs(item.children[0])
            self.once(f"{key}_region", f"{label} region", item.children[0], _pos(item))
        self._player(label, [item for item in ch
                             if item.data not in ("agent_range", "agent_region")], key)
        for item in rng:
            tok = item.children[0]
            radius = float(tok)
            hi = LIMITS["visibility range"]
            if not 0 <= radius <= hi:
                raise self.src.error(f"{label} range must be between 0 and {hi:,}, got "
                                     f"{_short(tok)}", _pos(tok))
            self.once(f"{key}_range", f"{label} range", Value(radius, _pos(tok)), _pos(item))
        for part in ("speed", "start", "range", "region"):
            if f"{key}_{part}" in self.fields:
                entry[part] = self.fields[f"{key}_{part}"]

    def target_stmt(self, ch: list, pos: Pos) -> None:
        self._player("target", ch)

    def visibility_stmt(self, ch: list, pos: Pos) -> None:
        model = str(ch[0])
        radius = float(ch[1]) if len(ch) > 1 else None
        if radius is not None and radius < 0:
            raise self.src.error(f"visibility range must be >= 0, got {ch[1]}", _pos(ch[1]))
        hi = LIMITS["visibility range"]
        if radius is not None and radius > hi:
            raise self.src.error(f"visibility range must be <= {hi:,}, got {_short(ch[1])}",
                                 _pos(ch[1]))
        self.once("visibility", "visibility", Value((model, radius), pos), pos)

    def partition_stmt(self, ch: list, pos: Pos) -> None:
        p = ch[0]
        if p.data == "partition_one":
            val: tuple = ("one",)
        elif p.data == "partition_grid":
            r, c = (Value(int(x), _pos(x)) for x in p.children)
            self.at_least(r, 1, "partition rows", "partition")
            self.at_least(c, 1, "partition columns", "partition")
            val = ("grid", int(r.value), int(c.value))  # type: ignore[arg-type]
        else:
            tok = p.children[0]
            val = ("image", str(tok)[1:-1], _pos(tok))
        self.once("partition", "belief partition", Value(val, _pos(p)), pos)

    def unit_block(self, ch: list, pos: Pos) -> None:
        v = Value(int(ch[0]), _pos(ch[0]))
        self.at_least(v, 1, "unit block size", "block size")
        self.once("unit", "belief unit", Value(("block", int(v.value)), v.pos), pos)

    def unit_blocks(self, ch: list, pos: Pos) -> None:
        tok = ch[0]
        self.once("unit", "belief unit", Value(("blocks", str(tok)[1:-1]), _pos(tok)), pos)

    def unit_cells(self, ch: list, pos: Pos) -> None:
        self.once("unit", "belief unit", Value(("cells",), pos), pos)

    def always_stmt(self, ch: list, pos: Pos) -> None:
        req = ch[0]
        if req.data in ("safety", "liveness"):
            v = Value(int(req.children[0]), _pos(req.children[0]))
            self.at_least(v, 1, "k")
            if req.data == "safety":
                self.once("safety_k", "`always belief <= k`", v, pos)
            else:
                self.once("liveness_k", "`always eventually belief <= k`", v, pos)
        else:
            cs = req.children[0]
            self.check_refs(cs)
            self.goals.append(Goal(cs, pos))

    def collision_stmt(self, ch: list, pos: Pos) -> None:
        self.once("collision", "collision", Value(str(ch[0]), _pos(ch[0])), pos)

    def patrol_stmt(self, ch: list, pos: Pos) -> None:
        v = Value(int(ch[0]), _pos(ch[0]))
        self.at_least(v, 1, "patrol window")
        self.once("patrol_window", "patrol window", v, pos)

    def planner_stmt(self, ch: list, pos: Pos) -> None:
        for item in ch:
            key = {"planner_steps": "steps", "planner_gain": "gain",
                   "planner_target": "target", "planner_scripted": "target",
                   "planner_seed": "seed"}[item.data]
            tok = item.children[0]
            if key in ("steps", "seed"):
                v = Value(int(tok), _pos(tok))
                self.at_least(v, 0 if key == "seed" else 1, f"planner {key}")
            elif item.data == "planner_scripted":
                v = Value(f"scripted:{str(tok)[1:-1]}", _pos(tok))
            else:
                v = Value(str(tok), _pos(tok))
            if key in self.planner:
                first = self.planner[key].pos
                raise self.src.error(f"planner {key} given twice (first on line {first.line})",
                                     _pos(item))
            self.planner[key] = v

    def camera_stmt(self, ch: list, pos: Pos) -> None:
        cell = ch[0]
        radius = float(ch[1]) if len(ch) > 1 else None
        if radius is not None and not 0 <= radius <= LIMITS["visibility range"]:
            raise self.src.error(f"camera range must be between 0 and "
                                 f"{LIMITS['visibility range']:,}, got {_short(ch[1])}",
                                 _pos(ch[1]))
        self.cameras.append(CameraStmt(cell, radius, pos))

    def alarm_stmt(self, ch: list, pos: Pos) -> None:
        cs = ch[0]
        for term in cs.terms:
            on_map = isinstance(term, Rect | CellList) or (isinstance(term, Cell)
                                                            and not term.block)
            if not on_map:
                raise self.src.error("an alarm lies on map cells: use `(r, c)`, "
                                     "`rect (r0, c0) to (r1, c1)` or `{(r, c), ...}`", term.pos)
        self.alarms.append(cs)

    def region_stmt(self, ch: list, pos: Pos) -> None:
        name_tok, cs = ch
        name = str(name_tok)
        if name in set(keywords()):
            raise self.src.error(f"'{name}' is a keyword and cannot name a region",
                                 _pos(name_tok))
        if name in self.regions:
            first = self.region_pos[name]
            raise self.src.error(f"region '{name}' defined twice (first on line {first.line})",
                                 _pos(name_tok))
        self.check_refs(cs)
        self.regions[name] = cs
        self.region_pos[name] = _pos(name_tok)


def _short(value: object) -> str:
    """A number for a message, shortened when it has more than 20 digits."""
    text = str(value)
    return text if len(text) <= 20 else f"{text[:8]}...{text[-4:]} ({len(text)} digits)"


def _check_region_cycles(src: SourceText, regions: dict[str, CellSet]) -> None:
    """Regions may refer to regions defined anywhere in the spec, but not to themselves."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in regions:  # depth first with an explicit stack: any chain length is fine
        if root in state:
            continue
        path: list[str] = [root]
        state[root] = 1
        stack = [iter([t for t in regions[root].terms if isinstance(t, RegionRef)])]
        while stack:
            term = next(stack[-1], None)
            if term is None:
                stack.pop()
                state[path.pop()] = 2
                continue
            if state.get(term.name) == 1:
                cycle = path[path.index(term.name):] + [term.name]
                size = "" if len(cycle) <= 12 else f" of {len(cycle) - 1} regions"
                shown = cycle if len(cycle) <= 12 else cycle[:5] + ["..."] + cycle[-5:]
                raise src.error(f"regions refer to each other in a cycle{size}: "
                                f"{' -> '.join(shown)}", term.pos)
            if state.get(term.name) is None:
                state[term.name] = 1
                path.append(term.name)
                stack.append(iter([t for t in regions[term.name].terms
                                   if isinstance(t, RegionRef)]))


def _build(src: SourceText, tree: Tree) -> Spec:
    col = _Collector(src)
    for st in tree.children:
        if st.data == "region_stmt":
            col.later.setdefault(str(st.children[0]), _pos(st.children[0]))
    for st in tree.children:
        handle = getattr(col, str(st.data), None)
        if handle is None:  # pragma: no cover - the grammar has no other statement
            raise src.error(f"unsupported statement {st.data}", _pos(st))
        handle(st.children, _pos(st))

    _check_region_cycles(src, col.regions)
    f = col.fields
    end = Pos(1, 1)
    agents = _agents(src, col)
    if agents and agents[0].name is not None:  # a named team: the first agent's items
        f["agent_speed"], f["agent_start"] = agents[0].speed, agents[0].start
    if not tree.children:
        raise src.error("the spec is empty: it needs a map, the agent, the target and a "
                        "requirement (docs/spec-language.md)", end)
    required = (("map_path", 'a map: `map "maps/NAME.txt"`'),
                ("agent_speed", "the agent's speed: `agent speed 1`"),
                ("agent_start", "the agent's start: `agent start (0, 0)`"),
                ("target_speed", "the target's speed: `target speed 1`"),
                ("target_start", "the target's start: `target start (1, 1)` or `start anywhere`"))
    for key, what in required:
        if key not in f:
            raise src.error(f"missing {what}", end)
    if "safety_k" not in f and "liveness_k" not in f:
        raise src.error("missing a surveillance requirement: `always belief <= k` or "
                        "`always eventually belief <= k`", end)
    return Spec(
        source=src,
        map_path=f["map_path"],  # type: ignore[arg-type]
        agent_speed=f["agent_speed"],  # type: ignore[arg-type]
        agent_start=f["agent_start"],  # type: ignore[arg-type]
        target_speed=f["target_speed"],  # type: ignore[arg-type]
        target_start=f["target_start"],  # type: ignore[arg-type]
        block=f.get("block"),  # type: ignore[arg-type]
        visibility=f.get("visibility"),  # type: ignore[arg-type]
        partition=f.get("partition"),  # type: ignore[arg-type]
        unit=f.get("unit"),  # type: ignore[arg-type]
        safety_k=f.get("safety_k"),  # type: ignore[arg-type]
        liveness_k=f.get("liveness_k"),  # type: ignore[arg-type]
        goals=col.goals,
        collision=f.get("collision"),  # type: ignore[arg-type]
        patrol_window=f.get("patrol_window"),  # type: ignore[arg-type]
        planner=col.planner,
        regions=col.regions,
        cameras=col.cameras,
        alarms=col.alarms,
        agents=agents,
    )


def _agents(src: SourceText, col: _Collector) -> list[AgentSpec]:
    """The spec's agents in order of first mention; a named agent needs its speed and start
    (the unnamed agent's are checked with the other required statements)."""
    out = []
    for name, entry in col.agents.items():
        if name is None:
            if "speed" not in entry or "start" not in entry:
                return []  # reported as a missing statement
        else:
            for part, example in (("speed", "speed 1"), ("start", "start (0, 0)")):
                if part not in entry:
                    raise src.error(f"agent {name} has no {part}: `agent {name} {example}`",
                                    entry["pos"])  # type: ignore[arg-type]
        out.append(AgentSpec(name, entry["speed"], entry["start"],  # type: ignore[arg-type]
                             entry.get("range"), entry["pos"],  # type: ignore[arg-type]
                             entry.get("region")))  # type: ignore[arg-type]
    return out
