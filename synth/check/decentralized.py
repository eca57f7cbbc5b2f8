"""``synth check`` on a team with regions of responsibility: the composition theorem's claims.

A team whose agents have regions of responsibility (``agent NAME ... in SET``) is checked the
way it is synthesized, by its local games (docs/teams.md, "Decentralized synthesis"):

* ``local game won (NAME)``: each local game solved by the explicit solver on every state
  (exhaustive), realizable from its initial states;
* ``composition premise P0`` / ``P2`` (per agent): checked on every location (exhaustive);
* ``the team's exact knowledge within k (composition theorem)``: follows from the claims above
  by the theorem; exhaustive when every premise and local game held, ``not checked`` (with the
  failing premise or lost game) otherwise;
* ``joint game with exact beliefs won``: where it fits (at most 64 locations and 5 M states),
  solved exhaustively; a lost joint game beside a held claim would contradict the theorem, and
  is reported as a violation of the claim.  Where it does not fit, no such claim is made (the
  theorem's premises, checked exhaustively, carry the claim) and ``joint`` says why.

``sound`` is true when the theorem's claim is shown and held (and the joint game, where it was
solved, was won), false when the joint game contradicts it, and null when a premise or a local
game fails (then no claim is made: the spec does not decompose, which is no unsoundness).
"""

from __future__ import annotations

import time

from synth.check.claims import EXHAUSTIVE, NOT_CHECKED, ClaimResult, verdict_word
from synth.solve.decentralized import solve_decentralized


def check_decentralized(problem) -> dict:
    """The check's JSON (the shape of :func:`synth.check.policy.check_problem`'s)."""
    from synth.check.provenance import provenance

    t0 = time.perf_counter()
    out = solve_decentralized(problem)
    claims: list[ClaimResult] = []
    for g in out["local_games"]:
        claims.append(ClaimResult(
            f"local game won ({g['agent']})", EXHAUSTIVE, held=g["realizable"],
            method="the explicit solver on every state of the agent's local game",
            cases={"states": g["states"]}, violations=0 if g["realizable"] else 1,
            seconds=g["seconds"]))
    for p in out["premises"]:
        claims.append(ClaimResult(
            f"composition premise {p['name']} ({p['agent']})", EXHAUSTIVE, held=p["holds"],
            method="checked on every location", violations=0 if p["holds"] else 1,
            details={"detail": p["detail"]} if p["detail"] else {}))
    failed = [c.claim for c in claims if not c.held]
    joint = out["joint"]
    theorem = f"the team's exact knowledge within k = {problem.k} (composition theorem)"
    if failed:
        claims.append(ClaimResult(theorem, NOT_CHECKED,
                                  reason="its premises do not all hold: " + "; ".join(failed)))
    else:
        contradicted = joint.get("realizable") is False
        claims.append(ClaimResult(
            theorem, EXHAUSTIVE, held=not contradicted,
            method="the composition theorem (docs/teams.md) on premises checked on every "
                   "location and local games solved on every state",
            violations=int(contradicted)))
    if joint.get("status") == "solved":
        claims.append(ClaimResult(
            "joint game with exact beliefs won", EXHAUSTIVE, held=bool(joint["realizable"]),
            method="the explicit solver on the team's joint game, every location its own "
                   "belief region", cases={"states": joint["states"]},
            violations=0 if joint["realizable"] else 1, seconds=joint["seconds"]))
    # premises and local games are conditions: where one fails no claim is made (not a failure
    # of soundness); the joint game is the claim's cross-check
    shown = next(c for c in claims if c.claim == theorem)
    cross = [c for c in claims if c.claim.startswith("joint")]
    if shown.status == NOT_CHECKED:
        sound = None
    else:
        sound = bool(shown.held) and all(c.held for c in cross)
    return {
        "sound": sound, "verdict": verdict_word(sound),
        "claims": [c.to_json() for c in claims],
        "violations": int(sound is False),
        "conservatism": None, "seconds": time.perf_counter() - t0,
        "claims_certified": 0,
        "claims_exhaustive": sum(c.status == EXHAUSTIVE for c in claims),
        "claims_sampled": 0, "claims_not_checked": sum(c.status == NOT_CHECKED for c in claims),
        "abstraction": problem.abstraction, "backends": {}, "backends_agree": None,
        "realizable": True if sound else None,
        "decentralized": {k: out[k] for k in ("claim", "claim_text", "local_seconds")},
        "joint": joint,  # the cross-check on the joint game, or why it was not run
        "provenance": provenance(problem), "certificate": None,
    }
