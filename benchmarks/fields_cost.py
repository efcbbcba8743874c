"""The cost of sampling coarse-grained fields (docs/performance.md): one field sample
(contacts, density, momentum, kinetic and contact stress on a grid of 1 d, Gaussian of
w = 1 d cut at 3 w, and Lucy) of the paper's U-tube (fig2a, N = 1610, shaken), against
the steps between two samples at the campaign's sampling interval of 10 t0 at
dt = t_col/25 (6.28e-4 t0, predicted dashpot velocity).

    python benchmarks/fields_cost.py
"""

import platform
import time

import numpy as np

import utube
from utube.analysis import fields


def cpu() -> str:
    info = {}
    try:
        for line in open("/proc/cpuinfo"):
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        return platform.processor()
    return (
        f"{info.get('model name', '?')} (family {info.get('cpu family', '?')}, model "
        f"{info.get('model', '?')}, stepping {info.get('stepping', '?')})"
    )


def main():
    scene = utube.scenes.paper("fig2a").replace(
        integrator={"dt_over_tcol": 0.04, "dashpot_velocity": "predicted"}
    )
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    sim.run(20.0, sample_interval=10.0, progress=False)  # a shaken bed
    steps = round(10.0 / sim.dt)
    # CPU time of this process: the host is shared, so wall time would count others' work.
    clock = time.process_time
    wall = clock()
    sim.step(steps)
    t_steps = clock() - wall
    grid = fields.Grid.over(sim, spacing=1.0)
    print(f"CPU: {cpu()}; vector path {sim.simd}; N = {sim.n_grains}; dt = {sim.dt:.4g} t0")
    print(f"grid {grid.shape[1]} x {grid.shape[0]} = {len(grid.points)} points (1 d)")
    print(f"{steps} steps (10 t0): {t_steps:.3f} s of CPU time")
    for kernel in (fields.Kernel("gaussian", 1.0), fields.Kernel("lucy", 1.0)):
        times, contact_times = [], []
        for _ in range(10):
            sim.step(round(1.0 / sim.dt))  # another state
            wall = clock()
            sim.contact_forces()
            contact_times.append(clock() - wall)
            wall = clock()
            fields.coarse_grain(sim, grid, kernel)
            times.append(clock() - wall)
        t, tc = np.median(times), np.median(contact_times)
        print(
            f"{kernel.kind}: one sample {1e3 * t:.1f} ms of CPU time (of it the contacts {1e3 * tc:.2f} ms), "
            f"{100 * t / t_steps:.2f} % of the 10 t0 of steps between samples"
        )


if __name__ == "__main__":
    main()
