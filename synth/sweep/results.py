"""The result log of a sweep: one JSON line per finished point, appended as each task ends.

``OUT/results.jsonl`` is append-only.  Each record is written by one ``write`` of a whole line
on a file opened with ``O_APPEND``, then ``fsync``: a record is either all there or (a line cut
by a crash, without its newline) ignored when the log is read, so an interrupted sweep loses at
most the records being written, and a rerun skips every point with a record
(docs/sweeps.md, "Resuming").  A lock file keeps two sweeps from writing one folder at once.
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path

from synth.errors import SynthError

LOG_NAME = "results.jsonl"


#: the keys every record has, with their types (a record without them is not a result)
RECORD_KEYS = {"point": str, "status": str}


def read_records(path: Path) -> Iterator[dict]:
    """Every complete, well-formed record of the log (a cut last line is skipped, and so is a
    line that is not a JSON object with a string ``point`` and ``status``)."""
    if not path.exists():
        return
    from synth.inputs import input_problem

    why = input_problem(path)
    if why is not None:
        raise SynthError(f"the sweep's result log cannot be read: {why}", file=str(path))
    with open(path, "rb") as fh:
        for raw in fh:
            if not raw.endswith(b"\n"):
                break  # cut by a crash while it was written
            try:
                rec = json.loads(raw)
            except ValueError:
                continue
            if isinstance(rec, dict) and all(isinstance(rec.get(k), t)
                                             for k, t in RECORD_KEYS.items()):
                yield rec


def latest(path: Path) -> dict[str, dict]:
    """The last record of every point (a rerun with ``--retry-failed`` appends newer ones)."""
    out: dict[str, dict] = {}
    for rec in read_records(path):
        out[rec["point"]] = rec
    return out


class ResultLog:
    """The append-only log in ``folder`` (created), held under an exclusive lock."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.path = folder / LOG_NAME
        try:
            folder.mkdir(parents=True, exist_ok=True)
            self._lock = open(folder / ".sweep.lock", "w")  # noqa: SIM115 - held until close
        except OSError as exc:
            raise SynthError(f"--out {folder}: cannot write here: {exc.strerror or exc}") \
                from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise SynthError(f"--out {folder}: another sweep is writing this folder") from None
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:  # a folder named results.jsonl, a read-only file ...
            self._lock.close()
            raise SynthError(f"--out {folder}: cannot write the result log {LOG_NAME}: "
                             f"{exc.strerror or exc}") from None
        self._cut_tail()

    def _cut_tail(self) -> None:
        """A line cut by a crash gets its newline, so the next record starts a line."""
        size = os.fstat(self._fd).st_size
        if size:
            with open(self.path, "rb") as fh:
                fh.seek(size - 1)
                if fh.read(1) != b"\n":
                    os.write(self._fd, b"\n")

    def append(self, record: dict) -> None:
        line = (json.dumps(record, default=_jsonable) + "\n").encode()
        os.write(self._fd, line)
        os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)
        fcntl.flock(self._lock, fcntl.LOCK_UN)
        self._lock.close()

    def __enter__(self) -> ResultLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _jsonable(x: object) -> object:
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
