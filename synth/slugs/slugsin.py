"""Parser for the ``.slugsin`` format (DESIGN section 4), independent of the native solver.

A spec has sections ``[INPUT] [OUTPUT] [ENV_INIT] [SYS_INIT] [ENV_TRANS] [SYS_TRANS]
[ENV_LIVENESS] [SYS_LIVENESS]``; variables one per line; formulas one per line in prefix
notation (``! & | ^ 0 1 v v'``) with memoization buffers ``$ N f0 ... f(N-1)`` (the value of
the last element) and references ``? i`` into the innermost buffer.  Lines starting with
``#`` are comments; the compiler's ``## Variable limits: lo<=x<=hi`` comments are kept as
:class:`IntVar` records so that counts can be restricted to valid integer encodings.

Formulas are returned as a DAG of :class:`Node` objects (shared through ``? i``).
Malformed input raises :class:`SlugsinError` carrying the line number.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from synth.slugs.intvar import IntVar

SECTIONS = (
    "INPUT",
    "OUTPUT",
    "ENV_INIT",
    "SYS_INIT",
    "ENV_TRANS",
    "SYS_TRANS",
    "ENV_LIVENESS",
    "SYS_LIVENESS",
)
FORMULA_SECTIONS = SECTIONS[2:]


class SlugsinError(ValueError):
    """A malformed ``.slugsin`` file; ``line`` is 1-based."""

    def __init__(self, line: int, message: str) -> None:
        super().__init__(f"line {line}: {message}")
        self.line = line
        self.message = message


@dataclass(frozen=True, eq=False)
class Node:
    """A formula node: op in ``0 1 var ! & | ^``; ``name``/``primed`` for variables."""

    op: str
    args: tuple[Node, ...] = ()
    name: str = ""
    primed: bool = False


@dataclass
class SlugsSpec:
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    formulas: dict[str, list[Node]] = field(
        default_factory=lambda: {s: [] for s in FORMULA_SECTIONS}
    )
    limits: list[IntVar] = field(default_factory=list)

    @property
    def variables(self) -> list[str]:
        """Declared (unprimed) variables in declaration order (inputs and outputs mixed)."""
        return list(self._order)

    _order: list[str] = field(default_factory=list)

    def limit_bits(self, limit: IntVar) -> list[str]:
        """Bits of an integer variable, least significant first (``x@0.lo.hi``, ``x@1``...)."""
        bits: list[str] = []
        while limit.bit(len(bits)) in self._order:
            bits.append(limit.bit(len(bits)))
        return bits


_LIMIT = re.compile(r"Variable limits:\s*(-?\d+)\s*<=\s*([^<\s]+?)'?\s*<=\s*(-?\d+)")


def _allowed(section: str, is_input: bool, primed: bool) -> bool:
    if section == "ENV_INIT":
        return is_input and not primed
    if section == "SYS_INIT":
        return not primed
    if section == "ENV_TRANS":
        return is_input or not primed
    return True


def parse_slugsin(text: str, formulas: bool = True) -> SlugsSpec:
    """Parse the text of a ``.slugsin`` file (``formulas=False``: the sections, variables and
    range comments only, every formula line skipped unparsed)."""
    spec = SlugsSpec()
    kinds: dict[str, bool] = {}  # name -> is input
    section: str | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _LIMIT.search(line)
            if m:
                lim = IntVar(m.group(2), int(m.group(1)), int(m.group(3)))
                if all(x.name != lim.name for x in spec.limits):
                    spec.limits.append(lim)
            continue
        toks = line.split()
        if toks[0].startswith("["):
            name = toks[0][1:-1] if toks[0].endswith("]") else None
            if name not in SECTIONS:
                raise SlugsinError(lineno, f"unknown section {toks[0]!r}")
            if len(toks) > 1:
                raise SlugsinError(lineno, f"stray token {toks[1]!r} after the section name")
            section = name
            continue
        if section is None:
            raise SlugsinError(lineno, f"text {toks[0]!r} outside of any section")
        if section in ("INPUT", "OUTPUT"):
            if len(toks) > 1:
                raise SlugsinError(lineno, f"stray token {toks[1]!r} after the variable name")
            var = toks[0]
            if (var.isdigit() or "'" in var or var in set("!&|^$?")
                    or any(ord(ch) < 0x20 or ord(ch) == 0x7F for ch in var)):
                raise SlugsinError(lineno, f"invalid variable name {var!r}")
            _check_integer_bit(var, lineno)
            if var in kinds:
                raise SlugsinError(lineno, f"duplicate variable {var!r}")
            kinds[var] = section == "INPUT"
            spec._order.append(var)
            (spec.inputs if section == "INPUT" else spec.outputs).append(var)
            continue
        if formulas:
            spec.formulas[section].append(_parse_formula(toks, lineno, section, kinds))
    return spec


def _check_integer_bit(var: str, lineno: int) -> None:
    """Bit 0 of a structured integer is named ``NAME@0.MIN.MAX`` with integer bounds, MIN at
    most MAX (as the native solver requires)."""
    at = var.find("@0.")
    if at < 0:
        return
    lo, dot, hi = var[at + 3:].partition(".")

    def integer(x: str) -> bool:
        return x.lstrip("-").isdigit() and len(x) < 18 and x.count("-") <= int(x[:1] == "-")

    if not dot or not integer(lo) or not integer(hi):
        raise SlugsinError(lineno, f"malformed integer variable {var!r}: bit 0 is named "
                           "NAME@0.MIN.MAX with integer MIN and MAX")
    if int(lo) > int(hi):
        raise SlugsinError(lineno, f"integer variable {var!r} has minimum {lo} above its "
                           f"maximum {hi}")


def _parse_formula(toks: list[str], lineno: int, section: str, kinds: dict[str, bool]) -> Node:
    pos = 0
    buffers: list[list[Node]] = []
    consts = {"0": Node("0"), "1": Node("1")}

    def take() -> str:
        nonlocal pos
        if pos >= len(toks):
            raise SlugsinError(lineno, "premature end of line")
        pos += 1
        return toks[pos - 1]

    def number(after: str) -> int:
        t = take()
        if not t.isdigit():
            raise SlugsinError(lineno, f"expected a number after {after!r}, found {t!r}")
        return int(t)

    def parse() -> Node:
        t = take()
        if t == "!":
            return Node("!", (parse(),))
        if t in ("&", "|", "^"):
            a = parse()
            return Node(t, (a, parse()))
        if t in consts:
            return consts[t]
        if t == "$":
            n = number("$")
            if n == 0:
                raise SlugsinError(lineno, "empty memoization buffer '$ 0'")
            buffers.append([])
            for _ in range(n):
                buffers[-1].append(parse())
            return buffers.pop()[-1]
        if t == "?":
            i = number("?")
            if not buffers or i >= len(buffers[-1]):
                raise SlugsinError(lineno, f"bad buffer reference '? {i}'")
            return buffers[-1][i]
        primed = t.endswith("'")
        name = t[:-1] if primed else t
        if name not in kinds:
            raise SlugsinError(lineno, f"undeclared variable {t!r}")
        if not _allowed(section, kinds[name], primed):
            raise SlugsinError(lineno, f"variable {t!r} not allowed in [{section}]")
        return Node("var", name=name, primed=primed)

    root = parse()
    if pos != len(toks):
        raise SlugsinError(lineno, f"stray token {toks[pos]!r}")
    return root


def read_slugsin(path: str | Path, formulas: bool = True) -> SlugsSpec:
    """Parse a ``.slugsin`` file; only a regular file is read (a FIFO would block, a device
    never end: :func:`synth.inputs.input_problem`)."""
    from synth.inputs import input_problem

    why = input_problem(path)
    if why is not None and why.kind not in ("missing", "folder"):
        raise SlugsinError(0, f"cannot read {path}: {why}")
    return parse_slugsin(Path(path).read_text(), formulas)


def fold(node: Node, leaf: Callable[[Node], object], ops: dict[str, Callable]) -> object:
    """Evaluate a formula DAG bottom-up with memoization (shared nodes evaluated once).

    ``leaf`` maps ``0``/``1``/variable nodes; ``ops['!']`` is unary, ``& | ^`` binary.
    """
    memo: dict[int, object] = {}
    stack: list[tuple[Node, bool]] = [(node, False)]
    while stack:
        n, ready = stack.pop()
        if id(n) in memo:
            continue
        if not n.args:
            memo[id(n)] = leaf(n)
        elif ready:
            memo[id(n)] = ops[n.op](*(memo[id(a)] for a in n.args))
        else:
            stack.append((n, True))
            stack.extend((a, False) for a in n.args if id(a) not in memo)
    return memo[id(node)]
