"""Plots with matplotlib: the tube with its grains, and Delta y(t)."""

from __future__ import annotations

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


def draw_tube(sim_or_scene, positions=None, diameters=None, color_by: str = "arm", ax=None,
              velocities=None, title: str | None = None):
    """Draw the container walls and the grains (coloured by arm or by speed)."""
    from matplotlib.collections import EllipseCollection, LineCollection

    plt = _pyplot()
    sim = sim_or_scene if hasattr(sim_or_scene, "_engine") else None
    scene = sim.scene if sim is not None else sim_or_scene
    if sim is not None:
        positions = sim.positions if positions is None else positions
        diameters = sim.diameters if diameters is None else diameters
        velocities = sim.velocities if velocities is None else velocities
        container = sim.container
    else:
        from .fill import make_container

        container = make_container(scene)
    if ax is None:
        c = scene.container
        aspect = c.L_y / c.L_x
        fig, ax = plt.subplots(figsize=(min(8.0, 9.0 / aspect + 0.8), min(9.0, 8.0 * aspect)))
    _, segs, corners = container.arrays()
    ax.add_collection(LineCollection(segs[:, :4].reshape(-1, 2, 2), colors="k", linewidths=1.5))
    if positions is not None and len(positions):
        pos = np.asarray(positions)
        diam = np.ones(len(pos)) if diameters is None else np.asarray(diameters)
        if color_by == "speed" and velocities is not None:
            values = np.hypot(*np.asarray(velocities).T)
            cmap = "viridis"
        else:
            c = scene.container
            values = np.where(pos[:, 1] < c.bottom_height, 0.5,
                              np.where(pos[:, 0] < c.L_x / 2, 0.0, 1.0)) if c.kind == "utube" \
                else np.zeros(len(pos))
            cmap = "coolwarm"
        coll = EllipseCollection(diam, diam, np.zeros(len(pos)), units="xy", offsets=pos,
                                 offset_transform=ax.transData, cmap=cmap, edgecolors="none")
        coll.set_array(values)
        ax.add_collection(coll)
        if color_by == "speed":
            plt.colorbar(coll, ax=ax, label="speed (sqrt(g d))")
    lo, hi = segs[:, :4].reshape(-1, 2).min(0), segs[:, :4].reshape(-1, 2).max(0)
    ax.set_xlim(lo[0] - 1, hi[0] + 1)
    ax.set_ylim(lo[1] - 1, hi[1] + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x / d")
    ax.set_ylabel("y / d")
    if title:
        ax.set_title(title)
    return ax


def plot_series(series, ax=None, fit=None, label: str | None = None, title: str | None = None):
    """Delta y(t) of a TimeSeries (and a fitted curve if given as (t, y) or a fit result)."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    ax.plot(series.t, series.dy, lw=1, label=label or "simulation")
    if fit is not None:
        if hasattr(fit, "curve"):
            ax.plot(series.t, fit.curve(series.t), "--", label=getattr(fit, "label", "fit"))
        else:
            ax.plot(fit[0], fit[1], "--", label="fit")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel("t / t0")
    ax.set_ylabel("Delta y / d")
    if title:
        ax.set_title(title)
    ax.legend(loc="best")
    return ax
