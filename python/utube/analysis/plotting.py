"""Plots with matplotlib.

* ``draw_tube``: the container and its grains, coloured by arm or by speed;
* ``plot_series``: Delta y(t) of one or more runs, with fitted curves;
* ``plot_sweep``: Delta y_sat against a swept parameter, with error bars;
* ``animate`` / ``animate_run``: a GIF (Pillow) or MP4 (ffmpeg) of snapshots;
* ``plot_phase_fields``: coarse-grained fields (``utube.analysis.fields``) over a drive period.

Every function draws into ``ax`` when given one and returns what it drew on, so
figures can be composed; none calls ``plt.show()``.
"""

from __future__ import annotations

import os

import numpy as np


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            import IPython  # noqa: F401

            if IPython.get_ipython() is None:
                matplotlib.use("Agg")
        except ImportError:
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _scene_and_container(sim_or_scene):
    if hasattr(sim_or_scene, "positions"):
        return sim_or_scene.scene, sim_or_scene.container
    from ..fill import make_container

    return sim_or_scene, make_container(sim_or_scene)


def arm_of(scene, positions) -> np.ndarray:
    """0 for grains in the left arm, 1 in the right arm, 0.5 in the bottom channel
    (and for every grain of a box)."""
    from ..fill import arm_ranges

    pos = np.asarray(positions)
    arms = arm_ranges(scene)
    if arms is None:
        return np.full(len(pos), 0.5)
    middle = 0.5 * (arms[1] + arms[2])  # the partition's middle
    return np.where(pos[:, 1] < arms[4], 0.5, np.where(pos[:, 0] < middle, 0.0, 1.0))


def _grain_collection(ax, scene, positions, diameters, color_by, velocities, vmax=None):
    from matplotlib.collections import EllipseCollection

    pos = np.asarray(positions)
    diam = np.full(len(pos), scene.grains.diameter) if diameters is None else np.asarray(diameters)
    if color_by == "speed":
        if velocities is None:
            raise ValueError("color_by='speed' needs velocities")
        values = np.hypot(*np.asarray(velocities).T)
        cmap, vmin = "viridis", 0.0
        vmax = float(np.max(values)) if vmax is None else vmax
    elif color_by == "arm":
        values = arm_of(scene, pos)
        cmap, vmin, vmax = "coolwarm", 0.0, 1.0
    else:
        raise ValueError(f"color_by = {color_by!r} is invalid: must be 'arm' or 'speed'")
    coll = EllipseCollection(
        diam,
        diam,
        np.zeros(len(pos)),
        units="xy",
        offsets=pos,
        offset_transform=ax.transData,
        cmap=cmap,
        edgecolors="none",
    )
    coll.set_array(values)
    coll.set_clim(vmin, vmax if vmax > vmin else vmin + 1.0)
    ax.add_collection(coll)
    return coll


def draw_tube(
    sim_or_scene,
    positions=None,
    diameters=None,
    color_by: str = "arm",
    ax=None,
    velocities=None,
    title: str | None = None,
    colorbar: bool = True,
):
    """Draw the container walls and the grains of a Simulation (its current state)
    or of a Scene with ``positions`` (N, 2). ``color_by``: ``"arm"`` (left blue,
    right red, channel grey) or ``"speed"`` (abs(v) in sqrt(g d), needs velocities)."""
    from matplotlib.collections import LineCollection

    plt = _pyplot()
    scene, container = _scene_and_container(sim_or_scene)
    if hasattr(sim_or_scene, "positions"):
        positions = sim_or_scene.positions if positions is None else positions
        diameters = sim_or_scene.diameters if diameters is None else diameters
        velocities = sim_or_scene.velocities if velocities is None else velocities
    if ax is None:
        c = scene.container
        aspect = c.L_y / c.L_x
        _, ax = plt.subplots(figsize=(min(8.0, 9.0 / aspect + 0.8), min(9.0, 8.0 * aspect)))
    _, segs, _ = container.arrays()
    ax.add_collection(LineCollection(segs[:, :4].reshape(-1, 2, 2), colors="k", linewidths=1.5))
    if positions is not None and len(positions):
        coll = _grain_collection(ax, scene, positions, diameters, color_by, velocities)
        if color_by == "speed" and colorbar:
            ax.figure.colorbar(coll, ax=ax, label=r"speed / $\sqrt{g d}$", shrink=0.8)
    lo, hi = segs[:, :4].reshape(-1, 2).min(0), segs[:, :4].reshape(-1, 2).max(0)
    ax.set_xlim(lo[0] - 1, hi[0] + 1)
    ax.set_ylim(lo[1] - 1, hi[1] + 1)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ / $d$")
    ax.set_ylabel(r"$y$ / $d$")
    if title:
        ax.set_title(title)
    return ax


def arm_legend(ax, loc: str = "upper right"):
    """The legend of ``draw_tube(..., color_by="arm")``: which grains count in Delta y
    (those whose centres lie in an arm above its lower end) and which do not."""
    from matplotlib.patches import Patch

    cmap = _pyplot().get_cmap("coolwarm")
    handles = [
        Patch(color=cmap(0.0), label=r"left arm (in $\Delta y$)"),
        Patch(color=cmap(1.0), label=r"right arm (in $\Delta y$)"),
        Patch(color=cmap(0.5), label="channel (not counted)"),
    ]
    return ax.legend(handles=handles, loc=loc, fontsize="small", framealpha=0.9)


def plot_series(
    series, ax=None, fit=None, label: str | None = None, title: str | None = None, **line_kw
):
    """Delta y(t) of a TimeSeries (anything with ``t`` and ``dy``), with fitted curves:
    ``fit`` is a FitResult, a list of them, or a (t, y) pair."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    ax.plot(series.t, series.dy, lw=1, label=label or "simulation", **line_kw)
    fits = (
        []
        if fit is None
        else (
            list(fit)
            if isinstance(fit, (list, tuple)) and (not fit or hasattr(fit[0], "curve"))
            else [fit]
        )
    )
    styles = ["--", ":", "-."]
    for k, f in enumerate(fits):
        if hasattr(f, "curve"):
            tt = np.linspace(float(np.min(series.t)), float(np.max(series.t)), 400)
            ax.plot(tt, f.curve(tt), styles[k % 3], color="k", lw=1.2, label=f.label)
        else:
            ax.plot(f[0], f[1], styles[k % 3], color="k", label="fit")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel(r"$t$ / $t_0$")
    ax.set_ylabel(r"$\Delta y$ / $d$")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_sweep(
    values,
    means,
    errors,
    ax=None,
    xlabel: str = "",
    label: str = "this model",
    title: str | None = None,
    **errorbar_kw,
):
    """abs(Delta y_sat) (means with one-sigma error bars) against a swept parameter."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    kw = dict(fmt="o-", capsize=3, lw=1)
    kw.update(errorbar_kw)
    ax.errorbar(
        np.asarray(values, dtype=float),
        np.asarray(means, dtype=float),
        yerr=np.asarray(errors, dtype=float),
        label=label,
        **kw,
    )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$|\Delta y_{sat}|$ / $d$")
    ax.axhline(0.0, color="0.6", lw=0.5)
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    return ax


def animate(
    scene,
    positions,
    path,
    times=None,
    velocities=None,
    diameters=None,
    color_by: str = "arm",
    fps: int = 10,
    dpi: int = 80,
) -> str:
    """Write an animation of snapshot frames: ``positions`` (S, N, 2), optional
    ``velocities`` (S, N, 2) for ``color_by="speed"``, ``times`` (S,) for the titles.
    ``path`` ending in ``.gif`` is written with Pillow, ``.mp4`` with ffmpeg (an
    error if ffmpeg is not installed). Returns ``path``."""
    from matplotlib import animation
    from matplotlib.figure import Figure

    frames = np.asarray(positions, dtype=float)
    if frames.ndim != 3 or frames.shape[2] != 2 or len(frames) == 0:
        raise ValueError(f"positions must have shape (S, N, 2) with S >= 1, got {frames.shape}")
    vel = None if velocities is None else np.asarray(velocities, dtype=float)
    if vel is not None and vel.shape != frames.shape:
        raise ValueError(
            f"velocities must have the shape of positions {frames.shape}, got {vel.shape}"
        )
    if color_by == "speed" and vel is None:
        raise ValueError("color_by='speed' needs velocities")
    if times is not None and len(times) != len(frames):
        raise ValueError(f"times has {len(times)} entries for {len(frames)} frames")
    path = str(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif ext == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise RuntimeError(
                f"cannot write {path}: MP4 needs ffmpeg, which is not installed; "
                "write a .gif instead or install ffmpeg"
            )
        writer = animation.FFMpegWriter(fps=fps)
    else:
        raise ValueError(f"animation path {path!r} must end in .gif or .mp4")

    c = scene.container
    aspect = c.L_y / c.L_x
    fig = Figure(figsize=(min(6.0, 7.0 / aspect + 1.0), min(8.0, 6.0 * aspect)))
    ax = fig.add_subplot()
    vmax = (
        float(np.percentile(np.hypot(vel[..., 0], vel[..., 1]), 99))
        if color_by == "speed"
        else None
    )
    draw_tube(scene, ax=ax)
    coll = _grain_collection(
        ax, scene, frames[0], diameters, color_by, None if vel is None else vel[0], vmax=vmax
    )
    if color_by == "speed":
        fig.colorbar(coll, ax=ax, label="speed (sqrt(g d))")

    def update(k):
        coll.set_offsets(frames[k])
        coll.set_array(np.hypot(*vel[k].T) if color_by == "speed" else arm_of(scene, frames[k]))
        ax.set_title(f"t = {times[k]:.1f} t0" if times is not None else f"frame {k}")
        return (coll,)

    update(0)
    anim = animation.FuncAnimation(fig, update, frames=len(frames), blit=False)
    anim.save(path, writer=writer, dpi=dpi)
    return path


def animate_run(run_path, path, color_by: str = "arm", fps: int = 10, dpi: int = 80) -> str:
    """Animate the snapshots of a run file (``utube run``'s HDF5, read through
    ``utube.io.read_scene`` and ``utube.io.read_snapshots``) into ``path``."""
    from ..io import read_scene, read_snapshots

    scene, _seed = read_scene(run_path)
    t, pos, vel = read_snapshots(run_path)
    if len(t) == 0:
        raise ValueError(f"{run_path} holds no snapshots (set output.snapshot_interval)")
    return animate(scene, pos, path, times=t, velocities=vel, color_by=color_by, fps=fps, dpi=dpi)


_FIELD_LABELS = {
    "density": r"$\rho$ / ($m_0 d^{-2}$)",
    "temperature": r"$T$ / ($m_0 g d$)",
    "pressure": r"$p = -\mathrm{tr}\,\sigma/2$ / ($m_0 g / d$)",
    "kinetic_pressure": r"$n T$ / ($m_0 g / d$)",
    "contact_pressure": r"$p_c$ / ($m_0 g / d$)",
}


def plot_phase_fields(
    phase_fields,
    quantities=("density", "temperature", "pressure"),
    fig=None,
    log=("temperature",),
    title: str | None = None,
):
    """Coarse-grained fields over one drive period: a row per quantity (a property of
    ``utube.analysis.fields.Fields``: density, temperature, pressure, ...), a column
    per phase bin of a phase average (``fields.phase_average`` or a FieldWriter's) on a
    regular grid, masked outside the container; one colour scale per row, logarithmic
    for the quantities in ``log``. Returns the figure."""
    from matplotlib.colors import LogNorm, Normalize

    plt = _pyplot()
    f = phase_fields
    grid = f.grid
    if grid.x is None or f.phase is None:
        raise ValueError("plot_phase_fields needs a phase average on a regular grid")
    bins = len(f.phase)
    if fig is None:
        c_x, c_y = grid.x[-1] - grid.x[0], grid.y[-1] - grid.y[0]
        w = 1.1 * bins * max(0.6, 3.2 * c_x / c_y)
        fig = plt.figure(figsize=(w + 1.2, 3.6 * len(quantities) + 0.6))
    axes = fig.subplots(len(quantities), bins, squeeze=False, sharex=True, sharey=True)
    extent = (
        grid.x[0] - 0.5 * (grid.x[1] - grid.x[0]),
        grid.x[-1] + 0.5 * (grid.x[1] - grid.x[0]),
        grid.y[0] - 0.5 * (grid.y[1] - grid.y[0]),
        grid.y[-1] + 0.5 * (grid.y[1] - grid.y[0]),
    )
    for row, name in enumerate(quantities):
        data = np.where(grid.inside, np.asarray(getattr(f, name), dtype=float), np.nan)
        finite = data[np.isfinite(data)]
        if name in log:
            pos = finite[finite > 0]
            hi = float(np.max(pos)) if len(pos) else 1.0
            norm = LogNorm(vmin=max(float(np.min(pos)) if len(pos) else 1e-6, hi * 1e-4), vmax=hi)
            data = np.where(data > 0, data, np.nan)
        else:
            lo = float(np.min(finite)) if len(finite) else 0.0
            norm = Normalize(vmin=min(lo, 0.0), vmax=float(np.max(finite)) if len(finite) else 1.0)
        for k in range(bins):
            ax = axes[row, k]
            im = ax.imshow(data[k], origin="lower", extent=extent, norm=norm, cmap="viridis")
            ax.set_aspect("equal")
            if row == 0:
                ax.set_title(
                    f"phase {np.degrees(f.phase[k]):.0f}°\n({int(f.samples[k])} samples)",
                    fontsize=8,
                )
            ax.tick_params(labelsize=7)
        fig.colorbar(im, ax=list(axes[row]), shrink=0.9, pad=0.01).set_label(
            _FIELD_LABELS.get(name, name), fontsize=9
        )
    for ax in axes[-1]:
        ax.set_xlabel("x / d", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("y / d", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
