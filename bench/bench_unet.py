"""Benchmark: the bare U-Net forward pass (batch norm folded, untrained weights) for several
channel widths, the cost side of widening the network (docs/gain-model.md section 5).

Columns (seconds, median of 3 after a warm-up): the forward pass of one 3-channel map at each size
on ``--threads`` torch threads, and one training step (forward, backward, AdamW) on a batch of 8
maps 128x128 on 2 threads; one row per memory layout, ``nchw`` (torch's default) and ``nhwc``
(``channels_last``, what :class:`gain_model.GainModel` uses).  The time does not depend on the
weights, so none are loaded.
``python bench/bench_unet.py [--sizes 256 1024] [--threads 1] [--widths 8,16,32,64,96,128,128 ...]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402

from gain_model.model import fuse_batchnorm  # noqa: E402
from gain_model.unet import DEFAULT_WIDTHS, GainUNet  # noqa: E402


def median_time(fn, repeat: int = 3) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 1024])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--widths", nargs="+", default=[",".join(map(str, DEFAULT_WIDTHS)),
                                                    "16,16,32,64,96,128,128",
                                                    "16,24,32,64,96,128,128"])
    args = ap.parse_args()
    torch.manual_seed(0)
    print(f"torch threads: {args.threads}")
    print(f"{'widths':>24} {'layout':>6} {'params':>9} "
          + " ".join(f"{f'{n}^2':>8}" for n in args.sizes) + f" {'train step':>10}")
    for spec in args.widths:
        widths = tuple(int(w) for w in spec.split(","))
        for layout, fmt in (("nchw", torch.contiguous_format), ("nhwc", torch.channels_last)):
            net = GainUNet(3, widths).to(memory_format=fmt)
            torch.set_num_threads(2)
            opt = torch.optim.AdamW(net.parameters())
            x = torch.rand(8, 3, 128, 128).to(memory_format=fmt)
            net.train()

            def step(net=net, opt=opt, x=x) -> None:
                opt.zero_grad()
                net(x).mean().backward()
                opt.step()

            train = median_time(step)
            torch.set_num_threads(args.threads)
            fused = fuse_batchnorm(net.eval()).to(memory_format=fmt)
            row = []
            for n in args.sizes:
                xb = torch.rand(1, 3, n, n).to(memory_format=fmt)
                with torch.inference_mode():
                    row.append(median_time(lambda f=fused, xb=xb: f(xb)))
            params = sum(p.numel() for p in net.parameters())
            print(f"{spec:>24} {layout:>6} {params:>9} " + " ".join(f"{t:>8.3f}" for t in row)
                  + f" {train:>10.3f}", flush=True)


if __name__ == "__main__":
    main()
