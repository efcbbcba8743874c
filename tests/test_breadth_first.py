"""Sweeps run breadth-first: the first seed of every setting before the second seed of
any, so a sweep stopped early leaves every setting with as many seeds as the others,
give or take one (issue 26). With the pool and with Dask."""

import textwrap
from collections import Counter
from concurrent.futures import Executor, Future

import pytest

from utube import cli
from utube.sweeps import execute, load_spec, run_sweep
from utube.sweeps.executor import breadth_first
from utube.sweeps.jobs import is_finished

SWEEP = """
    base = "tiny.toml"
    description = "breadth-first test"
    seeds = {seeds}
    duration = 4.0
    sample_interval = 0.5
    output = "out"
    prefix = "bf"
    workers = 1

    [variants.a]
    description = "e_w = 0.9"

    [variants.b]
    walls = {{ e_w = 0.8 }}

    [variants.c]
    walls = {{ e_w = 0.7 }}
"""


def _spec(tmp_path, tiny_scene, seeds=3):
    tiny_scene.to_toml(tmp_path / "tiny.toml")
    path = tmp_path / "bf.toml"
    path.write_text(textwrap.dedent(SWEEP.format(seeds=seeds)))
    return path, load_spec(path)


class _StopAfter(Executor):
    """Runs each submission at once in this process, and raises KeyboardInterrupt (a
    user's Ctrl-C) at the submission after the k-th: a sweep stopped after k runs."""

    def __init__(self, k):
        self.k, self.n = k, 0

    def submit(self, fn, *args):
        if self.n == self.k:
            raise KeyboardInterrupt
        self.n += 1
        fut = Future()
        fut.set_result(fn(*args))
        return fut


def test_the_order_is_by_rounds_of_seeds(tmp_path, tiny_scene):
    _, spec = _spec(tmp_path, tiny_scene, seeds=[4, 1, 7])
    jobs = spec.job_table(files=True)
    order = [(dict(jobs[k].tags)["variant"], jobs[k].seed) for k in breadth_first(jobs)]
    assert order == [(v, s) for s in (4, 1, 7) for v in "abc"]


@pytest.mark.parametrize("k", [1, 4, 5])
def test_a_sweep_stopped_after_k_runs_holds_as_many_seeds_of_each_setting(tmp_path, tiny_scene, k):
    """Stopped after k of the 9 runs of 3 settings: each setting holds floor(k/3) or
    ceil(k/3) finished runs; the report (--report-only) marks the settings with fewer
    seeds than asked; the full sweep then keeps every finished run."""
    path, spec = _spec(tmp_path, tiny_scene)
    jobs = spec.job_table(files=True)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(jobs, executor=_StopAfter(k), progress=False)
    done = Counter(dict(j.tags)["variant"] for j in jobs if is_finished(j))
    assert sum(done.values()) == k
    for v in "abc":
        assert done[v] in (k // 3, -(-k // 3)), (v, done)

    assert cli.main(["sweep", str(path), "--report-only", "--no-progress"]) == 0
    rows = _summary(tmp_path / "out" / "bf_summary.csv")
    for row in rows:
        assert row["seeds_asked"] == "3"
        assert int(row["runs"]) == done[row["reading"]]

    finished = {j.path for j in jobs if is_finished(j)}
    results = run_sweep(jobs, workers=1, progress=False)
    assert all(r.ok for r in results)
    assert {r.job.path for r in results if r.kept} == finished


def _summary(path):
    import csv

    with open(path) as fh:
        return list(csv.DictReader(fh))


def _started(x):
    import time

    return time.monotonic_ns(), x


def test_dask_starts_the_items_in_the_order_given():
    """One single-threaded Dask worker: the items start in the order execute was given
    (the sweep's breadth-first order), not in whatever order the scheduler prefers."""
    items = list(range(12))[::-1]
    out = execute(_started, items, local_cluster=1)
    started = [x for _, x in sorted(out)]
    assert started == items


def test_the_dry_run_prints_the_rounds_of_seeds(tmp_path, tiny_scene, capsys):
    """--dry-run prints the breadth-first order: one line per round of seeds with the
    runs of it left and their core time; a finished run leaves its round."""
    path, spec = _spec(tmp_path, tiny_scene)
    jobs = spec.job_table(files=True)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(jobs, executor=_StopAfter(2), progress=False)
    capsys.readouterr()
    assert cli.main(["sweep", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "order: breadth-first" in out
    lines = [line.strip() for line in out.splitlines() if line.strip().startswith("round ")]
    assert [line.split(" run(s)")[0] for line in lines] == [
        "round 1 (seed 0): 1",
        "round 2 (seed 1): 3",
        "round 3 (seed 2): 3",
    ]
    assert all("core-" in line for line in lines)


def test_a_reading_may_ask_for_more_seeds(tmp_path, tiny_scene, capsys):
    """A reading's own ``seeds`` (more for a point whose verdict needs them) replaces the
    file's for it alone: its extra seeds run after every reading's first rounds, its
    report row asks for that many, and a bad value names the reading's key."""
    from utube import SceneError

    tiny_scene.to_toml(tmp_path / "tiny.toml")
    text = textwrap.dedent(SWEEP.format(seeds=2)).replace(
        "walls = { e_w = 0.7 }", "walls = { e_w = 0.7 }\nseeds = 4"
    )
    path = tmp_path / "bf.toml"
    path.write_text(text)
    spec = load_spec(path)
    jobs = spec.job_table(files=True)
    order = [(dict(jobs[k].tags)["variant"], jobs[k].seed) for k in breadth_first(jobs)]
    assert order == [(v, s) for s in (0, 1) for v in "abc"] + [("c", 2), ("c", 3)]
    assert cli.main(["sweep", str(path), "--no-progress"]) == 0
    rows = _summary(tmp_path / "out" / "bf_summary.csv")
    asked = {r["reading"]: (r["seeds_asked"], r["runs"]) for r in rows}
    assert asked == {"a": ("2", "2"), "b": ("2", "2"), "c": ("4", "4")}
    assert "some readings name their own" in capsys.readouterr().out

    path.write_text(text.replace("seeds = 4", "seeds = 0"))
    with pytest.raises(SceneError, match=r"variants\.c\.seeds = 0 is invalid"):
        load_spec(path)
