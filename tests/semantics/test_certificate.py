"""Certificates (synth/check/certificate.py) checked against an explicit oracle, and the
abstraction's certificate (synth/check/concretize.py) against the solved concrete game.

* The checker accepts the explicit solver's W with its goal layers, on random maps and
  objectives, and rejects mutants of it (a state added, a state dropped, a layer off by one,
  a wrong initial state) exactly when the IR's own definition of the conditions (numpy, the
  explicit controllable predecessor) says they fail; at least 30 rejected mutants in all.
* A failing certificate names a state of W that breaks the condition, and the environment move
  that no agent answer survives.
* Pulled back from the abstraction, the certified states are exactly the concrete states
  related to a winning abstract state, and every one of them wins the concrete game solved
  explicitly (random maps, objectives and partitions).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_soundness import claims_of, make_problem

from synth.check.certificate import Certificate, GameBDDs, bad_states, check_certificate
from synth.check.claims import CERTIFIED, EXHAUSTIVE
from synth.check.concretize import abstract_layers, game_bdds
from synth.check.policy import CheckOptions, check_problem
from synth.compile.encoding import Encoding
from synth.compile.relations import Relations, factors
from synth.model.generators import city_map
from synth.solve.explicit import ControllablePre, solve_problem

OBJECTIVES = ["always belief <= 1", "always belief <= 3", "always eventually belief <= 2",
              "always belief <= 6\nalways eventually belief <= 2",
              "always belief <= 4\nregion r = rect (0, 0) to (5, 5)\nalways eventually agent in r"]


class Compiled:
    """A problem's own game as BDDs, and dense matrices turned into BDDs on its states."""

    def __init__(self, problem) -> None:
        self.problem = problem
        self.game = problem.game
        self.rel = Relations(problem, Encoding.of(problem))
        self.fac = factors(problem, self.rel)
        self.g: GameBDDs = game_bdds(self.rel, self.fac)

    def bdd_of(self, X: np.ndarray):
        n_values = self.game.n_values
        return self.rel.state_set(np.arange(n_values), [X[:, v] for v in range(n_values)])

    def decode(self, state: dict) -> tuple[int, int]:
        """The (location, value) of a picked assignment."""
        enc = self.rel.enc

        def value(var) -> int:
            bits = [state[var.bit(j)] for j in reversed(range(var.nbits))]
            return var.lo + int("".join(map(str, bits)), 2)

        a = (value(enc.ar), value(enc.ac))
        t = (value(enc.tr), value(enc.tc))
        loc = int(np.flatnonzero((enc.agent_code == a).all(axis=1))[0])
        val = int(np.flatnonzero((enc.value_code == t).all(axis=1))[0])
        return loc, val


def labels(problem):
    """The safe set and the goal labels of the problem's objective, as IR matrices."""
    game = problem.game
    safe = game.p(problem.k) if problem.objective in ("G", "G+GF") else None
    goals = []
    if problem.objective in ("GF", "G+GF"):
        goals.append(game.p(int(problem.k_live)))
    for g in problem.goals:
        goals.append(np.repeat(g.mask[:, None], game.n_values, axis=1))
    return safe, goals


def oracle(problem, W: np.ndarray, layers: list[list[np.ndarray]]) -> bool:
    """The certificate's conditions in the IR's terms, with the explicit CPre: safe(next) is
    in rho_s, so the system's target sets are intersected with the safe set."""
    game = problem.game
    cpre = ControllablePre(game)
    safe, goals = labels(problem)
    ok = np.ones_like(W) if safe is None else safe
    if not (W <= ok).all() or not (W <= cpre(W & ok)).all():
        return False
    for goal, ls in zip(goals, layers, strict=True):
        below = np.zeros_like(W)
        for layer in ls:
            if not (layer <= cpre(((goal & W) | below) & ok)).all():
                return False
            below = below | layer
        if not (W <= below).all():
            return False
    return all(W[game.init_agent, v] for v in game.init_values)


def certificate_of(c: Compiled, W: np.ndarray, layers: list[list[np.ndarray]]) -> Certificate:
    safe, _ = labels(c.problem)
    return Certificate(c.bdd_of(W), safe=None if safe is None else c.bdd_of(safe),
                       layers=[[c.bdd_of(x) for x in ls] for ls in layers])


def mutants(problem, W: np.ndarray, layers: list[list[np.ndarray]], rng: np.random.Generator):
    """(name, W', layers') mutants of a certificate."""
    game = problem.game
    win, lose = np.argwhere(W), np.argwhere(~W)
    out = []
    for _ in range(3):
        if len(lose):
            a, v = lose[rng.integers(len(lose))]
            W2 = W.copy()
            W2[a, v] = True
            out.append(("state added", W2, [[x | W2 if i == len(ls) - 1 else x
                                             for i, x in enumerate(ls)] for ls in layers]))
        if len(win):
            a, v = win[rng.integers(len(win))]
            W2 = W.copy()
            W2[a, v] = False
            out.append(("state dropped", W2, [[x & W2 for x in ls] for ls in layers]))
    for j, ls in enumerate(layers):
        for r in range(1, len(ls)):
            new = np.argwhere(ls[r] & ~ls[r - 1])
            if len(new):
                a, v = new[rng.integers(len(new))]
                shifted = [x.copy() for x in ls]
                shifted[r - 1][a, v] = True  # ranked one lower than it is
                out.append(("layer off by one", W, layers[:j] + [shifted] + layers[j + 1:]))
    v0 = int(game.init_values[0])
    if W[game.init_agent, v0]:
        W2 = W.copy()
        W2[game.init_agent, v0] = False
        out.append(("initial state dropped", W2, [[x & W2 for x in ls] for ls in layers]))
    return out


REJECTED: list[str] = []


@settings(max_examples=14, deadline=None)
@given(st.integers(0, 60), st.sampled_from(OBJECTIVES), st.sampled_from(["one", "grid 2 x 2"]))
def test_the_checker_accepts_w_and_rejects_exactly_the_broken_mutants(seed, objective, part):
    problem = make_problem(city_map(12, seed=seed), block=2, va=1, objective=objective,
                           partition=part, target="anywhere")
    sol = solve_problem(problem)
    W = np.asarray(sol.winning, dtype=bool)
    _, goals = labels(problem)
    layers = [abstract_layers(problem.game, W, g) for g in goals]
    c = Compiled(problem)
    initial = "realizable" if sol.realizable else "none"
    chk = check_certificate(c.g, certificate_of(c, W, layers), initial=initial)
    assert chk.held, chk
    assert oracle(problem, W, layers) is sol.realizable or initial == "none"
    rng = np.random.default_rng(seed)
    for name, W2, layers2 in mutants(problem, W, layers, rng):
        cert = certificate_of(c, W2, layers2)
        got = check_certificate(c.g, cert, initial="realizable").held
        want = oracle(problem, W2, layers2)
        assert got is want, (name, got, want)
        if not got:
            REJECTED.append(name)


def test_at_least_thirty_mutants_were_rejected():
    """Runs after the property above (file order): its rejected mutants, by kind."""
    if not REJECTED:
        pytest.skip("the mutation property did not run first")
    assert len(REJECTED) >= 30, REJECTED
    assert {"state added", "state dropped", "layer off by one"} <= set(REJECTED)


def test_a_failure_names_a_state_and_the_move_that_breaks_it():
    problem = make_problem(city_map(12, seed=3), block=2, va=1, objective="always belief <= 1",
                           target="anywhere")
    sol = solve_problem(problem)
    W = np.asarray(sol.winning, dtype=bool)
    c = Compiled(problem)
    safe = problem.game.p(problem.k)
    cpre = ControllablePre(problem.game)
    # a safe losing state that is not in CPre(W): adding it breaks the inductive condition
    cand = np.argwhere(safe & ~W & ~cpre(W))
    assert len(cand)
    a, v = cand[0]
    W2 = W.copy()
    W2[a, v] = True
    chk = check_certificate(c.g, certificate_of(c, W2, []), initial="none")
    assert not chk.held and chk.failed == "W within cpre(W)"
    loc, val = c.decode(chk.state)
    assert W2[loc, val] and not cpre(W2 & safe)[loc, val]
    # the move: a value the target can force after which no agent move stays in W2
    move = {k[:-1]: x for k, x in chk.move.items()}
    enc = c.rel.enc
    t = tuple(enc_value(move, var) for var in (enc.tr, enc.tc))
    nxt = int(np.flatnonzero((enc.value_code == t).all(axis=1))[0])
    assert nxt in problem.game.env_successors(loc, val)
    succ = problem.game.agent_successors(loc)
    assert not (W2[succ, nxt] & safe[succ, nxt]).any()
    # bad_states is the complement of cpre inside the set
    bad = bad_states(c.g, c.g.primed(c.bdd_of(W2)), c.bdd_of(W2))
    assert bad == c.bdd_of(W2 & ~cpre(W2 & safe))


def enc_value(assignment: dict, var) -> int:
    bits = [assignment[var.bit(j)] for j in reversed(range(var.nbits))]
    return var.lo + int("".join(map(str, bits)), 2)


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 40), st.sampled_from([2, 3]), st.integers(1, 2), st.sampled_from(OBJECTIVES),
       st.sampled_from(["one", "grid 2 x 2"]))
def test_the_pulled_back_certificate_agrees_with_the_solved_concrete_game(seed, block, va,
                                                                         objective, partition):
    problem = make_problem(city_map(12, seed=seed), block=block, va=va, objective=objective,
                           partition=partition, target="anywhere")
    out = check_problem(problem, CheckOptions(plays=0, cross_check="concrete"))
    claims = claims_of(out)
    soundness = [n for n in claims if n.startswith("abstraction soundness")
                 and "cross-check" not in n]
    assert soundness
    for name in soundness:
        c = claims[name]
        if c["status"] == EXHAUSTIVE:  # an empty abstract W: nothing to pull back
            assert c["winning_pairs"] == 0
            continue
        assert c["status"] == CERTIFIED and c["held"], c
        cross = claims[f"{name} (cross-check: concrete game solved)"]
        assert cross["status"] == EXHAUSTIVE and cross["held"] and cross["violations"] == 0
        assert c["states"] == cross["certified"]  # C is exactly the related states
    assert out["sound"] is True


def test_an_abstract_game_over_the_explicit_limit_gets_an_answer(monkeypatch):
    """Above the explicit solver's limit the abstract W is the native solver's (symbolic): the
    check answers (claims not checked, with reasons) instead of a traceback, and the backend it
    could not compare is not counted as agreeing."""
    import synth.check.agreement as agreement

    problem = make_problem(city_map(12, seed=1), block=2, va=1, target="anywhere")
    monkeypatch.setattr(agreement, "EXPLICIT_LIMIT", 10)
    out = check_problem(problem, CheckOptions(plays=2, steps=5))
    claims = claims_of(out)
    g = claims["abstraction soundness: G p_1"]
    assert g["status"] == "not checked" and "symbolic" in g["reason"]
    assert out["sound"] is None and out["backends_agree"] is None


def test_a_saved_certificate_is_re_checked_and_a_tampered_one_fails(tmp_path, capsys):
    """``synth check --out DIR`` saves the certificates that held; ``--verify DIR`` re-checks
    them without solving (exit 0); a W file replaced by a larger set fails (exit 1, the broken
    condition named); a spec edited since is refused (exit 2)."""
    import hashlib
    import json
    import shutil

    from synth.cli import main
    from synth.slugs.dddmp import load_dddmp

    problem = make_problem(city_map(12, seed=1), block=2, va=1, objective="always belief <= 3",
                           target="anywhere")  # an abstract W that is not empty
    spec = problem.spec.source.file
    out = tmp_path / "out"
    assert main(["check", spec, "-o", str(out), "--plays", "0"]) == 0
    capsys.readouterr()
    manifest = json.loads((out / "certificate" / "manifest.json").read_text())
    entry = manifest["certificates"][0]
    assert entry["objective"] == "G p_3" and entry["winning"].endswith(".dddmp")
    assert main(["check", "--verify", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["verified"] is True and got["claims"][0]["held"] is True
    # tampered: W is every state
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    w_file = bad / "certificate" / entry["winning"]
    b, root, _ = load_dddmp(w_file)
    w_file.unlink()
    bigger = root
    for v in sorted(b.vars):
        bigger |= b.var(v)  # far more states than W
    b.dump(str(w_file), [bigger])
    assert main(["check", "--verify", str(bad), "--json"]) == 2  # its digest is not the saved one
    assert "changed since it was saved" in capsys.readouterr().err
    m = json.loads((bad / "certificate" / "manifest.json").read_text())  # a consistent forgery
    m["certificates"][0]["sha256"][entry["winning"]] = hashlib.sha256(
        w_file.read_bytes()).hexdigest()
    (bad / "certificate" / "manifest.json").write_text(json.dumps(m))
    assert main(["check", "--verify", str(bad), "--json"]) == 1
    got = json.loads(capsys.readouterr().out)
    assert got["verified"] is False and got["claims"][0]["failed"]
    # the spec changed since
    with open(spec, "a") as fh:
        fh.write("\n# edited\n")
    assert main(["check", "--verify", str(out)]) == 2
    assert "the spec changed" in capsys.readouterr().err


def test_the_concrete_relations_are_cached_by_content(tmp_path, monkeypatch):
    """A second check of the same game loads the concrete relations from the cache (the same
    BDDs: the same certified claims); another map is another key; a damaged entry is rebuilt."""
    from synth.check.concretize import ConcreteBDDs, relations_key
    from synth.check.policy import _Context
    from synth.check.soundness import concrete_arena, concrete_counterpart

    monkeypatch.setenv("SYNTH_CACHE", str(tmp_path / "cache"))
    problem = make_problem(city_map(12, seed=1), block=2, va=1, target="anywhere")
    first = check_problem(problem, CheckOptions(plays=0))
    entries = list((tmp_path / "cache").glob("relations-*"))
    assert len(entries) == 1 and (entries[0] / "index.json").exists()
    second = check_problem(problem, CheckOptions(plays=0))
    strip = [{k: v for k, v in c.items() if "seconds" not in k} for c in first["claims"]]
    assert strip == [{k: v for k, v in c.items() if "seconds" not in k}
                     for c in second["claims"]]

    def bdds(p):
        ctx = _Context(p, None, CheckOptions(), lambda m: None, None)
        arena = concrete_arena(p.grid, p.block, 1, 1, p.visibility)
        conc = concrete_counterpart(p.grid, p.game, arena)
        return ConcreteBDDs(p, conc, arena, {}), ctx

    b, _ = bdds(problem)
    assert b.base.from_cache is True
    other = make_problem(city_map(12, seed=2), block=2, va=1, target="anywhere")
    assert relations_key(b.rel.problem) != relations_key(bdds(other)[0].rel.problem)
    for f in entries[0].glob("*.dddmp"):
        f.write_text("damaged")
    rebuilt, _ = bdds(problem)  # checked by digest before loading: rebuilt, no crash
    assert getattr(rebuilt.base, "from_cache", False) is False
    assert bdds(problem)[0].base.from_cache is True  # and written again


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 40), st.sampled_from(OBJECTIVES))
def test_the_native_w_is_certified_and_a_wrong_one_is_not(seed, objective):
    """The native solver's W passes its certificate on random maps and objectives; with one
    losing state added (where one exists outside cpre) it fails, naming a state."""
    import dataclasses

    from synth.check.agreement import solve_all
    from synth.check.solver_certificate import native_certificate_claim
    from synth.solve.slugs_backend import NATIVE_BINARY

    if not NATIVE_BINARY.exists():
        pytest.skip("native solver not built")
    problem = make_problem(city_map(12, seed=seed), block=2, va=1, objective=objective,
                           target="anywhere")
    results: dict = {}
    sol, _ = solve_all(problem, None, results=results)
    res = results["native"]
    claim = native_certificate_claim(problem, res)
    assert claim.status == CERTIFIED and claim.held, claim
    W = np.asarray(sol.winning, dtype=bool)
    safe, _ = labels(problem)
    cpre = ControllablePre(problem.game)
    outside = (~W) & (safe if safe is not None else True) & ~cpre(W)
    if not outside.any():
        return
    a, v = np.argwhere(outside)[0]
    region = res.region
    # the extra state, built in the solver's own manager
    from synth.compile.encoding import Encoding
    from synth.compile.relations import Relations

    rel = Relations(problem, Encoding.of(problem), region.bdd)
    one = np.zeros_like(W)
    one[a, v] = True
    bigger = region.f | rel.state_set(np.arange(W.shape[1]), [one[:, j] for j in
                                                               range(W.shape[1])])
    wrong = dataclasses.replace(res, region=type(region)(region.bdd, bigger, region.codes,
                                                         region.valid))
    bad = native_certificate_claim(problem, wrong)
    assert bad.held is False and bad.counter_play["state"], bad


def test_a_fine_map_over_the_memory_budget_is_not_checked_before_anything_is_built(
        monkeypatch):
    """The rules say "not checked" with the memory they would need when the fine arena's dense
    visibility is over the budget, and the soundness claims go to the methods that need no
    fine arena (here none: no plays); the fine arena is never built."""
    import synth.check.soundness as soundness

    problem = make_problem(city_map(12, seed=1), block=2, va=1, target="anywhere")

    def fail(*args, **kw):
        raise AssertionError("the fine arena was built")

    monkeypatch.setattr(soundness, "concrete_arena", fail)
    out = check_problem(problem, CheckOptions(plays=0, memory_gib=1e-6))
    rest = [c for c in out["claims"] if not c["claim"].startswith(("backend", "winning region"))]
    assert rest and all(c["status"] == "not checked" and "GiB" in c["reason"] for c in rest)
    assert out["sound"] is None


def test_old_relation_entries_are_pruned(tmp_path):
    """Only the most recently used relation entries stay in the cache."""
    import os

    from synth.check.concretize import prune_relations

    for i in range(5):
        d = tmp_path / f"relations-{i}"
        d.mkdir()
        os.utime(d, (1000 + i, 1000 + i))
    (tmp_path / "arena-x.npz").write_bytes(b"")
    prune_relations(tmp_path, keep=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arena-x.npz", "relations-3",
                                                         "relations-4"]


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 40), st.sampled_from(OBJECTIVES))
def test_the_objective_on_a_cached_base_is_the_compilers_conjunction(seed, objective):
    """with_objective(factors(labels=[])) has, section by section, the conjunction of
    factors(): the native certificate of a large game may take its base from the cache."""
    from synth.compile.encoding import Encoding
    from synth.compile.relations import Relations, factors, with_objective

    problem = make_problem(city_map(12, seed=seed), block=2, va=1, objective=objective,
                           target="anywhere")
    rel = Relations(problem, Encoding.of(problem))
    whole = factors(problem, rel)
    mixed = with_objective(problem, rel, factors(problem, rel, labels=[]))
    for name, lines in whole.sections().items():
        a, b = rel.bdd.true, rel.bdd.true
        for _, f in lines:
            a &= f
        for _, f in mixed.sections()[name]:
            b &= f
        assert a == b, name
        assert len(lines) == len(mixed.sections()[name]), name


def test_a_large_games_native_certificate_reads_its_base_from_the_cache(tmp_path,
                                                                         monkeypatch):
    """Above CACHED_FROM_STATES the relations with no objective come from the cache: the
    first certificate writes them, the second reads them, both hold."""
    from synth.check import solver_certificate
    from synth.check.agreement import solve_all
    from synth.solve.slugs_backend import NATIVE_BINARY

    if not NATIVE_BINARY.exists():
        pytest.skip("native solver not built")
    monkeypatch.setenv("SYNTH_CACHE", str(tmp_path))
    monkeypatch.setattr(solver_certificate, "CACHED_FROM_STATES", 0)
    problem = make_problem(city_map(12, seed=3), block=2, va=1, objective="always belief <= 1",
                           target="anywhere")
    results: dict = {}
    solve_all(problem, None, results=results)
    first = solver_certificate.native_certificate_claim(problem, results["native"])
    assert list(tmp_path.glob("relations-*"))
    second = solver_certificate.native_certificate_claim(problem, results["native"])
    assert first.status == second.status == CERTIFIED and first.held and second.held
