"""A small writer for ``.slugsin`` specifications with bounded integer variables.

Formulas are boolean circuits: every gate becomes one element of a ``$ N`` memoization
buffer and is referred to as ``? i``, so shared sub-circuits (adders, comparators) stay
linear in size.  Integers are encoded as upstream's structured-slugs compiler does (DESIGN
section 4): ``x:lo...hi`` uses the least ``n`` bits with ``2^n > hi - lo``, stores
``value - lo`` least significant bit first, names bit 0 ``x@0.lo.hi`` and the others
``x@1``, ``x@2``, ...; a ``## Variable limits: lo<=x<=hi`` comment precedes each range
constraint so that the native solver's ``--json`` counts the valid range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

SECTIONS = ("INPUT", "OUTPUT", "ENV_INIT", "SYS_INIT", "ENV_TRANS", "SYS_TRANS",
            "ENV_LIVENESS", "SYS_LIVENESS")


@dataclass
class IntVar:
    """A bounded integer variable ``name:lo...hi`` (``primed`` selects ``name'``)."""

    name: str
    lo: int
    hi: int
    primed: bool = False

    @property
    def width(self) -> int:
        return max(1, (self.hi - self.lo).bit_length())

    def bit_names(self) -> list[str]:
        return [f"{self.name}@0.{self.lo}.{self.hi}"] + [f"{self.name}@{k}" for k in
                                                         range(1, self.width)]

    def bits(self) -> list[str]:
        """Bit literals, least significant first (primed when the variable is)."""
        q = "'" if self.primed else ""
        return [b + q for b in self.bit_names()]

    def next(self) -> IntVar:
        return IntVar(self.name, self.lo, self.hi, True)


class Circuit:
    """Gates of one formula line; ``formula(root)`` wraps them in one ``$`` buffer."""

    def __init__(self) -> None:
        self.elems: list[str] = []

    def gate(self, expr: str) -> str:
        if " " not in expr or (expr.startswith("? ") and expr[2:].isdigit()):
            return expr  # constants, literals and references need no buffer slot
        self.elems.append(expr)
        return f"? {len(self.elems) - 1}"

    # Boolean connectives with constant folding.
    def not_(self, a: str) -> str:
        if a in ("0", "1"):
            return "1" if a == "0" else "0"
        return self.gate(f"! {a}")

    def and_(self, *xs: str) -> str:
        xs = tuple(x for x in xs if x != "1")
        if "0" in xs:
            return "0"
        if not xs:
            return "1"
        acc = xs[0]
        for x in xs[1:]:
            acc = self.gate(f"& {acc} {x}")
        return acc

    def or_(self, *xs: str) -> str:
        xs = tuple(x for x in xs if x != "0")
        if "1" in xs:
            return "1"
        if not xs:
            return "0"
        acc = xs[0]
        for x in xs[1:]:
            acc = self.gate(f"| {acc} {x}")
        return acc

    def xor(self, a: str, b: str) -> str:
        if a == "0":
            return b
        if b == "0":
            return a
        if a == "1":
            return self.not_(b)
        if b == "1":
            return self.not_(a)
        return self.gate(f"^ {a} {b}")

    def iff(self, a: str, b: str) -> str:
        return self.not_(self.xor(a, b))

    def implies(self, a: str, b: str) -> str:
        return self.or_(self.not_(a), b)

    # Bit vectors (lists of literals, least significant bit first).
    @staticmethod
    def const(value: int, width: int) -> list[str]:
        return ["1" if (value >> k) & 1 else "0" for k in range(width)]

    def eq(self, a: list[str], b: list[str]) -> str:
        w = max(len(a), len(b))
        a, b = a + ["0"] * (w - len(a)), b + ["0"] * (w - len(b))
        return self.and_(*(self.iff(x, y) for x, y in zip(a, b, strict=True)))

    def eq_const(self, a: list[str], value: int) -> str:
        if value < 0 or value >= 1 << len(a):
            return "0"
        return self.eq(a, self.const(value, len(a)))

    def add(self, a: list[str], b: list[str]) -> list[str]:
        """a + b with one more bit than the wider operand (no overflow)."""
        w = max(len(a), len(b))
        a, b = a + ["0"] * (w - len(a)), b + ["0"] * (w - len(b))
        out, carry = [], "0"
        for x, y in zip(a, b, strict=True):
            s = self.xor(x, y)
            out.append(self.xor(s, carry))
            carry = self.or_(self.and_(x, y), self.and_(s, carry))
        return out + [carry]

    def le(self, a: list[str], b: list[str]) -> str:
        """a <= b, unsigned."""
        w = max(len(a), len(b))
        a, b = a + ["0"] * (w - len(a)), b + ["0"] * (w - len(b))
        res = "1"  # equal so far (from the least significant end): a <= b
        for x, y in zip(a, b, strict=True):
            # a[0..k] <= b[0..k] iff (x < y) or (x == y and a[0..k-1] <= b[0..k-1])
            res = self.or_(self.and_(self.not_(x), y), self.and_(self.iff(x, y), res))
        return res

    def le_const(self, a: list[str], value: int) -> str:
        if value >= (1 << len(a)) - 1:
            return "1"
        if value < 0:
            return "0"
        return self.le(a, self.const(value, len(a)))

    def succ(self, a: list[str], b: list[str]) -> str:
        """a = b + 1."""
        return self.eq(a + ["0"], self.add(b, ["1"]))

    def within_one(self, a: list[str], b: list[str]) -> str:
        """|a - b| <= 1."""
        return self.or_(self.eq(a, b), self.succ(a, b), self.succ(b, a))

    def formula(self, root: str) -> str:
        if not self.elems:
            return root
        if root.startswith("? ") and root == f"? {len(self.elems) - 1}":
            return f"$ {len(self.elems)} " + " ".join(self.elems)
        return f"$ {len(self.elems) + 1} " + " ".join(self.elems) + " " + root


@dataclass
class Spec:
    """Sections of a spec; ``ints`` records integer declarations for range constraints."""

    sections: dict[str, list[str]] = field(default_factory=lambda: {s: [] for s in SECTIONS})

    def bool_var(self, section: str, name: str) -> str:
        self.sections[section].append(name)
        return name

    def int_var(self, section: str, name: str, lo: int, hi: int) -> IntVar:
        """Declare ``name:lo...hi`` in INPUT or OUTPUT, with upstream's range constraints
        (only when hi - lo + 1 is not a power of two)."""
        v = IntVar(name, lo, hi)
        self.sections[section].extend(v.bit_names())
        span = hi - lo + 1
        if span & (span - 1):
            init = "ENV_INIT" if section == "INPUT" else "SYS_INIT"
            trans = "ENV_TRANS" if section == "INPUT" else "SYS_TRANS"
            for where, var in ((init, v), (trans, v.next())):
                c = Circuit()
                q = "'" if var.primed else ""
                self.sections[where].append(f"## Variable limits: {lo}<={name}{q}<={hi}")
                self.sections[where].append(c.formula(c.le_const(var.bits(), hi - lo)))
        return v

    def add(self, section: str, build) -> None:
        """Append one formula line: ``build(circuit)`` returns the root literal."""
        c = Circuit()
        self.sections[section].append(c.formula(build(c)))

    def text(self) -> str:
        out = []
        for s in SECTIONS:
            if self.sections[s]:
                out.append(f"[{s}]")
                out.extend(self.sections[s])
                out.append("")
        return "\n".join(out)
