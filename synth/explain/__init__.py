"""Why a surveillance spec is unrealizable, on the map (``synth explain``, docs/explanation.md).

``explain(problem, out_dir, log, budget) -> Explanation`` (:mod:`synth.explain.explanation`) is the
entry point; ``Explanation.to_json()`` is the command's JSON and ``Explanation.markdown()`` the
report's section.
"""

from synth.explain.explanation import DEFAULT_BUDGET, Explanation, explain

__all__ = ["DEFAULT_BUDGET", "Explanation", "explain"]
