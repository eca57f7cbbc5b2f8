"""User-facing error types.

Every failure caused by bad input raises a subclass of :class:`SynthError`.  Its string form is the
one-line message the CLI prints, ``FILE:LINE:COL: message`` where a position exists (DESIGN.md
section 7); the CLI maps it to exit code 2 with no traceback.
"""

from __future__ import annotations

import unicodedata


class SynthError(Exception):
    """Bad input or usage, reported as one line ``FILE:LINE:COL: message``.

    ``detail`` is optional extra text (for example the offending source line with a caret) that the
    CLI prints after the one-line message.
    """

    def __init__(
        self,
        message: str,
        file: str | None = None,
        line: int | None = None,
        col: int | None = None,
        detail: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        self.detail = detail

    def location(self) -> str:
        parts = [p for p in (self.file, self.line, self.col) if p is not None]
        return ":".join(str(p) for p in parts)

    def __str__(self) -> str:
        loc = self.location()
        return f"{loc}: {self.message}" if loc else self.message


class MapError(SynthError):
    """A malformed or unusable map (file, image or generated grid)."""


class SpecError(SynthError):
    """A malformed or inconsistent spec file."""


class GameError(SynthError):
    """Inconsistent game parameters (start on an obstacle, k < 1, speed < 1, ...)."""


class SolverError(SynthError):
    """A solver backend failed or produced output that cannot be read."""


def describe_char(ch: str) -> str:
    """A character as a message shows it: ``'x'`` when it is printable ASCII, else its code point
    and Unicode name (``U+00A0 NO-BREAK SPACE``), so invisible characters can be found."""
    if " " < ch < "\x7f":
        return repr(ch)
    name = {"\t": "TAB", "\r": "CARRIAGE RETURN", "\ufeff": "BYTE ORDER MARK"}.get(
        ch, unicodedata.name(ch, ""))
    return f"U+{ord(ch):04X}" + (f" {name}" if name else "")
