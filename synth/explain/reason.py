"""Why the target wins, in words and map coordinates, read off one counter-play.

A counter-play (:func:`synth.explain.counterplay.counter_play`) is a play of the belief game
(paper section II-C) from a losing initial state in which the target follows its winning
counter-strategy and the agent its best defence.  Rounds are numbered from 1; the state after
round i is ``states[i]`` (state 0 is the initial state).  What is read off it:

* the **escape**: the last round e before the end in which the target goes from seen (a concrete
  value) to hidden (a belief), and the locations it may then occupy unseen,
  H = succ_t(gamma(v_e)) minus V(l_e); for each location of H, how many agent locations see it
  at all (under the block abstraction, paper section VI, a block counts as seen from a block only
  when every cell of the one sees every cell of the other: a block no location sees is a block
  the agent can never clear), and how many of the locations the agent can move to in that round
  see it;
* the **break** (objectives with ``G p_k``): the state (l, v) where p_k fails, its unseen count
  m = |gamma(v) minus V(l)| > k, the least m over the locations the agent could have moved to in
  that round (the best defence maximises the target's rank, so when it reaches a violation every
  alternative violates too), and the least m over every location of the map (above k: no agent
  position anywhere keeps this belief within k, so the belief itself is too coarse);
* for a **lasso** (GR(1) goals): the round from which the play repeats and the goal it never
  visits.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.compile.problem import Problem
from synth.explain.cells import MapCells
from synth.explain.counterplay import CounterPlay, TargetStrategy

LISTED = 3  # locations named in the words (all of them are in the JSON)


@dataclass
class Reason:
    """What the counter-play shows (module docstring); ``words`` is the sentence for people."""

    ends: str
    rounds: int
    words: str
    escape_round: int | None = None
    escape: list[int] = field(default_factory=list)
    escape_seen_by: list[int] = field(default_factory=list)
    escape_seen_from_next: list[int] = field(default_factory=list)
    starts_hidden: bool = False
    break_round: int | None = None
    unseen: int | None = None
    unseen_best_move: int | None = None
    unseen_best_anywhere: int | None = None
    belief_locations: int | None = None
    belief_regions: list[int] = field(default_factory=list)
    collision: bool = False
    loop_from: int | None = None
    goal: str | None = None

    def to_json(self, cells: MapCells) -> dict:
        return {
            "ends": self.ends, "rounds": self.rounds, "reason": self.words,
            "escape_round": self.escape_round, "escape": cells.cells(self.escape),
            "escape_seen_by": self.escape_seen_by,
            "escape_seen_from_next": self.escape_seen_from_next,
            "starts_hidden": self.starts_hidden,
            "break_round": self.break_round, "unseen": self.unseen,
            "unseen_best_move": self.unseen_best_move,
            "unseen_best_anywhere": self.unseen_best_anywhere,
            "belief_locations": self.belief_locations, "belief_regions": self.belief_regions,
            "collision": self.collision, "loop_from": self.loop_from, "goal": self.goal,
        }


def _count(n: int, unit: str) -> str:
    """``1 block``, ``3 blocks`` (``unit`` plural)."""
    return f"{n} {unit[:-1] if n == 1 else unit}"


def _listing(cells: MapCells, locs: list[int]) -> str:
    names = [cells.name(x) for x in locs[:LISTED]]
    more = len(locs) - LISTED
    return ", ".join(names) + (f" and {more} more" if more > 0 else "")


def _knowledge(problem: Problem, cells: MapCells, value: int) -> str:
    game = problem.game
    if value < game.n:
        return f"the target seen at {cells.name(value)}"
    g = int(game.gamma(value).sum())
    return f"a belief over {g} {cells.unit}"


def last_escape(game, play: CounterPlay) -> int | None:
    """The index (0-based) of the last round in which the target goes from seen to hidden."""
    for i in range(len(play.rounds) - 1, -1, -1):
        r = play.rounds[i]
        if r.value < game.n <= r.value_next:
            return i
    return None


def explain_play(problem: Problem, strategy: TargetStrategy, play: CounterPlay,
                 cells: MapCells) -> Reason:
    """The :class:`Reason` of ``play`` (module docstring)."""
    game = problem.game
    k = problem.k
    unit = cells.unit
    a0, v0 = play.start
    parts = [f"From the initial state ({cells.agent_name(a0)}, "
             f"{_knowledge(problem, cells, v0)}) the target wins against every "
             f"{'strategy of the team' if problem.team is not None else 'agent strategy'}"]
    reason = Reason(play.ends, len(play.rounds), "")
    team = problem.team is not None  # a team: positions are joint, the knowledge the team's
    place = "joint position of the team" if team else "agent location"
    mover = "the team" if team else "the agent"
    e = last_escape(game, play)
    if e is not None:
        r = play.rounds[e]
        hidden = np.flatnonzero(game.target_successors(r.value) & ~game.agent_vis[r.agent])
        seen_by = game.agent_vis[:, hidden].sum(axis=0)
        reason.escape_round, reason.escape = e + 1, hidden.tolist()
        reason.escape_seen_by = [int(x) for x in seen_by]
        never = [int(h) for h, s in zip(hidden, seen_by, strict=True) if s == 0]
        what = "sees entirely" if cells.abstract else "sees"
        text = (f"in round {e + 1} the target, known to be at {cells.name(r.value)}, steps out "
                f"of the sight of {cells.agent_name(r.agent)} into "
                f"{_count(len(hidden), unit)}: "
                f"{_listing(cells, hidden.tolist())}")
        nxt = game.agent_successors(r.agent)
        reason.escape_seen_from_next = [int(x) for x in game.agent_vis[np.ix_(nxt, hidden)]
                                        .sum(axis=0)]
        if never and len(never) == len(hidden):
            text += f", which no {place} {what}"
        elif never:
            text += (f"; of these, {_listing(cells, never)} no {place} {what}")
        if not any(reason.escape_seen_from_next) and len(never) < len(hidden):
            text += (f", and no {'joint position' if team else 'location'} {mover} can move to "
                     f"in that round {what} any of them")
        regions = game.belief_regions(r.value_next)
        size = int(game.gamma(r.value_next).sum())
        if game.n_regions == 1:
            text += (f"; with one belief region {mover}'s knowledge becomes the whole map's "
                     f"{size} {unit}")
        else:
            text += (f"; {mover}'s knowledge becomes the belief over regions "
                     f"{{{', '.join(map(str, regions))}}} of the {game.n_regions}, "
                     f"{size} {unit}")
        parts.append(text)
    elif v0 >= game.n:
        reason.starts_hidden = True
        parts.append(f"the target starts out of {mover}'s sight (the initial knowledge is a "
                     f"belief over {int(game.gamma(v0).sum())} {unit})")
    a, v = play.end
    if play.ends == "violation":
        column = (game.belief_hidden[:, v - game.n] if v >= game.n
                  else (~game.agent_vis[:, v]).astype(np.int64))
        unseen = int(column[a])
        reason.break_round = len(play.rounds)
        reason.unseen = unseen
        reason.belief_locations = int(game.gamma(v).sum())
        reason.belief_regions = game.belief_regions(v) if v >= game.n else []
        reason.unseen_best_anywhere = int(column.min())
        if play.rounds:
            opts = game.agent_successors(play.rounds[-1].agent)
            reason.unseen_best_move = int(column[opts].min())
        reason.collision = unseen <= k
        when = "in the initial state" if not play.rounds else f"after round {len(play.rounds)}"
        if reason.collision:
            parts.append(f"{when} the target is known to stand on the location of "
                         f"{cells.agent_name(a)}, which collision forbidden rules out")
        else:
            what = "the belief covers" if v >= game.n else "the target's location is"
            text = (f"{when} {what} {unseen} > k = {k} unseen {unit} from "
                    f"{cells.agent_name(a)}: p_{k} breaks")
            if reason.unseen_best_move is not None:
                text += (f" (every {'joint position' if team else 'location'} {mover} could "
                         "move to in that round leaves at "
                         f"least {reason.unseen_best_move} unseen)")
            if reason.unseen_best_anywhere > k:
                text += (f"; no {place} on the whole map keeps this belief within "
                         f"k = {k} (the best leaves {reason.unseen_best_anywhere} unseen): the "
                         f"belief is too coarse for k")
            parts.append(text)
    elif play.ends == "loop":
        labels = [lab for lab, _ in problem.liveness()]
        goal = strategy.goal_name(play.goal, labels)
        reason.loop_from, reason.goal = (play.loop_from or 0) + 1, goal
        lasso = _count(len(play.rounds) - (play.loop_from or 0), "rounds")
        text = (f"from round {reason.loop_from} on the play repeats forever (a lasso of "
                f"{lasso}) without '{goal}' ever holding")
        live = problem.liveness()
        if team and play.goal < len(live) and live[play.goal][0].startswith("agent in"):
            text += ": no agent of the team reaches the goal without giving the target the win"
        elif play.goal < len(live) and live[play.goal][0].startswith("agent in"):
            where = np.flatnonzero(live[play.goal][1][:, 0])
            text += (f": {mover} never reaches {_listing(cells, where.tolist())} (the goal's "
                     f"{_count(len(where), unit)}) without giving the target the win")
        else:
            text += ": the target keeps the belief from ever getting back within the bound"
        parts.append(text)
    else:
        parts.append(f"the play was cut after {len(play.rounds)} rounds before it ended "
                     "(a longer play would show the violation)")
    reason.words = "; ".join(parts) + "."
    return reason
