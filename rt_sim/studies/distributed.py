"""The distributed engine: batch flights on Dask distributed.

By default an embedded ``LocalCluster`` on this machine: worker processes (one thread each),
every socket on 127.0.0.1, no dashboard. ``scheduler="tcp://HOST:PORT"`` sends the same tasks
to an existing Dask cluster instead (its workers must be able to import ``rt_sim`` of the same
version); the embedded cluster is then not started. ``scheduler="inprocess"`` runs the tasks
in this process, one after another, without Dask (tests, baselines).

An external cluster on this machine, loopback only (Dask's command-line tools otherwise open
their HTTP endpoint on all interfaces, dashboard or not)::

    dask scheduler --host 127.0.0.1 --port 8786 --no-dashboard --dashboard-address 127.0.0.1:0
    dask worker tcp://127.0.0.1:8786 --host 127.0.0.1 --nworkers 2 --nthreads 1 \
        --no-dashboard --dashboard-address 127.0.0.1:0
    rtsim montecarlo --runs 1000 --seed 1 --scheduler tcp://127.0.0.1:8786

Results are identical whichever runs them: a task is a pure function of its arguments (every
random draw is seeded from them) and results come back in submission order.

Numba: a worker compiles, or loads from the on-disk cache, the plant and flight-software
kernels the first time it imports and flies ``rt_sim``. ``Engine`` warms every worker once
(one short flight each) before the first task, so timings exclude it.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, Sequence

from tqdm import tqdm

from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario

LOOPBACK = "127.0.0.1"
INPROCESS = "inprocess"


class EngineError(ValueError):
    """A bad ``--scheduler`` or an unreachable cluster: one line for the CLI (exit status 2)."""


# Tasks per worker a map is cut into: a flight takes ~50 ms and a Dask task costs the
# scheduler and client about a millisecond of the same two cores, so flights travel in
# chunks; twenty per worker still balance the load and keep the progress bar moving.
CHUNKS_PER_WORKER = 20


def run_chunk(fn: Callable, arg_tuples: Sequence[tuple]) -> list[Any]:
    """One task: ``fn`` over a slice of a map's arguments, in order."""
    return [fn(*a) for a in arg_tuples]


def warm_worker() -> int:
    """Compile or load every numba kernel a batch flight uses; returns the worker's pid."""
    for steering in ("predictive", "logarithmic", "exponential"):
        stop = 0.0 if steering == "predictive" else 13.0
        fly_batch(load_scenario("nominal", {"fsw.steering": steering, "run.stop_s": stop}))
    return os.getpid()


def check_scheduler_address(address: str) -> str:
    """``tcp://HOST:PORT`` (or ``tls://``); raises EngineError with one line otherwise."""
    proto, sep, rest = address.partition("://")
    host, colon, port = rest.rpartition(":")
    if not sep or proto not in ("tcp", "tls") or not colon or not host or not port.isdigit():
        raise EngineError(f"--scheduler {address!r}: expected tcp://HOST:PORT")
    return address


class _Progress:
    """tqdm on stderr (a dependency: the bar every user gets), or nothing when disabled."""

    def __init__(self, total: int, desc: str, enabled: bool):
        self._bar = tqdm(total=total, desc=desc, unit="flight", file=sys.stderr,
                         dynamic_ncols=True, leave=True) if enabled else None

    def update(self, n: int = 1) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class Engine:
    """Runs ``fn(*args)`` for many argument tuples; a context manager.

    ``scheduler``: None (embedded loopback LocalCluster of ``n_workers`` processes),
    ``"tcp://HOST:PORT"`` (an existing cluster) or ``"inprocess"`` (no Dask).
    """

    def __init__(self, scheduler: str | None = None, n_workers: int = 2, progress: bool = True,
                 connect_timeout_s: float = 20.0, min_workers: int = 1):
        if scheduler not in (None, INPROCESS):
            check_scheduler_address(scheduler)
        if n_workers < 1:
            raise EngineError(f"--workers {n_workers}: must be at least 1")
        self.scheduler = scheduler
        self.n_workers = n_workers
        self.progress = progress
        self.connect_timeout_s = connect_timeout_s
        self.min_workers = min_workers            # an existing cluster: wait for this many
        self.cluster = None
        self.client = None
        self.worker_pids: list[int] = []

    # -- lifecycle -------------------------------------------------------------------------
    def start(self) -> "Engine":
        if self.scheduler == INPROCESS:
            warm_worker()
            self.worker_pids = [os.getpid()]
            return self
        from dask.distributed import Client, LocalCluster
        if self.scheduler is None:
            # dashboard off; the scheduler's bare HTTP endpoint (health, metrics) on a free
            # loopback port instead of its default 8787
            self.cluster = LocalCluster(host=LOOPBACK, scheduler_port=0, dashboard_address=None,
                                        processes=True, n_workers=self.n_workers,
                                        threads_per_worker=1, worker_dashboard_address=None,
                                        scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"})
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.scheduler, timeout=f"{self.connect_timeout_s}s")
            except (OSError, TimeoutError) as exc:
                raise EngineError(f"--scheduler {self.scheduler}: cannot connect "
                                  f"({exc.__class__.__name__})") from None
            try:
                self.client.wait_for_workers(self.min_workers, timeout=self.connect_timeout_s)
            except (OSError, TimeoutError):
                self.client.close()
                raise EngineError(f"--scheduler {self.scheduler}: fewer than "
                                  f"{self.min_workers} workers joined within "
                                  f"{self.connect_timeout_s:.0f} s") from None
        pids = self.client.run(warm_worker)
        self.worker_pids = sorted(pids.values())
        return self

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def __enter__(self) -> "Engine":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def description(self) -> str:
        if self.scheduler == INPROCESS:
            return "in process (serial)"
        if self.scheduler is None:
            addr = self.cluster.scheduler_address if self.cluster is not None else "?"
            return f"embedded local cluster {addr}, {self.n_workers} workers"
        return f"cluster {self.scheduler}, {len(self.worker_pids)} workers"

    # -- work ------------------------------------------------------------------------------
    def map(self, fn: Callable, arg_tuples: Sequence[tuple], desc: str = "flights") -> list[Any]:
        """``[fn(*a) for a in arg_tuples]``, in that order, on the engine's workers."""
        bar = _Progress(len(arg_tuples), desc, self.progress)
        try:
            if self.scheduler == INPROCESS:
                out = []
                for a in arg_tuples:
                    out.append(fn(*a))
                    bar.update()
                return out
            if self.client is None:
                raise RuntimeError("Engine.map before start()")
            from dask.distributed import as_completed
            args = list(arg_tuples)
            n_chunks = max(1, len(self.worker_pids) * CHUNKS_PER_WORKER)
            size = max(1, -(-len(args) // n_chunks))
            chunks = [args[i:i + size] for i in range(0, len(args), size)]
            futures = [self.client.submit(run_chunk, fn, c, pure=False) for c in chunks]
            sizes = {f.key: len(c) for f, c in zip(futures, chunks)}
            for f in as_completed(futures):
                bar.update(sizes[f.key])
            result = [r for part in self.client.gather(futures) for r in part]
            self.client.cancel(futures)
            return result
        finally:
            bar.close()


def timed_map(engine: Engine | None, fn: Callable, arg_tuples: Sequence[tuple],
              desc: str) -> tuple[list[Any], float, str]:
    """``engine.map`` (a started Engine; None: an in-process one, started and closed here),
    timed: (results, wall seconds of the map, the engine's description)."""
    own = engine is None
    if own:
        engine = Engine(INPROCESS, progress=False).start()
    try:
        t0 = time.perf_counter()
        results = engine.map(fn, arg_tuples, desc=desc)
        return results, time.perf_counter() - t0, engine.description
    finally:
        if own:
            engine.close()
