"""Scenes by name: the preset catalogue and the paper's presets, in one namespace.

    utube.scenes.names()           # every preset: the paper's figures, the demo, neighbours
    utube.scenes.get("akiyama2001")
    utube.scenes.paper("fig2a")    # the paper's scene of a figure (fig2a ... fig5)
    utube.scenes.sweep_values("fig3"), utube.scenes.paper_point("fig3", 5.5)

This module is part of the package's face (docs/architecture.md): it joins the general
catalogue (``utube.catalogue``, where any package registers presets) with the presets
that utube ships (``utube.paper.presets``). The general layers use ``utube.catalogue``.
"""

from __future__ import annotations

import os

from .catalogue import describe, get, names
from .paper.presets import (
    PRESETS,
    akiyama2001,
    demo,
    ohtsuki1998,
    outer_width,
    paper,
    paper_point,
    sweep_values,
)

__all__ = [
    "names",
    "get",
    "describe",
    "paper",
    "demo",
    "sweep_values",
    "paper_point",
    "PRESETS",
    "akiyama2001",
    "ohtsuki1998",
    "outer_width",
    "write_catalogue",
]


def write_catalogue(directory, pictures: str | None = None) -> list[str]:
    """Write every preset as ``<directory>/<name>.toml`` (and, with ``pictures``, a
    picture of its initial fill as ``<pictures>/<name>.png``). Returns the paths."""
    os.makedirs(directory, exist_ok=True)
    out = []
    for name in names():
        scene = get(name)
        path = os.path.join(directory, f"{name}.toml")
        text = f"# {name}: {describe(name)}\n# utube.scenes.get({name!r}); regenerate with `utube scenes --write scenes`\n"
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text + scene.to_toml())
        out.append(path)
        if pictures is not None:
            out.append(_picture(scene, name, pictures))
    return out


def _picture(scene, name: str, directory: str) -> str:
    from .analysis.plotting import _pyplot, arm_legend, draw_tube
    from .simulation import Simulation

    os.makedirs(directory, exist_ok=True)
    plt = _pyplot()
    sim = Simulation(scene, seed=0)
    c = scene.container
    fig, ax = plt.subplots(figsize=(max(3.0, 4.5 * c.L_x / c.L_y + 1.5), 5.0))
    draw_tube(sim, ax=ax, color_by="arm", title=f"{name}: N = {sim.n_grains}")
    if c.kind != "box":
        arm_legend(ax)
    fig.tight_layout()
    path = os.path.join(directory, f"{name}.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
