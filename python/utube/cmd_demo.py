"""`utube demo`: a short shaken U-tube, printed and plotted (the README's main job)."""

from __future__ import annotations

import os
import time


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="run a short shaken U-tube and plot it (about a minute)")
    p.add_argument("--duration", type=float, default=None,
                   help="shaking time in t0 (default: the demo scene's, 300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--outdir", default=".", help="where the PNGs go (default: here)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np

    from . import Simulation, scenes
    from .plotting import _pyplot, draw_tube, plot_series

    scene = scenes.demo()
    duration = scene.output.duration if args.duration is None else args.duration
    os.makedirs(args.outdir, exist_ok=True)
    sim = Simulation(scene, seed=args.seed)
    c = scene.container
    print(f"utube demo: U-tube L_x = {c.L_x:g}, L_y = {c.L_y:g}, d_t = {c.d_t:g}; "
          f"N = {sim.n_grains} grains; Gamma = {scene.drive.Gamma:.3g}; dt = {scene.dt:g} t0")
    t0 = time.perf_counter()
    res = sim.settle()
    print(f"settled in {res.time:g} t0 (kinetic energy per grain {res.kinetic_energy_per_grain:.2g}); "
          f"Delta y_0 = {sim.height_difference():.3f} d")
    series = sim.run(duration, sample_interval=scene.output.sample_interval,
                     progress=not args.no_progress)
    wall = time.perf_counter() - t0
    print(f"{'t / t0':>10} {'Delta y / d':>12} {'N_left':>7} {'N_right':>7}")
    every = max(1, len(series) // 15)
    for k in list(range(0, len(series), every)) + ([len(series) - 1] if (len(series) - 1) % every else []):
        print(f"{series.t[k]:10.1f} {series.dy[k]:12.3f} {series.n_left[k]:7d} {series.n_right[k]:7d}")
    steps = sim.step_count
    print(f"{steps} steps of {sim.n_grains} grains in {wall:.1f} s "
          f"({steps * sim.n_grains / wall:.3g} particle-steps/s)")

    plt = _pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 5.5), gridspec_kw={"width_ratios": [1, 1.6]})
    draw_tube(sim, ax=ax0, color_by="arm", title=f"t = {sim.t:.0f} t0, N = {sim.n_grains}")
    plot_series(series, ax=ax1, title="Delta y(t), demo U-tube")
    fig.tight_layout()
    tube_png = os.path.join(args.outdir, "utube_demo.png")
    fig.savefig(tube_png, dpi=110)
    plt.close(fig)
    print(f"wrote {tube_png} (the tube with its grains, and Delta y(t)); "
          f"mean |Delta y| over the last third: {np.mean(np.abs(series.dy[2 * len(series) // 3:])):.2f} d")
    return 0
