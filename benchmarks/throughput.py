"""Throughput of the engine: particle-steps per second, ns per particle-step and per
contact, memory per grain, two runs at once, threads.

    python benchmarks/throughput.py                      # everything (about 15 min)
    python benchmarks/throughput.py --cases paper        # the paper scene only
    python benchmarks/throughput.py --quick              # fewer repeats, N <= 20000

Cases
  paper     fig2a preset (N = 1610), settled, then shaken. Windows, after one drive
            period T = 2 pi / 0.49 t0 of warm-up: "compressed" = 1 t0 from t = T + 5.5,
            where the landed bed has the most contacts (about 2.1 per grain; the bed
            lands some 3 t0 after the peak of the effective gravity at T + T/4);
            "period" = [T, 2T], a full drive period. Also the settled bed at rest.
  scaling   wide boxes of the paper's fill height, N = 1700, 20000, 200000: the settled
            bed (drive off) and the compressed phase of the first period.
  memory    N = 200000: resident-set growth on building and stepping the engine, and
            the engine's own buffer sizes.
  parallel  two independent paper-scene runs at once (two processes), against one.
  threads   N = 200000, compressed window, threads = 1 and 2: speed-up, identical bits.
  precision with "paper": the same windows (the same states) in mixed precision and
            with the predicted dashpot velocity, timed round robin with double.
Results: printed, and written to benchmarks/results/throughput.json.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import (
    PERIOD,
    Snapshot,
    Window,
    advance_to,
    machine,
    settled,  # noqa: E402
    time_window,
    time_windows,
)

import utube  # noqa: E402

COMPRESSED = 5.5  # t0 after T: the start of the compressed window


def paper_snapshots() -> dict:
    """The paper scene's window starts, from one double-precision trajectory (cached):
    the settled bed, t = T (start of the period window), t = T + 5.5 (compressed)."""
    path = os.path.join(common.CACHE, "fig2a_snapshots.npz")
    keys = ("settled", "period", "compressed")
    if not os.path.exists(path):
        sim = settled(common.paper_scene(), "fig2a_settled")
        snaps = {"settled": Snapshot.take(sim)}
        advance_to(sim, PERIOD)
        snaps["period"] = Snapshot.take(sim)
        advance_to(sim, PERIOD + COMPRESSED)
        snaps["compressed"] = Snapshot.take(sim)
        np.savez(
            path,
            **{
                f"{k}_{f}": getattr(snaps[k], f)
                for k in keys
                for f in ("pos", "vel", "force", "ref", "step", "step0")
            },
        )
    d = np.load(path)
    return {
        k: Snapshot(
            *(d[f"{k}_{f}"] for f in ("pos", "vel", "force", "ref")),
            int(d[f"{k}_step"]),
            int(d[f"{k}_step0"]),
        )
        for k in keys
    }


VARIANTS = {
    "double": {},
    "mixed": {"precision": "mixed"},
    "predicted": {"dashpot_velocity": "predicted"},
}


def paper_windows(repeats: int, variants=("double",)):
    snaps = paper_snapshots()
    n_period = int(round(PERIOD / common.paper_scene().dt))
    windows = []
    for v in variants:
        tag = "" if v == "double" else f" [{v}]"
        s = snaps["settled"]
        sim = utube.Simulation(
            common.paper_scene(**VARIANTS[v]), seed=0, positions=s.pos, velocities=s.vel
        )
        windows += [
            Window(f"paper settled (drive off){tag}", sim, s, 10000, drive=False),
            Window(f"paper compressed (1 t0 from T+5.5){tag}", sim, snaps["compressed"], 10000),
            Window(f"paper full period [T, 2T]{tag}", sim, snaps["period"], n_period),
        ]
    return time_windows(windows, repeats)


def scaling(sizes, repeats):
    out = []
    for n in sizes:
        scene = common.wide_box(n)
        sim = settled(scene, f"box{n}_settled", max_time=5.0)
        steps = max(500, int(2e8 / n) // 100 * 100)
        steps = min(steps, 10000)
        sim.drive_enabled = False
        out.append(time_window("box settled (drive off)", sim, Snapshot.take(sim), steps, repeats))
        advance_to(sim, PERIOD / 4 - 0.5 * steps * sim.dt)
        out.append(time_window("box compressed (t = T/4)", sim, Snapshot.take(sim), steps, repeats))
    return out


def rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory(n=200000):
    scene = common.wide_box(n)
    path = os.path.join(common.CACHE, f"box{n}_settled.npz")
    if not os.path.exists(path):
        settled(scene, f"box{n}_settled", max_time=5.0)
    d = np.load(path)
    pos, vel = d["pos"], d["vel"]
    base = rss_bytes()
    sim = utube.Simulation(scene, seed=0, positions=pos, velocities=vel)
    built = rss_bytes()
    sim.step(200)
    stepped = rss_bytes()
    eng = sim.diagnostics().memory_bytes
    res = {
        "N": n,
        "rss_after_build": built - base,
        "rss_after_steps": stepped - base,
        "engine_bytes": eng,
        "rss_per_grain": (stepped - base) / n,
        "engine_bytes_per_grain": eng / n,
        "list_slots_per_grain": sim.diagnostics().neighbour_slots / n,
    }
    print(
        f"memory N={n}: RSS growth {res['rss_per_grain']:.0f} B/grain "
        f"({(stepped - base) / 2**20:.1f} MiB), engine buffers "
        f"{res['engine_bytes_per_grain']:.0f} B/grain"
    )
    return res


def paper_windows_compressed(repeats):
    snap = paper_snapshots()["compressed"]
    sim = utube.Simulation(common.paper_scene(), seed=0, positions=snap.pos, velocities=snap.vel)
    return time_window("paper compressed", sim, snap, 10000, repeats, stats=False, drive=True)


def parallel_runs(repeats):
    paper_snapshots()
    single = paper_windows_compressed(repeats)
    ctx = mp.get_context("spawn")
    pipes = [ctx.Pipe() for _ in range(2)]
    procs = [ctx.Process(target=_worker, args=(repeats, p[1])) for p in pipes]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    results = [p[0].recv() for p in pipes]
    for p in procs:
        p.join()
    span = time.perf_counter() - t0
    n_ps = single.n_grains * single.steps
    r1 = np.median(single.rates("wall"))
    rates = [n_ps / np.median(w) for w, _ in results]
    agg = sum(rates)
    res = {
        "single_rate": float(r1),
        "concurrent_rates": [float(r) for r in rates],
        "aggregate_rate": float(agg),
        "speedup": float(agg / r1),
        "span_s": span,
    }
    print(
        f"two runs at once: each {rates[0]:.3g}, {rates[1]:.3g} p-steps/s; aggregate "
        f"{agg:.3g} = {agg / r1:.2f}x one run alone ({r1:.3g})"
    )
    return res


def _worker(repeats, conn):
    tm = paper_windows_compressed(repeats)
    conn.send((tm.wall, tm.cpu))
    conn.close()


def threads(n, repeats, counts=(1, 2)):
    scene = common.wide_box(n)
    sim = settled(scene, f"box{n}_settled", max_time=5.0)
    steps = 1000 if n >= 100000 else 5000
    advance_to(sim, PERIOD / 4 - 0.5 * steps * sim.dt)
    snap = Snapshot.take(sim)
    out, finals = [], {}
    for t in counts:
        sim.threads = t
        tm = time_window(
            f"box compressed, threads={t}", sim, snap, steps, repeats, stats=(t == counts[0])
        )
        finals[t] = (np.array(sim.positions), np.array(sim.velocities))
        out.append(tm)
    same = all(np.array_equal(finals[counts[0]][k], finals[t][k]) for t in counts for k in (0, 1))
    base = np.median(out[0].rates("wall"))
    for tm in out[1:]:
        tm.contacts_per_grain = out[0].contacts_per_grain
        tm.extra["speedup"] = float(np.median(tm.rates("wall")) / base)
        tm.extra["bit_identical_to_1_thread"] = bool(same)
    print(f"threads: bit-identical final state across {counts}: {same}")
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="paper,precision,scaling,memory,parallel,threads")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="3 repeats, N <= 20000")
    p.add_argument("--out", default=os.path.join(common.HERE, "results", "throughput.json"))
    args = p.parse_args(argv)
    cases = args.cases.split(",")
    repeats = 3 if args.quick else args.repeats
    info = machine()
    print(
        f"{info['date']}  {info['cpu']} ({info['isa']}, {info['cores']} cores), "
        f"{info['cpu_vendor']} family {info['cpu_family']} model {info['cpu_model']} "
        f"stepping {info['cpu_stepping']}, clock {info['clock_ghz']:.2f} GHz, "
        f"path {info['simd']}, load {info['load_average']}, commit {info['commit']}"
    )
    results = {"machine": info, "command": " ".join(sys.argv), "timings": []}

    def report(timings):
        for tm in timings:
            print(tm.line(), flush=True)
            results["timings"].append(tm.summary())

    if "paper" in cases:
        variants = ("double", "mixed", "predicted") if "precision" in cases else ("double",)
        report(paper_windows(repeats, variants))
    if "scaling" in cases:
        report(scaling((1700, 20000) if args.quick else (1700, 20000, 200000), repeats))
    if "memory" in cases and not args.quick:
        results["memory"] = memory()
    if "parallel" in cases:
        results["parallel"] = parallel_runs(repeats)
    if "threads" in cases:
        report(threads(20000 if args.quick else 200000, repeats))
    results["machine"]["load_average_end"] = os.getloadavg()
    common.write_json(args.out, results)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
