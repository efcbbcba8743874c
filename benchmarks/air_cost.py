"""What the gas costs per step on the paper's scene, one core (BENCHMARKS.md, "Air").

The paper's U-tube open at the top (N = 1610 at the fill to L_y/2), at the campaign's
dt = 3.125e-4 t0 (predicted dashpot velocity), settled and shaken for 6 t0; then the
same window of steps, from the same state each time (get_state / set_state, so every
repeat is the same trajectory), timed dry and with air at several (cell size, k),
round robin over `--rounds` rounds, medians of the process's CPU time (one thread: the
engine's work; on a shared machine wall time also counts the other processes' slices,
which it reports beside). Also the gas step's own parts, from a
window with k = 1 (the grains' share then measured by the dry window), and one whole
air run of the paper's scene at the defaults: wall time per 100 t0, dry beside it.

Run: python benchmarks/air_cost.py [--rounds 7] [--out benchmarks/results/air_cost.json]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import utube

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import common  # noqa: E402

DT = 3.125e-4
SETTINGS = [(1.0, 1), (1.0, 64), (1.0, 100), (1.5, 32), (2.0, 1), (2.0, 20), (2.0, 50)]


def scene(air: dict | None) -> utube.Scene:
    s = utube.scenes.paper("fig2a").replace(
        container={"lid": False}, integrator={"dt": DT, "dashpot_velocity": "predicted"}
    )
    return s.replace(air={"model": "darcy", **air}) if air is not None else s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=3200)
    ap.add_argument("--run-time", type=float, default=100.0, help="t0 of the whole run")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "air_cost.json"))
    args = ap.parse_args()

    dry = utube.Simulation(scene(None), seed=0)
    dry.settle()
    pos, vel = np.array(dry.positions), np.array(dry.velocities)
    sims = {"dry": utube.Simulation(scene(None), seed=0, positions=pos, velocities=vel)}
    for cell, k in SETTINGS:
        sims[f"cell {cell:g} k {k}"] = utube.Simulation(
            scene({"cell_size": cell, "gas_every": k}), seed=0, positions=pos, velocities=vel
        )
    states = {}
    for name, sim in sims.items():
        sim.step(int(round(6.0 / DT)))
        states[name] = sim.get_state()
    cpus = {name: [] for name in sims}
    walls = {name: [] for name in sims}
    for _ in range(args.rounds):
        for name, sim in sims.items():
            sim.set_state(states[name])
            t, c = time.perf_counter(), time.process_time()
            sim.step(args.steps)
            cpus[name].append(time.process_time() - c)
            walls[name].append(time.perf_counter() - t)
    us = {name: 1e6 * float(np.median(w)) / args.steps for name, w in cpus.items()}
    us_wall = {name: 1e6 * float(np.median(w)) / args.steps for name, w in walls.items()}
    rows = []
    for name in sims:
        rows.append(
            {
                "setting": name,
                "cpu_us_per_step": us[name],
                "cpu_us_per_step_min": 1e6 * min(cpus[name]) / args.steps,
                "cpu_us_per_step_max": 1e6 * max(cpus[name]) / args.steps,
                "wall_us_per_step": us_wall[name],
                "added": us[name] / us["dry"] - 1.0,
                "cells": sims[name].air.cells if sims[name].air is not None else 0,
            }
        )
        print(
            f"{name:16s} cpu {us[name]:8.2f} us/step (+{100 * (us[name] / us['dry'] - 1):5.1f} %)"
            f"  [{1e6 * min(cpus[name]) / args.steps:.2f}-{1e6 * max(cpus[name]) / args.steps:.2f}]"
            f"  wall {us_wall[name]:8.2f}"
        )
    gas_step = {f"cell {c:g}": us[f"cell {c:g} k 1"] - us["dry"] for c, k in SETTINGS if k == 1}
    print("one gas step (k = 1 minus dry):", {k: f"{v:.0f} us" for k, v in gas_step.items()})

    runs = {}
    for name, air in (("dry", None), ("air (defaults)", {})):
        sim = utube.Simulation(scene(air), seed=0)
        sim.settle()
        t, c = time.perf_counter(), time.process_time()
        sim.run(args.run_time, sample_interval=10.0, progress=False)
        runs[name] = {
            "cpu_s_per_100_t0": (time.process_time() - c) * 100.0 / args.run_time,
            "wall_s_per_100_t0": (time.perf_counter() - t) * 100.0 / args.run_time,
        }
        print(
            f"whole run, {name}: {runs[name]['cpu_s_per_100_t0']:.1f} s (cpu) / "
            f"{runs[name]['wall_s_per_100_t0']:.1f} s (wall) per 100 t0 (N = {sim.n_grains})"
        )
    out = {
        "scene": "fig2a, container.lid = false, dt = 3.125e-4, predicted",
        "n_grains": int(dry.n_grains),
        "steps": args.steps,
        "rounds": args.rounds,
        "rows": rows,
        "gas_step_us": gas_step,
        "run_per_100_t0": runs,
        "defaults": {"cell_size": utube.Air().cell_size, "gas_every": utube.Air().gas_every},
        "machine": common.machine(),
    }
    common.write_json(args.out, out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
