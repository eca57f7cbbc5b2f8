"""Seeded procedural map generators (deterministic for a given seed and size).

* :func:`city_map`: city-like maps resembling aerial building footprints: a street grid of varied
  block sizes (main avenues wider), each block filled with one or more rectangular buildings of
  varied size with gaps between them; occasional open squares (parks).
* :func:`rooms_map`: rooms and corridors: a recursive split of the area into rooms with walls one
  cell thick and doors.
* :func:`clutter_map`: random clutter: independent obstacle cells with a given density plus small
  random rectangles.
* :func:`oblique_city_map`: the city of :func:`city_map` turned by an angle (default: random in
  [0, 90) degrees), so streets and footprints run at every orientation, as in aerial maps whose
  grid is not aligned with the streets (the authors' Chicago crops run at about 45 degrees).
* :func:`caves_map`: caves: random fill smoothed by a cellular automaton (the 4-5 rule), organic
  walls of every orientation and no straight streets; the gain model's held-out family.

Every generator returns a :class:`~synth.model.grid.GridMap` whose free space is one connected
component (smaller components are filled in as obstacles), so every free cell is reachable.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from synth.model.grid import GridMap


def largest_component(free: np.ndarray) -> np.ndarray:
    """Keep only the largest 4-connected free component."""
    labels, n = ndimage.label(free)
    if n <= 1:
        return free.copy()
    sizes = ndimage.sum(free, labels, index=np.arange(1, n + 1))
    return labels == (1 + int(np.argmax(sizes)))


def city_map(height: int, width: int | None = None, seed: int = 0, scale: float = 1.0) -> GridMap:
    """A city-like map: streets between blocks of buildings of varied sizes.

    ``scale`` multiplies the typical block size (1.0: blocks of about 10-24 cells at 128x128).
    """
    width = width or height
    rng = np.random.default_rng(seed)
    free = np.zeros((height, width), dtype=bool)
    unit = max(1.0, min(height, width) / 128.0) * scale

    def cuts(length: int) -> list[tuple[int, int]]:
        """Street positions along one axis: list of (start, street width)."""
        pos, out = 0, []
        while pos < length:
            street = int(rng.choice([1, 2, 2, 3, 4]) * unit) or 1
            out.append((pos, street))
            pos += street + int(rng.integers(int(8 * unit) + 2, int(22 * unit) + 4))
        return out

    rows, cols = cuts(height), cuts(width)
    for r0, rw in rows:
        free[r0 : r0 + rw, :] = True
    for c0, cw in cols:
        free[:, c0 : c0 + cw] = True
    # fill each block with buildings, separated by alleys; some blocks are open squares
    c_edges = [c0 + cw for c0, cw in cols] + [width]
    r_starts = [r + rw for r, rw in rows]
    for i, br0 in enumerate(r_starts):
        br1 = rows[i + 1][0] if i + 1 < len(rows) else height
        for j, bc0 in enumerate(c_edges[:-1]):
            bc1 = cols[j + 1][0] if j + 1 < len(cols) else width
            if br1 <= br0 or bc1 <= bc0:
                continue
            if rng.random() < 0.08:  # park / square
                free[br0:br1, bc0:bc1] = True
                continue
            _fill_block(free, rng, br0, br1, bc0, bc1)
    free = largest_component(free)
    return GridMap(free, name=f"city_{height}x{width}_s{seed}")


def _fill_block(
    free: np.ndarray, rng: np.random.Generator, r0: int, r1: int, c0: int, c1: int
) -> None:
    """Split a block into 1-4 buildings with alleys; buildings are obstacles, alleys free."""
    h, w = r1 - r0, c1 - c0
    # optional setback from the street
    if h > 6 and w > 6 and rng.random() < 0.5:
        free[r0:r1, c0:c1] = True
        r0, r1, c0, c1 = r0 + 1, r1 - 1, c0 + 1, c1 - 1
        h, w = r1 - r0, c1 - c0
    if h > 8 and rng.random() < 0.5:  # split horizontally by an alley
        m = r0 + int(rng.integers(h // 3, 2 * h // 3 + 1))
        free[m : m + 1, c0:c1] = True
        _fill_block_simple(free, rng, r0, m, c0, c1)
        _fill_block_simple(free, rng, m + 1, r1, c0, c1)
    elif w > 8 and rng.random() < 0.5:
        m = c0 + int(rng.integers(w // 3, 2 * w // 3 + 1))
        free[r0:r1, m : m + 1] = True
        _fill_block_simple(free, rng, r0, r1, c0, m)
        _fill_block_simple(free, rng, r0, r1, m + 1, c1)
    else:
        _fill_block_simple(free, rng, r0, r1, c0, c1)


def _fill_block_simple(
    free: np.ndarray, rng: np.random.Generator, r0: int, r1: int, c0: int, c1: int
) -> None:
    if r1 <= r0 or c1 <= c0:
        return
    free[r0:r1, c0:c1] = False
    # an L-shaped or notched footprint now and then
    h, w = r1 - r0, c1 - c0
    if h > 4 and w > 4 and rng.random() < 0.35:
        nh, nw = int(rng.integers(1, h // 2 + 1)), int(rng.integers(1, w // 2 + 1))
        corner = rng.integers(4)
        rs = slice(r0, r0 + nh) if corner < 2 else slice(r1 - nh, r1)
        cs = slice(c0, c0 + nw) if corner % 2 == 0 else slice(c1 - nw, c1)
        free[rs, cs] = True


def rooms_map(height: int, width: int | None = None, seed: int = 0, min_room: int = 5) -> GridMap:
    """Rooms and corridors: recursive division with one-cell walls and doors."""
    width = width or height
    rng = np.random.default_rng(seed)
    free = np.ones((height, width), dtype=bool)
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False

    def divide(r0: int, r1: int, c0: int, c1: int) -> None:
        h, w = r1 - r0, c1 - c0
        if h < 2 * min_room + 1 and w < 2 * min_room + 1:
            return
        horizontal = h > w if h != w else bool(rng.random() < 0.5)
        if horizontal and h >= 2 * min_room + 1:
            m = int(rng.integers(r0 + min_room, r1 - min_room))
            free[m, c0:c1] = False
            door = int(rng.integers(c0, c1))
            width_door = int(rng.integers(1, 3))
            free[m, door : door + width_door] = True
            divide(r0, m, c0, c1)
            divide(m + 1, r1, c0, c1)
        elif w >= 2 * min_room + 1:
            m = int(rng.integers(c0 + min_room, c1 - min_room))
            free[r0:r1, m] = False
            door = int(rng.integers(r0, r1))
            width_door = int(rng.integers(1, 3))
            free[door : door + width_door, m] = True
            divide(r0, r1, c0, m)
            divide(r0, r1, m + 1, c1)

    divide(1, height - 1, 1, width - 1)
    free = largest_component(free)
    return GridMap(free, name=f"rooms_{height}x{width}_s{seed}")


def clutter_map(
    height: int, width: int | None = None, seed: int = 0, density: float = 0.15
) -> GridMap:
    """Random clutter: obstacle cells with probability ``density`` plus a few small rectangles."""
    width = width or height
    rng = np.random.default_rng(seed)
    free = rng.random((height, width)) >= density
    for _ in range(max(1, height * width // 400)):
        h, w = int(rng.integers(1, 5)), int(rng.integers(1, 5))
        r, c = int(rng.integers(0, height)), int(rng.integers(0, width))
        free[r : r + h, c : c + w] = False
    if not free.any():
        free[height // 2, width // 2] = True
    free = largest_component(free)
    return GridMap(free, name=f"clutter_{height}x{width}_s{seed}")


def caves_map(
    height: int, width: int | None = None, seed: int = 0, fill: float = 0.45, iterations: int = 4
) -> GridMap:
    """Caves: each cell is rock with probability ``fill``; then ``iterations`` times every cell
    becomes rock iff at least 5 of the 9 cells of its 3x3 neighbourhood are rock (cells outside
    the map count as rock)."""
    width = width or height
    rng = np.random.default_rng(seed)
    rock = rng.random((height, width)) < fill
    for _ in range(iterations):
        n = ndimage.uniform_filter(rock.astype(np.float64), size=3, mode="constant", cval=1.0) * 9
        rock = n >= 4.5
    free = ~rock
    if not free.any():
        free[height // 2, width // 2] = True
    free = largest_component(free)
    return GridMap(free, name=f"caves_{height}x{width}_s{seed}")


def oblique_city_map(
    height: int, width: int | None = None, seed: int = 0, scale: float = 1.0,
    angle: float | None = None,
) -> GridMap:
    """A city turned by ``angle`` degrees (random in [0, 90) if None, drawn from ``seed``).

    A :func:`city_map` large enough to cover the turned window (side ``ceil(sqrt(2) max(h, w))``)
    is rotated about its centre with nearest-neighbour sampling (``scipy.ndimage.rotate``,
    ``order=0``), and the centre ``height x width`` window is kept."""
    width = width or height
    rng = np.random.default_rng([seed, 3])
    theta = float(rng.uniform(0.0, 90.0)) if angle is None else float(angle)
    side = int(np.ceil(np.sqrt(2.0) * max(height, width))) + 2
    # city_map's blocks grow with its side: keep them at the size of a height x width city
    unit_scale = max(1.0, min(height, width) / 128.0) / max(1.0, side / 128.0)
    big = city_map(side, seed=seed, scale=scale * unit_scale).free
    turned = ndimage.rotate(big.astype(np.uint8), theta, reshape=False, order=0, cval=0) > 0
    r0, c0 = (side - height) // 2, (side - width) // 2
    free = turned[r0 : r0 + height, c0 : c0 + width]
    if not free.any():
        free[height // 2, width // 2] = True
    free = largest_component(free)
    return GridMap(free, name=f"oblique_{height}x{width}_s{seed}")


GENERATORS = {"city": city_map, "rooms": rooms_map, "clutter": clutter_map,
              "oblique": oblique_city_map, "caves": caves_map}


def generate(family: str, height: int, width: int | None = None, seed: int = 0) -> GridMap:
    """Generate a map of a named family (the keys of :data:`GENERATORS`)."""
    return GENERATORS[family](height, width, seed=seed)


def arena_map(size: int = 128, block: int = 4, seed: int = 7, n_buildings: int = 14) -> GridMap:
    """An arena modelled on the paper's Fig. 1: a few large buildings in open streets and squares.

    Buildings are rectangles aligned to ``block`` x ``block`` blocks (so the block abstraction of
    paper section VI loses no free space), 2 to 6 blocks on a side, kept at least two blocks apart
    so that streets are wide.  ``size`` should be a multiple of ``block``.
    """
    rng = np.random.default_rng(seed)
    nb = size // block
    occ = np.zeros((nb, nb), dtype=bool)
    placed, tries = 0, 0
    while placed < n_buildings and tries < 5000:
        tries += 1
        h, w = int(rng.integers(2, 7)), int(rng.integers(2, 7))
        r, c = int(rng.integers(1, nb - h)), int(rng.integers(1, nb - w))
        if occ[max(0, r - 2) : r + h + 2, max(0, c - 2) : c + w + 2].any():
            continue
        occ[r : r + h, c : c + w] = True
        placed += 1
    free = ~np.kron(occ, np.ones((block, block), dtype=bool))
    return GridMap(largest_component(free), name=f"arena_{size}_s{seed}")
