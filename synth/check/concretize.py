"""The abstract winning region pulled back to the concrete game, as a certificate there.

Paper section VI's theorem (docs/semantics.md, "Spatial abstraction (paper VI) and its
soundness") says that every concrete state related to a winning abstract state wins.  Its proof
is a strategy: from (a, v) ~ (A, w) in W_psi the agent copies the abstract strategy.  So the
*concretization*

    C = { (a, v) : some (A, w) in W_psi has a in A and gamma(v) inside gamma_psi(w) }

is closed under that strategy, and is a certificate on the concrete game
(:mod:`synth.check.certificate`): C inside the concrete label, C inside cpre(C), and for a goal
the abstract layers pulled back the same way.  Checking it takes one controllable predecessor on
the concrete game's BDDs per layer, instead of the concrete game's whole fixpoint; if it holds,
every related concrete state wins (the soundness claim), without the concrete W.

The abstract layers of a goal G (the certificate's ranks) are computed here on the abstract
game's IR from its W: L^r = W and CPre((G and W) or L^(r-1)), until stable.  They need not be
trusted: the checker checks every pulled-back layer on the concrete game.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from dd import cudd

from synth.check.certificate import CertificateCheck, GameBDDs
from synth.check.soundness import ConcreteGame, relation
from synth.compile.relations import Factors, Relations, relations_key
from synth.model.game import BeliefGame


def game_bdds(rel: Relations, fac: Factors) -> GameBDDs:
    """The compiled game's sections as a :class:`GameBDDs` (the target's bits are the
    inputs, the agent's the outputs)."""
    def fs(lines: list) -> list[cudd.Function]:
        return [f for _, f in lines]

    return GameBDDs(rel.bdd, rel.enc.inputs, rel.enc.outputs, fs(fac.env_init), fs(fac.sys_init),
                    fs(fac.env_trans), fs(fac.sys_trans), [], fs(fac.sys_liveness))


def concretization(rel: Relations, abstract_game: BeliefGame, concrete: ConcreteGame,
                   sets: list[np.ndarray], R: np.ndarray | None = None) -> list[cudd.Function]:
    """For each (n_blocks, abstract n_values) boolean matrix X in ``sets``, the concrete states
    related to a state of X (module docstring), as a BDD over the concrete game's unprimed
    bits.  ``R`` is :func:`~synth.check.soundness.relation` (computed when not given)."""
    if R is None:
        R = relation(abstract_game, concrete)
    Rs = sp.csr_matrix(R.astype(np.float32))
    out = []
    for X in sets:
        # blocks_of_value[v, A]: some w related to v has (A, w) in X
        blocks_of_value = np.asarray((Rs @ np.asarray(X, dtype=np.float32).T) > 0)
        packed = np.packbits(blocks_of_value, axis=1)
        rows, group = np.unique(packed, axis=0, return_inverse=True)
        nb = blocks_of_value.shape[1]
        locations = [np.unpackbits(r)[:nb].astype(bool)[concrete.block_of] for r in rows]
        out.append(rel.state_set(group.ravel(), locations))
    return out


def abstract_layers(game: BeliefGame, winning: np.ndarray, goal: np.ndarray
                    ) -> list[np.ndarray]:
    """The layers of ``goal`` (an (n, n_values) label) inside ``winning``:
    L^r = W and CPre((goal and W) or L^(r-1)) from L^0 = empty, until stable (module
    docstring).  Raises ValueError when they do not cover W (W is not a GR(1) winning set)."""
    from synth.solve.explicit import ControllablePre

    cpre = ControllablePre(game)
    W = np.asarray(winning, dtype=bool)
    target = goal & W
    layers: list[np.ndarray] = []
    below = np.zeros_like(W)
    while True:
        nxt = W & cpre(target | below)
        if layers and (nxt == below).all():
            break
        layers.append(nxt)
        below = nxt
        if len(layers) > W.size + 1:  # cannot happen: the layers grow until stable
            raise RuntimeError("the layers did not stabilise")
    if not (below == W).all():
        raise ValueError(f"the goal's layers cover {int(below.sum()):,} of the "
                         f"{int(W.sum()):,} states of W")
    return layers


@dataclass
class PulledBack:
    """One objective's certificate on the concrete game, as the check built and checked it:
    the concrete game's BDDs, the concretized W, the check's outcome, the objective's
    conjuncts and the concretized layers of each goal (what :mod:`synth.check.saved`
    writes)."""

    game: GameBDDs
    winning: cudd.Function
    check: CertificateCheck
    parts: list
    layers: list[list[cudd.Function]]


class ConcreteBDDs:
    """The concrete game's compiled relations, built once per check and shared by its claims:
    the environment and the agent's moves (:func:`synth.compile.relations.factors` with no
    objective), and each conjunct's concrete label as a BDD, unprimed and primed."""

    def __init__(self, problem, concrete: ConcreteGame, arena, labels: dict[str, np.ndarray]
                 ) -> None:
        from synth.check.symbolic import concrete_problem
        from synth.compile.encoding import Encoding
        from synth.compile.relations import factors

        cp = concrete_problem(problem, concrete, arena)
        self.rel = Relations(cp, Encoding.of(cp))
        self.base = cached_factors(cp, self.rel, lambda: factors(cp, self.rel, labels=[]))
        self.labels = {name: (self.rel.label(t, False), self.rel.label(t, True))
                       for name, t in labels.items()}

    def game(self, safety: list[str], goals: list[str]) -> GameBDDs:
        """The concrete game of the conjunction of G ``safety`` and GF ``goals`` (label
        names), in slugs' form: the safe labels of the next state in SYS_TRANS and of the
        first in SYS_INIT, each goal a SYS_LIVENESS line."""
        g = game_bdds(self.rel, self.base)
        for name in safety:
            now, nxt = self.labels[name]
            g.sys_init.append(now)
            g.sys_trans.append(nxt)
        g.sys_live = [self.labels[name][0] for name in goals]
        return g

    def safe(self, safety: list[str]) -> cudd.Function | None:
        if not safety:
            return None
        f = self.rel.bdd.true
        for name in safety:
            f &= self.labels[name][0]
        return f


# the concrete relations, cached by content -----------------------------------------------------
KEEP_RELATIONS = 8  # relation entries kept in the cache (the most recently used)


def prune_relations(folder, keep: int = KEEP_RELATIONS) -> None:
    """Remove all but the ``keep`` most recently used relation entries of the cache (each can
    be tens of MB, and a change to the relations' code makes every old one unreachable)."""
    import shutil

    from synth.model.cache import least_recent

    for old in least_recent((e for e in folder.glob("relations-*") if e.is_dir()), keep):
        shutil.rmtree(old, ignore_errors=True)


def cached_factors(problem, rel: Relations, build) -> Factors:
    """``build()`` (the factors of ``problem`` with no objective), or the same BDDs loaded from
    the cache (``$SYNTH_CACHE``, :mod:`synth.model.cache`; one DDDMP file per factor and an
    index), keyed by :func:`relations_key`.  A damaged entry is rebuilt; a cache that cannot be
    written is not an error.  The result's ``from_cache`` says which happened."""
    import json
    import os
    import shutil
    import tempfile
    from pathlib import Path

    from synth.check.provenance import file_digest
    from synth.model.cache import cache_dir

    folder = cache_dir()
    if folder is None:
        return build()
    entry = folder / f"relations-{relations_key(problem)}"
    index = entry / "index.json"
    if index.exists():
        try:
            sections = json.loads(index.read_text())
            # CUDD's DDDMP loader crashes the process on a malformed file: every file is
            # checked against its SHA-256 in the index before it is loaded
            for lines in sections.values():
                for _, f, digest in lines:
                    if file_digest(entry / f) != digest:
                        raise ValueError(f"{f}: not the file the index names")
            loaded = {}
            for name, lines in sections.items():
                loaded[name] = []
                for comment, f, _ in lines:
                    roots = rel.bdd.load(str(entry / f))
                    loaded[name].append((comment, roots[0]))
            fac = Factors(env_init=loaded["ENV_INIT"], sys_init=loaded["SYS_INIT"],
                          env_trans=loaded["ENV_TRANS"], sys_trans=loaded["SYS_TRANS"],
                          sys_liveness=loaded["SYS_LIVENESS"])
            fac.from_cache = True  # type: ignore[attr-defined]
            os.utime(entry)  # most recently used: kept by prune_relations
            return fac
        except Exception:  # noqa: BLE001 - a damaged entry of any kind is rebuilt
            pass
    fac = build()
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".relations-", dir=folder))
        sections = {}
        for name, lines in fac.sections().items():
            sections[name] = []
            for i, (comment, f) in enumerate(lines):
                fname = f"{name.lower()}-{i}.dddmp"
                rel.bdd.dump(str(tmp / fname), [f])
                sections[name].append([comment, fname, file_digest(tmp / fname)])
        (tmp / "index.json").write_text(json.dumps(sections))
        if entry.exists():
            shutil.rmtree(entry, ignore_errors=True)
        tmp.rename(entry)
        prune_relations(folder)
    except OSError:  # a read-only or full cache is not an error
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return fac
