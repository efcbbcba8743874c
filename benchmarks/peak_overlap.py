"""Peak grain-grain overlap of a healthy shaken bed (the basis of the default
``integrator.max_overlap``, docs/output.md).

    python benchmarks/peak_overlap.py [--preset fig2a] [--periods 4] [--seed 0]

Settles the preset, then shakes it period by period and prints, for each drive
period, the largest overlap (fraction of the pair's contact distance) that any pair
reached in any force evaluation.
"""

from __future__ import annotations

import argparse
import math
import time

import utube


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="fig2a")
    p.add_argument("--periods", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    scene = utube.scenes.paper(args.preset)
    sim = utube.Simulation(scene, seed=args.seed)
    wall = time.perf_counter()
    res = sim.settle()
    print(
        f"{args.preset}: N = {sim.n_grains}, k_n = {scene.contact.k_n:g}, "
        f"Gamma = {scene.drive.Gamma:.3g}, dt = {scene.dt:g}; settled in {res.time:g} t0"
    )
    print(f"peak overlap at rest after settling: {sim.peak_overlap(reset=True):.4f}")
    period = 2 * math.pi / scene.drive.omega
    # Whole steps per period; the drive phase drifts by under one step per period.
    steps = int(round(period / scene.dt))
    peaks = []
    for k in range(args.periods):
        sim.step(steps)
        peaks.append(sim.peak_overlap(reset=True))
        print(f"period {k + 1} (t = {sim.t:7.1f} t0): peak overlap {peaks[-1]:.4f} of d_ij")
    print(
        f"largest over {args.periods} periods: {max(peaks):.4f}; default limit "
        f"integrator.max_overlap = {scene.integrator.max_overlap:g} "
        f"({time.perf_counter() - wall:.0f} s wall)"
    )


if __name__ == "__main__":
    main()
