"""The coarse-grained fields of the paper's U-tube over one drive period
(docs/analysis.md, "Coarse-grained fields"): fig2a (leveled start, N = 1610) at
dt = t_col/25 with the predicted dashpot velocity, settled, then 200 t0 of shaking
sampled every 0.4 t0 into 8 bins of the drive's phase; density, temperature and
pressure on a grid of 1 d with a Gaussian of w = 1 d cut at 3 w.

    python benchmarks/fields_figure.py [-o docs/figures/fields_phase.png]
"""

import argparse
import time

import utube
from utube.analysis import fields, plotting


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="docs/figures/fields_phase.png")
    p.add_argument("--duration", type=float, default=200.0, help="t0 of shaking")
    p.add_argument("--bins", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    scene = utube.scenes.paper("fig2a").replace(
        integrator={"dt_over_tcol": 0.04, "dashpot_velocity": "predicted"}
    )
    sim = utube.Simulation(scene, seed=args.seed)
    sim.settle()
    writer = fields.FieldWriter(
        fields.Grid.over(sim, spacing=1.0), fields.Kernel("gaussian", 1.0), phase_bins=args.bins
    )
    wall = time.perf_counter()
    sim.run(args.duration, sample_interval=0.4, progress=False, writers=[writer])
    wall = time.perf_counter() - wall
    print(
        f"{writer.samples} samples in {wall:.1f} s of wall time, "
        f"{writer.seconds:.1f} s of them coarse-graining"
    )
    fig = plotting.plot_phase_fields(
        writer.phase_average,
        title=(
            f"fig2a, {args.duration:g} t0 of shaking after settling, {args.bins} phase bins "
            "(tube at -A sin(phase)); Gaussian w = 1 d, grid 1 d"
        ),
    )
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
