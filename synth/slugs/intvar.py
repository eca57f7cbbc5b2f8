"""Integer variables of the slugs formats, the one model shared by every reader and writer.

Upstream's structuredslugs convention (Ehlers and Raman, "Slugs: Extensible GR(1) Synthesis",
CAV 2016; DESIGN.md section 4): an integer ``x:lo...hi`` is stored in the least ``b`` bits with
``2**b > hi - lo``, holding ``x - lo``, least significant bit first.  Bit 0 is named
``x@0.lo.hi``, the others ``x@1``, ``x@2``, ...; a primed bit appends ``'``.  When
``hi - lo + 1`` is not a power of two, the compiler adds the range constraint
``x - lo < hi - lo + 1``, preceded by the comment ``## Variable limits: lo<=x<=hi``.

The encoding manifest of a compiled game, the structuredslugs translator, the slugsin parser's
``## Variable limits`` comments and the decoder of W all use :class:`IntVar`.
"""

from __future__ import annotations

from dataclasses import dataclass


def bit_width(lo: int, hi: int) -> int:
    """Bits of an integer variable ``lo...hi``: the least b with 2^b > hi - lo."""
    return (hi - lo).bit_length()


@dataclass(frozen=True)
class IntVar:
    """An integer slugs variable ``name:lo...hi``; ``kind`` (input/output) and ``role`` are
    labels for the manifest."""

    name: str
    lo: int
    hi: int
    kind: str = ""
    role: str = ""

    @property
    def nbits(self) -> int:
        return bit_width(self.lo, self.hi)

    @property
    def size(self) -> int:
        """Number of encodings, ``2**nbits``."""
        return 1 << self.nbits

    @property
    def needs_limit(self) -> bool:
        """Whether some encodings lie outside ``lo...hi`` (then a range constraint is added)."""
        return self.size != self.hi - self.lo + 1

    def bit(self, j: int, primed: bool = False) -> str:
        base = f"{self.name}@0.{self.lo}.{self.hi}" if j == 0 else f"{self.name}@{j}"
        return base + ("'" if primed else "")

    def bits(self, primed: bool = False) -> list[str]:
        return [self.bit(j, primed) for j in range(self.nbits)]

    def declaration(self) -> str:
        return f"{self.name}:{self.lo}...{self.hi}"

    def limit_comment(self, primed: bool) -> str:
        p = "'" if primed else ""
        return f"## Variable limits: {self.lo}<={self.name}{p}<={self.hi}"

    def limit_formula(self, primed: bool) -> str:
        """The range constraint ``x - lo < hi - lo + 1`` over the bits, in prefix form (the exact
        token sequence of upstream's structuredslugs compiler)."""
        diff = self.hi - self.lo + 1
        tokens = ["0"]
        for j in range(self.nbits):
            op = "| !" if (1 << j) & diff else "& !"
            tokens = [op, self.bit(j, primed)] + tokens
        return " ".join(tokens)
