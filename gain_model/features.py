"""Network inputs and labels (paper section V-C; DESIGN.md section 2, "CNN").

Input channels, images of the map's shape (:data:`KNOWN_CHANNELS`; a weights file names the ones
its network reads, in order):

0. ``free``: the obstacle map (1 = free cell of L);
1. ``seen``: the cumulative visible set Omega restricted to free cells;
2. ``shadow``: the shadow boundary B = (boundary of Omega) minus the obstacle boundary, as a band
   two cells wide: the free cells of Omega with an unseen free 8-neighbour, and the unseen free
   cells with a seen free 8-neighbour.  Boundaries against obstacles do not count.
3. ``rays`` (optional, DESIGN's "whatever else helps"): the *ray gain* r(l), the number of unseen
   free cells on the eight compass rays from l up to the first obstacle or the map's edge, divided
   by its maximum over the map (:func:`ray_gain`).  The rays are a part of the field of view V(l),
   so r(l) <= g(l) up to the visibility model's treatment of corners; it is exact long-range
   information the convolutions would otherwise have to assemble, and invariant under the
   symmetries of the square like g.  O(8 HW).

Label: the normalized exact gain ``g / max_L g`` (all zero when nothing is left to see), in [0, 1].
Maps are padded to a multiple of 64 with obstacle cells (nothing free, nothing seen there).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage

KNOWN_CHANNELS = ("free", "seen", "shadow", "rays")
CHANNELS = ("free", "seen", "shadow")  # what the shipped weights read (docs/gain-model.md)
MULTIPLE = 64
_EIGHT = np.ones((3, 3), dtype=bool)


def shadow_boundary(free: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The two-sided band between seen free cells and unseen free cells (8-neighbourhood)."""
    seen_free = free & seen
    unseen_free = free & ~seen
    near_unseen = ndimage.binary_dilation(unseen_free, structure=_EIGHT)
    near_seen = ndimage.binary_dilation(seen_free, structure=_EIGHT)
    return (seen_free & near_unseen) | (unseen_free & near_seen)


def _rays_down(free: np.ndarray, unseen: np.ndarray, steps: Sequence[int]) -> np.ndarray:
    """Sum over d in ``steps`` of the unseen cells on the ray (r, c) + t (1, d), t >= 1, before
    the first obstacle: the recurrence C(r, c) = free(r+1, c+d) (unseen(r+1, c+d) + C(r+1, c+d)),
    one vectorised row at a time from the bottom."""
    h, w = free.shape
    pf = np.zeros((h, w + 2), dtype=np.int32)
    pf[:, 1:-1] = free
    pu = np.zeros((h, w + 2), dtype=np.int32)
    pu[:, 1:-1] = unseen
    total = np.zeros((h, w), dtype=np.int32)
    below = np.zeros((len(steps), w + 2), dtype=np.int32)
    here = np.zeros_like(below)
    for r in range(h - 2, -1, -1):
        for i, d in enumerate(steps):
            s = slice(1 + d, w + 1 + d)
            np.add(pu[r + 1, s], below[i, s], out=here[i, 1:-1])
            here[i, 1:-1] *= pf[r + 1, s]
        total[r] = here[:, 1:-1].sum(axis=0)
        below, here = here, below
    return total


def ray_counts(free: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Unseen free cells on the eight compass rays from each free cell, up to the first obstacle
    (int32, zero off free cells)."""
    unseen = free & ~seen
    total = _rays_down(free, unseen, (-1, 0, 1))
    total += _rays_down(free[::-1], unseen[::-1], (-1, 0, 1))[::-1]
    ft, ut = np.ascontiguousarray(free.T), np.ascontiguousarray(unseen.T)
    total += _rays_down(ft, ut, (0,)).T
    total += _rays_down(ft[::-1], ut[::-1], (0,))[::-1].T
    return np.where(free, total, 0)


def ray_gain(free: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The ``rays`` channel: :func:`ray_counts` divided by its maximum (zeros if that is 0)."""
    return normalized_label(ray_counts(free, seen))


def check_channels(channels: Sequence[str]) -> tuple[str, ...]:
    """``channels`` as a tuple; a ValueError names an unknown or repeated one, or a set that does
    not start with the three basic channels."""
    channels = tuple(channels)
    unknown = [c for c in channels if c not in KNOWN_CHANNELS]
    if unknown or len(set(channels)) != len(channels) or channels[:3] != CHANNELS:
        raise ValueError(f"input channels {list(channels)}: must be {list(CHANNELS)} followed by "
                         f"any of {list(KNOWN_CHANNELS[3:])}, each once")
    return channels


def input_stack(free: np.ndarray, seen: np.ndarray,
                channels: Sequence[str] = CHANNELS) -> np.ndarray:
    """The (C, H, W) float32 input of the network for one map and seen set."""
    maps = {"free": lambda: free, "seen": lambda: free & seen,
            "shadow": lambda: shadow_boundary(free, seen), "rays": lambda: ray_gain(free, seen)}
    return np.stack([maps[c]() for c in channels]).astype(np.float32)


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
