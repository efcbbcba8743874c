"""Running a sweep file's jobs resumably, with progress in grain-steps (docs/sweeps.md).

Every job writes its own run file (``utube.io``) with checkpoints, so the sweep can be
killed at any moment and started again: finished runs are read back (never run
again), interrupted ones continue from their checkpoints, failed ones are reported.
A run depends only on its scene and seed, and a resumed run equals an uninterrupted
one bit for bit, so the summary of a resumed sweep equals that of one never stopped.

Where the jobs run: a local process pool (``workers``), a Dask cluster (a scheduler
address or a ``dask.distributed.Client``; ``local_cluster=N`` starts a
``LocalCluster`` of N single-threaded worker processes), or any
``concurrent.futures.Executor`` (``executor=``, e.g. mpi4py's ``MPIPoolExecutor``).
Progress is read from the run files themselves (they are flushed every half second),
so it works the same for all of them, as long as the files are on a filesystem this
process sees.
"""

from __future__ import annotations

import math
import os
import sys
import time

from .sweep import InvalidJob, Job, JobResult, _failed_result, default_workers, run_job
from .timing import steps

__all__ = ["run_sweep", "Progress", "grains_of"]

POLL_SECONDS = 2.0


def grains_of(scene) -> int:
    """N of a scene's fill (cheap: the lattice, no engine)."""
    import numpy as np

    from .fill import make_fill

    return len(make_fill(scene, np.random.default_rng(0)).positions)


class Progress:
    """Progress of a sweep in grain-steps of shaking: a tqdm bar on a terminal, one
    line per finished run (and a status line every ``line_every`` s) otherwise."""

    def __init__(self, jobs: list, enabled: bool, stream=None, line_every: float = 300.0):
        self.jobs = jobs
        self.stream = stream or sys.stdout
        self.enabled = enabled
        cache: dict = {}
        self.total = {}
        for k, j in enumerate(jobs):
            if isinstance(j, Job):
                key = (j.scene.container, j.scene.grains)
                if key not in cache:
                    cache[key] = grains_of(j.scene)
                self.total[k] = cache[key] * steps(j.duration, j.scene.dt, "duration")
        self.grand = sum(self.total.values())
        self.done_steps: dict[int, int] = {}
        self.finished: dict[int, JobResult] = {}
        self.line_every = line_every
        self._last_line = time.monotonic()
        self.start = time.monotonic()
        self.bar = None
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        if self.tty:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=self.grand,
                unit=" grain-steps",
                unit_scale=True,
                desc="utube sweep",
                dynamic_ncols=True,
                file=self.stream,
            )

    def _counts(self) -> tuple[int, int, int, int]:
        done = sum(1 for r in self.finished.values() if r.ok)
        failed = sum(1 for r in self.finished.values() if not r.ok)
        kept = sum(1 for r in self.finished.values() if r.kept)
        running = sum(1 for k in self.done_steps if k not in self.finished)
        return done, running, failed, kept

    def poll(self) -> None:
        """Read how far each unfinished run's file has got. The files are opened
        without HDF5's file lock: a reader's lock would stop a worker from reopening
        its file to resume it."""
        import h5py

        for k, j in enumerate(self.jobs):
            if k in self.finished or not isinstance(j, Job) or j.path is None:
                continue
            if not os.path.exists(j.path):
                continue
            try:
                with h5py.File(j.path, "r", locking=False) as f:
                    # the datasets are laid out for the whole run: the counted rows
                    rows = int(f["observables"].attrs.get("utube_rows", 0))
                    times = f["observables/delta_y/time"]
                    last = float(times[rows - 1]) if rows else 0.0
            except Exception:  # a file being created, settling or cut short: look later
                continue
            if math.isfinite(last):
                self.done_steps[k] = int(min(1.0, last / j.duration) * self.total[k])
        self._show()

    def finish(self, k: int, result: JobResult) -> None:
        self.finished[k] = result
        self.done_steps[k] = self.total.get(k, 0)
        if self.enabled and not self.tty:
            j = self.jobs[k]
            tags = dict(j.tags)
            name = tags.get("variant") or "base"
            extra = "".join(f", {key} = {v:g}" for key, v in tags.items() if key != "variant")
            if result.ok:
                sat = result.saturation
                what = (
                    f"complete{' (kept)' if result.kept else ''}, late Delta y = "
                    f"{sat.value:+.3f} ± {sat.stderr:.3f} d"
                    if sat
                    else "complete"
                )
            else:
                what = f"FAILED: {result.error}"
            n_done = len(self.finished)
            print(
                f"[{n_done}/{len(self.jobs)}] {name}{extra}, seed {j.seed}: {what} "
                f"({result.wall_time:.0f} s)",
                file=self.stream,
                flush=True,
            )
        self._show()

    def _show(self) -> None:
        done_steps = sum(self.done_steps.values())
        done, running, failed, kept = self._counts()
        if self.bar is not None:
            self.bar.set_postfix_str(
                f"runs {done} done ({kept} kept), {running} running, {failed} failed", refresh=False
            )
            self.bar.update(done_steps - self.bar.n)
        elif self.enabled and time.monotonic() - self._last_line >= self.line_every:
            self._last_line = time.monotonic()
            elapsed = time.monotonic() - self.start
            frac = done_steps / self.grand if self.grand else 1.0
            rate = done_steps / elapsed if elapsed > 0 else 0.0
            eta = (
                f"{(self.grand - done_steps) / rate / 60:.0f} min left"
                if rate > 0
                else "time left unknown"
            )
            print(
                f"utube sweep: {100 * frac:.1f} % of {self.grand:.3g} grain-steps "
                f"({rate:.3g}/s); runs {done} done, {running} running, {failed} failed; "
                f"{elapsed / 60:.1f} min, {eta}",
                file=self.stream,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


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
    InvalidJobs, which come back as failed results) and return one result per entry,
    in order. A job that fails does not stop the others."""
    results: list[JobResult | None] = [None] * len(jobs)
    todo = []
    for k, j in enumerate(jobs):
        if isinstance(j, InvalidJob):
            results[k] = _invalid_result(j)
        else:
            todo.append(k)
    bar = Progress(jobs, progress, stream=stream)
    for k, r in enumerate(results):
        if r is not None:
            bar.finish(k, r)
    try:
        if todo:
            _dispatch(
                jobs,
                todo,
                results,
                bar,
                workers=workers,
                scheduler=scheduler,
                local_cluster=local_cluster,
                executor=executor,
            )
    finally:
        bar.close()
    return results  # type: ignore[return-value]


def _invalid_result(j: InvalidJob) -> JobResult:
    from .scenes import paper

    # A placeholder job to carry the tags and seed (its scene is not the point's).
    job = Job(paper("fig2a"), seed=j.seed, duration=1.0, sample_interval=1.0, tags=j.tags)
    return _failed_result(job, f"invalid scene: {j.error}", status="invalid")


def _dispatch(jobs, todo, results, bar, *, workers, scheduler, local_cluster, executor) -> None:
    if executor is not None:
        return _run_futures(executor.submit, jobs, todo, results, bar, _wait_cf)
    if scheduler is not None or local_cluster is not None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise RuntimeError('Dask is needed here: pip install "utube[dask]"') from None
        cluster = None
        if isinstance(scheduler, Client):
            client, own = scheduler, False
        elif scheduler is not None:
            client, own = Client(scheduler), True
        else:
            cluster = LocalCluster(
                n_workers=int(local_cluster),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client, own = Client(cluster), True
        try:
            # pure=False: two equal jobs are still two runs.
            submit = lambda f, j: client.submit(f, j, pure=False)  # noqa: E731
            return _run_futures(submit, jobs, todo, results, bar, _wait_dask)
        finally:
            if own:
                client.close()
            if cluster is not None:
                cluster.close()
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise ValueError(f"workers = {workers!r} is invalid: must be an integer >= 1")
    # spawn, not fork: see utube.sweep.run_jobs.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(n, len(todo)), mp_context=ctx) as pool:
        _run_futures(pool.submit, jobs, todo, results, bar, _wait_cf)


def _wait_cf(futures, timeout):
    from concurrent.futures import FIRST_COMPLETED, wait

    done, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
    return done


def _wait_dask(futures, timeout):
    from dask.distributed import wait
    from dask.distributed.client import TimeoutError as DaskTimeout  # noqa: F401

    try:
        wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
    except Exception:  # the timeout: nothing finished yet
        pass
    return {f for f in futures if f.done()}


def _run_futures(submit, jobs, todo, results, bar, wait) -> None:
    futures = {submit(run_job, jobs[k]): k for k in todo}
    pending = set(futures)
    while pending:
        done = wait(pending, POLL_SECONDS)
        for fut in done:
            pending.discard(fut)
            k = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # a worker that died, or an error outside the run
                res = _failed_result(jobs[k], f"{type(exc).__name__}: {exc}")
            results[k] = res
            bar.finish(k, res)
        bar.poll()


def median_wall(results) -> float:
    """Median wall time (s) of the complete runs among ``results`` (NaN if none)."""
    import numpy as np

    walls = [r.wall_time for r in results if r.ok and r.wall_time > 0]
    return float(np.median(walls)) if walls else math.nan
