"""The gain function handed to the planner: the one place where the CNN is wired in.

``synth`` never imports ``gain_model`` elsewhere (DESIGN.md section 8): the planner receives a
function ``gain(free, seen, candidates) -> grid``.
"""

from __future__ import annotations


def gain_function(kind: str, vantage_area: int):
    """exact | cnn | hybrid | auto, as ``(function, name used)``.  ``hybrid``: the CNN proposes
    vantage points among the candidates (R*), the exact gain at those few cells decides
    (``GainModel.refined``).  ``auto``: the exact gain up to 256^2 cells, above that the hybrid
    when weights exist, else exact."""
    from synth.model.gain import exact_gain

    def exact(free, seen, cand):
        return exact_gain(free, seen, cand)

    if kind == "exact" or (kind == "auto" and vantage_area <= 256 * 256):
        return exact, "exact"
    from gain_model import GainModel

    model = GainModel.load()
    if model.backend != "cnn":
        return exact, "exact (no CNN weights)"

    def cnn(free, seen, cand):
        return model.predict(free, seen)

    def hybrid(free, seen, cand):
        return model.refined(free, seen, cand)

    return (cnn, "cnn") if kind == "cnn" else (hybrid, "hybrid")
