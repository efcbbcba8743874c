"""`utube demo`: a short shaken U-tube, printed and plotted (the README's main job).

The demo tube (``utube.scenes.demo()``: arms 8 d wide, 500 grains, the paper's contact
law and drive) starts unbalanced, its left arm 6 d higher (Delta y_0 = 6 d): the
question of the paper's fig. 2b, in small. Whether the height difference relaxes, and
how fast, shows in a few hundred t0 (in this narrow tube it barely moves in 300 t0). The picture shows the tube by arm (which
grains count in Delta y), the grains coloured by speed at the moment of the last drive
period when the bed flies highest, and Delta y(t) with the surfaces' difference.
"""

from __future__ import annotations

import math
import os
import time

from ..writers import Writer


def add_parser(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="run a short shaken U-tube and plot it",
        description="Shake the demo U-tube (500 grains, the paper's contact law and drive, "
        "started 6 d unbalanced), print Delta y(t) and write utube_demo.png: "
        "the tube by arm, the grains by speed in flight, and Delta y(t).",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="T",
        help="shaking time in t0 (default: the demo scene's, 300 t0)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="random seed of the fill's jitter and the rough walls (default 0)",
    )
    p.add_argument(
        "-o",
        "--outdir",
        default=".",
        metavar="DIR",
        help="folder for utube_demo.png (default: the current folder)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


class _Flight(Writer):
    """Keeps the state of the sample with the largest kinetic energy in the last drive
    period: a moment of flight."""

    def __init__(self, t_from: float):
        self.t_from, self.best, self.state = t_from, -1.0, None

    def sample(self, sim, row) -> None:
        if row.t >= self.t_from and row.kinetic_energy > self.best:
            self.best = row.kinetic_energy
            self.state = (row.t, sim.positions.copy(), sim.velocities.copy())


def run(args) -> int:
    import numpy as np

    from ..analysis.plotting import _pyplot, arm_legend, draw_tube, plot_series
    from ..paper.presets import demo
    from ..simulation import Simulation
    from . import CLIError

    scene = demo()
    duration = scene.output.duration if args.duration is None else args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise CLIError(f"--duration {duration:g} is invalid: must be a number of t0 > 0")
    os.makedirs(args.outdir, exist_ok=True)
    sim = Simulation(scene, seed=args.seed)
    c = scene.container
    print(
        f"utube demo: U-tube L_x = {c.L_x:g}, L_y = {c.L_y:g}, d_t = {c.d_t:g}; "
        f"N = {sim.n_grains} grains; Gamma = {scene.drive.Gamma:.3g}; dt = {scene.dt:g} t0 "
        f"(t_col/{scene.t_col / scene.dt:.0f})"
    )
    print(
        "It starts unbalanced (the left arm higher, Delta y_0 = 6 d): does the height "
        "difference relax, and how fast? (the paper's fig. 2b, in small)"
    )
    t0 = time.perf_counter()
    res = sim.settle(progress=not args.no_progress)
    print(
        f"settled in {res.time:g} t0 (kinetic energy per grain {res.kinetic_energy_per_grain:.2g}); "
        f"Delta y_0 = {sim.height_difference():.3f} d"
    )
    period = 2 * math.pi / scene.drive.omega
    flight = _Flight(max(0.0, duration - period))
    series = sim.run(
        duration,
        sample_interval=scene.output.sample_interval,
        progress=not args.no_progress,
        writers=[flight],
    )
    wall = time.perf_counter() - t0
    print(f"{'t / t0':>10} {'Delta y / d':>12} {'dy_surface / d':>15} {'N_left':>7} {'N_right':>7}")
    every = max(1, len(series) // 15)
    for k in list(range(0, len(series), every)) + (
        [len(series) - 1] if (len(series) - 1) % every else []
    ):
        print(
            f"{series.t[k]:10.1f} {series.dy[k]:12.3f} {series.dy_surface[k]:15.3f} "
            f"{series.n_left[k]:7d} {series.n_right[k]:7d}"
        )
    steps = sim.step_count
    print(
        f"{steps} steps of {sim.n_grains} grains in {wall:.1f} s "
        f"({steps * sim.n_grains / wall:.3g} particle-steps/s)"
    )
    print(answer(series))

    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.8), gridspec_kw={"width_ratios": [1, 1.15, 1.9]})
    draw_tube(sim, ax=axes[0], color_by="arm", title=f"t = {sim.t:.0f} t0: by arm")
    arm_legend(axes[0])
    if flight.state is not None:
        tf, pos, vel = flight.state
        draw_tube(
            scene,
            positions=pos,
            diameters=sim.diameters,
            velocities=vel,
            ax=axes[1],
            color_by="speed",
            title=f"t = {tf:.1f} t0: speed, in flight",
        )
    plot_series(
        series,
        ax=axes[2],
        label=r"$\Delta y$ (centres of mass)",
        title=r"$\Delta y(t)$, demo U-tube started at $\Delta y_0$ = 6 d",
    )
    axes[2].plot(
        series.t,
        series.dy_surface / 2,
        lw=0.8,
        color="C1",
        label=r"$\Delta y_{surface}/2$ (free surfaces)",
    )
    axes[2].legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    tube_png = os.path.join(args.outdir, "utube_demo.png")
    fig.savefig(tube_png, dpi=100)
    plt.close(fig)
    print(
        f"wrote {tube_png} (the tube by arm, the grains by speed in flight, and Delta y(t)); "
        f"mean |Delta y| over the last third: {np.mean(np.abs(series.dy[2 * len(series) // 3 :])):.2f} d"
    )
    return 0


def answer(series) -> str:
    """The demo's answer to its question, in words and numbers: the relaxation fit of
    Delta y(t) (``utube.fit_relaxation``: Delta y_0 -> Delta y_sat with time scale tau)
    when the data constrain it, else the plain statement that the run is too short to
    tell, with the start, the late mean and why the fit refuses."""
    from ..analysis import FitError, fit_relaxation, saturation

    if len(series) < 8:
        return (
            f"Answer: {series.t[-1]:g} t0 is too short to tell (fewer than 8 samples); "
            "the default 300 t0 gives a first look"
        )
    start = float(series.dy[0])
    late = saturation(series, 1.0 / 3.0)
    said = (
        f"Delta y went from {start:+.2f} d to {late.value:+.2f} ± {late.stderr:.2f} d "
        f"(the mean of the last third, t >= {late.t_from:g} t0)"
    )
    try:
        fit = fit_relaxation(series.t - series.t[0], series.dy)
    except FitError as exc:
        return (
            f"Answer: {series.t[-1] - series.t[0]:g} t0 is too short to tell how fast it "
            f"relaxes: {said}; the relaxation fit refuses ({exc}). A longer run tells "
            "more: utube demo --duration 3000"
        )
    p, e = fit.params, fit.errors
    sat, sat_err = p["dy_sat"], e["dy_sat"]
    where = (
        "to zero, within its error"
        if abs(sat) <= 2 * sat_err
        else f"but not to zero: it levels off at Delta y_sat = {sat:+.2f} ± {sat_err:.2f} d"
    )
    way = "falls" if abs(sat) < abs(p["dy_0"]) else "moves"
    span = float(series.t[-1] - series.t[0])
    # A fit that explains little of the series (R^2 < 0.5) describes a step at the start
    # and fluctuations after it: say so, and what a longer run would tell.
    caveat = (
        f"; the fit explains {100 * fit.r2:.0f} % of the variance (the rest is the bed's "
        f"fluctuation), so this says what happened in {span:g} t0, not where it ends: the "
        "paper's fig. 2b relaxes over thousands of t0 (utube demo --duration 3000)"
        if fit.r2 < 0.5
        else ""
    )
    return (
        f"Answer: {said}. The relaxation fit (utube.fit_relaxation) says it {way} "
        f"{where}, with the time scale tau = {p['tau']:.3g} ± {e['tau']:.2g} t0 "
        f"(R^2 = {fit.r2:.2f} over {fit.n} samples){caveat}"
    )
