"""``GainModel``: the trained U-Net behind the planner's gain (paper section V-C), numpy in and out.

``GainModel.load()`` reads the shipped weights ``gain_model/weights/gain_unet.pt`` (CPU, thread
count set deliberately); without weights it falls back to the exact gain with a warning.
``model.predict(grid, seen)`` returns the *normalized* gain estimate in [0, 1] (an estimate of
``g / max_L g``, paper V-C trains on that), zero off free cells; the planner only needs its argmax.
The exact fallback returns the normalized exact gain, so both backends share one scale.

``model.refined(grid, seen)`` is the hybrid the planner uses on large maps: the CNN proposes a few
vantage points (the cells it rates highest, :func:`proposals`) and the exact gain, computed at
those cells only (one field of view each), decides among them.

Weights file: ``torch.save`` of a dict ``{"format": "gain_model/1", "widths": [...],
"channels": [...], "state_dict": {...}, "card": {...}}`` loaded with ``weights_only=True``.
"""

from __future__ import annotations

import io
import os
import warnings
from pathlib import Path

import numpy as np

from synth.errors import SynthError
from synth.model.gain import as_free_grid, as_seen_mask, candidate_mask, exact_gain
from synth.model.grid import atomic_write_bytes

from .features import (
    CHANNELS,
    KNOWN_CHANNELS,
    check_channels,
    input_stack,
    normalized_label,
    pad,
    padded_shape,
)

FORMAT = "gain_model/1"
WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
DEFAULT_WEIGHTS = WEIGHTS_DIR / "gain_unet.pt"
PROPOSALS = 16  # vantage points the CNN proposes to the exact gain (docs/gain-model.md section 4)
# the symmetries of the square as (quarter turns, then mirror columns); the first n are averaged
SYMMETRIES = ((0, False), (2, False), (1, False), (3, False), (0, True), (2, True), (1, True),
              (3, True))
SPACING = 0  # > 0: proposals only at local maxima over (2 SPACING + 1)^2 windows


class WeightsError(SynthError):
    """A weights file that is missing, corrupt or does not match the network."""


def default_threads() -> int:
    """Thread count, chosen deliberately: ``$GAIN_MODEL_THREADS`` if set; else up to 2 threads,
    minus the cores other processes keep busy (1-minute load average), at least 1.  On a shared
    2-core machine a second thread that competes with another process makes convolutions several
    times slower (DESIGN.md section 5; measured again for this model, docs/gain-model.md)."""
    env = os.environ.get("GAIN_MODEL_THREADS")
    if env:
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"GAIN_MODEL_THREADS must be an integer, got {env!r}") from None
        if n < 1:
            raise ValueError(f"GAIN_MODEL_THREADS must be >= 1, got {n}")
        return n
    cpus = os.cpu_count() or 1
    try:
        busy = int(round(os.getloadavg()[0]))
    except OSError:
        busy = 0
    return max(1, min(2, cpus - busy))


def channels_of(net) -> tuple[str, ...]:
    """The input channels a network reads: its ``channels`` attribute (set by :func:`load_network`
    and by training), else the basic three."""
    channels = tuple(getattr(net, "channels", CHANNELS))
    if len(channels) != net.in_channels:
        raise ValueError(f"network reads {net.in_channels} channels, named {list(channels)}")
    return channels


def save_weights(net, path: str | Path, card: dict | None = None) -> None:
    """Write the network's weights atomically in the format above."""
    import torch

    blob = {
        "format": FORMAT,
        "widths": list(net.widths),
        "channels": list(channels_of(net)),
        "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
        "card": card or {},
    }
    buf = io.BytesIO()
    torch.save(blob, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_network(path: str | Path):
    """Read a weights file into a :class:`~gain_model.unet.GainUNet` (eval mode, CPU)."""
    import torch

    from .unet import GainUNet

    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise WeightsError("weights file not found", file=str(path)) from None
    except Exception as exc:  # torch raises many types for a damaged file
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise WeightsError(f"corrupt or unreadable weights file ({type(exc).__name__}: {first})",
                           file=str(path)) from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        got = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise WeightsError(f"not a gain_model weights file (format {got!r}, expected {FORMAT!r})",
                           file=str(path))
    try:
        channels = check_channels(blob.get("channels", []))
    except (TypeError, ValueError):
        raise WeightsError(f"weights expect input channels {blob.get('channels')}, this code "
                           f"builds {list(CHANNELS)} and optionally {list(KNOWN_CHANNELS[3:])}",
                           file=str(path)) from None
    try:
        net = GainUNet(len(channels), tuple(blob["widths"]))
        net.load_state_dict(blob["state_dict"], strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        msg = str(exc).splitlines()[0]
        raise WeightsError(f"weights do not match the network: {msg}", file=str(path)) from None
    net.eval()
    net.channels = channels  # type: ignore[attr-defined]
    net.card = blob.get("card", {})  # type: ignore[attr-defined]
    return net


def fuse_batchnorm(net):
    """An inference copy of ``net`` with every batch norm folded into its convolution:
    ``BN(W * x) = (gamma / sigma) W * x + (beta - gamma mu / sigma)`` (eval-mode statistics)."""
    import copy

    import torch
    from torch import nn

    from .unet import ConvBNAct

    fused = copy.deepcopy(net).eval()
    with torch.no_grad():
        for mod in fused.modules():
            if isinstance(mod, ConvBNAct):
                conv, bn = mod[0], mod[1]
                scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
                new = nn.Conv2d(conv.in_channels, conv.out_channels, 3, stride=conv.stride,
                                padding=conv.padding, bias=True)
                new.weight.copy_(conv.weight * scale[:, None, None, None])
                new.bias.copy_(bn.bias - bn.running_mean * scale)
                mod[0], mod[1] = new, nn.Identity()
    return fused


def proposals(score: np.ndarray, allowed: np.ndarray, spacing: int = SPACING,
              limit: int | None = None) -> np.ndarray:
    """The cells of ``allowed`` by decreasing ``score`` (ties in raster order), as an (n, 2) array
    of (row, col); only the best ``limit`` if given.  ``spacing`` s > 0 keeps only the local
    maxima of ``score`` over their ``(2 s + 1)^2`` window (among allowed cells), so that the
    proposals spread over several peaks; s = 0 (the default) keeps every cell: on the evaluation
    maps the plain best cells did as well as or better than the spread ones
    (docs/gain-model.md section 4)."""
    masked = np.where(allowed, score, -np.inf)
    keep = allowed
    if spacing > 0:
        from scipy import ndimage

        peak = ndimage.maximum_filter(masked, size=2 * spacing + 1, mode="constant",
                                      cval=-np.inf)
        keep = allowed & (masked >= peak)
    cells = np.argwhere(keep)
    values = -masked[cells[:, 0], cells[:, 1]]
    if limit is not None and limit < len(cells):
        # the best `limit` (ties at the boundary broken in raster order, as a full sort would)
        cut = np.partition(values, limit - 1)[limit - 1]
        first = np.flatnonzero(values < cut)
        tied = np.flatnonzero(values == cut)[: limit - len(first)]
        pick = np.sort(np.concatenate([first, tied]))
        cells, values = cells[pick], values[pick]
    return cells[np.argsort(values, kind="stable")]


def refine(score: np.ndarray, free: np.ndarray, seen: np.ndarray, allowed: np.ndarray,
           k: int = PROPOSALS, spacing: int = SPACING) -> np.ndarray:
    """The hybrid of :meth:`GainModel.refined` on an already computed CNN ``score``: the exact
    gain at the best ``k`` :func:`proposals` of ``allowed``, zero elsewhere, or at all of
    ``allowed`` when none of the ``k`` has gain left."""
    cells = proposals(score, allowed, spacing, limit=k)
    chosen = np.zeros(free.shape, dtype=bool)
    chosen[cells[:, 0], cells[:, 1]] = True
    out = exact_gain(free, seen, chosen, method="direct")
    if out.max() > 0 or not (allowed & ~chosen).any():
        return out
    return exact_gain(free, seen, allowed)


class GainModel:
    """The planner's gain: the CNN (``backend == "cnn"``) or the exact fallback (``"exact"``)."""

    def __init__(self, net=None, threads: int | None = None, symmetries: int = 1) -> None:
        if not 1 <= symmetries <= len(SYMMETRIES):
            raise ValueError(f"symmetries must be 1..{len(SYMMETRIES)}, got {symmetries}")
        self.net = net
        self.threads = threads or default_threads()
        self.symmetries = symmetries
        self._infer = None
        self.channels = CHANNELS
        if net is not None:
            self.channels = channels_of(net)
            import torch

            torch.set_num_threads(self.threads)
            # NHWC ("channels last") convolutions: half the CPU time of NCHW at 1024^2 for the
            # same result (bench/bench_unet.py, docs/gain-model.md section 3)
            self._infer = fuse_batchnorm(net).to(memory_format=torch.channels_last)

    @property
    def backend(self) -> str:
        return "exact" if self.net is None else "cnn"

    @property
    def card(self) -> dict:
        return getattr(self.net, "card", {}) if self.net is not None else {}

    @classmethod
    def load(cls, path: str | Path | None = None, *, threads: int | None = None,
             fallback: bool = True, symmetries: int = 1) -> GainModel:
        """Load the shipped (or the given) weights.  A missing default file falls back to the exact
        gain with a warning (``fallback=False``: raise instead); a corrupt or mismatched file, or a
        missing explicitly given one, raises :class:`WeightsError`.  ``symmetries`` n > 1 averages
        the prediction over the first n symmetries of the square (:data:`SYMMETRIES`; n forward
        passes)."""
        target = Path(path) if path is not None else DEFAULT_WEIGHTS
        if not target.exists() and path is None and fallback:
            warnings.warn(f"no gain model weights at {target}; falling back to the exact gain "
                          "(slow on large maps)", RuntimeWarning, stacklevel=2)
            return cls(None, threads, symmetries)
        return cls(load_network(target), threads, symmetries)

    def predict(self, grid: object, seen: object, candidates: object | None = None
                ) -> np.ndarray:
        """Normalized gain estimate in [0, 1] for every free cell (zero elsewhere, and outside
        ``candidates`` if given: a boolean mask or an iterable of (row, col), e.g. R*).
        ``grid``: bool (True = free), ``seen``: bool Omega."""
        free = as_free_grid(grid)
        seen_mask = as_seen_mask(seen, free.shape)
        if self.net is None:
            out = normalized_label(exact_gain(free, seen_mask, candidates)).astype(np.float64)
        else:
            out = self._forward(free, seen_mask)
            if candidates is not None:
                out[~candidate_mask(candidates, free)] = 0.0
        return out

    def refined(self, grid: object, seen: object, candidates: object | None = None, *,
                k: int = PROPOSALS, spacing: int = SPACING) -> np.ndarray:
        """The exact gain g (paper eq. 1, a count of cells) at the CNN's ``k`` best cells among
        the free cells (of ``candidates`` if given; see :func:`proposals` for ``spacing``), zero
        elsewhere; its argmax is the planner's next vantage point.  If none of the ``k`` has gain
        left, the exact gain at all candidates is returned instead (``exact_gain`` then takes the
        cheaper of one field of view per candidate or per unseen cell; late in an exploration few
        cells are unseen), so the argmax has positive gain whenever some candidate has.  The exact
        backend returns the exact gain at all candidates."""
        free = as_free_grid(grid)
        seen_mask = as_seen_mask(seen, free.shape)
        allowed = free if candidates is None else candidate_mask(candidates, free)
        if k < 1 or spacing < 0:
            raise ValueError(f"k must be at least 1 and spacing at least 0, got {k}, {spacing}")
        if self.net is None:
            return exact_gain(free, seen_mask, allowed)
        return refine(self._forward(free, seen_mask), free, seen_mask, allowed, k, spacing)

    def _forward(self, free: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """The prediction, averaged over ``self.symmetries`` symmetries of the square: visibility,
        and so the gain, is invariant under them (g(T l; T L, T Omega) = g(l; L, Omega)), the
        network only approximately."""
        if self.symmetries == 1:
            return self._forward_once(free, seen)
        total = np.zeros(free.shape, dtype=np.float64)
        for k, flip in SYMMETRIES[: self.symmetries]:
            f, o = np.rot90(free, k), np.rot90(seen, k)
            if flip:
                f, o = f[:, ::-1], o[:, ::-1]
            out = self._forward_once(np.ascontiguousarray(f), np.ascontiguousarray(o))
            if flip:
                out = out[:, ::-1]
            total += np.rot90(out, -k)
        return total / self.symmetries

    def _forward_once(self, free: np.ndarray, seen: np.ndarray) -> np.ndarray:
        import torch

        torch.set_num_threads(self.threads)
        x = pad(input_stack(free, seen, self.channels), padded_shape(free.shape))
        with torch.inference_mode():
            x_in = torch.from_numpy(x)[None].to(memory_format=torch.channels_last)
            logit = self._infer(x_in)[0]
            prob = torch.sigmoid(logit).numpy()
        out = prob[: free.shape[0], : free.shape[1]].astype(np.float64)
        out[~free] = 0.0
        return out
