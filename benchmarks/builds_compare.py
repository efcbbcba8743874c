"""Two builds of utube on the same windows of the paper scene, alternated in one run.

    python benchmarks/builds_compare.py --python OLD_VENV/bin/python --python NEW_VENV/bin/python
    python benchmarks/builds_compare.py ... --readings     # also the new build's readings
    python benchmarks/builds_compare.py ... --reading "tilted drive and tube"  # one of them
    python benchmarks/builds_compare.py --python PY@avx2 --python PY@scalar  # vector paths

``PY@PATH`` runs that build with UTUBE_SIMD=PATH (one of its vector paths),
``PY@PATH:LOADS`` also with UTUBE_LOADS=LOADS ("gather" or "records").

Each build runs in its own process (its own installed utube) from the same cached
states (benchmarks/.cache, made by throughput.py's paper_snapshots), restored exactly:
the compressed window (1 t0 from T + 5.5, about 2 contacts per grain) and a full
drive period [T, 2T] of the fig2a preset (N = 1610, dt = 1e-4, double). Builds with
the same engine compute the same bits. A third window times the Python loop around the
engine: ``Simulation.run`` over 12.8 t0 from the period's state, sampled every 1 t0. Rounds alternate the builds (old, new, old, new, ...), so the machine's noise
falls on both alike; medians over the rounds, the ratio of the medians, and the median
(and range) of each round's own ratio, in which the machine's drift cancels.

``--readings``: with the last build given, the same windows of the same states with
the scene's readings changed (soft walls at mu = 0.5 and at mu = 0, the rough rule in
the lab frame, at every contact step, grain-mass dashpots, a tilted drive and tube,
...): what each reading costs when a scene uses it; ``--reading NAME`` picks some.

Results: printed, and written to benchmarks/results/builds_compare.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))

# Each build restores the cached state exactly (forces, list and step counters too),
# through Simulation.set_state; builds from before set_state existed (01424c3 and
# earlier) only had the engine's own restore, which the fallback calls.
WORKER = r"""
import json, sys, time
import numpy as np
import utube
d = np.load(sys.argv[1])
changes = json.loads(sys.argv[2])
steps = {"compressed": 10000, "period": 128227}
out = {"utube": utube.__file__}
for name in ("compressed", "period"):
    scene = utube.scenes.paper("fig2a")
    if changes:
        scene = scene.replace(**changes)
    a = {f: d[name + "_" + f] for f in ("pos", "vel", "force", "ref", "step", "step0")}
    sim = utube.Simulation(scene, seed=0, positions=a["pos"], velocities=a["vel"])
    if hasattr(sim, "set_state"):
        spin = {}
        if getattr(scene.grains, "rotation", False):  # the cached state has no spins: none
            spin = dict(angular_velocities=np.zeros(sim.n_grains), torques=np.zeros(sim.n_grains))
        sim.set_state(utube.SimState(positions=a["pos"], velocities=a["vel"], forces=a["force"],
                                     reference_positions=a["ref"], step=int(a["step"]),
                                     step_origin=int(a["step0"]), drive_enabled=True, **spin))
    else:  # an older build
        sim._engine.restore(a["pos"], a["vel"], a["force"], a["ref"], int(a["step"]),
                            int(a["step0"]))
        sim._engine.drive_enabled = True
    w = time.perf_counter()
    sim.step(steps[name])
    out[name] = sim.n_grains * steps[name] / (time.perf_counter() - w)
# The Python time loop around the engine: a shaken stretch through Simulation.run,
# sampled every 1 t0 (what a user's run costs, samples included).
scene = utube.scenes.paper("fig2a")
if changes:
    scene = scene.replace(**changes)
a = {f: d["period_" + f] for f in ("pos", "vel")}
sim = utube.Simulation(scene, seed=0, positions=a["pos"], velocities=a["vel"])
if hasattr(sim, "surface_height_difference"):
    sim.surface_height_difference()  # scipy's first import is not the loop's cost
w = time.perf_counter()
sim.run(12.8, sample_interval=1.0, progress=False)
out["run"] = sim.n_grains * 128000 / (time.perf_counter() - w)
print(json.dumps(out))
"""

READINGS = {
    "soft walls, mu = 0.5": {"walls": {"model": "soft"}},
    "soft walls, mu = 0": {"walls": {"model": "soft", "mu": 0.0}},
    "rough, lab frame": {"walls": {"frame": "lab"}},
    "rough, every contact step": {"walls": {"trigger": "contact"}},
    "grain-mass dashpots": {"contact": {"dashpot_mass": "grain"}},
    "frictionless (mu = 0)": {"contact": {"mu": 0.0}},
    "rotating grains": {"grains": {"rotation": True}},
    "triangular drive (same Gamma)": {"drive": {"waveform": "triangular", "Gamma": 1.64}},
    "tilted drive and tube": {"drive": {"tilt": 3.0}, "gravity": {"tilt": 1.0}},
}


def _run(python: str, snaps: str, changes: dict) -> dict:
    import common  # main() put benchmarks/ on the path

    python, _, choice = python.partition("@")
    simd, _, loads = choice.partition(":")
    env = {"UTUBE_SIMD": simd or None, "UTUBE_LOADS": loads or None}
    return common.run_in_build(python, WORKER, [snaps, json.dumps(changes)], env)


def main() -> None:
    import numpy as np

    sys.path.insert(0, HERE)
    import common
    from throughput import paper_snapshots

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--python",
        action="append",
        required=True,
        help="a Python executable with a utube build installed (give two or more); "
        "PY@PATH forces the vector path PATH (UTUBE_SIMD)",
    )
    p.add_argument("--label", action="append", default=None, help="a name per --python")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--readings", action="store_true")
    p.add_argument(
        "--reading",
        action="append",
        default=[],
        choices=list(READINGS),
        help="one reading of the last build (repeatable; --readings: all)",
    )
    p.add_argument(
        "--out", default=None, help="results JSON (default benchmarks/results/builds_compare.json)"
    )
    args = p.parse_args()
    labels = args.label or [f"build {k}" for k in range(len(args.python))]
    paper_snapshots()  # makes the cache if needed
    snaps = os.path.join(common.CACHE, "fig2a_snapshots.npz")
    cases = [(lab, py, {}) for lab, py in zip(labels, args.python)]
    chosen = list(READINGS) if args.readings else args.reading
    cases += [(f"{labels[-1]}: {name}", args.python[-1], READINGS[name]) for name in chosen]
    windows = ("compressed", "period", "run")
    rates: dict = {c[0]: {w: [] for w in windows} for c in cases}
    for r in range(args.rounds):
        for label, py, changes in cases:
            res = _run(py, snaps, changes)
            for w in windows:
                rates[label][w].append(res[w])
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    result = {"machine": common.machine(), "rounds": args.rounds, "cases": {}}
    ghz = result["machine"]["clock_ghz"]
    base = cases[0][0]
    for label, _, changes in cases:
        row = {"changes": changes}
        for w in windows:
            a = np.array(rates[label][w])
            row[w] = {
                "median": float(np.median(a)),
                "min": float(a.min()),
                "max": float(a.max()),
                "ns_per_particle_step": float(1e9 / np.median(a)),
                "cycles_per_particle_step": float(1e9 / np.median(a) * ghz),
                "vs_first": float(np.median(a) / np.median(rates[base][w])),
            }
            # Paired by round: the builds of a round ran minutes apart at most, so the
            # machine's drift (other tenants) cancels in their ratio.
            q = a / np.array(rates[base][w])
            row[w]["vs_first_by_round"] = {
                "median": float(np.median(q)),
                "min": float(q.min()),
                "max": float(q.max()),
            }
        result["cases"][label] = row
        by_round = "   ".join(
            f"{w} {row[w]['vs_first_by_round']['median']:.3f}x "
            f"[{row[w]['vs_first_by_round']['min']:.3f}-{row[w]['vs_first_by_round']['max']:.3f}]"
            for w in windows
        )
        print(
            f"{label:40s} compressed {row['compressed']['median']:.3g} p-steps/s "
            f"[{row['compressed']['min']:.3g}-{row['compressed']['max']:.3g}] "
            f"({row['compressed']['vs_first']:.3f}x)   period {row['period']['median']:.3g} "
            f"[{row['period']['min']:.3g}-{row['period']['max']:.3g}] "
            f"({row['period']['vs_first']:.3f}x)   run() {row['run']['median']:.3g} "
            f"({row['run']['vs_first']:.3f}x)   ns (cycles) per p-step: "
            f"{row['compressed']['ns_per_particle_step']:.2f} "
            f"({row['compressed']['cycles_per_particle_step']:.1f}), "
            f"{row['period']['ns_per_particle_step']:.2f} "
            f"({row['period']['cycles_per_particle_step']:.1f})\n"
            f"{'':40s} against {base}, round by round (median [min-max]): {by_round}"
        )
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(args.out or os.path.join(HERE, "results", "builds_compare.json"), "w") as fh:
        json.dump(result, fh, indent=1)
    m = result["machine"]
    print(
        "date",
        time.strftime("%Y-%m-%d %H:%M"),
        "cpu",
        m["cpu"],
        "vendor",
        m["cpu_vendor"],
        "family",
        m["cpu_family"],
        "model",
        m["cpu_model"],
        "stepping",
        m["cpu_stepping"],
        f"clock {ghz:.2f} GHz",
    )


if __name__ == "__main__":
    main()
