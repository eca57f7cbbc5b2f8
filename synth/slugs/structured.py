"""Our own structuredslugs -> slugsin translation (upstream's compiler semantics, DESIGN section 4).

Input: sections ``[INPUT] [OUTPUT] [ENV_INIT] [SYS_INIT] [ENV_TRANS] [SYS_TRANS] [ENV_LIVENESS]
[SYS_LIVENESS]``; a variable line is a boolean name or ``x:min...max``; every other line is a
formula in infix notation, or already a slugsin prefix formula (then copied unchanged).
``#`` lines are comments and dropped.

Integers: ``x:min...max`` uses the least b with 2^b > max - min bits, holding x - min, least
significant first; bit 0 is ``x@0.min.max``, the others ``x@1``...  Where max - min + 1 is not a
power of two the range constraint ``x - min < max - min + 1`` is added: unprimed to
``ENV_INIT``/``SYS_INIT`` (inputs/outputs), primed to ``ENV_TRANS``/``SYS_TRANS``, preceded by the
comment ``## Variable limits: min<=x<=max`` (``thoroughly=True`` also adds the unprimed one to
TRANS, upstream's ``--thorougly``).

Formulas, loosest first: ``<->``, ``->`` (both left-associative), ``^``, ``|``, ``&``, then unary
``!`` and ``next(...)``/``X``; atoms ``TRUE``, ``FALSE``, ``( )``/``[ ]``, boolean variables (``v``,
``v'``) and comparisons ``e op e`` with op in ``= != < <= > >=`` and e a sum (``+``) of integer
variables (primed or not) and non-negative numerals.  Arithmetic is on unbounded naturals (no
wrap-around: ``x' = x + 1`` is false at x = max since x' <= max).  A comparison becomes one
memo buffer ``$ N ...``: ripple-carry adders on the bits (each variable's value is its bits plus
its min), then an equality or a less-than chain from the least significant bit up.

The translation is checked against upstream's own compiled outputs of the corpus examples by
BDD equivalence of every section (tests/test_compile_structured.py).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from synth.errors import SynthError
from synth.slugs.intvar import IntVar

SECTIONS = ("INPUT", "OUTPUT", "ENV_INIT", "SYS_INIT", "ENV_TRANS", "SYS_TRANS",
            "ENV_LIVENESS", "SYS_LIVENESS")
OUTPUT_ORDER = ("ENV_TRANS", "ENV_INIT", "SYS_TRANS", "SYS_INIT", "ENV_LIVENESS",
                "SYS_LIVENESS")


class StructuredError(SynthError):
    """A structuredslugs file that cannot be translated."""


@dataclass
class _Spec:
    inputs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    ints: dict[str, IntVar] = field(default_factory=dict)
    int_kind: dict[str, str] = field(default_factory=dict)
    bools: set[str] = field(default_factory=set)
    lines: dict[str, list[tuple[int, str]]] = field(
        default_factory=lambda: {s: [] for s in SECTIONS[2:]})


# tokens -----------------------------------------------------------------------------------------
_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<word>[A-Za-z_.'@][A-Za-z0-9_.'@]*)
  | (?P<num>[0-9]+)
  | (?P<op><-->|<->|-->|->|<=|>=|!=|&&|\|\||/\\|\\/|[!~&|^()\[\]=<>+\-*])
""", re.VERBOSE)
_CANON = {"<-->": "<->", "-->": "->", "&&": "&", "/\\": "&", "||": "|", "\\/": "|", "~": "!"}
_TEMPORAL = {"F", "G", "U", "W"}


def _tokenize(text: str, err) -> list[str]:
    out = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise err(f"unexpected character {text[pos]!r}", pos + 1)
        pos = m.end()
        if m.lastgroup == "ws":
            continue
        tok = m.group(0)
        out.append(_CANON.get(tok, tok))
    return out


# prefix lines -----------------------------------------------------------------------------------
def _is_prefix_formula(tokens: list[str], aps: set[str]) -> bool:
    """Whether the tokens form one slugsin prefix formula over the boolean APs."""
    pos = 0

    def formula(depth_sizes: list[int]) -> bool:
        nonlocal pos
        if pos >= len(tokens):
            return False
        tok = tokens[pos]
        pos += 1
        if tok == "!":
            return formula(depth_sizes)
        if tok in ("&", "|", "^"):
            return formula(depth_sizes) and formula(depth_sizes)
        if tok in ("0", "1"):
            return True
        if tok == "$":
            if pos >= len(tokens) or not tokens[pos].isdigit():
                return False
            n = int(tokens[pos])
            pos += 1
            if n < 1:
                return False
            frame = [0]
            for _ in range(n):
                if not formula(depth_sizes + frame):
                    return False
                frame[0] += 1
            return True
        if tok == "?":
            if pos >= len(tokens) or not tokens[pos].isdigit() or not depth_sizes:
                return False
            i = int(tokens[pos])
            pos += 1
            return i < depth_sizes[-1]
        return tok.rstrip("'") in aps and tok.count("'") <= 1 and \
            (not tok.endswith("'") or tok[:-1] in aps)

    try:
        return formula([]) and pos == len(tokens)
    except RecursionError:  # pragma: no cover
        return False


# infix parsing ----------------------------------------------------------------------------------
class _Parser:
    def __init__(self, tokens: list[str], spec: _Spec, err) -> None:
        self.toks = tokens
        self.pos = 0
        self.spec = spec
        self.err = err

    def peek(self) -> str | None:
        return self.toks[self.pos] if self.pos < len(self.toks) else None

    def take(self, tok: str | None = None) -> str:
        t = self.peek()
        if t is None or (tok is not None and t != tok):
            raise self.err(f"expected {tok!r}" + (f", found {t!r}" if t else " at end of line"))
        self.pos += 1
        return t

    def parse(self):
        f = self.biimp()
        if self.peek() is not None:
            raise self.err(f"unexpected {self.peek()!r}")
        return f

    def _left(self, op: str, sub):
        f = sub()
        while self.peek() == op:
            self.pos += 1
            f = (op, f, sub())
        return f

    def biimp(self):
        return self._left("<->", self.imp)

    def imp(self):
        return self._left("->", self.xor)

    def xor(self):
        return self._left("^", self.disj)

    def disj(self):
        return self._left("|", self.conj)

    def conj(self):
        return self._left("&", self.unary)

    def unary(self):
        t = self.peek()
        if t == "!":
            self.pos += 1
            return ("!", self.unary())
        if t in ("next", "X"):
            self.pos += 1
            return ("next", self.unary())
        if t == "(" and self.pos + 1 < len(self.toks) and self.toks[self.pos + 1] == ")":
            self.pos += 2
            return ("next", self.unary())
        if t in _TEMPORAL:
            raise self.err(f"temporal operator {t!r} is not supported")
        return self.atom()

    def atom(self):
        t = self.peek()
        if t is None:
            raise self.err("formula ends too early")
        if t == "TRUE":
            self.pos += 1
            return ("1",)
        if t == "FALSE":
            self.pos += 1
            return ("0",)
        start = self.pos
        cmp = self._try_comparison()
        if cmp is not None:
            return cmp
        self.pos = start
        if t in ("(", "["):
            self.pos += 1
            f = self.biimp()
            self.take(")" if t == "(" else "]")
            return f
        base = t.rstrip("'")
        if base in self.spec.bools:
            self.pos += 1
            return ("ap", t)
        if base in self.spec.ints:
            raise self.err(f"integer variable {base!r} used without a comparison")
        raise self.err(f"unknown variable or token {t!r}")

    # comparisons
    def _try_comparison(self):
        try:
            left = self.numexpr()
        except _NoNum:
            return None
        op = self.peek()
        if op not in ("=", "!=", "<", "<=", ">", ">="):
            return None
        self.pos += 1
        right = self.numexpr()
        return ("cmp", op, left, right)

    def numexpr(self):
        terms = [self.numatom()]
        while self.peek() in ("+", "-", "*"):
            op = self.take()
            if op != "+":
                raise self.err(f"operator {op!r} is not supported (only + of naturals)")
            terms.append(self.numatom())
        return terms

    def numatom(self):
        t = self.peek()
        if t is None:
            raise _NoNum()
        if t.isdigit():
            self.pos += 1
            return ("num", int(t))
        if t == "(":
            self.pos += 1
            inner = self.numexpr()
            if self.peek() != ")":
                raise _NoNum()
            self.pos += 1
            return ("sum", inner)
        if t.rstrip("'") in self.spec.ints:
            self.pos += 1
            return ("int", t)
        raise _NoNum()


class _NoNum(Exception):
    pass


# translation ------------------------------------------------------------------------------------
class _Buffer:
    """The memo buffer of one comparison, with constant folding."""

    def __init__(self) -> None:
        self.elems: list[str] = []

    def emit(self, f: str) -> str:
        self.elems.append(f)
        return f"? {len(self.elems) - 1}"

    def not_(self, p: str) -> str:
        if p == "0":
            return "1"
        if p == "1":
            return "0"
        if re.fullmatch(r"! (\? \d+|\S+)", p):
            return p[2:]
        return "! " + p

    def and_(self, p: str, q: str) -> str:
        if "0" in (p, q):
            return "0"
        if p == "1":
            return q
        if q == "1":
            return p
        return self.emit(f"& {p} {q}")

    def or_(self, p: str, q: str) -> str:
        if "1" in (p, q):
            return "1"
        if p == "0":
            return q
        if q == "0":
            return p
        return self.emit(f"| {p} {q}")

    def xor(self, p: str, q: str) -> str:
        if p == "0":
            return q
        if q == "0":
            return p
        if p == "1":
            return self.not_(q)
        if q == "1":
            return self.not_(p)
        return self.emit(f"^ {p} {q}")

    def add(self, a: list[str], b: list[str]) -> list[str]:
        out = []
        carry = "0"
        for i in range(max(len(a), len(b))):
            x = a[i] if i < len(a) else "0"
            y = b[i] if i < len(b) else "0"
            s1 = self.xor(x, y)
            out.append(self.xor(s1, carry))
            carry = self.or_(self.and_(x, y), self.and_(carry, s1))
        if carry != "0":
            out.append(carry)
        return out

    def less(self, a: list[str], b: list[str], strict: bool) -> str:
        """a < b (strict) or a <= b, from the least significant bit up."""
        r = "0" if strict else "1"
        for i in range(max(len(a), len(b))):
            x = a[i] if i < len(a) else "0"
            y = b[i] if i < len(b) else "0"
            lt_here = self.and_(self.not_(x), y)
            same = self.not_(self.xor(x, y))
            r = self.or_(lt_here, self.and_(same, r))
        return r

    def equal(self, a: list[str], b: list[str]) -> str:
        r = "1"
        for i in range(max(len(a), len(b))):
            x = a[i] if i < len(a) else "0"
            y = b[i] if i < len(b) else "0"
            r = self.and_(r, self.not_(self.xor(x, y)))
        return r

    def line(self, result: str) -> str:
        if not self.elems:
            return result
        if result != f"? {len(self.elems) - 1}":
            self.emit(result)
        return f"$ {len(self.elems)} " + " ".join(self.elems)


def _num_bits(n: int) -> list[str]:
    out = []
    while n:
        out.append("1" if n & 1 else "0")
        n >>= 1
    return out


class _Translator:
    def __init__(self, spec: _Spec, err) -> None:
        self.spec = spec
        self.err = err

    def formula(self, f, primed: bool) -> str:
        op = f[0]
        if op in ("0", "1"):
            return op
        if op == "ap":
            name = f[1]
            if primed:
                if name.endswith("'"):
                    raise self.err(f"{name} is primed inside next(...)")
                name += "'"
            return name
        if op == "!":
            return "! " + self.formula(f[1], primed)
        if op == "next":
            if primed:
                raise self.err("nested next(...) is not supported")
            return self.formula(f[1], True)
        if op in ("&", "|", "^"):
            return f"{op} {self.formula(f[1], primed)} {self.formula(f[2], primed)}"
        if op == "->":
            return f"| ! {self.formula(f[1], primed)} {self.formula(f[2], primed)}"
        if op == "<->":
            a, b = self.formula(f[1], primed), self.formula(f[2], primed)
            return f"| & ! {a} ! {b} & {a} {b}"
        if op == "cmp":
            return self.comparison(f[1], f[2], f[3], primed)
        raise AssertionError(f)  # pragma: no cover

    def _value(self, buf: _Buffer, terms, primed: bool) -> list[str]:
        total: list[str] = []
        for term in terms:
            kind = term[0]
            if kind == "num":
                bits = _num_bits(term[1])
            elif kind == "sum":
                bits = self._value(buf, term[1], primed)
            else:
                name = term[1]
                p = name.endswith("'")
                if p and primed:
                    raise self.err(f"{name} is primed inside next(...)")
                decl = self.spec.ints[name.rstrip("'")]
                suffix = "'" if (p or primed) else ""
                bits = [b + suffix for b in decl.bits()]
                if decl.lo:
                    bits = buf.add(bits, _num_bits(decl.lo))
            total = buf.add(total, bits) if total else bits
        return total

    def comparison(self, op: str, left, right, primed: bool) -> str:
        buf = _Buffer()
        a = self._value(buf, left, primed)
        b = self._value(buf, right, primed)
        if op == "=":
            r = buf.equal(a, b)
        elif op == "!=":
            r = buf.not_(buf.equal(a, b))
        elif op == "<":
            r = buf.less(a, b, strict=True)
        elif op == "<=":
            r = buf.less(a, b, strict=False)
        elif op == ">":
            r = buf.less(b, a, strict=True)
        else:
            r = buf.less(b, a, strict=False)
        return buf.line(r)


def _read(text: str, file: str | None) -> _Spec:
    spec = _Spec()
    section = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            name = line.strip("[]")
            if not (line.startswith("[") and line.endswith("]")) or name not in SECTIONS:
                raise StructuredError(f"unknown section {line}", file, lineno, 1)
            section = name
            continue
        if section is None:
            raise StructuredError("a line before the first section", file, lineno, 1)
        if section in ("INPUT", "OUTPUT"):
            kind = "input" if section == "INPUT" else "output"
            target = spec.inputs if kind == "input" else spec.outputs
            if "'" in line or "@" in line:
                raise StructuredError(f"variable name {line!r} must not contain ' or @",
                                      file, lineno, 1)
            m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_.]*)\s*:\s*(-?\d+)\s*\.\.\.\s*(-?\d+)", line)
            if ":" in line:
                if not m:
                    raise StructuredError(f"bad integer variable {line!r} (use name:min...max)",
                                          file, lineno, 1)
                name, lo, hi = m.group(1), int(m.group(2)), int(m.group(3))
                if lo > hi:
                    raise StructuredError(f"{name}: min {lo} > max {hi}", file, lineno, 1)
                if name in spec.ints or name in spec.bools:
                    raise StructuredError(f"variable {name} declared twice", file, lineno, 1)
                decl = IntVar(name, lo, hi)
                spec.ints[name] = decl
                spec.int_kind[name] = kind
                target.extend(decl.bits())
                spec.bools.update(decl.bits())  # bits may be used directly (as upstream)
            else:
                if line in spec.ints or line in spec.bools:
                    raise StructuredError(f"variable {line} declared twice", file, lineno, 1)
                spec.bools.add(line)
                target.append(line)
            continue
        spec.lines[section].append((lineno, line))
    return spec


def translate_structured(text: str, file: str | None = None, thoroughly: bool = False) -> str:
    """Translate a structuredslugs text to slugsin (see the module docstring)."""
    spec = _read(text, file)
    out = ["[INPUT]", *spec.inputs, "", "", "[OUTPUT]", *spec.outputs, "", ""]
    lines = {s: [] for s in SECTIONS[2:]}
    for section, items in spec.lines.items():
        for lineno, line in items:
            def err(msg: str, col: int = 1, _l: int = lineno) -> StructuredError:
                return StructuredError(msg, file, _l, col)
            tokens = line.split()
            if _is_prefix_formula(tokens, spec.bools):
                lines[section].append(line)
                continue
            toks = _tokenize(line, err)
            tree = _Parser(toks, spec, err).parse()
            lines[section].append(_Translator(spec, err).formula(tree, False))
    for name, decl in spec.ints.items():
        if not decl.needs_limit:
            continue
        who = "ENV" if spec.int_kind[name] == "input" else "SYS"
        for primed, section in ((False, f"{who}_INIT"), (True, f"{who}_TRANS")):
            lines[section] += [decl.limit_comment(primed), decl.limit_formula(primed)]
        if thoroughly:
            lines[f"{who}_TRANS"] += [decl.limit_comment(False), decl.limit_formula(False)]
    for section in OUTPUT_ORDER:
        if lines[section]:
            out.append(f"[{section}]")
            out.extend(lines[section])
            out += ["", ""]
    return "\n".join(out) + "\n"
