"""Train the gain U-Net: ``python -m gain_model.train`` (paper section V-C).

Loss: the binary cross entropy of the paper, ``E(p, q) = -mean_x [p log q + (1 - p) log (1 - q)]``
between the normalized exact gain p and the prediction q = sigmoid(logit), averaged over the
*free* cells of each map (obstacles carry no gain and are masked out).  Adam with a one-cycle
learning-rate schedule; each sample gets a random symmetry of the square (rotations and flips:
visibility is invariant under them).  A fixed 5 % of the maps (never their samples) is held out
for the validation loss.

``--distill N`` (with ``--init``) trains toward ``(p + t) / 2`` instead of p, t being the
``--init`` network averaged over N symmetries of the square (a fixed teacher, one batched pass of
N views per batch): self-distillation of the symmetric average into one pass.

Checkpoints (model, optimizer, schedule, step, random states, loss history) are written atomically
to ``OUT/checkpoint.pt`` every ``--checkpoint-every`` steps and at the end (never half-written:
temporary file, then rename); ``--resume`` continues from the last one with bit-identical results
to an uninterrupted run (tested).  At the end the
weights are exported to ``--export`` (default ``gain_model/weights/gain_unet.pt``) together with
the training card (data, steps, losses) and a loss-curve PNG ``OUT/loss_curve.png``.
"""

from __future__ import annotations

import argparse
import io
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from synth.model.grid import atomic_write_bytes

from .data import GainDataset
from .features import CHANNELS, KNOWN_CHANNELS, check_channels, input_stack


class TrainingInputError(ValueError):
    """Bad input to a training run (data, ``--init`` weights, checkpoint): one line, exit 2."""


def load_dataset(paths: Sequence[str | Path]) -> GainDataset:
    """The stored pairs of ``paths`` (one data set); a missing, unreadable or mismatched file is a
    :class:`TrainingInputError` naming it."""
    try:
        return GainDataset(*paths)
    except FileNotFoundError as exc:
        raise TrainingInputError(f"{exc.filename}: no such data file (make it with python -m "
                                 "gain_model.data)") from None
    except ValueError as exc:  # GainDataset's messages name the file
        raise TrainingInputError(str(exc)) from None


def batch_arrays(ds: GainDataset, idx: np.ndarray, rng: np.random.Generator | None,
                 channels: Sequence[str] = CHANNELS
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inputs (B, C, S, S), labels (B, S, S), free masks (B, S, S); random D4 symmetry if rng."""
    xs, ys, ms = [], [], []
    for i in idx:
        free, seen = ds.masks(int(i))
        y = ds.label_of(int(i))
        if rng is not None:
            k, flip = int(rng.integers(4)), bool(rng.integers(2))
            free, seen, y = (np.rot90(a, k) for a in (free, seen, y))
            if flip:
                free, seen, y = (a[:, ::-1] for a in (free, seen, y))
        xs.append(input_stack(free, seen, channels))
        ys.append(y)
        ms.append(free)
    return (np.stack(xs).astype(np.float32), np.stack(ys).astype(np.float32),
            np.stack(ms).astype(np.float32))


def symmetric_teacher(net, symmetries: int):
    """``x -> mean over the first n symmetries T of the square of T^-1 sigmoid(net(T x))``: the
    prediction of ``net`` averaged like ``GainModel(symmetries=n)`` (one batched pass)."""
    import torch

    from .model import SYMMETRIES, fuse_batchnorm

    fused = fuse_batchnorm(net).eval()
    syms = SYMMETRIES[:symmetries]

    def teacher(x):
        with torch.inference_mode():
            turned = [torch.rot90(x, k, (2, 3)) for k, _ in syms]  # quarter turns, then mirror
            views = [v.flip(3) if flip else v for v, (_, flip) in zip(turned, syms, strict=True)]
            x_in = torch.cat(views)[:, : fused.in_channels]  # a teacher may read fewer channels
            outs = torch.sigmoid(fused(x_in)).split(len(x))
            back = [o.flip(2) if flip else o for o, (_, flip) in zip(outs, syms, strict=True)]
            return torch.stack([torch.rot90(o, -k, (1, 2))
                                for o, (k, _) in zip(back, syms, strict=True)]).mean(0)

    return teacher


def masked_bce(logits, target, mask, peak_weight: float = 0.0):
    """Mean over free cells of the binary cross entropy (paper V-C), per batch.

    ``peak_weight`` a > 0 weights each cell by ``1 + a p`` (p its label), so that the cells of high
    gain, whose argmax the planner takes, count more; a = 0 is the paper's loss."""
    import torch.nn.functional as F

    loss = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    weight = mask * (1.0 + peak_weight * target) if peak_weight else mask
    return (loss * weight).sum() / weight.sum().clamp(min=1.0)


def _torch_save_bytes(obj) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def plot_loss(history: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    steps = [h["step"] for h in history]
    ax.plot(steps, [h["train"] for h in history], label="train (running mean)")
    val = [(h["step"], h["val"]) for h in history if h.get("val") is not None]
    if val:
        ax.plot(*zip(*val, strict=True), "o-", label="validation")
    ax.set_xlabel("step")
    ax.set_ylabel("masked BCE")
    ax.set_title("gain U-Net training loss")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def train(args: argparse.Namespace) -> dict:
    import torch
    from tqdm import tqdm

    from .model import SYMMETRIES, save_weights
    from .unet import DEFAULT_WIDTHS, GainUNet, add_inputs, widen

    if not 1 <= args.distill <= len(SYMMETRIES):  # before the (slow) data is read
        raise TrainingInputError(f"--distill must be 1..{len(SYMMETRIES)}, got {args.distill}")
    if args.distill > 1 and not args.init:
        raise TrainingInputError("--distill needs --init (the teacher's weights)")
    try:
        channels = check_channels(args.channels)
    except ValueError as exc:
        raise TrainingInputError(f"--channels: {exc}") from None
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    out = Path(args.out)
    ckpt_path = out / "checkpoint.pt"
    data_files = [args.data] if isinstance(args.data, (str, Path)) else list(args.data)
    ds = load_dataset(data_files)
    n_maps = len(ds.free)
    val_maps = np.arange(n_maps)[np.random.default_rng(args.seed).random(n_maps) < 0.05]
    is_val = np.isin(ds.map, val_maps)
    train_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)[:: max(1, is_val.sum()
                                                                                 // 256)]
    widths = tuple(args.widths) if args.widths else DEFAULT_WIDTHS
    net = GainUNet(len(channels), widths)
    if args.init:  # fine-tuning: start from trained weights
        from .model import WeightsError, load_network

        try:
            start = load_network(args.init)
        except WeightsError as exc:  # one line, no traceback
            raise TrainingInputError(str(exc)) from None
        if start.channels != channels[: len(start.channels)]:
            raise TrainingInputError(
                f"{args.init}: weights read channels {list(start.channels)}, this run "
                f"{list(channels)}: --channels must extend them")
        grown = add_inputs(start, len(channels))  # new input channels: zero weights, same function
        if tuple(start.widths) == widths:
            net.load_state_dict(grown.state_dict())
        else:  # wider levels: the same function to start from, new channels to train
            try:
                net = widen(grown, widths)
            except ValueError:
                raise TrainingInputError(
                    f"{args.init}: weights have widths {list(start.widths)}, this run "
                    f"{list(widths)}: --widths must match or widen every level") from None
    net.channels = channels
    # NHWC convolutions: faster on the CPU (timings in docs/gain-model.md, bench/bench_unet.py)
    nhwc = torch.channels_last
    net = net.to(memory_format=nhwc)
    teacher = symmetric_teacher(start, args.distill) if args.distill > 1 else None
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=args.steps,
                                                pct_start=0.1)
    rng = np.random.default_rng(args.seed)
    step, history, seconds = 0, [], 0.0
    if args.resume and ckpt_path.exists():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        if (ck["config"]["steps"] != args.steps or tuple(ck["config"]["widths"]) != widths
                or tuple(ck["config"].get("channels", CHANNELS)) != channels):
            raise TrainingInputError(f"{ckpt_path}: checkpoint was made with other "
                                     "--steps/--widths/--channels")
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        sched.load_state_dict(ck["sched"])
        rng.bit_generator.state = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        step, history, seconds = ck["step"], ck["history"], ck["seconds"]
        print(f"resumed from {ckpt_path} at step {step}")

    def checkpoint() -> None:
        atomic_write_bytes(ckpt_path, _torch_save_bytes({
            "model": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
            "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(), "step": step,
            "history": history, "seconds": seconds,
            "config": {"steps": args.steps, "widths": list(widths), "channels": list(channels)},
        }))

    def validate() -> float:
        net.eval()
        total, count = 0.0, 0
        with torch.inference_mode():
            for s in range(0, len(val_idx), 64):
                x, y, m = (torch.from_numpy(a) for a in batch_arrays(ds, val_idx[s:s + 64], None,
                                                                        channels))
                x = x.to(memory_format=nhwc)
                total += float(masked_bce(net(x), y, m)) * len(x)
                count += len(x)
        net.train()
        return total / max(count, 1)

    net.train()
    running = None
    bar = tqdm(total=args.steps, initial=step, desc="train", unit="step")
    t_start = time.perf_counter() - seconds
    try:
        while step < args.steps:
            idx = rng.choice(train_idx, size=args.batch, replace=False)
            x, y, m = (torch.from_numpy(a) for a in batch_arrays(ds, idx, rng, channels))
            x = x.to(memory_format=nhwc)
            if teacher is not None:  # distillation: halfway between label and teacher
                y = 0.5 * (y + teacher(x) * m)
            loss = masked_bce(net(x), y, m, args.peak_weight)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            lv = loss.item()
            running = lv if running is None else 0.98 * running + 0.02 * lv
            bar.update(1)
            bar.set_postfix(loss=f"{running:.4f}")
            if step % args.log_every == 0 or step == args.steps:
                val = validate() if (step % args.val_every == 0 or step == args.steps) else None
                history.append({"step": step, "train": running, "val": val,
                                "seconds": time.perf_counter() - t_start})
            if step % args.checkpoint_every == 0 or step == args.steps:
                seconds = time.perf_counter() - t_start
                checkpoint()
    except KeyboardInterrupt:
        # the last periodic checkpoint is the consistent state (model, optimizer and random
        # states of one step); a half-done step is dropped, so --resume repeats it exactly
        bar.close()
        done = (step // args.checkpoint_every) * args.checkpoint_every
        raise SystemExit(f"interrupted at step {step}; resume with --resume from the "
                         f"checkpoint of step {done} in {ckpt_path}") from None
    bar.close()
    seconds = time.perf_counter() - t_start
    plot_loss(history, out / "loss_curve.png")
    vals = [h["val"] for h in history if h.get("val") is not None]
    card = {
        "data": {"files": [str(f) for f in data_files], "samples": len(ds), "maps": n_maps,
                 "train_samples": int(len(train_idx)), "val_maps": int(len(val_maps)),
                 "map_size": ds.size},
        "init": str(args.init) if args.init else None, "peak_weight": args.peak_weight,
        "distill": args.distill,
        "steps": step, "batch": args.batch, "lr": args.lr, "seed": args.seed,
        "threads": args.threads, "widths": list(widths), "channels": list(channels),
        "train_seconds": round(seconds, 1),
        "final_train_loss": running, "final_val_loss": vals[-1] if vals else None,
        "history": history,
    }
    if args.export:
        save_weights(net, args.export, card)
        print(f"weights -> {args.export}")
    atomic_write_bytes(out / "card.json", json.dumps(card, indent=1).encode())
    return card


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m gain_model.train",
                                 description="Train the gain U-Net (paper V-C).")
    ap.add_argument("--data", nargs="+", default=["out/gain_data/train.npz"],
                    help="data files of one map size, read as one data set")
    ap.add_argument("--out", default="out/gain_train", help="checkpoint/log folder")
    ap.add_argument("--export", default="gain_model/weights/gain_unet.pt",
                    help="where to write the final weights ('' = do not export)")
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2, help="torch threads (set deliberately)")
    ap.add_argument("--widths", type=int, nargs=7, default=None, help="channels per level 0..6")
    ap.add_argument("--channels", nargs="+", default=list(CHANNELS),
                    help=f"input channels, {' '.join(CHANNELS)} then any of "
                         f"{' '.join(KNOWN_CHANNELS[3:])} (gain_model/features.py)")
    ap.add_argument("--log-every", type=int, default=50)
    ap.add_argument("--val-every", type=int, default=250)
    ap.add_argument("--checkpoint-every", type=int, default=250)
    ap.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    ap.add_argument("--peak-weight", type=float, default=0.0,
                    help="training loss weight 1 + a * label per cell (0: the paper's BCE; the "
                         "validation loss is always the paper's)")
    ap.add_argument("--distill", type=int, default=1,
                    help="N > 1: train toward (label + teacher) / 2, the teacher being the --init "
                         "network averaged over N symmetries of the square (fixed)")
    ap.add_argument("--init", default=None,
                    help="start from these weights (fine-tuning; a new schedule of --steps); "
                         "with larger --widths the network is widened first (same function)")
    return ap


def main(argv: list[str] | None = None) -> None:
    ap = parser()
    try:
        card = train(ap.parse_args(argv))
    except TrainingInputError as exc:
        ap.exit(2, f"{ap.prog}: error: {exc}\n")
    print(f"done: {card['steps']} steps, train loss {card['final_train_loss']:.4f}, "
          f"val loss {card['final_val_loss']}, {card['train_seconds']:.0f} s")


if __name__ == "__main__":
    main()
