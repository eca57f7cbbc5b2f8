"""Checking as claims: each statement the checker makes, how it was checked, and the verdict.

A *claim* is one statement about a problem that the checker can confirm or refute:

* ``backend agreement (B vs explicit)``: backend B's winning region equals the explicit solver's,
  state by state (:mod:`synth.check.agreement`);
* ``abstraction soundness, PHI``: every concrete state related to an abstract state that wins
  PHI wins the concrete counterpart of PHI (docs/semantics.md, "Spatial abstraction (paper VI)
  and its soundness"), for PHI each conjunct of the objective (``G p_k``, ``GF p_k``, each
  ``GF agent in S``) and, when there are several, the whole objective.

Every claim ends with one status, earned by what actually ran:

* ``certified``: proved by a certificate that an independent checker verified in one step
  (:mod:`synth.check.certificate`: a set shown inductive, with ranks for goals), with the number
  of states it covers;
* ``exhaustive``: checked on every case the claim covers (every state of W; every related pair of
  states), with the number of cases;
* ``sampled``: checked along concrete plays only (plays x steps, and how the plays were chosen):
  evidence, not a proof;
* ``not checked``: nothing applied, with the reason.

A claim that was checked also says whether it ``held``; a violated claim carries a concrete
counter-play.  The verdict over all claims (:func:`verdict`) is ``sound = True`` only when every
claim was certified or checked exhaustively and held, ``False`` when some claim was violated,
and ``None`` (unchecked) otherwise.

Each claim is checked by trying its *methods* in order (:data:`Method`): a method returns a
:class:`ClaimResult` or a :class:`Skip` saying why it does not apply, and the first result wins.
The exhaustive methods come first, so a further way to earn ``exhaustive`` (a symbolic check of the
concrete game, say) is one more function in the list.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

CERTIFIED, EXHAUSTIVE = "certified", "exhaustive"
SAMPLED, NOT_CHECKED = "sampled", "not checked"
STATUSES = (CERTIFIED, EXHAUSTIVE, SAMPLED, NOT_CHECKED)
PROOFS = (CERTIFIED, EXHAUSTIVE)  # the statuses that prove a claim
# the keys a claim's ``cases`` may have (they appear at the top level of its JSON)
CASE_KEYS = ("states", "cell_moves", "cell_pairs", "related_pairs", "winning_pairs", "plays",
             "steps")


@dataclass
class ClaimResult:
    """The outcome of checking one claim.

    * ``status``: one of :data:`STATUSES`;
    * ``held``: ``True``/``False`` once checked (``None`` when not checked);
    * ``method``: how it was checked (``"explicit concrete game"``, ``"concrete plays"``, ...);
    * ``cases``: what was enumerated (``{"related_pairs": N}``, ``{"states": N}``) for an
      exhaustive check, ``{"plays": P, "steps": S}`` for a sampled one;
    * ``how``: for a sampled check, how the samples were chosen;
    * ``reason``: why it was not checked, or, for a sampled check, why no exhaustive method applied;
    * ``violations``: the number of violating cases found (0 when it held);
    * ``counter_play``: on a violation, a concrete play that shows it;
    * ``details``: further figures of the method (sizes, conservatism, ...).
    """

    claim: str
    status: str
    held: bool | None = None
    method: str | None = None
    cases: dict = field(default_factory=dict)
    how: str | None = None
    reason: str | None = None
    violations: int = 0
    counter_play: dict | None = None
    details: dict = field(default_factory=dict)
    seconds: float = 0.0

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"unknown claim status {self.status!r}")
        if self.status == NOT_CHECKED and self.held is not None:
            raise ValueError("a claim that was not checked neither held nor failed")
        if self.status != NOT_CHECKED and self.held is None:
            raise ValueError("a checked claim says whether it held")

    def to_json(self) -> dict:
        assert set(self.cases) <= set(CASE_KEYS), self.cases
        out: dict = {"claim": self.claim, "status": self.status, "held": self.held}
        if self.method:
            out["method"] = self.method
        out.update(self.cases)
        for key in ("how", "reason"):
            if getattr(self, key):
                out[key] = getattr(self, key)
        if self.status != NOT_CHECKED:
            out["violations"] = self.violations
        if self.counter_play is not None:
            out["counter_play"] = self.counter_play
        out.update(self.details)
        out["seconds"] = round(self.seconds, 4)
        return out

    @classmethod
    def from_json(cls, d: dict) -> ClaimResult:
        """The claim of its JSON (the figures that :meth:`summary` uses)."""
        return cls(d["claim"], d["status"], held=d["held"], method=d.get("method"),
                   cases={k: d[k] for k in CASE_KEYS if k in d}, how=d.get("how"),
                   reason=d.get("reason"), violations=d.get("violations", 0))

    def summary(self) -> str:
        """One line for the text output and report.md."""
        if self.status == NOT_CHECKED:
            return f"{self.claim}: not checked ({self.reason})"
        held = "held" if self.held else f"VIOLATED ({self.violations} violations)"
        if self.status in PROOFS:
            what = ", ".join(f"{v:,} {k.replace('_', ' ')}" for k, v in self.cases.items())
            how = f"{self.method}; {what}" if what else self.method
            return f"{self.claim}: {self.status} ({how}): {held}"
        plays, steps = self.cases.get("plays", 0), self.cases.get("steps", 0)
        return (f"{self.claim}: sampled ({plays} plays, {steps} steps; not a proof): {held}"
                + (f"; exhaustive not run: {self.reason}" if self.reason else ""))


@dataclass(frozen=True)
class Skip:
    """A method that does not apply to a claim, and why (an empty reason is not reported: the
    method was only a shortcut)."""

    reason: str


Method = Callable[..., "ClaimResult | Skip"]


def first_applicable(claim: str, methods: list[Callable[[], ClaimResult | Skip]]) -> ClaimResult:
    """Run the methods in order and return the first result; when none applies, the claim is
    ``not checked`` with every method's reason.  A sampled result records why the exhaustive
    methods before it did not apply."""
    reasons: list[str] = []
    for method in methods:
        res = method()
        if isinstance(res, Skip):
            if res.reason and res.reason not in reasons:  # one reason said once
                reasons.append(res.reason)
            continue
        if res.status == SAMPLED and reasons and not res.reason:
            res.reason = "; ".join(reasons)
        return res
    return ClaimResult(claim, NOT_CHECKED, reason="; ".join(reasons) or "no method applies")


def verdict(claims: list[ClaimResult]) -> bool | None:
    """``True`` iff every claim was certified or checked exhaustively and held; ``False`` iff
    some claim was violated; ``None`` (unchecked) otherwise, and for an empty list."""
    if any(c.held is False for c in claims):
        return False
    if claims and all(c.status in PROOFS and c.held for c in claims):
        return True
    return None


def verdict_word(sound: bool | None) -> str:
    return {True: "sound", False: "UNSOUND", None: "unchecked"}[sound]
