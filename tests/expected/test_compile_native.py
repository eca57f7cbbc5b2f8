"""The native solver on our compiled files: its W equals the explicit W through the documented
relation W_native = CPre(W_explicit) (valid encodings), W_native & S = W_explicit, same verdict.

Also the paper's case study end to end: realizable, about 55k winning states of 688k, a
.slugsin under 5 MB.  Skipped where tools/slugs/build/slugs has not been built.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles.lowering import cpre
from support import SPECS

from synth.compile import compile_problem, load_problem
from synth.compile.encoding import Encoding
from synth.slugs.decode import Codes, decode_winning
from synth.slugs.structured import translate_structured
from synth.solve.explicit import solve_problem
from synth.solve.slugs_backend import NATIVE_BINARY, solve_slugsin

needs_native = pytest.mark.skipif(not NATIVE_BINARY.exists(),
                                  reason=f"native solver not built ({NATIVE_BINARY}); "
                                         "run `make -C tools/slugs`")


def _native_w(problem, text: str, tmp_path, name: str):
    path = tmp_path / f"{name}.slugsin"
    path.write_text(text)
    return solve_slugsin(path, backend="native")


def _check(problem, res, sol) -> None:
    """W of the native solver on states equals CPre(W_explicit), and W & S = W_explicit."""
    enc = Encoding.of(problem)
    codes = Codes(enc.agent, enc.target, enc.agent_code, enc.value_code)
    got = decode_winning(res.bdd, res.winning, codes)
    assert np.array_equal(got, cpre(problem.game, sol.winning))
    safe = problem.safety()
    if safe is not None:
        assert np.array_equal(got & safe, sol.winning)
    assert res.realizable == sol.realizable


@needs_native
@pytest.mark.parametrize("name", ["tiny_ring.surv", "tiny_room.surv", "tiny_corridor.surv",
                                  "city_blocks.surv"])
def test_native_w_on_compiled_file_equals_explicit_w(name: str, tmp_path) -> None:
    problem = load_problem(SPECS / name)
    compiled = compile_problem(problem)
    sol = solve_problem(problem)
    _check(problem, _native_w(problem, compiled.slugsin, tmp_path, "direct"), sol)
    structured = translate_structured(compiled.structured)
    _check(problem, _native_w(problem, structured, tmp_path, "structured"), sol)


@pytest.fixture(scope="module")
def case_study():
    problem = load_problem(SPECS / "case_study.surv")
    return problem, compile_problem(problem), solve_problem(problem)


@pytest.mark.slow
def test_case_study_explicit(case_study) -> None:
    problem, compiled, sol = case_study
    assert problem.arena.shape == (32, 32) and problem.game.n_regions == 1
    assert problem.k == 1 and problem.objective == "G" and problem.patrol_window == 5
    assert sol.realizable
    assert 50_000 <= sol.winning_states <= 60_000
    assert 680_000 <= problem.game.n_states <= 700_000
    assert len(compiled.slugsin.encode()) <= 5_000_000


@pytest.mark.slow
@needs_native
def test_case_study_native(case_study, tmp_path) -> None:
    problem, compiled, sol = case_study
    _check(problem, _native_w(problem, compiled.slugsin, tmp_path, "case_study"), sol)
