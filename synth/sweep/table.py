"""The results table: one row per point of the sweep, every figure its task measured.

Columns, in order: ``point`` (the digest), ``status`` (``done`` | ``failed``), ``spec``,
``map``, one column per grid key (the values as the sweep file gives them), the figures of the
stages (:mod:`synth.sweep.stages`, in the order first met), then ``seconds`` (the task's wall
time on its worker), ``peak_rss_mib``, ``attempts``, ``worker``, ``error_kind`` and ``error``.
Written as CSV (``OUT/table.csv``), atomically; a figure a point did not measure is empty.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable
from pathlib import Path

from synth.model.grid import atomic_write_bytes

TAIL = ("seconds", "peak_rss_mib", "attempts", "worker", "error_kind", "error")


def rows(records: Iterable[dict], grid_keys: list[str]) -> tuple[list[str], list[dict]]:
    """The table's columns and rows of ``records`` (the log's latest record per point)."""
    figure_keys: list[str] = []
    out = []
    for rec in records:
        figs = rec.get("figures") or {}
        for k in figs:
            if k not in figure_keys and k not in grid_keys:
                figure_keys.append(k)
        row = {"point": rec["point"], "status": rec["status"], "spec": rec.get("spec"),
               "map": rec.get("map")}
        params = rec.get("params") or {}
        for k in grid_keys:
            v = params.get(k)
            row[k] = json.dumps(v) if isinstance(v, list) else v
        row.update({k: v for k, v in figs.items() if k not in grid_keys})
        row.update(seconds=rec.get("seconds"), peak_rss_mib=rec.get("peak_rss_mib"),
                   attempts=rec.get("attempts"), worker=rec.get("worker"),
                   error_kind=rec.get("kind"), error=rec.get("error"))
        out.append(row)
    columns = ["point", "status", "spec", "map", *grid_keys, *figure_keys, *TAIL]
    return columns, out


def write_csv(path: Path, records: Iterable[dict], grid_keys: list[str]) -> int:
    """Write the table; returns its number of rows."""
    columns, table = rows(records, grid_keys)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in table:
        w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    atomic_write_bytes(path, buf.getvalue().encode())
    return len(table)
