"""Compact serialisation of the game IR: one compressed ``.npz`` file.

``save_game(game, path)`` writes the arena's arrays (packed visibility, CSR move relations, block
members) and the game's arrays (regions, beliefs, their hidden counts, initial states; the
environment CSR is rebuilt on demand);
``load_game(path)`` rebuilds an identical :class:`~synth.model.game.BeliefGame`.  Writing is
atomic (temporary file, then rename).
"""

from __future__ import annotations

import io
import os

import numpy as np

from synth.errors import GameError
from synth.model.arena import Arena
from synth.model.game import BeliefGame
from synth.model.grid import atomic_write_bytes

FORMAT_VERSION = 2


def save_game(game: BeliefGame, path: str | os.PathLike) -> None:
    arrays = game.arena.to_arrays()
    arrays.update(
        format_version=np.asarray(FORMAT_VERSION),
        regions=game.regions, n_regions=np.asarray(game.n_regions), k=np.asarray(game.k),
        collision=np.asarray(game.collision), beliefs=game.beliefs,
        belief_hidden=game.belief_hidden,
        init_agent=np.asarray(game.init_agent), init_values=game.init_values,
        target_start=game.target_start, name=np.asarray(game.arena.name),
    )
    if game.units is not None:
        arrays["units"] = game.units
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_game(path: str | os.PathLike) -> BeliefGame:
    try:
        with np.load(path, allow_pickle=False) as f:
            d = {key: f[key] for key in f.files}
    except (OSError, ValueError) as exc:
        raise GameError(f"cannot read game file: {exc}", file=str(path)) from None
    if int(d.get("format_version", -1)) != FORMAT_VERSION:
        raise GameError("unsupported game file version", file=str(path))
    arena = Arena.from_arrays(d, name=str(d["name"]))
    return BeliefGame(
        arena=arena, regions=d["regions"], n_regions=int(d["n_regions"]), k=int(d["k"]),
        collision=str(d["collision"]), beliefs=d["beliefs"], belief_hidden=d["belief_hidden"],
        init_agent=int(d["init_agent"]),
        init_values=d["init_values"], target_start=d["target_start"],
        units=d.get("units"),
    )
