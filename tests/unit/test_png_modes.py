"""PNG maps and label images in every mode a user's export may have (issue 26).

The images are written by a small PNG encoder here (zlib, no filter), independent of Pillow, so
each colour type and bit depth is exactly what the file's header says.  One darkness pattern is
written in each mode; every mode must give the same free cells at the same threshold, and label
images must keep every distinct value."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from support import SPECS

from synth.cli import main
from synth.errors import MapError
from synth.model.grid import PNG_FREE_THRESHOLD, load_map, png_header, read_png_labels


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def write_png(path: Path, samples: np.ndarray, depth: int, colour_type: int,
              palette: np.ndarray | None = None, trns: bytes | None = None) -> Path:
    """A PNG of ``samples`` (h x w, or h x w x channels) at ``depth`` bits per sample."""
    arr = np.asarray(samples, dtype=np.int64)
    h, w = arr.shape[:2]
    rows = []
    for r in range(h):
        px = arr[r].reshape(-1)
        if depth == 16:
            raw = px.astype(">u2").tobytes()
        elif depth == 8:
            raw = px.astype(np.uint8).tobytes()
        else:
            bits = "".join(format(int(v), f"0{depth}b") for v in px)
            bits += "0" * (-len(bits) % 8)
            raw = bytes(int(bits[i:i + 8], 2) for i in range(0, len(bits), 8))
        rows.append(b"\x00" + raw)
    data = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth,
                                                                colour_type, 0, 0, 0))
    if palette is not None:
        data += _chunk(b"PLTE", np.asarray(palette, dtype=np.uint8).tobytes())
    if trns is not None:
        data += _chunk(b"tRNS", trns)
    data += _chunk(b"IDAT", zlib.compress(b"".join(rows))) + _chunk(b"IEND", b"")
    path.write_bytes(data)
    return path


# the darkness pattern: 0 black, 0.5 and 0.92 grey (obstacles at threshold 254), 1 white
LEVELS = np.array([[1.0, 1.0, 0.0, 1.0],
                   [1.0, 0.5, 1.0, 1.0],
                   [1.0, 1.0, 0.92, 1.0],
                   [1.0, 1.0, 1.0, 1.0]])
FREE = LEVELS >= 1.0


def _each_mode(tmp: Path) -> dict[str, Path]:
    g8 = np.round(LEVELS * 255).astype(np.int64)
    g16 = np.round(LEVELS * 65535).astype(np.int64)
    opaque8, opaque16 = np.full_like(g8, 255), np.full_like(g16, 65535)
    levels4 = np.round(LEVELS * 15).astype(np.int64)
    palette = np.array([[v, v, v] for v in range(256)])
    return {
        "grey8": write_png(tmp / "grey8.png", g8, 8, 0),
        "grey16": write_png(tmp / "grey16.png", g16, 16, 0),
        "grey4": write_png(tmp / "grey4.png", levels4, 4, 0),
        "grey1": write_png(tmp / "grey1.png", (LEVELS >= 1.0).astype(np.int64), 1, 0),
        "rgb8": write_png(tmp / "rgb8.png", np.stack([g8] * 3, -1), 8, 2),
        "rgb16": write_png(tmp / "rgb16.png", np.stack([g16] * 3, -1), 16, 2),
        "greyalpha8": write_png(tmp / "ga8.png", np.stack([g8, opaque8], -1), 8, 4),
        "greyalpha16": write_png(tmp / "ga16.png", np.stack([g16, opaque16], -1), 16, 4),
        "rgba8": write_png(tmp / "rgba8.png", np.stack([g8] * 3 + [opaque8], -1), 8, 6),
        "rgba16": write_png(tmp / "rgba16.png", np.stack([g16] * 3 + [opaque16], -1), 16, 6),
        "palette": write_png(tmp / "pal.png", g8, 8, 3, palette=palette),
    }


def test_the_header_is_read_from_the_file(tmp_path) -> None:
    paths = _each_mode(tmp_path)
    assert png_header(paths["grey16"]) == png_header(paths["grey16"])
    h = png_header(paths["rgba16"])
    assert (h.width, h.height, h.depth, h.colour_type) == (4, 4, 16, 6)


@pytest.mark.parametrize("mode", ["grey8", "grey16", "grey4", "grey1", "rgb8", "rgb16",
                                  "greyalpha8", "greyalpha16", "rgba8", "rgba16", "palette"])
def test_every_mode_reads_the_same_darkness(tmp_path, mode) -> None:
    grid = load_map(_each_mode(tmp_path)[mode])
    assert np.array_equal(grid.free, FREE), (mode, grid.free.astype(int))


def test_sixteen_bit_grey_is_read_at_its_own_depth(tmp_path) -> None:
    """The threshold on a 16-bit sample is the 8-bit threshold on its high byte: just below
    254 x 256 is an obstacle, 254 x 256 is free (Pillow's 8-bit conversion called both free)."""
    g = np.array([[PNG_FREE_THRESHOLD * 256 - 1, PNG_FREE_THRESHOLD * 256, 300, 65535]])
    grid = load_map(write_png(tmp_path / "edge16.png", g, 16, 0))
    assert grid.free.tolist() == [[False, True, False, True]]


def test_transparent_pixels_are_background(tmp_path) -> None:
    """Alpha is composited over white: a transparent black pixel is free, a half-transparent
    black one is grey (an obstacle), an opaque one keeps its darkness."""
    rgba = np.array([[[0, 0, 0, 0], [0, 0, 0, 128], [0, 0, 0, 255], [255, 255, 255, 255]]])
    grid = load_map(write_png(tmp_path / "alpha.png", rgba, 8, 6))
    assert grid.free.tolist() == [[True, False, False, True]]
    # a palette with a transparent entry (tRNS): entry 0 is black but transparent
    pal = write_png(tmp_path / "paltrns.png", np.array([[0, 1, 1, 0]]), 8, 3,
                    palette=np.array([[0, 0, 0], [255, 255, 255]]), trns=b"\x00")
    assert load_map(pal).free.tolist() == [[True, True, True, True]]


def test_sixteen_bit_grey_labels_keep_every_value(tmp_path) -> None:
    labels = np.array([[0, 1, 256, 257], [65535, 1, 0, 256]])
    arr = read_png_labels(write_png(tmp_path / "lab16.png", labels, 16, 0))
    assert np.array_equal(arr, labels)
    assert len(np.unique(arr)) == 5


def test_sixteen_bit_colour_labels_are_refused(tmp_path) -> None:
    rgb = np.zeros((2, 2, 3), dtype=np.int64)
    rgb[0, 0] = [1, 0, 0]  # differs from black only in the low byte
    with pytest.raises(MapError, match="16-bit RGB label image cannot be read faithfully"):
        read_png_labels(write_png(tmp_path / "lab_rgb16.png", rgb, 16, 2))


def test_a_sixteen_bit_map_solves_like_its_eight_bit_copy(tmp_path, capsys) -> None:
    """End to end (the issue's case): ``synth reach`` on a map with grey pillars gives the
    same locations and winning states as 8-bit and as 16-bit PNG."""
    base = load_map(SPECS / "maps" / "tiny_room.txt").free
    dark = np.where(base, 1.0, 0.3)  # 30 % grey obstacles, the case Pillow clipped to white
    g8 = write_png(tmp_path / "room8.png", np.round(dark * 255).astype(np.int64), 8, 0)
    g16 = write_png(tmp_path / "room16.png", np.round(dark * 65535).astype(np.int64), 16, 0)
    assert np.array_equal(load_map(g8).free, base)
    assert np.array_equal(load_map(g16).free, base)
    outs = []
    for path in (g8, g16):
        assert main(["reach", str(SPECS / "tiny_room.surv"), "--map", str(path),
                     "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        outs.append({k: v for k, v in out.items() if not k.endswith("seconds")})
    assert outs[0] == outs[1]
