"""Two default builds on the window of issue 28, every vector path, alternated rounds.

    python benchmarks/kernels_paired.py --build OLD_PKG --build NEW_PKG [--rounds 5]
        [--t0 50 --t1 200] [--simd avx512,avx2,scalar] [--out results/kernels_paired.json]

Each --build is a folder to put on PYTHONPATH (a utube package whose _core is that
build). The window is phase_cycles.py's: the leveled paper U-tube (fig2a preset) at
dt = t_col/50, settled, shaken from t = 0, timed over t = 50-200 t0 of shaking through
Simulation.run (sampled every 1 t0), from one cached state at t = 50. Every build runs
in its own kept-alive worker process (phase_cycles.Worker, no counters), the same
window on each path; a round runs every (path, build), the order reversed every other
round, so that a drift in the machine's load falls on both builds alike. Reported per
path: the median over rounds of each build's CPU time per particle-step (ns, and
particle-steps per CPU second), and the median of the per-round ratios old / new.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", action="append", required=True, help="folder holding a utube")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--t0", type=float, default=50.0)
    p.add_argument("--t1", type=float, default=200.0)
    p.add_argument("--simd", default=None, help="comma-separated paths (default: all available)")
    p.add_argument("--out", default=None, help="JSON file for the results")
    args = p.parse_args(argv)
    sys.path.insert(0, HERE)
    import common
    import phase_cycles

    info = common.machine()
    paths = args.simd.split(",") if args.simd else info["simd_available"]
    print(common.machine_line(info), flush=True)
    state = phase_cycles.window_state(args.t0)
    builds = [os.path.abspath(b) for b in args.build]
    workers = [phase_cycles.Worker(b, state, args.t1 - args.t0) for b in builds]
    runs = {q: [[] for _ in builds] for q in paths}
    for r in range(args.rounds):
        order = [(q, k) for q in paths for k in range(len(builds))]
        if r % 2:
            order.reverse()
        for q, k in order:
            out = workers[k].run(q, -1)
            runs[q][k].append(out)
            print(
                f"round {r + 1} {q:7s} build {k} "
                f"{out['n'] * out['steps'] / out['cpu']:.4g} particle-steps per CPU second "
                f"({out['cpu'] / out['wall']:.0%} of a core, {out['builds']} list builds)",
                flush=True,
            )
    for w in workers:
        w.close()
    results = {
        "machine": info,
        "command": " ".join(["python", "benchmarks/kernels_paired.py", *sys.argv[1:]]),
        "window": phase_cycles.window_info(args.t0, args.t1),
        "builds": builds,
        "rounds": args.rounds,
        "paths": {},
    }
    for q in paths:
        ns = [
            [o["cpu"] / (o["n"] * o["steps"]) * 1e9 for o in runs[q][k]] for k in range(len(builds))
        ]
        ratios = [[a / b for a, b in zip(ns[0], ns[k])] for k in range(len(builds))]
        s = {
            "ns_per_particle_step_median": [float(np.median(x)) for x in ns],
            "rate_median": [float(np.median([1e9 / v for v in x])) for x in ns],
            "speedup_vs_first_median": [float(np.median(x)) for x in ratios],
            "speedup_vs_first_range": [[float(min(x)), float(max(x))] for x in ratios],
            "ns_per_particle_step": ns,
            "list_builds": [[o["builds"] for o in runs[q][k]] for k in range(len(builds))],
        }
        results["paths"][q] = s
        print(
            f"{q}: "
            + ", ".join(
                f"build {k} {s['ns_per_particle_step_median'][k]:.3f} ns "
                f"({s['rate_median'][k]:.3g}/s, x{s['speedup_vs_first_median'][k]:.3f})"
                for k in range(len(builds))
            ),
            flush=True,
        )
    results["machine"]["load_average_end"] = os.getloadavg()
    if args.out:
        common.write_json(args.out, results)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
