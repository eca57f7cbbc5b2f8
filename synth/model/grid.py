"""Grid maps: the environment L of paper section II-A.

A map is a rectangular grid of cells, each free (in L) or an obstacle (in L^c).  Cell ``(row, col)``
has the index ``row * width + col`` (DESIGN.md section 2).

File formats
------------
* ASCII (``.txt`` / ``.map``): one line per row, ``.`` free, ``#`` obstacle.  Lines starting with
  ``;`` are comments and are skipped (their line numbers still count in error messages).
* PNG occupancy images: grey value ``>= threshold`` is free, anything darker is an obstacle.  The
  default threshold 254 follows the paper's authors (white 255 = free; DESIGN / reference maps
  README).  Colour images are converted to luminance first, 16-bit samples are read at their
  high byte and transparent pixels are composited over white (:func:`read_png_grey`), so the
  threshold means the same darkness in every PNG mode.

Files are checked by content: a ``.png`` must hold PNG data and a text map must not hold image or
binary data; a leading UTF-8 byte-order mark is accepted; at most :data:`MAX_MAP_CELLS` cells.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.errors import MapError, describe_char

FREE_CHAR = "."
OBSTACLE_CHAR = "#"
PNG_FREE_THRESHOLD = 254


@dataclass(frozen=True, eq=False)
class GridMap:
    """An immutable occupancy grid; ``free[r, c]`` is True iff cell (r, c) is in L."""

    free: np.ndarray
    name: str = "map"
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        arr = np.asarray(self.free)
        if arr.ndim != 2 or arr.size == 0:
            raise MapError("a map must be a non-empty 2-D grid", file=self.source)
        if arr.dtype != np.bool_:
            raise MapError(f"a map grid must be boolean, got {arr.dtype}", file=self.source)
        if not arr.any():
            raise MapError("the map has no free cell", file=self.source)
        arr = arr.copy()
        arr.setflags(write=False)
        object.__setattr__(self, "free", arr)

    # geometry ------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    @property
    def height(self) -> int:
        return self.free.shape[0]

    @property
    def width(self) -> int:
        return self.free.shape[1]

    @property
    def n_free(self) -> int:
        return int(self.free.sum())

    def index(self, row: int, col: int) -> int:
        return row * self.width + col

    def cell(self, index: int) -> tuple[int, int]:
        return divmod(int(index), self.width)

    def in_bounds(self, row: int, col: int) -> bool:
        return 0 <= row < self.height and 0 <= col < self.width

    def free_cells(self) -> np.ndarray:
        """Flat indices of the free cells, ascending."""
        return np.flatnonzero(self.free.ravel())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GridMap) and np.array_equal(self.free, other.free)

    def __hash__(self) -> int:
        return hash((self.shape, self.free.tobytes()))

    def to_ascii(self) -> str:
        rows = ("".join(FREE_CHAR if f else OBSTACLE_CHAR for f in row) for row in self.free)
        return "\n".join(rows) + "\n"

    def __repr__(self) -> str:
        return f"GridMap({self.name!r}, {self.height}x{self.width}, free={self.n_free})"


# ASCII --------------------------------------------------------------------------------------
def parse_ascii(text: str, source: str | None = None, name: str | None = None) -> GridMap:
    """Parse an ASCII map; raises :class:`MapError` with ``FILE:LINE:COL`` on bad input.

    Blank lines before and after the grid are ignored; a blank line between two rows is an error.
    """
    text = text.removeprefix("\ufeff")
    rows: list[list[bool]] = []
    width = 0
    first_line = 0
    blank_after_rows: int | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.rstrip()
        if line.startswith(";"):
            continue
        if not line:
            if rows and blank_after_rows is None:
                blank_after_rows = lineno
            continue
        if blank_after_rows is not None:
            raise MapError("blank line inside the grid", file=source, line=blank_after_rows, col=1)
        row: list[bool] = []
        for colno, ch in enumerate(line, start=1):
            if ch == FREE_CHAR:
                row.append(True)
            elif ch == OBSTACLE_CHAR:
                row.append(False)
            else:
                raise MapError(
                    f"unknown map character {describe_char(ch)} (use '.' free, '#' obstacle)",
                    file=source, line=lineno, col=colno,
                )
        if not rows:
            width, first_line = len(row), lineno
        elif len(row) != width:
            raise MapError(
                f"ragged row: {len(row)} cells, expected {width} as on line {first_line}",
                file=source, line=lineno, col=min(len(row), width) + 1,
            )
        rows.append(row)
    if not rows:
        raise MapError("empty map", file=source, line=1, col=1)
    grid = np.array(rows, dtype=bool)
    if not grid.any():
        raise MapError("the map has no free cell", file=source, line=first_line, col=1)
    return GridMap(grid, name=name or (Path(source).stem if source else "map"), source=source)


MAX_MAP_CELLS = 4096 * 4096  # the largest map (or label image) accepted, in cells

# what a file's first bytes say it is (images are recognised by content, not by name)
SIGNATURES = ((b"\x89PNG\r\n\x1a\n", "PNG"), (b"\xff\xd8\xff", "JPEG"), (b"GIF87a", "GIF"),
              (b"GIF89a", "GIF"), (b"BM", "BMP"), (b"II*\x00", "TIFF"), (b"MM\x00*", "TIFF"),
              (b"RIFF", "RIFF (WebP?)"), (b"%PDF", "PDF"), (b"PK\x03\x04", "ZIP"),
              (b"\x1f\x8b", "gzip"))


def sniff(path: str | os.PathLike) -> str | None:
    """The file format its first bytes announce (``"PNG"``, ``"JPEG"``, ...), or None.  Only a
    regular file is opened (a FIFO would block, a device never end): anything else is a
    :class:`MapError` (:func:`synth.inputs.input_problem`)."""
    from synth.inputs import input_problem

    why = input_problem(path)
    if why is not None and why.kind not in ("missing", "folder"):
        raise MapError(f"cannot read: {why}", file=str(path))
    with open(path, "rb") as fh:
        head = fh.read(16)
    for magic, name in SIGNATURES:
        if head.startswith(magic):
            return name
    return None


def read_text_map(path: str | os.PathLike) -> str:
    """The text of an ASCII map or label file: UTF-8, a leading byte-order mark accepted;
    binary content (an image named like a text file) is a :class:`MapError` naming it."""
    path = str(path)
    try:
        kind = sniff(path)
        if kind is not None:
            raise MapError(f"this file holds {kind} data, not a text map (an image map must be "
                           "a .png file)", file=path)
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise MapError("map file not found", file=path) from None
    except IsADirectoryError:
        raise MapError("the map path is a folder", file=path) from None
    except OSError as exc:
        raise MapError(f"cannot read map: {exc.strerror or exc}", file=path) from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise MapError("UTF-16 text; save the map as UTF-8 ('.' free, '#' obstacle)", file=path)
    if len(data) > 2 * MAX_MAP_CELLS:
        raise MapError(f"the file has {len(data):,} bytes, more than a map of at most "
                       f"{MAX_MAP_CELLS:,} cells", file=path)
    if b"\x00" in data[:4096]:
        raise MapError("binary data, not a text map ('.' free, '#' obstacle)", file=path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise MapError("not UTF-8 text (use '.' free, '#' obstacle)", file=path, line=line,
                       col=col) from None


def load_ascii(path: str | os.PathLike) -> GridMap:
    path = str(path)
    grid = parse_ascii(read_text_map(path), source=path)
    if grid.free.size > MAX_MAP_CELLS:
        raise MapError(f"the map has {grid.free.size:,} cells; at most {MAX_MAP_CELLS:,} are "
                       "supported", file=path)
    return grid


# PNG ----------------------------------------------------------------------------------------
#: PNG colour types (IHDR byte 9) by name, for messages.
PNG_COLOUR_TYPES = {0: "grey", 2: "RGB", 3: "palette", 4: "grey + alpha", 6: "RGBA"}


@dataclass(frozen=True)
class PngHeader:
    """The PNG image header (IHDR): size, bits per sample and colour type."""

    width: int
    height: int
    depth: int
    colour_type: int


def png_header(path: str | os.PathLike) -> PngHeader:
    """The IHDR of a PNG file, read from its first 33 bytes (nothing is decoded).

    The header is the authority on the sample depth: Pillow opens 16-bit grey as mode ``I;16``
    but 16-bit colour as 8-bit ``RGB``/``RGBA`` (the high byte of each sample)."""
    with open(path, "rb") as fh:
        head = fh.read(33)
    if len(head) < 33 or head[12:16] != b"IHDR":
        raise MapError("unreadable PNG image: no image header (IHDR) after the signature",
                       file=str(path))
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    return PngHeader(w, h, head[24], head[25])


def _open_checked(path: str):
    """Check that ``path`` holds PNG data (whatever its name says) of at most
    :data:`MAX_MAP_CELLS` pixels, before any pixel is decoded; return its header."""
    try:
        kind = sniff(path)
    except FileNotFoundError:
        raise MapError("map image not found", file=path) from None
    except IsADirectoryError:
        raise MapError("the map path is a folder", file=path) from None
    except OSError as exc:
        raise MapError(f"cannot read map image: {exc.strerror or exc}", file=path) from None
    if kind != "PNG":
        what = f"{kind} data" if kind else "no PNG data"
        raise MapError(f"named .png but holds {what} (maps are PNG or ASCII text)", file=path)
    header = png_header(path)
    if header.width * header.height > MAX_MAP_CELLS:
        raise MapError(f"the image is {header.width} x {header.height} pixels; at most "
                       f"{MAX_MAP_CELLS:,} cells are supported", file=path)
    return header


def _decode(path: str, read):
    """Run ``read(img)`` on the opened image; decoder failures become :class:`MapError`."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                return read(img)
    except Image.DecompressionBombError as exc:
        raise MapError(f"the image is too large to decode ({exc})", file=path) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise MapError(f"unreadable PNG image: {exc}", file=path) from None


def read_png_grey(path: str | os.PathLike) -> np.ndarray:
    """The darkness of every pixel of a PNG map as grey on the 8-bit scale 0..255 (float).

    Every PNG mode means the same darkness at the same threshold:

    * grey at 1, 2, 4 or 8 bits: the sample scaled to 0..255 (a 2-bit 3 is 255);
    * 16-bit grey: the sample's high byte (``v >> 8``), the reading Pillow gives 16-bit colour,
      so a 16-bit grey and a 16-bit RGB pixel of the same value agree (Pillow's own conversion
      of 16-bit grey to 8 bits clips every value above 255 to white: a dark pillar became floor);
    * colour (RGB, palette): luminance ``(299 R + 587 G + 114 B) / 1000`` (ITU-R 601);
    * alpha (RGBA, grey + alpha, palette or grey with a transparent entry): composited over
      white, so a transparent pixel is background (free) and an opaque one keeps its grey.
    """
    path = str(path)
    header = _open_checked(path)

    def read(img) -> np.ndarray:
        if img.mode.startswith("I"):
            arr = np.asarray(img).astype(np.int64)
            if header.depth == 16:
                arr = arr >> 8
            if "transparency" in img.info:
                raise MapError("a 16-bit grey map with a transparent grey value (tRNS) is not "
                               "supported; save it without transparency", file=path)
            return arr.astype(np.float64)
        has_alpha = img.mode in ("RGBA", "LA", "PA") or "transparency" in img.info
        if not has_alpha:
            return np.asarray(img.convert("L"), dtype=np.float64)
        rgba = img.convert("RGBA")
        luma = np.asarray(rgba.convert("RGB").convert("L"), dtype=np.float64)
        alpha = np.asarray(rgba, dtype=np.float64)[..., 3] / 255.0
        return luma * alpha + 255.0 * (1.0 - alpha)

    return _decode(path, read)


def read_png_labels(path: str | os.PathLike) -> np.ndarray:
    """The pixels of a PNG label image as stored: one integer per pixel for grey (8 or 16 bit,
    every 16-bit value its own label) and palette images (the palette index), an ``(h, w, 4)``
    RGBA array for colour.  16-bit colour cannot be read faithfully (Pillow keeps the high byte
    of each sample, so colours that differ only in the low byte would merge into one label):
    refused with a :class:`MapError`."""
    path = str(path)
    header = _open_checked(path)
    if header.depth == 16 and header.colour_type != 0:
        kind = PNG_COLOUR_TYPES.get(header.colour_type, f"colour type {header.colour_type}")
        raise MapError(f"a 16-bit {kind} label image cannot be read faithfully (its colours "
                       "would be cut to 8 bits and could merge); save it with 8-bit channels "
                       "or as 16-bit grey", file=path)

    def read(img) -> np.ndarray:
        if img.mode.startswith("I"):
            return np.asarray(img).astype(np.int64)
        if img.mode in ("1", "L", "P"):
            return np.asarray(img).astype(np.int64)
        return np.asarray(img.convert("RGBA"))

    return _decode(path, read)


def load_png(path: str | os.PathLike, threshold: int = PNG_FREE_THRESHOLD) -> GridMap:
    """Load an occupancy image: luminance >= ``threshold`` is free."""
    path = str(path)
    grey = read_png_grey(path)
    free = grey >= threshold
    if not free.any():
        raise MapError(f"the map image has no free cell (threshold {threshold})", file=path)
    return GridMap(free, name=Path(path).stem, source=path)


def load_map(path: str | os.PathLike) -> GridMap:
    """Load a map by extension: ``.png`` images, anything else as ASCII (contents checked)."""
    if str(path).lower().endswith(".png"):
        return load_png(path)
    return load_ascii(path)


# saving (atomic: temporary file, then rename) -------------------------------------------------
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_ascii(grid: GridMap, path: str | os.PathLike) -> None:
    atomic_write_bytes(path, grid.to_ascii().encode())


def save_png(grid: GridMap, path: str | os.PathLike) -> None:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.where(grid.free, 255, 0).astype(np.uint8), mode="L").save(buf, "PNG")
    atomic_write_bytes(path, buf.getvalue())
