"""The gas's numerical error against a fine reference: grid cell size and gas steps
every k grain steps (docs/performance.md, "The gas's grid and step").

The paper's U-tube open at the top, 200 um glass in air (air.pressure as given), at
the campaign's dt = 3.125e-4 t0 (predicted dashpot velocity). The gas is one-way
coupled, so every (cell size, k) sees the very same grain trajectory, bit for bit (the
grains' dry one), and its fields can be compared at the same moments: through one
flight of the bed and its landing (t = 6 to 13 t0 after the start of shaking), every
163 steps (a prime: the samples fall anywhere between gas steps, so the error of
holding a force between gas steps counts). Against the reference (cell 1 d, k = 1):

- force: rms over samples and grains of |F - F_ref|, over the rms of |F_ref|;
- arm force: rms over samples of the error of each arm's total vertical gas force,
  over its rms (what moves a bed as a whole);
- pressure: rms over samples and grains of the error of p - 1 at the grains (bilinear
  on the cell centres), over its rms.

Run: python benchmarks/air_error.py [--pressure 101325] [--out benchmarks/results/air_error.json]
(about 15 minutes on one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy import ndimage
from scipy.interpolate import RegularGridInterpolator

import utube

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import common  # noqa: E402

DT = 3.125e-4
T0, T1, EVERY = 6.0, 13.0, 163
CELLS = (1.0, 1.5, 2.0, 3.0)
KS = (1, 4, 16, 32, 64, 100, 128)


def scene(pressure: float, cell: float = 2.0, k: int = 1, model: str = "darcy") -> utube.Scene:
    return utube.scenes.paper("fig2a").replace(
        container={"lid": False},
        integrator={"dt": DT, "dashpot_velocity": "predicted"},
        air={
            "model": model,
            "coupling": "one_way",
            "pressure": pressure,
            "cell_size": cell,
            "gas_every": k,
        },
    )


def pressure_at(air, pos) -> np.ndarray:
    """p - 1 at the grains: bilinear on the cell centres, the cells without gas filled
    from their nearest gas cell (a grain next to a wall)."""
    p = np.array(air.pressure) - 1.0
    bad = ~np.isfinite(p)
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        p = p[tuple(idx)]
    xc, yc = air.centres
    f = RegularGridInterpolator((yc, xc), p, bounds_error=False, fill_value=None)
    return f(np.stack([pos[:, 1], pos[:, 0]], axis=1))


def record(pos0, vel0, sc: utube.Scene):
    sim = utube.Simulation(sc, seed=0, positions=pos0, velocities=vel0)
    arms = utube.fill.arm_ranges(sc)
    sim.step(int(round(T0 / DT)))
    forces, pressures, arm = [], [], []
    wall = time.perf_counter()
    steps0 = sim.step_count
    while sim.t < T1:
        sim.step(EVERY)
        f = np.array(sim.air.forces)
        x = sim.positions[:, 0]
        left = x <= arms[1]
        right = x >= arms[2]
        forces.append(f)
        pressures.append(pressure_at(sim.air, sim.positions))
        arm.append([f[left, 1].sum(), f[right, 1].sum()])
    per_step = (time.perf_counter() - wall) / (sim.step_count - steps0)
    return np.array(forces), np.array(pressures), np.array(arm), per_step, sim.air.cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pressure", type=float, default=101325.0)
    ap.add_argument("--out", default=os.path.join(HERE, "results", "air_error.json"))
    ap.add_argument("--cells", type=float, nargs="*", default=list(CELLS))
    ap.add_argument("--ks", type=int, nargs="*", default=list(KS))
    args = ap.parse_args()
    dry = utube.Simulation(scene(args.pressure, model="none"), seed=0)
    dry.settle()
    pos0, vel0 = np.array(dry.positions), np.array(dry.velocities)
    ref_f, ref_p, ref_arm, ref_cost, _ = record(pos0, vel0, scene(args.pressure, 1.0, 1))
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    rows = []
    for cell in args.cells:
        for k in args.ks:
            if (cell, k) == (1.0, 1):
                f, p, arm, cost, cells = ref_f, ref_p, ref_arm, ref_cost, None
            else:
                f, p, arm, cost, cells = record(pos0, vel0, scene(args.pressure, cell, k))
            row = {
                "cell_size": cell,
                "gas_every": k,
                "gas_step_t0": k * DT,
                "force_error": rms(f - ref_f) / rms(ref_f),
                "arm_force_error": rms(arm - ref_arm) / rms(ref_arm),
                "pressure_error": rms(p - ref_p) / rms(ref_p),
                "wall_s_per_step": cost,
                "cells": cells,
            }
            rows.append(row)
            print(
                f"cell {cell:4.1f} d  k {k:3d} (dt_g {k * DT:.2e} t0): force {row['force_error']:.3f}"
                f"  arm force {row['arm_force_error']:.3f}  pressure {row['pressure_error']:.3f}",
                flush=True,
            )
    out = {
        "pressure_pa": args.pressure,
        "dt": DT,
        "window_t0": [T0, T1],
        "reference": {"cell_size": 1.0, "gas_every": 1},
        "rms_reference_force": rms(ref_f),
        "rms_reference_pressure": rms(ref_p),
        "machine": common.machine(),
        "rows": rows,
    }
    common.write_json(args.out, out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
