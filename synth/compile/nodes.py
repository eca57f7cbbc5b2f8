"""Reduced ordered BDDs as numpy node tables, built from sparse relations.

A relation over a few integer variables is given by the *keys* of its true points: each key is
the concatenation of the variables' bits in the BDD variable order (top variable first, most
significant key bit).  :meth:`NodeTable.reduce` turns a sorted key set into a BDD bottom up, one
level (one key bit) at a time:

* at level j the live prefixes are ``key >> j``; a prefix with both extensions present gets the
  node ``(var_j, low, high)``, one with a single extension ``(var_j, child, FALSE)`` or
  ``(var_j, FALSE, child)``; where ``low = high`` no node is made (the variable does not matter);
* nodes are unique per ``(var, low, high)`` across the whole table (a hash table), so the result
  is the reduced ordered BDD of the relation, shared with everything else in the table.

The leaves need not be TRUE: ``reduce`` also takes one node id per key, which builds a function
whose lower variables are already built (for example a relation over (t', a) from the column
functions of every t' over a).  Nothing is ever enumerated beyond the relation's true points,
and the work is O(points x bits) in vectorised numpy, plus one dictionary lookup per distinct
node candidate.

Node ids: 0 is FALSE, 1 is TRUE; internal nodes follow, children before parents.  There are no
complemented edges.  :meth:`NodeTable.to_dd` copies a root into a dd.cudd manager (one ``ite``
per node) and :meth:`NodeTable.slugsin_line` writes it as one ``.slugsin`` formula (a ``$``
buffer with one element per node, DESIGN.md section 4).
"""

from __future__ import annotations

import numpy as np

FALSE, TRUE = 0, 1


class NodeTable:
    """A forest of reduced ordered BDDs over the variables ``names`` (in order, top first)."""

    def __init__(self, names: list[str]) -> None:
        self.names = list(names)
        self.level = {x: i for i, x in enumerate(self.names)}
        self.var: list[int] = [len(self.names), len(self.names)]  # leaves sit below all levels
        self.low: list[int] = [FALSE, TRUE]
        self.high: list[int] = [FALSE, TRUE]
        self._unique: dict[tuple[int, int, int], int] = {}

    def __len__(self) -> int:
        return len(self.var)

    def node(self, level: int, low: int, high: int) -> int:
        """The node ``ite(var_level, high, low)`` (``low`` itself when ``low == high``)."""
        if low == high:
            return low
        key = (level, low, high)
        i = self._unique.get(key)
        if i is None:
            i = self._unique[key] = len(self.var)
            self.var.append(level)
            self.low.append(low)
            self.high.append(high)
        return i

    def reduce(self, keys: np.ndarray, levels: list[int], leaves: np.ndarray | None = None
               ) -> int:
        """The root of the function that is ``leaves[i]`` (TRUE by default) on ``keys[i]`` and
        FALSE elsewhere.  ``keys``: unique, ascending uint64; bit ``len(levels) - 1 - p`` of a key
        is the variable at manager level ``levels[p]`` (``levels`` ascending: top first)."""
        if len(keys) == 0:
            return FALSE
        _, ids = self.reduce_low(keys, levels, leaves)
        return int(ids[0])

    def reduce_low(self, keys: np.ndarray, levels: list[int], leaves: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Reduce only the ``len(levels)`` lowest key bits (``levels``: their manager levels,
        top first): returns the distinct higher parts of the keys (ascending) and, for each,
        the root of its function of the low bits.  With as many levels as key bits this is
        :meth:`reduce` (one prefix, 0)."""
        if len(levels) and np.any(np.diff(levels) <= 0):
            raise ValueError("levels must be strictly ascending (top variable first)")
        keys = np.asarray(keys, dtype=np.uint64)
        ids = (np.full(len(keys), TRUE, dtype=np.int64) if leaves is None
               else np.asarray(leaves, dtype=np.int64).copy())
        pref = keys
        for p in range(len(levels) - 1, -1, -1):
            level = int(levels[p])
            bit = (pref & np.uint64(1)).astype(bool)
            parent = pref >> np.uint64(1)
            # pref is ascending and unique, so equal parents are adjacent, the 0-child first
            first = np.ones(len(parent), dtype=bool)
            first[1:] = parent[1:] != parent[:-1]
            starts = np.flatnonzero(first)
            n_par = len(starts)
            low = np.full(n_par, FALSE, dtype=np.int64)
            high = np.full(n_par, FALSE, dtype=np.int64)
            group = np.cumsum(first) - 1
            low[group[~bit]] = ids[~bit]
            high[group[bit]] = ids[bit]
            ids = self._nodes(level, low, high)
            pref = parent[starts]
        return pref, ids

    def _nodes(self, level: int, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """``node(level, low[i], high[i])`` for every i, one dictionary lookup per distinct
        pair."""
        out = low.copy()
        diff = np.flatnonzero(low != high)
        if len(diff) == 0:
            return out
        lo_d, hi_d = low[diff], high[diff]
        m = np.int64(max(int(lo_d.max()), int(hi_d.max())) + 1)
        uniq, inv = _unique(lo_d * m + hi_d, int(m) * int(m))
        lo_u, hi_u = np.divmod(uniq, m)
        node = self.node
        made = np.fromiter((node(level, lo, hi) for lo, hi in zip(lo_u.tolist(), hi_u.tolist(),
                                                                   strict=True)),
                           dtype=np.int64, count=len(uniq))
        out[diff] = made[inv.ravel()]
        return out

    # operations on roots ----------------------------------------------------------------------
    def size(self, root: int) -> int:
        """Internal nodes reachable from ``root``."""
        return len(self._reachable(root))

    def _reachable(self, root: int) -> list[int]:
        """Internal nodes below ``root``, children before parents."""
        seen: set[int] = set()
        order: list[int] = []
        stack = [(root, False)]
        while stack:
            u, done = stack.pop()
            if u <= TRUE:
                continue
            if done:
                order.append(u)
                continue
            if u in seen:
                continue
            seen.add(u)
            stack.append((u, True))
            stack.append((self.high[u], False))
            stack.append((self.low[u], False))
        return order

    def to_dd(self, bdd, root: int, cache: dict[int, object] | None = None):
        """``root`` as a dd.cudd function of ``bdd`` (whose variables include ``names``)."""
        memo = cache if cache is not None else {}
        memo.setdefault(FALSE, bdd.false)
        memo.setdefault(TRUE, bdd.true)
        for u in self._reachable(root):
            if u not in memo:
                memo[u] = bdd.ite(bdd.var(self.names[self.var[u]]), memo[self.high[u]],
                                  memo[self.low[u]])
        return memo[root]

    def slugsin_line(self, root: int) -> str:
        """``root`` as one ``.slugsin`` formula: element i of a ``$`` buffer per node,
        ``| & x h & ! x l`` with the cheaper forms where a child is a constant."""
        if root == TRUE:
            return "1"
        if root == FALSE:
            return "0"
        order = self._reachable(root)
        index = {u: i for i, u in enumerate(order)}

        def ref(u: int) -> str:
            return "1" if u == TRUE else "0" if u == FALSE else f"? {index[u]}"

        elements = []
        for u in order:
            x = self.names[self.var[u]]
            lo, hi = self.low[u], self.high[u]
            if hi == TRUE and lo == FALSE:
                elements.append(x)
            elif hi == FALSE and lo == TRUE:
                elements.append(f"! {x}")
            elif hi == TRUE:
                elements.append(f"| {x} {ref(lo)}")
            elif lo == FALSE:
                elements.append(f"& {x} {ref(hi)}")
            elif hi == FALSE:
                elements.append(f"& ! {x} {ref(lo)}")
            elif lo == TRUE:
                elements.append(f"| ! {x} {ref(hi)}")
            else:
                elements.append(f"| & {x} {ref(hi)} & ! {x} {ref(lo)}")
        return f"$ {len(elements)} " + " ".join(elements)


def _unique(keys: np.ndarray, space: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)``, by a presence table when the key space is small
    against the keys (the lower levels of a BDD, where the arrays are longest): the table costs
    O(space), the sort O(n log n), so a few keys in a large space are sorted."""
    if space <= max(1 << 16, 16 * len(keys)):
        present = np.zeros(space, dtype=bool)
        present[keys] = True
        uniq = np.flatnonzero(present)
        rank = np.cumsum(present) - 1
        return uniq, rank[keys]
    return np.unique(keys, return_inverse=True)


def keys_of(codes: list[np.ndarray], widths: list[int], positions: list[list[int]]) -> np.ndarray:
    """Keys of points given per variable: ``codes[g][i]`` is variable g's value at point i, of
    ``widths[g]`` bits; ``positions[g][j]`` is where bit j (least significant first) of variable
    g goes in the key, counted from the most significant key bit (0 = top)."""
    total = sum(widths)
    key = np.zeros(len(codes[0]) if codes else 0, dtype=np.uint64)
    for code, width, pos in zip(codes, widths, positions, strict=True):
        c = np.asarray(code, dtype=np.uint64)
        for j in range(width):
            shift = np.uint64(total - 1 - pos[j])
            key |= ((c >> np.uint64(j)) & np.uint64(1)) << shift
    return key
