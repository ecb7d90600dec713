"""Batches of independent runs on Dask distributed.

Every batch of the studies — a claim map's runs, a study's in-process cases
and seeds, the analysis of many bags — goes through :class:`Batches`:

- ``--workers N``: an embedded ``LocalCluster`` of N single-threaded worker
  processes (default: the machine's cores), nothing to set up;
- ``--scheduler ADDRESS`` (or ``DASK_SCHEDULER_ADDRESS``): the same runs on
  an existing cluster (its workers need this workspace sourced);
- ``--workers 0``: serial, in this process (the reference for "same bits").

A run is a module-level function of one picklable job; its result comes back
pickled, so a distributed run gives the serial run's bits (tested). Results
are cached by content (:mod:`rehab_studies.run_cache`) unless ``--no-cache``.
Progress goes to stderr (:mod:`rehab_studies.progress`), with the Dask
dashboard's address (or why there is none).
"""
from __future__ import annotations

import argparse
import importlib.util
import logging
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from rehab_studies.progress import Progress
from rehab_studies.run_cache import RunCache, default_dir

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not Linux
        return os.cpu_count() or 1


def add_batch_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--no-cache``, ``--cache-dir`` (every study and map)."""
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help=f"worker processes of the embedded Dask cluster (default: the cores, {cores()} here); "
                             "0 = serial, in this process")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help=f"run on an existing Dask cluster (default: ${SCHEDULER_ENV} if set, else embedded)")
    parser.add_argument("--no-cache", action="store_true", help="run every run again (the cache is not read)")
    parser.add_argument("--cache-dir", default=None, metavar="DIR",
                        help="where runs are cached by content (default bags/cache/runs; $REHAB_CACHE_DIR)")


@dataclass(frozen=True)
class BatchOptions:
    """How a command runs its batches."""

    workers: int | None = None          # None: the cores; 0: serial in this process
    scheduler: str | None = None        # an existing cluster (else $DASK_SCHEDULER_ADDRESS, else embedded)
    cache_dir: Path | None = None       # None: no cache
    json_lines: bool = False            # a JSON line per finished item (on stderr)
    progress: bool = True

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> BatchOptions:
        workers = getattr(args, "workers", None)
        if workers is not None and workers < 0:
            raise ValueError("--workers must be >= 0")
        no_cache = bool(getattr(args, "no_cache", False))
        cache_dir = None if no_cache else Path(getattr(args, "cache_dir", None) or default_dir())
        return cls(workers=workers, scheduler=getattr(args, "scheduler", None) or os.environ.get(SCHEDULER_ENV) or None,
                   cache_dir=cache_dir, json_lines=bool(getattr(args, "json", False)))

    @property
    def serial(self) -> bool:
        return self.workers == 0 and not self.scheduler


@dataclass
class BatchStats:
    """What one batch did."""

    label: str
    jobs: int
    ran: int
    cached: int
    wall_s: float
    where: str
    workers: int

    def as_dict(self) -> dict[str, Any]:
        return {"label": self.label, "jobs": self.jobs, "ran": self.ran, "cached": self.cached,
                "wall_s": self.wall_s, "where": self.where, "workers": self.workers}


@dataclass
class Batches:
    """The cluster (started on the first batch that needs one) and the cache of
    one command; use as a context manager so the embedded cluster is closed."""

    options: BatchOptions = field(default_factory=BatchOptions)
    stream: TextIO | None = None
    history: list[BatchStats] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.cache = RunCache(self.options.cache_dir) if self.options.cache_dir is not None else None
        self._client: Any = None
        self._cluster: Any = None
        self._where = "serial (this process)"
        self._workers = 1

    def __enter__(self) -> Batches:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def log(self, msg: str) -> None:
        if self.options.progress:
            print(msg, file=self.stream or sys.stderr, flush=True)

    # ------------------------------------------------------------------ the cluster
    def _connect(self) -> Any:
        if self._client is not None:
            return self._client
        from distributed import Client, LocalCluster

        has_bokeh = importlib.util.find_spec("bokeh") is not None
        if self.options.scheduler:
            self._client = Client(self.options.scheduler)
            self._where = f"Dask cluster at {self.options.scheduler}"
        else:
            n = self.options.workers if self.options.workers is not None else cores()
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=0,
                                         dashboard_address=":0" if has_bokeh else None,
                                         silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
            self._where = f"embedded Dask LocalCluster, {n} worker process{'es' if n != 1 else ''}"
        self._workers = max(1, len(self._client.scheduler_info(n_workers=-1).get("workers", {})))
        dash = self._client.dashboard_link if has_bokeh else None
        self.log(f"[dask] {self._where}; dashboard: "
                 + (dash if dash else "unavailable (bokeh is not installed)" if not has_bokeh else "unavailable"))
        return self._client

    def warm_up(self, modules: Sequence[str]) -> None:
        """Start the cluster and import ``modules`` on every worker (serial: here)."""
        import importlib

        if self.options.serial:
            for name in modules:
                importlib.import_module(name)
            return
        client = self._connect()
        for name in modules:
            client.run(importlib.import_module, name)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    # ------------------------------------------------------------------ one batch
    def map(self, fn: Callable[[Any], Any], jobs: Sequence[Any], label: str,
            on_result: Callable[[int, Any], dict[str, Any] | None] | None = None,
            progress: bool = True, unit: str = "runs", cache: bool = True) -> list[Any]:
        """``[fn(job) for job in jobs]``, on the cluster (or serially), cached.

        ``on_result(index, result)`` is called in this process as each run
        finishes (cached ones first); what it returns goes into that run's
        JSON line. ``progress``: a bar of this batch's runs (False: the caller
        shows its own). ``cache``: False for runs whose job is not their
        content (a bag's path). A batch of one run, with no cluster started
        yet and none given, runs here: a cluster would only add its start."""
        t0 = time.monotonic()
        results: list[Any] = [None] * len(jobs)
        keys: list[str | None] = [None] * len(jobs)
        todo: list[int] = []
        cached = 0
        store = self.cache if cache else None
        for i, job in enumerate(jobs):
            if store is not None:
                keys[i] = store.key(fn, job)
                hit, value = store.get(keys[i])
                if hit:
                    results[i] = value
                    cached += 1
                    continue
            todo.append(i)
        bar = Progress(label, len(jobs), unit, stream=self.stream, json_lines=self.options.json_lines,
                       enabled=self.options.progress) if progress is True else None
        if bar is not None:
            bar.start()

        def finished(i: int, value: Any, was_cached: bool) -> None:
            results[i] = value
            if not was_cached and store is not None and keys[i] is not None:
                store.put(keys[i], value)
            info = on_result(i, value) if on_result is not None else None
            if bar is not None:
                bar.advance(1, {"index": i, "cached": was_cached, **(info or {})})

        pending = set(todo)
        for i in range(len(jobs)):
            if i not in pending:
                finished(i, results[i], True)
        here = self.options.serial or (len(todo) == 1 and self._client is None and not self.options.scheduler)
        if todo and here:
            for i in todo:
                finished(i, fn(jobs[i]), False)
        elif todo:
            from distributed import as_completed

            client = self._connect()
            futures = {client.submit(fn, jobs[i], pure=False, key=f"{label}-{i}-{os.getpid()}-{time.time_ns()}"): i
                       for i in todo}
            for fut, value in as_completed(list(futures), with_results=True):
                finished(futures[fut], value, False)
        if bar is not None:
            bar.close()
        stats = BatchStats(label, len(jobs), len(todo), cached, time.monotonic() - t0,
                           self._where if todo and not here else ("serial (this process)" if todo else "cache"),
                           self._workers if todo and not here else 1)
        self.history.append(stats)
        self.log(f"[{label}] {len(jobs)} runs: {len(todo)} ran ({stats.where}), {cached} from the cache, "
                 f"{stats.wall_s:.1f} s")
        return results
