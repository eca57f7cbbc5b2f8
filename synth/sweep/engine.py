"""Independent tasks on Dask distributed, with per-task limits and one retry: the engine of
``synth sweep`` and of the gain model's training data.

The one module that imports ``dask`` and ``distributed`` (tools/import_graph.py keeps it so).
An :class:`Engine` is either an embedded :class:`distributed.LocalCluster` of N worker processes
with one thread each (the default), or a client of a running scheduler (``tcp://host:port``);
the same code runs on both.  Each task is a call ``fn(item)`` of a module-level function
(picklable by reference) wrapped by :func:`attempt` on the worker, which never lets an exception
escape: it returns the value, or the error as text, with the task's wall time and the peak
resident memory of the worker process while it ran.

What the client does (docs/sweeps.md, "Limits, failures, retries"):

* every attempt announces its start on the worker (a Dask event on :data:`TOPIC`); the client
  times the attempt from that moment, and an attempt over the time limit is cancelled and its
  worker process ended (a Python thread cannot be stopped otherwise): its nanny starts a fresh
  one;
* the attempt samples its process's memory; over the memory limit it says so on the same topic
  and is stopped the same way; on the embedded cluster the nanny also restarts a worker that
  passes :data:`NANNY_MARGIN` times the limit (memory that grows faster than it is sampled;
  one task per worker, so a worker's memory is its task's);
* a task that raised, ran over a limit, or whose worker died while running it is recorded with
  its error and tried once more (``retries``, default 1); an input error
  (:class:`~synth.errors.SynthError`, deterministic) is not retried.  A task that was only
  queued on a worker that died is resubmitted without counting as a try;
* nothing of this is fatal: :meth:`Engine.run` calls ``on_outcome`` once per item, done or
  failed, as soon as it is known.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
import traceback
import uuid
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from synth.errors import SynthError

TOPIC = "synth-sweep"
SAMPLE_SECONDS = 0.05
NANNY_MARGIN = 1.25  # the nanny's limit over the task's: the backstop for memory sampled too late
MAX_REQUEUES = 10  # resubmissions of an attempt that never started (its worker died first)
PROBE_SECONDS = 5.0  # how long the scheduler probe waits for a Dask handshake
CONNECT_SECONDS = 10.0  # how long to try to reach a scheduler
HEAL_SECONDS = 2.0  # how often the local cluster's size is checked


@dataclass
class Outcome:
    """What became of one item: ``status`` ``done`` (``value`` is ``fn(item)``) or ``failed``
    (``kind``: ``input``, ``error``, ``timeout``, ``memory`` or ``worker died``; ``error`` the
    message of the last try); ``failures`` lists every failed try."""

    key: str
    status: str
    value: object = None
    error: str | None = None
    kind: str | None = None
    attempts: int = 1
    failures: list[dict] = field(default_factory=list)
    seconds: float | None = None
    peak_rss: int | None = None
    worker: str | None = None


def _memory_sampler(limit: int | None, on_over: Callable[[int], None]):
    """A thread sampling this process's resident memory every :data:`SAMPLE_SECONDS`; returns
    ``(stop, peak)`` where ``stop()`` ends it and ``peak()`` is the largest sample."""
    import psutil

    proc = psutil.Process()
    peak = [proc.memory_info().rss]
    done = threading.Event()
    told = [False]

    def loop() -> None:
        while not done.wait(SAMPLE_SECONDS):
            rss = proc.memory_info().rss
            peak[0] = max(peak[0], rss)
            if limit is not None and rss > limit and not told[0]:
                told[0] = True
                on_over(rss)

    t = threading.Thread(target=loop, name="synth-memory-sampler", daemon=True)
    t.start()

    def stop() -> None:
        done.set()
        t.join()
        peak[0] = max(peak[0], proc.memory_info().rss)

    return stop, lambda: peak[0]


def attempt(item: object, key: str, fn: Callable[[object], object],
            memory_limit: int | None = None) -> dict:
    """Run ``fn(item)`` on a worker (one try of one task, Dask key ``key``): announce the start,
    sample memory, and return ``{"status": "done"|"input"|"error", "value", "error", "seconds",
    "peak_rss", "worker"}``; never raises."""
    try:
        from distributed import get_worker

        worker = get_worker()
        where = worker.address
    except (ImportError, ValueError):  # called outside a worker (tests of fn alone)
        worker, where = None, f"pid {os.getpid()}"

    def tell(event: str, **extra: object) -> None:
        if worker is not None:
            worker.log_event(TOPIC, {"event": event, "key": key, "worker": where,
                                     "pid": os.getpid(), **extra})

    tell("start")
    stop, peak = _memory_sampler(memory_limit, lambda rss: tell("memory", rss=rss))
    t0 = time.perf_counter()
    out: dict = {"status": "done", "value": None, "error": None}
    try:
        out["value"] = fn(item)
    except SynthError as exc:
        out.update(status="input", error=str(exc))
    except Exception as exc:  # any failure of the task is a result, never the sweep's end
        frame = traceback.extract_tb(exc.__traceback__)[-1:]
        at = f" ({os.path.basename(frame[0].filename)}:{frame[0].lineno})" if frame else ""
        out.update(status="error", error=f"{type(exc).__name__}: {exc}{at}")
    finally:
        stop()
    out.update(seconds=time.perf_counter() - t0, peak_rss=int(peak()), worker=where)
    return out


@dataclass
class _Try:
    item_key: str
    item: object
    number: int
    future: object
    started: float | None = None
    worker: str | None = None
    requeues: int = 0


def _mib(n: int | None) -> str:
    return "?" if n is None else f"{n / 2**20:,.0f} MiB"


def parse_scheduler(address: str) -> tuple[str, int]:
    """``tcp://HOST:PORT`` (or ``HOST:PORT``) as (host, port); anything else, an empty
    address, another protocol (tls, ucx, inproc: not supported here) or a port outside
    1..65535, a :class:`SynthError` naming the flag."""
    where = f"--scheduler {address!r}"
    text = address.strip()
    if not text:
        raise SynthError(f"{where}: an empty address (leave the flag out for a local cluster)")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme != "tcp":
        raise SynthError(f"{where}: the {scheme}:// protocol is not supported; give the "
                         "scheduler's tcp://HOST:PORT address")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise SynthError(f"{where}: expected tcp://HOST:PORT with a port from 1 to 65535")
    return host.strip("[]"), int(port)


def probe_scheduler(address: str, seconds: float = PROBE_SECONDS) -> None:
    """Check, before Dask is asked to connect, that a Dask scheduler answers at ``address``:
    a scheduler greets a new connection with its handshake (a frame header: the message's
    length, then a small frame count), so a closed port, a silent peer (an HTTP server waits
    for a request) or a peer that sends something else is a one-line :class:`SynthError`
    within ``seconds``, instead of a long wait or an attempt to allocate what garbage bytes
    announce."""
    import socket

    host, port = parse_scheduler(address)
    where = f"--scheduler {address}"
    try:
        with socket.create_connection((host, port), timeout=seconds) as conn:
            conn.settimeout(seconds)
            head = b""
            while len(head) < 16:
                chunk = conn.recv(16 - len(head))
                if not chunk:
                    break
                head += chunk
    except TimeoutError:
        raise SynthError(f"{where}: no Dask scheduler answers there (nothing within "
                         f"{seconds:g} s)") from None
    except OSError as exc:
        raise SynthError(f"{where}: cannot connect: {exc.strerror or exc}") from None
    if len(head) < 16:
        raise SynthError(f"{where}: the peer closed the connection; not a Dask scheduler")
    total, frames = int.from_bytes(head[:8], "little"), int.from_bytes(head[8:16], "little")
    if not (0 < frames <= 64 and 16 <= total <= 1 << 20):
        raise SynthError(f"{where}: the peer does not speak Dask's protocol (its first bytes "
                         "are not a Dask handshake)")


class Engine:
    """Dask distributed for independent tasks (module docstring).  Use as a context manager::

        with Engine(workers=2, seconds=600, memory=4 * 2**30) as engine:
            engine.run(fn, [(key, item), ...], on_outcome)

    ``scheduler``: the address of a running scheduler, else an embedded local cluster of
    ``workers`` processes, one thread each.  ``memory``: bytes per task (default: the machine's
    memory shared by the local workers; on a remote cluster, only what the task's own sampler
    sees is enforced, next to the workers' own limits)."""

    def __init__(self, scheduler: str | None = None, workers: int = 2,
                 seconds: float | None = None, memory: int | None = None, retries: int = 1,
                 log: Callable[[str], None] | None = None) -> None:
        self.scheduler, self.workers = scheduler, workers
        self.seconds, self.memory, self.retries = seconds, memory, retries
        self.log = log or (lambda msg: None)
        self.client = None
        self.cluster = None
        self._events: list[dict] = []
        self._lock = threading.Lock()
        self.restarts = 0
        self._healed = 0.0

    # set-up --------------------------------------------------------------------------------
    def __enter__(self) -> Engine:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @staticmethod
    def _quiet() -> None:
        for name in ("distributed", "tornado", "asyncio", "bokeh"):
            logging.getLogger(name).setLevel(logging.CRITICAL)

    def _config(self) -> dict:
        return {
            "distributed.scheduler.worker-saturation": 1.0,  # one task per worker thread
            "distributed.worker.memory.target": False,
            "distributed.worker.memory.spill": False,
            "distributed.worker.memory.pause": False,
            "distributed.worker.memory.terminate": 1.0 if self.memory else False,
            "distributed.admin.tick.limit": "1h",  # long tasks hold the GIL: not a warning
            "distributed.worker.daemon": False,
        }

    def start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        self._quiet()
        if self.scheduler:
            probe_scheduler(self.scheduler)
            try:
                self.client = Client(self.scheduler, timeout=CONNECT_SECONDS)
            except Exception as exc:  # noqa: BLE001 - any failure to connect is one message
                raise SynthError(f"--scheduler {self.scheduler}: cannot connect: "
                                 f"{exc}") from None
        else:
            if self.memory is None:
                import psutil

                self.memory = psutil.virtual_memory().available // max(1, self.workers)
            with dask.config.set(self._config()), warnings.catch_warnings():
                # the scheduler's HTTP server (no dashboard) moves off a busy default port
                warnings.filterwarnings("ignore", "Port .* is already in use")
                self.cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    memory_limit=int(self.memory * NANNY_MARGIN), dashboard_address=None,
                    scheduler_kwargs={"allowed_failures": 0},
                    silence_logs=logging.CRITICAL,
                    host="127.0.0.1")
                self.client = Client(self.cluster)
        self.client.subscribe_topic(TOPIC, self._on_event)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            if self.client is not None:
                self.client.close(timeout=10)
        with contextlib.suppress(Exception):
            if self.cluster is not None:
                self.cluster.close(timeout=20)
        self.client = self.cluster = None

    def _on_event(self, event: tuple) -> None:
        with self._lock:
            self._events.append(event[1])

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1)["workers"]) if self.client else 0

    def worker_pids(self) -> dict[str, int]:
        """The process id of every worker (for tests that kill one)."""
        return self.client.run(os.getpid)

    # running -------------------------------------------------------------------------------
    def run(self, fn: Callable[[object], object], items: Iterable[tuple[str, object]],
            on_outcome: Callable[[Outcome], None]) -> None:
        """``fn(item)`` for every ``(key, item)``, ``on_outcome`` called once per key (done or
        failed) in the order they finish; returns when every key has its outcome."""
        from distributed import as_completed

        client = self.client
        assert client is not None, "Engine.start first"
        run_id = uuid.uuid4().hex[:8]
        pending: dict[str, _Try] = {}
        failures: dict[str, list[dict]] = {}
        ac = as_completed()

        def dask_key(item_key: str, number: int) -> str:
            return f"{item_key}-try{number}-{run_id}-{uuid.uuid4().hex[:6]}"

        def submit(batch: list[tuple[str, object, int, int]]) -> None:
            if not batch:
                return
            keys = [dask_key(k, n) for k, _, n, _ in batch]
            futs = client.map(attempt, [it for _, it, _, _ in batch], keys, key=keys,
                              pure=False, fn=fn, memory_limit=self.memory)
            for (k, it, n, rq), dk, fut in zip(batch, keys, futs, strict=True):
                pending[dk] = _Try(k, it, n, fut, requeues=rq)
                ac.add(fut)

        def finish(tr: _Try, out: Outcome) -> None:
            out.failures = failures.pop(tr.item_key, [])
            on_outcome(out)

        def fail(tr: _Try, kind: str, error: str, seconds: float | None = None,
                 peak: int | None = None) -> None:
            failures.setdefault(tr.item_key, []).append(
                {"attempt": tr.number, "kind": kind, "error": error, "worker": tr.worker})
            if kind != "input" and tr.number <= self.retries:
                submit([(tr.item_key, tr.item, tr.number + 1, 0)])
                return
            finish(tr, Outcome(tr.item_key, "failed", error=error, kind=kind,
                               attempts=tr.number, seconds=seconds, peak_rss=peak,
                               worker=tr.worker))

        def stop(dk: str, kind: str, error: str) -> None:
            # end the worker first: a cancelled task frees its slot on the scheduler at once,
            # and a task sent there meanwhile would die with the worker
            tr = pending.pop(dk)
            self._restart(tr.worker)
            tr.future.cancel()
            fail(tr, kind, error, time.monotonic() - (tr.started or time.monotonic()))

        submit([(k, it, 1, 0) for k, it in items])
        while pending:
            with self._lock:
                events, self._events = self._events, []
            for ev in events:
                tr = pending.get(ev.get("key", ""))
                if tr is None:
                    continue
                if ev["event"] == "start":
                    tr.started, tr.worker = time.monotonic(), ev.get("worker")
                elif ev["event"] == "memory":
                    stop(ev["key"], "memory", f"over the memory limit of {_mib(self.memory)} "
                                              f"(the worker held {_mib(ev.get('rss'))})")
            for fut in ac.next_batch(block=False):
                tr = pending.pop(fut.key, None)
                if tr is None:  # cancelled by a limit, already recorded
                    continue
                self._completed(tr, fut, fail, submit, finish)
            self._heal()
            if self.seconds is not None:
                now = time.monotonic()
                for dk, tr in list(pending.items()):
                    if tr.started is not None and now - tr.started > self.seconds:
                        stop(dk, "timeout", f"over the time limit of {self.seconds:g} s")
            time.sleep(0.005)

    def _completed(self, tr: _Try, fut, fail, submit, finish) -> None:
        from distributed import KilledWorker

        if fut.status == "finished":
            r = fut.result()
            fut.release()
            if r["status"] == "done":
                finish(tr, Outcome(tr.item_key, "done", r["value"], attempts=tr.number,
                                   seconds=r["seconds"], peak_rss=r["peak_rss"],
                                   worker=r["worker"]))
            else:
                tr.worker = r["worker"]
                fail(tr, "input" if r["status"] == "input" else "error", r["error"],
                     r["seconds"], r["peak_rss"])
            return
        if fut.status == "cancelled":  # pragma: no cover - only our own cancellations
            return
        exc = fut.exception()
        fut.release()
        if isinstance(exc, KilledWorker):
            if tr.started is None:
                if tr.requeues < MAX_REQUEUES:
                    submit([(tr.item_key, tr.item, tr.number, tr.requeues + 1)])
                    return
                fail(tr, "worker died", f"its worker died {tr.requeues + 1} times before it "
                                        "started (crashes, or other tasks stopped at a limit)")
                return
            mem = f"; memory limit {_mib(self.memory)}" if self.memory else ""
            fail(tr, "worker died", f"the worker died while running it (killed, crashed or "
                                    f"out of memory{mem})")
            return
        fail(tr, "error", f"{type(exc).__name__}: {exc}")

    def _heal(self) -> None:
        """Bring the local cluster back to its size: a nanny whose worker died again while it
        was starting gives up, and the cluster would shrink with every such death."""
        now = time.monotonic()
        if self.cluster is None or now - self._healed < HEAL_SECONDS:
            return
        self._healed = now
        if len(self.cluster.workers) < self.workers:
            self.log(f"the local cluster lost a worker: starting {self.workers} again")
            self.cluster.scale(self.workers)

    def _restart(self, worker: str | None) -> None:
        """End the process of ``worker`` (the only way to stop a task's thread); its nanny
        starts a fresh one.  A worker without a nanny is gone for the rest of the run."""
        if worker is None or self.client is None:
            return
        self.restarts += 1
        try:
            self.client.run(os._exit, 1, workers=[worker], on_error="ignore")
        except Exception as exc:  # the worker went away first: nothing left to stop
            self.log(f"stopping {worker}: {type(exc).__name__}: {exc}")


def run_tasks(fn: Callable[[object], object], items: list[tuple[str, object]],
              scheduler: str | None = None, workers: int = 2,
              on_outcome: Callable[[Outcome], None] | None = None,
              seconds: float | None = None, memory: int | None = None) -> dict[str, Outcome]:
    """Every item through a fresh :class:`Engine`; the outcomes by key."""
    out: dict[str, Outcome] = {}

    def keep(o: Outcome) -> None:
        out[o.key] = o
        if on_outcome is not None:
            on_outcome(o)

    with Engine(scheduler, workers, seconds=seconds, memory=memory) as engine:
        engine.run(fn, items, keep)
    return out
