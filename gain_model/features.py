"""Network inputs and labels (paper section V-C; DESIGN.md section 2, "CNN").

Input channels, each a {0, 1} image of the map's shape:

0. ``free``: the obstacle map (1 = free cell of L);
1. ``seen``: the cumulative visible set Omega restricted to free cells;
2. ``shadow``: the shadow boundary B = (boundary of Omega) minus the obstacle boundary, as a band
   two cells wide: the free cells of Omega with an unseen free 8-neighbour, and the unseen free
   cells with a seen free 8-neighbour.  Boundaries against obstacles do not count.

Label: the normalized exact gain ``g / max_L g`` (all zero when nothing is left to see), in [0, 1].
Maps are padded to a multiple of 64 with obstacle cells (nothing free, nothing seen there).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

CHANNELS = ("free", "seen", "shadow")
MULTIPLE = 64
_EIGHT = np.ones((3, 3), dtype=bool)


def shadow_boundary(free: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The two-sided band between seen free cells and unseen free cells (8-neighbourhood)."""
    seen_free = free & seen
    unseen_free = free & ~seen
    near_unseen = ndimage.binary_dilation(unseen_free, structure=_EIGHT)
    near_seen = ndimage.binary_dilation(seen_free, structure=_EIGHT)
    return (seen_free & near_unseen) | (unseen_free & near_seen)


def input_stack(free: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The (3, H, W) float32 input of the network for one map and seen set."""
    seen_free = free & seen
    return np.stack([free, seen_free, shadow_boundary(free, seen)]).astype(np.float32)


def normalized_label(gain: np.ndarray) -> np.ndarray:
    """``g / max g`` as float32 (zeros when max g = 0)."""
    top = float(gain.max()) if gain.size else 0.0
    if top <= 0:
        return np.zeros(gain.shape, dtype=np.float32)
    return (gain / top).astype(np.float32)


def padded_shape(shape: tuple[int, int]) -> tuple[int, int]:
    h, w = shape
    return (-(-h // MULTIPLE) * MULTIPLE, -(-w // MULTIPLE) * MULTIPLE)


def pad(x: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Zero-pad the last two axes of ``x`` at the bottom and right to ``shape``."""
    ph, pw = shape[0] - x.shape[-2], shape[1] - x.shape[-1]
    widths = [(0, 0)] * (x.ndim - 2) + [(0, ph), (0, pw)]
    return np.pad(x, widths)
