"""The symbolic soundness method (the concrete game solved by the native BDD solver) reaches the
explicit method's verdict and counts on random maps and objectives, so it inherits its teeth."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_soundness import claims_of, make_problem

import synth.check.policy as policy
from synth.check.claims import EXHAUSTIVE
from synth.check.policy import CheckOptions, check_problem
from synth.check.symbolic import symbolic_concrete_game
from synth.model.generators import city_map
from synth.solve.slugs_backend import NATIVE_BINARY

pytestmark = pytest.mark.skipif(not NATIVE_BINARY.exists(), reason="native solver not built")

OBJECTIVES = ["always belief <= 1", "always belief <= 3",
              "always eventually belief <= 2",
              "always belief <= 6\nalways eventually belief <= 2",
              "always belief <= 4\nregion r = rect (0, 0) to (5, 5)\nalways eventually agent in r"]


@settings(max_examples=8)
@given(st.integers(0, 40), st.sampled_from([2, 3]), st.integers(1, 2), st.sampled_from(OBJECTIVES),
       st.sampled_from(["one", "grid 2 x 2"]))
def test_symbolic_method_equals_the_explicit_one(seed, block, va, objective, partition):
    problem = make_problem(city_map(12, seed=seed), block=block, va=va, objective=objective,
                           partition=partition, target="anywhere")
    explicit = claims_of(check_problem(problem, CheckOptions(plays=0, certificate=False)))
    saved = policy.SOUNDNESS_METHODS
    policy.SOUNDNESS_METHODS = (symbolic_concrete_game,)
    try:
        symbolic = claims_of(check_problem(problem, CheckOptions(plays=0)))
    finally:
        policy.SOUNDNESS_METHODS = saved
    soundness = [c for c in explicit if c.startswith("abstraction soundness")]
    assert soundness and all(explicit[c].get("related_pairs") is not None for c in soundness)
    for name in soundness:
        e, s = explicit[name], symbolic[name]
        assert s["status"] == EXHAUSTIVE and "native" in s["method"]
        for key in ("held", "violations", "related_pairs", "winning_pairs", "conservatism",
                    "concrete_winning", "certified"):
            assert s.get(key) == e.get(key), (name, key, s.get(key), e.get(key))
