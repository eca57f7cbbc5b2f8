"""The U-Net g_theta of paper section V-C (after Ly and Tsai, "Autonomous exploration,
reconstruction, and surveillance of 3D environments aided by deep learning", ICRA 2019).

Architecture, exactly as the paper states it: nineteen 3x3 convolutions, each followed by batch norm
and leaky ReLU; six of them have stride 2 (downsampling), six are preceded by bilinear upsampling;
skip connections join the encoder and the decoder at every scale.  Layout with ``widths = (c0, ...,
c6)`` (level j has resolution H / 2^j):

* encoder: ``conv(in -> c0)``; then for j = 1..6: ``conv_s2(c_{j-1} -> c_j)``, ``conv(c_j -> c_j)``
  (1 + 12 = 13 convolutions, 6 with stride 2);
* decoder: for j = 6..1: ``up2(x)``, concatenate the encoder output of level j-1,
  ``conv(c_j + c_{j-1} -> c_{j-1})`` (6 convolutions, each preceded by bilinear upsampling);
* head: a 1x1 convolution to one logit (not one of the nineteen: it has no batch norm or ReLU).

The input height and width must be multiples of 64 (2^6); :mod:`gain_model.features` pads.
The network returns logits; ``sigmoid(logit)`` estimates the normalized gain g / max g.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

DEPTH = 6
DEFAULT_WIDTHS = (8, 16, 32, 64, 96, 128, 128)


class ConvBNAct(nn.Sequential):
    """3x3 convolution, batch norm, leaky ReLU (slope 0.1)."""

    def __init__(self, cin: int, cout: int, stride: int = 1) -> None:
        super().__init__(
            nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False),
            nn.BatchNorm2d(cout),
            nn.LeakyReLU(0.1, inplace=True),
        )


class GainUNet(nn.Module):
    """U-Net with 19 3x3 conv layers (6 stride-2, 6 after bilinear upsampling) and a 1x1 head."""

    def __init__(self, in_channels: int = 3, widths: tuple[int, ...] = DEFAULT_WIDTHS) -> None:
        super().__init__()
        if len(widths) != DEPTH + 1:
            raise ValueError(f"widths needs {DEPTH + 1} entries (levels 0..{DEPTH}), got {widths}")
        self.in_channels = in_channels
        self.widths = tuple(int(w) for w in widths)
        w = self.widths
        self.stem = ConvBNAct(in_channels, w[0])
        self.down = nn.ModuleList(ConvBNAct(w[j - 1], w[j], stride=2) for j in range(1, DEPTH + 1))
        self.enc = nn.ModuleList(ConvBNAct(w[j], w[j]) for j in range(1, DEPTH + 1))
        # dec[j-1] maps level j up to level j-1
        self.dec = nn.ModuleList(ConvBNAct(w[j] + w[j - 1], w[j - 1]) for j in range(1, DEPTH + 1))
        self.head = nn.Conv2d(w[0], 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] % 2**DEPTH or x.shape[-2] % 2**DEPTH:
            raise ValueError(f"input size {tuple(x.shape[-2:])} is not a multiple of {2**DEPTH}")
        skips = [self.stem(x)]
        for down, enc in zip(self.down, self.enc, strict=True):
            skips.append(enc(down(skips[-1])))
        y = skips[-1]
        for j in range(DEPTH, 0, -1):
            y = F.interpolate(y, scale_factor=2, mode="bilinear", align_corners=False)
            y = self.dec[j - 1](torch.cat([y, skips[j - 1]], dim=1))
        return self.head(y)[:, 0]


def count_layers(model: nn.Module) -> dict[str, int]:
    """Counts used by the tests: 3x3 convolutions, stride-2 ones, batch norms, leaky ReLUs."""
    convs = [m for m in model.modules() if isinstance(m, nn.Conv2d) and m.kernel_size == (3, 3)]
    return {
        "conv3x3": len(convs),
        "stride2": sum(1 for m in convs if m.stride == (2, 2)),
        "batchnorm": sum(1 for m in model.modules() if isinstance(m, nn.BatchNorm2d)),
        "leaky_relu": sum(1 for m in model.modules() if isinstance(m, nn.LeakyReLU)),
        "upsampled": DEPTH if isinstance(model, GainUNet) else 0,
        "parameters": sum(p.numel() for p in model.parameters()),
    }


def widen(net: GainUNet, widths: tuple[int, ...]) -> GainUNet:
    """A copy of ``net`` with ``widths`` channels per level (each at least the old width) that
    computes the same function (function-preserving widening, as in Net2Net, Chen et al., ICLR
    2016, but with zero weights instead of copied channels).

    Each old channel keeps its filter, batch norm and statistics and reads only the old channels
    (its weights from new channels are zero); a new channel gets a fresh random filter over all
    its inputs.  So no old channel, and not the head, sees a new one: the output is unchanged
    until training moves those zero weights (their gradients are not zero).
    The decoder's concatenated input ``[up(level j), skip(level j-1)]`` is remapped block by
    block, since widening moves the skip block."""
    old, new = tuple(net.widths), tuple(int(w) for w in widths)
    if len(new) != DEPTH + 1 or any(b < a for a, b in zip(old, new, strict=True)):
        raise ValueError(f"widths {list(new)} cannot widen {list(old)} (same length, each "
                         "at least the old width)")
    out = GainUNet(net.in_channels, new)
    src = dict(net.named_modules())

    def copy_block(dst: ConvBNAct, name: str, in_blocks: list[tuple[int, int, int]]) -> None:
        """``in_blocks``: (old start, new start, length) of each input block to carry over."""
        conv, bn = src[name][0], src[name][1]
        cout = conv.out_channels
        with torch.no_grad():
            w = dst[0].weight
            w[:cout].zero_()  # old output rows see only the old inputs
            for o0, n0, length in in_blocks:
                w[:cout, n0:n0 + length] = conv.weight[:, o0:o0 + length]
            for attr in ("weight", "bias", "running_mean", "running_var"):
                getattr(dst[1], attr)[:cout] = getattr(bn, attr)
            dst[1].num_batches_tracked.copy_(bn.num_batches_tracked)

    copy_block(out.stem, "stem", [(0, 0, net.in_channels)])
    for j in range(1, DEPTH + 1):
        copy_block(out.down[j - 1], f"down.{j - 1}", [(0, 0, old[j - 1])])
        copy_block(out.enc[j - 1], f"enc.{j - 1}", [(0, 0, old[j])])
        copy_block(out.dec[j - 1], f"dec.{j - 1}",
                   [(0, 0, old[j]), (old[j], new[j], old[j - 1])])
    with torch.no_grad():
        out.head.weight.zero_()
        out.head.weight[:, : old[0]] = net.head.weight
        out.head.bias.copy_(net.head.bias)
    if hasattr(net, "channels"):
        out.channels = net.channels
    return out


def add_inputs(net: GainUNet, in_channels: int) -> GainUNet:
    """A copy of ``net`` reading ``in_channels`` >= ``net.in_channels`` input channels, the old
    ones first, that computes the same function: the stem's weights from the new channels are
    zero (their gradients are not), everything else is copied."""
    if in_channels < net.in_channels:
        raise ValueError(f"cannot drop input channels ({net.in_channels} -> {in_channels})")
    out = GainUNet(in_channels, net.widths)
    out.load_state_dict({k: v for k, v in net.state_dict().items() if k != "stem.0.weight"},
                        strict=False)
    with torch.no_grad():
        w = out.stem[0].weight
        w.zero_()
        w[:, : net.in_channels] = net.stem[0].weight
    return out
