"""The receding-horizon patrol planner under the W shield (paper Problem 2, section IV-B, solved
by re-planning after every observation).

Paper Problem 2 asks, at every time step, for the next vantage point l_i maximising g^K(l_i) such
that the run can still satisfy the surveillance objective whatever the target does.  The paper
answers it with R* (section V-B): a whole path that stays in W *without reacting* to the target,
walked to its end.  Here the constraint is read step by step: after the observation v' of the
target's move, any l' in Shield(l, v') = {l' in succ_a(l) : (l', v') in W} keeps the run winning
(:mod:`synth.plan.shield`), so the planner chooses among those and decides again after the next
observation.

The choice looks H steps ahead.  A candidate is a path m_1 ... m_H with m_1 in Shield(l, v') and
m_(j+1) in succ_a(m_j); its value is the receding gain it collects,

    J(m) = sum_{j=1..H} gamma^(j-1) F_(j-1)(m_j) g^K(m_j; Omega_j),

where Omega_j is the window of the K vantage points before m_j (the agent's own history followed by
m_1 ... m_(j-1)), g^K the gain of paper eq. 1 (exact, or the CNN of V-C, passed in), F_0 = 1 on the
shield and F_j the forecast that m_(j+1) is still safe after j unseen target moves; steps after
the first with F_j(m) < theta are not considered.  Two kinds of candidates compete:

* a beam search over safe moves (:mod:`synth.plan.lookahead`): at every depth every extension of
  the B kept partial paths is scored and the B best are kept, at most one per (first move, last
  location);
* the witness paths of R*(l, v) up to H steps (the paper's candidates, paper V-B, from the state
  before the target's move): every step of those is safe whatever the target does, so F = 1 on
  all of them.

Both are open-loop: a path is fixed before the target moves, its later steps only weighted by
how likely they are to stay allowed.  The agent really decides again after every observation, so
the best ``expect_top`` first moves m_1 of that ranking are valued closed-loop over the next
target move (an expectimax of one chance level under the random-walk model of
:mod:`synth.plan.shield`):

    Q(m_1) = g^K(m_1; Omega_1) + gamma sum_w P(w | m_1, v') J*_(H-1)(m_1, w),

w the next observation and J*_(H-1)(m_1, w) the open-loop value of the best path of H - 1 steps
from m_1 whose first step lies in Shield(m_1, w) (the forecast from w after it; beam
``expect_beam``).  The agent takes the m_1 of largest Q.  Ties prefer staying, then the lower
location index.  With ``expect_top = 0``, a forecast passed in, a gain function passed in (the
CNN: one forward pass per query, and the stage asks hundreds), or a game whose branching per
round (mean agent moves times mean target moves per location) exceeds ``expect_branching`` (the
stage searches about expect_top x target-moves roots over the agent's moves, so its cost grows
with that product: docs/planner.md) it takes m_1 of the best open-loop candidate.

Only m_1 is executed, and it is checked against the shield of the value actually observed, so the
look-ahead may be wrong about the target without any risk: the planner never leaves W.  With
liveness goals (GF p_k, GF agent in R) the planner may patrol freely for ``patrol_steps`` rounds
after each visit of the current goal and then takes only progress moves of the GR(1) strategy
(rank decreasing towards the goal) until the goal holds again: every goal is still visited
infinitely often, because progress moves reach it in finitely many rounds.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from synth.model.game import BeliefGame
from synth.model.grid import GridMap
from synth.model.visibility import VisibilityModel
from synth.plan.lookahead import Root, beam_search
from synth.plan.planner import Decision, vantage_cells
from synth.plan.shield import Shield
from synth.plan.views import FunctionGain, GainFunction, ViewTable, WindowGain
from synth.region.reach import maximal_reach_set
from synth.region.winning import WinningRegion


@dataclass(frozen=True)
class RecedingSettings:
    """H (horizon), B (beam width), gamma (discount), theta (forecast threshold), and the
    closed-loop stage: how many first moves it values (0: off), the beam of each search after
    the next observation, the beam of each first move's own open-loop search that ranks them,
    and the largest branching per round (agent moves x target moves) it runs on."""

    horizon: int = 6
    beam: int = 16
    discount: float = 0.9
    threshold: float = 0.3
    expect_top: int = 8
    expect_beam: int = 8
    rank_beam: int = 4
    expect_branching: float = 2000.0

    def __post_init__(self) -> None:
        if min(self.horizon, self.beam, self.expect_beam, self.rank_beam) < 1 \
                or self.expect_top < 0:
            raise ValueError("horizon, beam, expect_beam, rank_beam must be >= 1, "
                             "expect_top >= 0")
        if not 0.0 < self.discount <= 1.0 or not 0.0 <= self.threshold <= 1.0:
            raise ValueError("discount in (0, 1], threshold in [0, 1]")


@dataclass
class _Branch:
    score: float
    path: list[int]


class RecedingPlanner:
    """The receding-horizon planner: :meth:`plan` after every observation.

    ``gain``: ``None`` for the exact g^K (on packed visible sets, :class:`ViewTable`), or a gain
    function ``gain(free, seen, candidates) -> grid`` (exact, CNN, hybrid).
    """

    def __init__(self, game: BeliefGame, winning: WinningRegion | np.ndarray,
                 vantage_map: GridMap, gain: GainFunction | None = None, K: int = 5,
                 settings: RecedingSettings | None = None,
                 visibility: VisibilityModel | None = None,
                 views: ViewTable | None = None) -> None:
        self.game = game
        self.shield = Shield(game, winning)
        self.vantage_map = vantage_map
        self.K = K
        self.settings = settings or RecedingSettings()
        self.cells = vantage_cells(game, vantage_map)
        self.views = views or ViewTable(vantage_map, self.cells, visibility)
        self.gain: WindowGain = self.views if gain is None else FunctionGain(gain, self.views)
        arena = game.arena
        self.branching = arena.agent_moves.nnz * arena.target_moves.nnz / max(1, game.n) ** 2

    def plan(self, agent: int, value_next: int, history: Sequence[int],
             first_moves: np.ndarray | None = None,
             forecast: Sequence[np.ndarray] | None = None, value: int | None = None
             ) -> Decision:
        """The decision after observing ``value_next`` from ``agent``; ``history`` lists the
        agent's past locations (the last is ``agent``).  ``first_moves``: the moves allowed now
        (default the whole shield; the GR(1) progress moves when a goal is pursued).
        ``forecast``: F_1 .. F_(H-1) to use instead of the random walk's (another target model,
        or the target's future told to an oracle in a benchmark); it also turns the closed-loop
        stage off, which rests on the random walk.  ``value``: the knowledge before the target's
        move; when given, the witness paths of R*(agent, value) compete too, with F = 1 on every
        step."""
        t0 = time.perf_counter()
        s = self.settings
        first = self.shield.moves(agent, value_next) if first_moves is None else first_moves
        first = np.asarray(first, dtype=np.int64)
        if len(first) == 0:
            raise ValueError(f"no safe move from location {agent} for value {value_next}")
        told = forecast is not None
        if forecast is None:
            forecast = self.shield.forecast(value_next, s.horizon - 1) if s.horizon > 1 else []
        past = list(history)
        layer = beam_search(self.game, self.gain, [Root(past, first, forecast)], self.K,
                            s.horizon, s.beam, s.discount, s.threshold)[0]
        branches = [_Branch(float(sc), [int(x) for x in path])
                    for sc, path in zip(layer.scores.tolist(), layer.paths, strict=True)]
        if value is not None:
            branches += self._witness_branches(agent, value, past, set(first.tolist()))
        ranked = _select(branches, agent, len(branches))
        best = ranked[0]
        if s.expect_top > 0 and s.horizon > 1 and not told and self.gain is self.views \
                and self.branching <= s.expect_branching:
            best = self._closed_loop(agent, value_next, past, ranked, forecast, first)
        return Decision(goal=best.path[-1], path=best.path, reach_set=first,
                        gain=float(best.score), seconds=time.perf_counter() - t0)

    def _closed_loop(self, agent: int, value_next: int, past: list[int],
                     ranked: list[_Branch], forecast: Sequence[np.ndarray],
                     allowed: np.ndarray) -> _Branch:
        """Q(m_1) for the best ``expect_top`` first moves by their open-loop value (each first
        move's own beam search, the joint search's and the witness paths' best; module
        docstring): g^K(m_1) plus gamma times the expected open-loop value J_(H-1) after the next
        observation w ~ P(w | m_1, v'), searched from the shield of w.  The best Q wins (ties:
        staying, then the lower location); its path continues along the most likely w."""
        s = self.settings
        first = sorted(set(allowed.tolist()))
        alone = beam_search(self.game, self.gain, [Root(past, np.array([m]), forecast)
                                                   for m in first], self.K, s.horizon,
                            s.rank_beam, s.discount, s.threshold)
        open_value = {m: lay.best for m, lay in zip(first, alone, strict=True)}
        for b in ranked:  # the witness paths and the joint beam's paths count too
            open_value[b.path[0]] = max(open_value[b.path[0]], b.score)
        firsts = sorted(first, key=lambda m: (-open_value[m], m != agent, m))[: s.expect_top]
        own = np.asarray(self.gain(past[-self.K :], np.array(firsts)), dtype=float)
        roots, chance = [], []
        for i, m in enumerate(firsts):
            values, probs = self.shield.next_values(m, value_next)
            for w, pw in zip(values.tolist(), probs.tolist(), strict=True):
                safe = self.shield.moves(m, w)
                if len(safe) == 0:  # cannot happen from a state in W; valued 0 if it did
                    continue
                fc = self._forecast_cache(w)
                roots.append(Root(past + [m], safe, fc))
                chance.append((i, pw))
        layers = beam_search(self.game, self.gain, roots, self.K, s.horizon - 1,
                             s.expect_beam, s.discount, s.threshold)
        q = own.copy()
        likely: dict[int, tuple[float, list[int]]] = {}
        for (i, pw), lay in zip(chance, layers, strict=True):
            q[i] += s.discount * pw * lay.best
            if len(lay.scores) and pw > likely.get(i, (-1.0, []))[0]:
                likely[i] = (pw, [int(x) for x in lay.paths[0]])
        order = sorted(range(len(firsts)), key=lambda i: (-q[i], firsts[i] != agent, firsts[i]))
        i = order[0]
        return _Branch(float(q[i]), [firsts[i]] + likely.get(i, (0.0, []))[1])

    def _forecast_cache(self, value: int) -> list[np.ndarray]:
        """F_1 .. F_(H-2) from the knowledge ``value`` (it depends on the value alone, so it is
        kept across decisions, up to 256 values)."""
        cache = self.__dict__.setdefault("_forecasts", {})
        if len(cache) > 256:
            cache.clear()
        hit = cache.get(value)
        if hit is None:
            hit = cache[value] = self.shield.forecast(value, max(self.settings.horizon - 2, 0))
        return hit

    def _witness_branches(self, agent: int, value: int, past: list[int], first: set[int]
                          ) -> list[_Branch]:
        """Every witness path of R*(agent, value) (paper V-B) up to H steps, scored by J with
        F = 1: R* guarantees each of its steps for every target behaviour."""
        s = self.settings
        reach = maximal_reach_set(self.game, self.shield.region, agent, value,
                                  max_depth=s.horizon)
        tree = {agent: _Branch(0.0, [])}
        out = []
        for j, layer in enumerate(reach.layers, start=1):
            children: dict[int, list[int]] = {}
            for loc in layer.tolist():
                children.setdefault(reach.parent[j][loc], []).append(loc)
            level = {}
            for parent, kids in children.items():
                br = tree.get(parent)
                if br is None:
                    continue
                cand = np.array(kids, dtype=np.int64)
                g = np.asarray(self.gain((past + br.path)[-self.K :], cand), dtype=float)
                for loc, gain in zip(kids, g.tolist(), strict=True):
                    level[loc] = _Branch(br.score + s.discount ** (j - 1) * gain,
                                         br.path + [loc])
            tree = level
            out += [b for b in level.values() if b.path[0] in first]
        return out


def _select(branches: list[_Branch], agent: int, k: int) -> list[_Branch]:
    """The k best branches, one per (first move, last location)."""
    branches.sort(key=lambda b: (-b.score, b.path[0] != agent, b.path[0], b.path))
    out, seen = [], set()
    for b in branches:
        key = (b.path[0], b.path[-1])
        if key in seen:
            continue
        seen.add(key)
        out.append(b)
        if len(out) == k:
            break
    return out
