"""The learned visibility gain of paper section V-C: a U-Net g_theta approximating the normalized
exact gain of eq. 1.  ``from gain_model import GainModel, exact_gain``.

``exact_gain`` is re-exported from :mod:`synth.model.gain` (the gain is visibility arithmetic and
lives with the model, DESIGN.md section 8); this package builds on it.
"""

from synth.model.gain import GainField, exact_gain, receding_gain, visibility_counts

__all__ = ["GainField", "GainModel", "exact_gain", "receding_gain", "visibility_counts"]


def __getattr__(name: str):  # torch is imported only when the CNN is used
    if name == "GainModel":
        from .model import GainModel

        return GainModel
    raise AttributeError(name)
