"""Decentralized synthesis: one local game per agent of a team, on its region of responsibility.

After S. Bharadwaj, R. Dimitrova, U. Topcu, "Distributed Synthesis of Surveillance Strategies for
Mobile Sensors" (2019): the global requirement is split into one local requirement per agent.
Each agent's strategy is synthesized from its own subgame, and the agents do not coordinate at
run time.  The readings and the composition theorem are in docs/teams.md, "Decentralized
synthesis".

Agent i is responsible for the locations L_i (the regions partition L).  O_i are the locations
outside L_i that agent i sees from every location of L_i (the static sensors' cells, mostly:
:func:`watched_outside`).  Its **local game** is the single-agent belief game on the locations
L_i and O_i plus one location ``out``, "the target is beyond L_i and O_i":

* the target moves inside L_i and O_i as succ_t does; from c to ``out`` when succ_t(c) leaves
  them; from ``out`` to ``out``, or to a location of L_i or O_i that succ_t reaches from beyond;
* agent i moves by succ_i between locations of L_i (O_i and ``out`` are no agent positions);
* agent i sees what vis_i sees; O_i is seen by definition, and ``out`` is always seen: agent i
  knows whether the target is in its region (the premises below make that true of the real
  play), and where it is on the watched cells around it;
* p_k counts L_i's hidden locations (or units) only (O_i and ``out`` are never hidden), with the
  spec's k.

Premises (checked exhaustively on the arena, :func:`premises`):

* P1: the regions partition the locations, and each agent starts in its own (the spec's
  ``in SET``, checked when the problem is built);
* P2 (crossings are seen): for every agent i, every location of L_i and every boundary location
  c of L_i (an entry of L_i, or a location outside L_i that succ_t reaches from L_i), vis_i
  holds, so agent i sees every step of the target into or out of its region;
* P0 (the start is known): agent i knows at the start whether the target is in L_i: the
  target's start set S lies in L_i and O_i, or agent i sees from its start all of S inside L_i.

Theorem (docs/teams.md): if P0-P2 hold and every local game is won from its initial states,
then the agents playing their local strategies keep the team's exact knowledge of the target
within k hidden locations (units) at every step, against every target.  The reason is that
exactly one agent's region holds the target, and that agent knows it.  The team's knowledge is
a subset of that agent's local belief, and the other agents' knowledge lies outside their
regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from synth.model.arena import Arena
from synth.model.game import BeliefGame, build_game


@dataclass(frozen=True)
class Premise:
    """One premise of the composition theorem for one agent: whether it holds, and if not the
    first location that breaks it."""

    name: str
    agent: str
    holds: bool
    detail: str = ""


@dataclass(frozen=True, eq=False)
class LocalGame:
    """Agent ``index``'s local game: ``locations[j]`` is the team arena's location of local
    location j; the last local location is ``out``."""

    index: int
    name: str
    locations: np.ndarray
    game: BeliefGame

    @property
    def out(self) -> int:
        return len(self.locations)


def boundary(tm: sp.csr_matrix, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(entries, exits) of a region (boolean masks over locations): the region's locations that
    succ_t reaches from outside it, and the locations outside it that succ_t reaches from it."""
    tm = tm.tocsr().astype(np.int32)
    inside = region.astype(np.int32)
    reached_from_outside = (tm.T @ (1 - inside)) > 0
    reached_from_inside = (tm.T @ inside) > 0
    return region & reached_from_outside, ~region & reached_from_inside


def watched_outside(arena: Arena, region: np.ndarray) -> np.ndarray:
    """O_i: the locations outside the region that agent i sees from every location of it (the
    static sensors' cells, mostly), as a mask over locations."""
    rows = arena.vis[np.flatnonzero(region)]
    return ~region & (rows.all(axis=0) if len(rows) else False)


def local_arena(arena: Arena, region: np.ndarray) -> tuple[Arena, np.ndarray]:
    """Agent i's local arena (module docstring) from its own arena and region mask, and the
    arena's locations of its local locations but ``out`` (the region's and O_i's, ascending)."""
    keep = region | watched_outside(arena, region)
    L = np.flatnonzero(keep)
    nl = len(L)
    tm = arena.target_moves.tocsr()
    inner = tm[L][:, L].astype(bool)
    leaves = np.asarray(tm[L][:, ~keep].sum(axis=1)).ravel() > 0
    comes = (tm.T.astype(np.int32) @ (~keep).astype(np.int32)) > 0  # reached from beyond
    tl = sp.bmat([[inner, sp.csr_matrix(leaves[:, None])],
                  [sp.csr_matrix(comes[L][None, :]), sp.csr_matrix(np.ones((1, 1), bool))]],
                 format="csr").astype(bool)
    own = region[L]
    am = arena.agent_moves.tocsr()[L][:, L].astype(bool).tolil()
    for j in np.flatnonzero(~own):  # O_i and out are no agent positions: they only stay
        am.rows[j], am.data[j] = [int(j)], [True]
    am = sp.csr_matrix(am)
    am = am.multiply(sp.csr_matrix(own[None, :] | ~own[:, None])).tocsr()
    al = sp.bmat([[am, None], [None, sp.csr_matrix(np.ones((1, 1), bool))]],
                 format="csr").astype(bool)
    vis = np.ones((nl + 1, nl + 1), dtype=bool)  # out is always seen; out is no agent position
    vis[:nl, :nl] = arena.vis[np.ix_(L, L)]
    coords = np.vstack([arena.coords[L], [[arena.shape[0], 0]]]).astype(np.int64)
    return Arena(shape=(arena.shape[0] + 1, arena.shape[1]), coords=coords, agent_moves=al,
                 target_moves=tl, vis=vis, name=f"{arena.name}/local", block=arena.block,
                 sensed=True), L


def premises(problem) -> list[Premise]:
    """P0 and P2 for every agent of ``problem``'s team (P1 holds by construction)."""
    team, regions = problem.team, problem.responsibility
    tm = problem.arena.target_moves
    start = np.zeros(problem.arena.n, dtype=bool)
    start[problem.game.target_start] = True
    pos0 = problem.team_starts
    out: list[Premise] = []
    for i, (name, arena, region) in enumerate(zip(team.names, team.arenas, regions,
                                                  strict=True)):
        entries, exits = boundary(tm, region)
        crossing = np.flatnonzero(entries | exits)
        unseen = ~arena.vis[np.ix_(np.flatnonzero(region), crossing)].all(axis=0)
        detail = ""
        if unseen.any():
            detail = (f"{problem.describe_location(int(crossing[np.argmax(unseen)]))} is a "
                      "crossing of its region's boundary that it does not always see")
        out.append(Premise("P2 crossings seen", name, not unseen.any(), detail))
        keep = region | watched_outside(arena, region)
        inside = start & region
        known = not (start & ~keep).any() or arena.vis[pos0[i]][inside].all()
        out.append(Premise("P0 start known", name, bool(known),
                           "" if known else "the target may start beyond its region, or "
                           "inside it where it does not see from its start"))
    return out


def local_games(problem) -> list[LocalGame]:
    """One :class:`LocalGame` per agent of ``problem``'s team (module docstring)."""
    team, regions, game = problem.team, problem.responsibility, problem.game
    pos0 = problem.team_starts
    start = np.zeros(problem.arena.n, dtype=bool)
    start[game.target_start] = True
    out = []
    for i, (name, arena, region) in enumerate(zip(team.names, team.arenas, regions,
                                                  strict=True)):
        local, L = local_arena(arena, region)
        nl = len(L)
        parts = game.regions[L]
        regs = np.append(parts, parts.max() + 1 if nl else 0)  # out: a region of its own
        units = None
        if game.units is not None:
            units = np.append(game.units[L], int(game.units.max()) + 1)
        tstart = list(np.flatnonzero(start[L]))
        if (start & ~np.isin(np.arange(len(start)), L)).any():
            tstart.append(nl)  # the target may start beyond the region and O_i
        agent0 = int(np.searchsorted(L, pos0[i]))
        lg = build_game(local, k=game.k, agent_start=agent0,
                        target_start=np.array(tstart, dtype=np.int64), regions=regs,
                        collision=game.collision, units=units)
        out.append(LocalGame(i, name, L, lg))
    return out
