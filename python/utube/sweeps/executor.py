"""Where jobs run: one executor for a local process pool, Dask and any
``concurrent.futures.Executor``, used by the in-memory API (``run_jobs``) and by the
resumable file-backed sweep (``run_sweep``).

* ``workers=W``: a local pool of W spawned processes (default one per available
  core; ``workers=1`` runs the jobs one after another in this process);
* ``scheduler=``: a Dask cluster, given a ``dask.distributed.Client`` or a scheduler
  address such as ``"tcp://host:8786"``; ``local_cluster=N`` starts a
  ``LocalCluster`` of N single-threaded worker processes;
* ``executor=``: any ``concurrent.futures.Executor`` (mpi4py's ``MPIPoolExecutor``,
  a ``ThreadPoolExecutor``).

A job depends only on its own fields, so every way gives the same bits.

Workers stop with their sweep. A pool worker watches the process that started it
(``_watch_parent``: the parent's pid, polled every ``PARENT_POLL`` seconds): when that
process dies, even by ``kill -9``, the worker kills itself at once, so its run file is
left as a kill leaves it (resumable) and no orphan goes on computing, nor holds the
file's lock against the rerun.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable

import numpy as np

from .jobs import InvalidJob, Job, JobResult, failed_result, invalid_result, run_job
from .progress import Progress

__all__ = [
    "execute",
    "run_jobs",
    "run_sweep",
    "breadth_first",
    "default_workers",
    "median_wall",
    "PARENT_POLL",
]

POLL_SECONDS = 2.0
PARENT_POLL = 0.5


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _watch_parent(parent: int) -> None:
    """A pool worker's initializer: a daemon thread that kills this process when the
    process that started it is gone (its parent pid changes: re-parented to init or a
    subreaper). A thread, not PR_SET_PDEATHSIG: the latter fires when the *thread*
    that spawned the worker ends, and works on Linux only."""

    def watch():
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os.kill(os.getpid(), signal.SIGKILL)

    if os.getppid() != parent:  # the parent died while this worker started
        os.kill(os.getpid(), signal.SIGKILL)
    threading.Thread(target=watch, name="utube-parent-watch", daemon=True).start()


def execute(
    fn: Callable,
    items: list,
    *,
    workers: int | None = None,
    scheduler=None,
    local_cluster: int | None = None,
    executor=None,
    on_done: Callable[[int, object], None] | None = None,
    on_error: Callable[[object, BaseException], object] | None = None,
    poll: Callable[[], None] | None = None,
) -> list:
    """``[fn(item) for item in items]``, computed where the arguments say (module
    docstring), in the order of ``items``. ``on_done(k, result)`` is called as each
    finishes; ``poll()`` every ``POLL_SECONDS`` while any runs. A call that raises:
    ``on_error(item, exc)`` gives its result, or without ``on_error`` the exception is
    raised (after the others have finished)."""
    results: list = [None] * len(items)
    if not items:
        return results
    if scheduler is not None and local_cluster is not None:
        raise ValueError("scheduler= and local_cluster= exclude each other")
    if executor is not None:
        _drain(executor.submit, _wait_cf, fn, items, results, on_done, on_error, poll)
    elif scheduler is not None or local_cluster is not None:
        with _dask_client(scheduler, local_cluster) as client:
            # pure=False: two equal jobs are still two runs (Dask would merge them).
            # priority: Dask starts the items in the order given, as a pool does.
            order = {id(x): -k for k, x in enumerate(items)}
            submit = lambda f, x: client.submit(f, x, pure=False, priority=order[id(x)])  # noqa: E731
            _drain(submit, _wait_dask, fn, items, results, on_done, on_error, poll)
    else:
        n = default_workers() if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"workers = {workers!r} is invalid: must be an integer >= 1")
        if n == 1:
            for k, item in enumerate(items):
                results[k] = _call(fn, item, on_error)
                if on_done is not None:
                    on_done(k, results[k])
            return results
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn, not fork: the parent may hold threads (matplotlib, tqdm, a notebook
        # kernel) and forking a threaded process can deadlock; a worker costs one import.
        with ProcessPoolExecutor(
            max_workers=min(int(n), len(items)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_watch_parent,
            initargs=(os.getpid(),),
        ) as pool:
            _drain(pool.submit, _wait_cf, fn, items, results, on_done, on_error, poll)
    return results


def _call(fn, item, on_error):
    if on_error is None:
        return fn(item)
    try:
        return fn(item)
    except Exception as exc:
        return on_error(item, exc)


def _drain(submit, wait, fn, items, results, on_done, on_error, poll) -> None:
    futures = {submit(fn, item): k for k, item in enumerate(items)}
    pending = set(futures)
    first_error = None
    while pending:
        for fut in wait(pending, POLL_SECONDS):
            pending.discard(fut)
            k = futures[fut]
            try:
                results[k] = fut.result()
            except Exception as exc:  # a worker that died, or an error outside the run
                if on_error is None:
                    first_error = first_error or exc
                    continue
                results[k] = on_error(items[k], exc)
            if on_done is not None:
                on_done(k, results[k])
        if poll is not None:
            poll()
    if first_error is not None:
        raise first_error


def _wait_cf(futures, timeout):
    from concurrent.futures import FIRST_COMPLETED, wait

    done, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
    return done


def _wait_dask(futures, timeout):
    from dask.distributed import wait

    try:
        wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
    except Exception:  # the timeout: nothing finished yet
        pass
    return {f for f in futures if f.done()}


class _dask_client:
    """A Dask client for ``scheduler`` (a Client, used as it is, or an address) or for a
    new LocalCluster of ``local_cluster`` workers; closes what it opened."""

    def __init__(self, scheduler, local_cluster):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise RuntimeError('Dask is needed here: pip install "utube[dask]"') from None
        self.cluster = None
        if isinstance(scheduler, Client):
            self.client, self.own = scheduler, False
            return
        if scheduler is None:
            self.cluster = LocalCluster(
                n_workers=int(local_cluster),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
        self.client, self.own = Client(scheduler or self.cluster), True

    def __enter__(self):
        return self.client

    def __exit__(self, *exc):
        if self.own:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


# ---- the two front ends ----------------------------------------------------------------
def run_jobs(
    jobs: Iterable[Job],
    workers: int | None = None,
    scheduler=None,
    progress: bool = False,
    executor=None,
) -> list[JobResult]:
    """Run jobs and return their results in the order of ``jobs`` (``execute``: a local
    pool of ``workers``, a Dask ``scheduler`` or an ``executor``). ``progress``: a tqdm
    bar of finished jobs on a terminal. A job that raises stops the call (after the
    others finish); jobs with run files report failures as results instead."""
    jobs = list(jobs)
    for j in jobs:
        if not isinstance(j, Job):
            raise TypeError(f"run_jobs takes utube.sweeps.Job objects, got {type(j).__name__}")
    bar = None
    if progress and jobs:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), unit="run", disable=None, desc="utube runs")
    try:
        return execute(
            run_job,
            jobs,
            workers=workers,
            scheduler=scheduler,
            executor=executor,
            on_done=None if bar is None else lambda k, r: bar.update(1),
        )
    finally:
        if bar is not None:
            bar.close()


def run_sweep(
    jobs: list,
    *,
    workers: int | None = None,
    scheduler=None,
    local_cluster: int | None = None,
    executor=None,
    progress: bool = True,
    stream=None,
) -> list[JobResult]:
    """Run a sweep's job table (``SweepSpec.job_table()``: Jobs with run files, and
    InvalidJobs, which come back as results with status "invalid") and return one
    result per entry, in order, with progress in grain-steps read from the run files.
    A job that fails does not stop the others."""
    results: list[JobResult | None] = [None] * len(jobs)
    todo = breadth_first(jobs)
    todo = [k for k in todo if not isinstance(jobs[k], InvalidJob)]
    bar = Progress(jobs, progress, stream=stream)
    for k, j in enumerate(jobs):
        if isinstance(j, InvalidJob):
            results[k] = invalid_result(j)
            bar.finish(k, results[k])
    try:
        done = execute(
            run_job,
            [jobs[k] for k in todo],
            workers=workers,
            scheduler=scheduler,
            local_cluster=local_cluster,
            executor=executor,
            on_done=lambda i, r: bar.finish(todo[i], r),
            on_error=lambda job, exc: failed_result(job, f"{type(exc).__name__}: {exc}"),
            poll=bar.poll,
        )
    finally:
        bar.close()
    for k, r in zip(todo, done):
        results[k] = r
    return results  # type: ignore[return-value]


def breadth_first(jobs: list) -> list[int]:
    """The indices of ``jobs`` in the order a sweep starts them: the first seed of every
    setting (a job's ``tags``) before the second seed of any, settings in the order of
    ``jobs``. A sweep stopped after k runs of S settings then holds floor(k/S) or
    ceil(k/S) seeds of each (with one worker; W workers add at most W - 1 to that)."""
    rank: dict = {}
    keys = []
    for k, j in enumerate(jobs):
        r = rank.get(j.tags, 0)
        rank[j.tags] = r + 1
        keys.append((r, k))
    return [k for _, k in sorted(keys)]


def median_wall(results) -> float:
    """Median wall time (s) of the complete runs among ``results`` (NaN if none)."""
    walls = [r.wall_time for r in results if r.ok and r.wall_time > 0]
    return float(np.median(walls)) if walls else math.nan
