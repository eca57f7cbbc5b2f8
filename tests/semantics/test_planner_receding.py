"""The receding-horizon planner: its gain is eq. 1 exactly, its search finds the best path, its
forecast is the random walk's, and the live receding gain is paper VII-A's metric."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import random_grid

from synth.model.abstraction import block_arena
from synth.model.arena import grid_arena
from synth.model.gain import exact_gain, receding_gain, window_seen
from synth.model.game import build_game
from synth.model.grid import GridMap
from synth.plan.episode import Episode, RecedingController, StillController
from synth.plan.lookahead import Root, beam_search
from synth.plan.planner import vantage_cells
from synth.plan.receding import RecedingPlanner, RecedingSettings
from synth.plan.shield import Shield, observe, target_moves
from synth.plan.targets import random_target
from synth.plan.views import FunctionGain, ViewTable
from synth.solve.explicit import solve


def small_game(seed: int, h: int = 5, w: int = 6, va: int = 2):
    grid = random_grid(seed, h, w)
    arena = grid_arena(grid, va, 1)
    rng = np.random.default_rng(seed)
    for _ in range(8):
        a, t = (int(x) for x in rng.integers(0, arena.n, size=2))
        game = build_game(arena, k=1, agent_start=a, target_start=t)
        sol = solve(game)
        if sol.realizable:
            return grid, game, sol
    return None


def receding(grid, game, sol, K: int, gain=None, **settings) -> RecedingPlanner:
    """The receding planner on a solved small game, ``settings`` its RecedingSettings."""
    return RecedingPlanner(game, sol.winning, grid, gain, K=K,
                           settings=RecedingSettings(**settings))


def play(game, shield, seed: int, rounds: int, decide) -> None:
    """``rounds`` rounds from the initial state: each a random observation (seeded) that the
    shield can answer, then ``decide(agent, value, history)``, which returns the agent's move."""
    rng = np.random.default_rng(seed)
    agent, value = game.init_agent, int(game.init_values[0])
    history = [agent]
    for _ in range(rounds):
        value = int(rng.choice([v for v in game.env_successors(agent, value).tolist()
                                if len(shield.moves(agent, v))]))
        agent = decide(agent, value, history)
        history.append(agent)

@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 9), st.integers(2, 9), st.integers(0, 4),
       st.sampled_from([1, 2]))
def test_view_table_gain_is_exact_gain(seed, h, w, n_window, block):
    """g^K(l; Omega) from packed visible sets equals exact_gain on the same window, on concrete
    and block-abstracted maps (the vantage cells of blocks)."""
    grid = random_grid(seed, h * block, w * block)
    arena = grid_arena(grid, 1, 1) if block == 1 else block_arena(grid, block, 1, 1)
    cells = vantage_cells(build_game(arena, k=1, agent_start=0, target_start=0), grid)
    views = ViewTable(grid, cells)
    rng = np.random.default_rng(seed)
    window = rng.integers(0, arena.n, size=n_window).tolist()
    cand = np.arange(arena.n)
    seen = window_seen(grid.free, [tuple(cells[x]) for x in window], None)
    want = exact_gain(grid.free, seen)[cells[:, 0], cells[:, 1]]
    assert np.array_equal(views(window, cand), want)
    assert np.array_equal(views.seen(window), seen)
    wrapped = FunctionGain(lambda f, s, c: exact_gain(f, s, c), views)
    assert np.array_equal(wrapped(window, cand), want)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6))
def test_live_receding_gain_is_the_metric(seed, K):
    found = small_game(seed)
    if found is None:
        return
    grid, game, sol = found
    planner = receding(grid, game, sol, K=K, horizon=2, beam=3)
    ep = Episode(game, sol, grid, RecedingController(planner, sol), K=K, seed=seed)
    for _ in range(12):
        ep.step(random_target(ep, ep.rng))
    path = [tuple(ep.cells[x]) for x in ep.agents]
    assert np.allclose(ep.receding, receding_gain(grid.free, path, K))


def best_path_value(planner: RecedingPlanner, history: list[int], first: np.ndarray,
                    forecast: list[np.ndarray], horizon: int) -> float:
    """max J over every path m_1 .. m_horizon from ``first`` (module docstring of
    synth.plan.receding), by enumeration; where no path reaches the horizon, over the longest."""
    s = planner.settings
    ends: list[tuple[int, float]] = []

    def walk(path: list[int], score: float) -> None:
        depth = len(path)
        if depth == horizon:
            ends.append((depth, score))
            return
        if depth == 0:
            cand, weight = first, np.ones(len(first))
        else:
            succ = planner.game.agent_successors(path[-1])
            f = forecast[depth - 1][succ]
            keep = f >= max(s.threshold, 1e-12)
            cand, weight = succ[keep], f[keep]
        if len(cand) == 0:
            ends.append((depth, score))
            return
        g = planner.gain((history + path)[-planner.K :], cand)
        for m, wgt, gi in zip(cand.tolist(), weight, g, strict=True):
            walk(path + [m], score + s.discount**depth * wgt * gi)

    walk([], 0.0)
    longest = max(d for d, _ in ends)
    return max(score for d, score in ends if d == longest)


def brute_force(planner: RecedingPlanner, agent: int, value_next: int, history: list[int]):
    """max J over every path m_1 .. m_H from the shield."""
    H = planner.settings.horizon
    return best_path_value(planner, history, planner.shield.moves(agent, value_next),
                           planner.shield.forecast(value_next, H - 1), H)


def brute_closed_loop(planner: RecedingPlanner, agent: int, value_next: int,
                      history: list[int]) -> dict[int, float]:
    """Q(m_1) of every first move in the shield, by enumeration: g^K(m_1) plus gamma times the
    expectation over the next observation w (enumerated target moves, not next_values) of the
    best open-loop path of H - 1 steps from Shield(m_1, w)."""
    s, game, shield = planner.settings, planner.game, planner.shield
    H = s.horizon
    p0 = shield.knowledge(value_next)
    out = {}
    for m in shield.moves(agent, value_next).tolist():
        q = float(planner.gain(history[-planner.K :], np.array([m]))[0])
        for t in np.flatnonzero(p0 > 0).tolist():
            moves = target_moves(game, t)
            for t2 in moves.tolist():
                w = observe(game, m, value_next, t2)
                safe = shield.moves(m, w)
                if len(safe):
                    j = best_path_value(planner, history + [m], safe,
                                        shield.forecast(w, H - 2), H - 1)
                    q += s.discount * p0[t] / len(moves) * j
        out[m] = q
    return out


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3), st.sampled_from([0.0, 0.3]))
def test_wide_beam_finds_the_best_path(seed, horizon, threshold):
    """With a beam wider than the tree (H <= 3), the open-loop planner's path is optimal for J."""
    found = small_game(seed, 4, 5, 1)
    if found is None:
        return
    grid, game, sol = found
    planner = receding(grid, game, sol, K=2, horizon=horizon, beam=10_000, threshold=threshold,
                       expect_top=0)

    def decide(agent, value, history):
        d = planner.plan(agent, value, history)
        assert d.gain == pytest.approx(brute_force(planner, agent, value, history))
        return d.path[0]

    play(game, planner.shield, seed, 4, decide)


def test_horizon_one_is_the_greedy_argmax_and_prefers_staying():
    found = small_game(11)
    assert found is not None
    grid, game, sol = found
    planner = receding(grid, game, sol, K=3, horizon=1, beam=1)
    agent, value = game.init_agent, int(game.init_values[0])
    for v in game.env_successors(agent, value).tolist():
        safe = planner.shield.moves(agent, v)
        if not len(safe):
            continue
        g = planner.views([agent], safe)
        d = planner.plan(agent, v, [agent])
        assert d.path[0] in set(safe[g == g.max()].tolist())
        # with nothing to gain anywhere the agent stays
        if g.max() == 0 and agent in set(safe.tolist()):
            assert d.path[0] == agent


def test_forecast_is_the_random_walk():
    found = small_game(5)
    assert found is not None
    grid, game, sol = found
    shield = Shield(game, sol.winning)
    t = int(game.target_start[0])
    F1, F2 = shield.forecast(t, 2)
    moves = target_moves(game, t)
    assert np.allclose(F1, sol.winning[:, moves].mean(axis=1))
    two = np.zeros(game.n)
    for m in moves.tolist():
        nxt = target_moves(game, m)
        for m2 in nxt.tolist():
            two += sol.winning[:, m2] / (len(moves) * len(nxt))
    assert np.allclose(F2, two)
    assert ((F1 >= 0) & (F1 <= 1)).all()


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 3), st.sampled_from([0.0, 0.3]))
def test_closed_loop_value_is_the_expectimax(seed, horizon, threshold):
    """With beams wider than the tree and every first move refined, the planner's decision is
    worth max Q, Q enumerated by brute force (target moves one by one), and its move attains it;
    the whole play stays in W."""
    found = small_game(seed, 5, 6, 2)
    if found is None:
        return
    grid, game, sol = found
    planner = receding(grid, game, sol, K=3, horizon=horizon, beam=10_000, threshold=threshold,
                       expect_top=10_000, expect_beam=10_000)

    def decide(agent, value, history):
        q = brute_closed_loop(planner, agent, value, history)
        d = planner.plan(agent, value, history)
        assert d.gain == pytest.approx(max(q.values()))
        assert q[d.path[0]] == pytest.approx(max(q.values()))
        assert sol.winning[d.path[0], value]
        return d.path[0]

    play(game, planner.shield, seed, 3, decide)


def test_the_closed_loop_stage_changes_decisions():
    """On small random games the open-loop choice (expect_top = 0) sometimes misses max Q; the
    planner with the closed-loop stage never does."""
    missed = [0]
    for seed in range(30):
        found = small_game(seed, 5, 6, 2)
        if found is None:
            continue
        grid, game, sol = found
        wide = dict(horizon=3, beam=10_000, expect_beam=10_000)
        open_loop = receding(grid, game, sol, K=3, **wide, expect_top=0)
        closed = receding(grid, game, sol, K=3, **wide, expect_top=10_000)

        def decide(agent, value, history, closed=closed, open_loop=open_loop):
            q = brute_closed_loop(closed, agent, value, history)
            best = max(q.values())
            missed[0] += q[open_loop.plan(agent, value, history).path[0]] < best - 1e-9
            move = closed.plan(agent, value, history).path[0]
            assert q[move] == pytest.approx(best)
            return move

        play(game, closed.shield, seed, 3, decide)
    assert missed[0] > 0


def test_the_closed_loop_stage_stays_off_above_its_branching():
    """Where agent moves x target moves per round exceed ``expect_branching`` the planner
    decides as the open-loop one does, everywhere a closed-loop planner would differ."""
    differs = [0]
    for seed in range(30):
        found = small_game(seed, 5, 6, 2)
        if found is None:
            continue
        grid, game, sol = found
        wide = dict(horizon=3, beam=10_000, expect_beam=10_000, expect_top=10_000)
        closed = receding(grid, game, sol, K=3, **wide)
        arena = game.arena
        branching = arena.agent_moves.nnz * arena.target_moves.nnz / game.n ** 2
        assert closed.branching == pytest.approx(branching)
        capped = receding(grid, game, sol, K=3, **wide, expect_branching=branching / 2)
        open_loop = receding(grid, game, sol, K=3, **{**wide, "expect_top": 0})

        def decide(agent, value, history, closed=closed, capped=capped, open_loop=open_loop):
            got = capped.plan(agent, value, history).path
            assert got == open_loop.plan(agent, value, history).path
            differs[0] += got[0] != closed.plan(agent, value, history).path[0]
            return got[0]

        play(game, closed.shield, seed, 3, decide)
    assert differs[0] > 0


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 2))
def test_next_values_are_the_random_walk_observed(seed, va):
    """P(w | l, v) of Shield.next_values equals enumerating t ~ p_0 and t' uniform on
    succ_t(t), each observed with observe(); it sums to 1."""
    found = small_game(seed, 5, 6, va)
    if found is None:
        return
    grid, game, sol = found
    shield = Shield(game, sol.winning)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        agent = int(rng.integers(game.n))
        value = int(rng.integers(game.n_values))
        if not game.gamma(value).any():
            continue
        want: dict[int, float] = {}
        p0 = shield.knowledge(value)
        for t in np.flatnonzero(p0 > 0).tolist():
            moves = target_moves(game, t)
            for t2 in moves.tolist():
                w = observe(game, agent, value, t2)
                want[w] = want.get(w, 0.0) + p0[t] / len(moves)
        values, probs = shield.next_values(agent, value)
        assert values.tolist() == sorted(want)
        assert np.allclose(probs, [want[w] for w in values.tolist()])
        assert probs.sum() == pytest.approx(1.0)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 4), st.integers(1, 6))
def test_roots_searched_together_equal_roots_searched_alone(seed, horizon, beam):
    """beam_search over several roots at once returns, root by root, what each root's search
    alone returns (the batched gain query mixes nothing up); ViewTable.batch and
    FunctionGain.batch equal the gain of each window."""
    found = small_game(seed, 5, 6, 2)
    if found is None:
        return
    grid, game, sol = found
    shield = Shield(game, sol.winning)
    views = ViewTable(grid, vantage_cells(game, grid))
    rng = np.random.default_rng(seed)
    roots = []
    for _ in range(4):
        hist = rng.integers(0, game.n, size=int(rng.integers(1, 5))).tolist()
        v = int(rng.integers(game.n))
        first = shield.moves(hist[-1], v)
        roots.append(Root(hist, first, shield.forecast(v, horizon - 1)))
    together = beam_search(game, views, roots, 3, horizon, beam, 0.9, 0.3)
    for root, lay in zip(roots, together, strict=True):
        alone = beam_search(game, views, [root], 3, horizon, beam, 0.9, 0.3)[0]
        assert np.array_equal(lay.paths, alone.paths)
        assert np.allclose(lay.scores, alone.scores)
    wins = rng.integers(0, game.n, size=(3, 3))
    cand = rng.integers(0, game.n, size=12)
    owner = rng.integers(0, 3, size=12)
    want = np.array([views(wins[o].tolist(), np.array([c]))[0]
                     for c, o in zip(cand, owner, strict=True)])
    assert np.array_equal(views.batch(wins, cand, owner), want)
    wrapped = FunctionGain(lambda f, s, c: exact_gain(f, s, c), views)
    assert np.allclose(wrapped.batch(wins, cand, owner), want)


@pytest.mark.parametrize("bad", [dict(horizon=0), dict(beam=0), dict(discount=0.0),
                                 dict(threshold=1.5), dict(expect_top=-1),
                                 dict(expect_beam=0)])
def test_settings_are_checked(bad):
    with pytest.raises(ValueError):
        RecedingSettings(**bad)


def test_a_passed_gain_function_decides():
    """The planner follows the gain it is given: a gain that only rates one cell leads there."""
    grid = GridMap(np.ones((3, 7), dtype=bool), name="strip")
    arena = grid_arena(grid, 2, 1)
    game = build_game(arena, k=30, agent_start=arena.location_of(1, 3),
                      target_start=arena.location_of(1, 4))
    sol = solve(game)
    goal = (1, 1)

    def beacon(free, seen, cand):
        out = np.zeros(free.shape)
        out[goal] = 1.0
        return out * cand

    planner = receding(grid, game, sol, K=3, gain=beacon, horizon=1, beam=1)
    d = planner.plan(game.init_agent, int(game.init_values[0]), [game.init_agent])
    assert tuple(arena.coords[d.path[0]]) == goal


def test_baseline_keeps_still_when_it_can():
    grid = GridMap(np.ones((4, 4), dtype=bool), name="open")
    arena = grid_arena(grid, 1, 1)
    game = build_game(arena, k=1, agent_start=0, target_start=5)
    sol = solve(game)
    ep = Episode(game, sol, grid, StillController(sol), K=3, seed=0)
    for _ in range(8):
        ep.step(ep.target)  # the target stays: so does the baseline on an open map
    assert set(ep.agents) == {0}
    assert list(itertools.accumulate(ep.receding))[-1] == 0.0


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 4))
def test_witness_paths_of_r_star_compete_with_certainty(seed, horizon):
    """With the knowledge before the target's move, the decision is worth at least the best
    witness path of R* scored by J with F = 1 (computed here from ReachSet.path_to)."""
    from synth.region.reach import maximal_reach_set

    found = small_game(seed, 5, 6, 2)
    if found is None:
        return
    grid, game, sol = found
    planner = receding(grid, game, sol, K=3, horizon=horizon, beam=2, expect_top=0)
    agent, value = game.init_agent, int(game.init_values[0])
    R = maximal_reach_set(game, sol.winning, agent, value, max_depth=horizon)
    want = {}
    for j, layer in enumerate(R.layers, start=1):
        for loc in layer.tolist():
            path = R.path_to(loc, layer=j)
            want[tuple(path)] = sum(planner.settings.discount**i
                                    * planner.views(([agent] + path[:i])[-3:], np.array([m]))[0]
                                    for i, m in enumerate(path))
    firsts = set(game.agent_successors(agent).tolist())
    got = {tuple(b.path): b.score for b in planner._witness_branches(agent, value, [agent],
                                                                      firsts)}
    assert got.keys() == want.keys()
    assert all(got[p] == pytest.approx(want[p]) for p in want)
    for v in game.env_successors(agent, value).tolist():
        safe = planner.shield.moves(agent, v)
        if not len(safe):
            continue
        d = planner.plan(agent, v, [agent], value=value)
        assert d.gain >= max([want[p] for p in want if p[0] in set(safe.tolist())] or [0]) - 1e-9
        assert d.path[0] in set(safe.tolist())


def test_a_large_view_table_stays_lazy_and_equal():
    grid = random_grid(3, 9, 9)
    arena = grid_arena(grid, 1, 1)
    dense = ViewTable(grid, arena.coords)
    sparse = ViewTable(grid, arena.coords, dense_bytes=0)
    assert dense.dense and not sparse.dense and not sparse.fill()
    cand = np.arange(arena.n)
    for window in ([], [0], [1, 5, 2]):
        assert np.array_equal(dense(window, cand), sparse(window, cand))
    assert len(sparse._rows) == arena.n
