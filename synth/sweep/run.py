"""A whole sweep: read the sweep file, skip the points already finished, run the rest on the
engine, log each result as it arrives, then write the table, the pictures and a summary.

Outputs in ``OUT`` (default ``out/NAME``, NAME the sweep file's name): ``results.jsonl`` (the
append-only result log, :mod:`synth.sweep.results`), ``table.csv``, ``img/*.png``,
``summary.json``, and ``maps/`` for generated maps.  Nothing is created when the sweep file or
one of its inputs is bad (every input is checked before the folder is made).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from synth.errors import SynthError
from synth.model.grid import atomic_write_bytes
from synth.sweep.points import Point, display, expand, write_generated
from synth.sweep.results import LOG_NAME, ResultLog, latest
from synth.sweep.sweepfile import load_sweep


def _record(point: Point, outcome) -> dict:
    return {
        "point": point.id, "status": outcome.status, "spec": point.spec_label,
        "map": point.map_label, "params": point.params, "tasks": list(point.task.tasks),
        "figures": outcome.value if outcome.status == "done" else {},
        "error": outcome.error, "kind": outcome.kind, "attempts": outcome.attempts,
        "failures": outcome.failures, "seconds": outcome.seconds,
        "peak_rss_mib": None if outcome.peak_rss is None else round(outcome.peak_rss / 2**20, 1),
        "worker": outcome.worker, "finished": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _bar(total: int):
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    return tqdm(total=total, desc="sweep", unit="point", file=sys.stderr, dynamic_ncols=True,
                mininterval=0.5 if tty else 5.0, smoothing=0.1)


def run_sweep(path: str | os.PathLike, out: str | os.PathLike | None = None,
              scheduler: str | None = None, workers: int | None = None,
              retry_failed: bool = False, extras: dict[str, Callable] | None = None,
              log: Callable[[str], None] | None = None, progress: bool = True) -> dict:
    """Run the sweep of ``path``; the summary (the JSON of ``synth sweep``)."""
    from synth.sweep.engine import Engine

    log = log or (lambda msg: None)
    t0 = time.perf_counter()
    sf = load_sweep(path)
    out_dir = Path(out) if out is not None else Path("out") / sf.name
    if out_dir.exists() and not out_dir.is_dir():
        raise SynthError(f"--out {out_dir}: exists and is not a folder")
    expand(sf, [], extras)  # every input checked before anything is written
    engine = Engine(scheduler, workers or 1, seconds=sf.limits.seconds,
                    memory=sf.limits.memory, log=log)
    if scheduler:
        engine.start()  # an unreachable scheduler is an error before anything is written
    try:
        return _run(sf, out_dir, engine, workers, retry_failed, extras, log, progress, t0)
    finally:
        engine.close()


def _run(sf, out_dir: Path, engine, workers: int | None, retry_failed: bool,
         extras: dict[str, Callable] | None, log: Callable[[str], None], progress: bool,
         t0: float) -> dict:
    from synth.sweep.stages import run_point

    scheduler = engine.scheduler
    with ResultLog(out_dir) as rlog:
        generated = write_generated(sf.generate, out_dir / "maps")
        points = expand(sf, generated, extras)
        earlier = latest(rlog.path)
        todo = [p for p in points if p.id not in earlier
                or (retry_failed and earlier[p.id]["status"] != "done")]
        by_id = {p.id: p for p in points}
        n_workers = workers or max(1, min(os.cpu_count() or 1, len(todo)))
        where = scheduler or f"a local cluster of {n_workers} workers"
        log(f"sweep {sf.name}: {len(points)} points, {len(points) - len(todo)} finished "
            f"earlier, " + (f"{len(todo)} to run on {where}" if todo else "nothing to run"))
        ran: Counter = Counter()
        restarts = 0
        try:
            if todo:
                bar = _bar(len(todo)) if progress else None

                def done(outcome) -> None:
                    rec = _record(by_id[outcome.key], outcome)
                    rlog.append(rec)
                    earlier[outcome.key] = rec
                    ran[outcome.status] += 1
                    ran["retried"] += outcome.attempts > 1
                    if bar is not None:
                        bar.set_postfix(failed=ran["failed"], refresh=False)
                        bar.update(1)

                try:
                    if engine.client is None:
                        engine.workers = n_workers
                        engine.start()
                    engine.run(run_point, [(p.id, p.task) for p in todo], done)
                finally:
                    restarts = engine.restarts
                    if bar is not None:
                        bar.close()
        finally:
            summary = _finish(sf, points, earlier, out_dir, redraw=bool(ran) or not
                              (out_dir / "table.csv").exists())
    summary.update(ran=ran["done"] + ran["failed"], ran_done=ran["done"],
                   ran_failed=ran["failed"], retried=ran["retried"], restarts=restarts,
                   skipped=len(points) - len(todo),
                   workers=n_workers if todo and not scheduler else None,
                   scheduler=scheduler or "local", seconds=time.perf_counter() - t0)
    atomic_write_bytes(out_dir / "summary.json", (json.dumps(summary, indent=1) + "\n").encode())
    return summary


def _finish(sf, points: list[Point], records: dict[str, dict], out_dir: Path,
            redraw: bool = True) -> dict:
    """Table, pictures and counts of every point of the sweep that has a record (the table and
    pictures are left as they are when ``redraw`` is false: nothing new was recorded)."""
    from synth.sweep.pictures import NAMES, draw_all
    from synth.sweep.table import write_csv

    recs = [records[p.id] for p in points if p.id in records]
    table = out_dir / "table.csv"
    if redraw:
        write_csv(table, recs, list(sf.grid))
        pictures = draw_all(recs, out_dir / "img")
    else:
        pictures = [p for p in (out_dir / "img" / n for n in NAMES) if p.exists()]
    status = Counter(r["status"] for r in recs)
    kinds = Counter(r.get("kind") for r in recs if r["status"] != "done")
    return {"tasks": len(points), "done": status["done"], "failed": status["failed"],
            "unfinished": len(points) - len(recs), "failures": dict(kinds),
            "table": display(table), "log": display(out_dir / LOG_NAME),
            "pictures": [display(p) for p in pictures], "out": display(out_dir)}
