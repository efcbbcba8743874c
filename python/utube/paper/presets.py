"""Preset scenes with the paper's parameters (docs/reproduction.md, paper Table 1 and captions).

``paper("fig2a")``: N about 1700 grains (derived from the fill to L_y/2), L_x = 35.7,
d_t = 11, rho = 1.27, k_n = 20000, gamma_n = gamma_s = 20, mu = 0.5, e_w = 0.9,
A = 6.83, w = 0.49, dt = 1e-4, leveled start. ``"fig2b"``: the same with
Delta y_0 = 20.86. ``"fig3"``, ``"fig4"``, ``"fig5"``: the base scene of each sweep
(d_t, density and e_w at their fig-2 values); ``sweep_values(name)`` gives the values
swept and ``paper_point(name, value)`` the scene of one point.

``register(catalogue)`` adds them all to the preset catalogue (``utube.catalogue``,
through the ``utube.presets`` entry point): the paper's figures, the demo, and the
neighbours the paper compares with, ``akiyama2001`` and ``ohtsuki1998``; and the
paper's outer widths as the width rule ``"paper"`` (``outer_width``). Each preset has a
TOML copy in the repository's ``scenes/`` folder (``utube scenes --write scenes``).
"""

from __future__ import annotations

import numpy as np

from ..scene import Contact, Container, Drive, Grains, Integrator, Output, Scene, Walls

__all__ = [
    "paper",
    "demo",
    "sweep_values",
    "paper_point",
    "PRESETS",
    "akiyama2001",
    "ohtsuki1998",
    "outer_width",
    "register",
]

PRESETS = ("fig2a", "fig2b", "fig3", "fig4", "fig5")

# Outer width against arm width: the paper gives L_x = 23.1 at d_t = 5.5, 35.7 at
# d_t = 11 (fig. 2) and 45.44 at d_t = 16.67 (Table 1); between them we interpolate
# linearly (our choice, docs/model.md).
_LX_POINTS = ((5.5, 23.1), (11.0, 35.7), (16.67, 45.44))


def outer_width(d_t: float) -> float:
    """L_x for an arm width d_t: linear between the paper's three (d_t, L_x) points;
    outside them the partition keeps the width it has at the nearest end."""
    xs, ys = zip(*_LX_POINTS)
    if d_t < xs[0]:
        return 2 * d_t + (ys[0] - 2 * xs[0])
    if d_t > xs[-1]:
        return 2 * d_t + (ys[-1] - 2 * xs[-1])
    return float(np.interp(d_t, xs, ys))


def _base() -> Scene:
    return Scene(
        container=Container(kind="utube", L_x=35.7, L_y=120.5, d_t=11.0, lid=True),
        grains=Grains(density=1.27, diameter=1.0),
        contact=Contact(k_n=20000.0, gamma_n=20.0, gamma_s=20.0, mu=0.5),
        walls=Walls(model="rough", e_w=0.9),
        drive=Drive(waveform="sine", amplitude=6.83, omega=0.49),
        integrator=Integrator(dt=1e-4),
        output=Output(duration=30000.0, sample_interval=10.0),
    )


def paper(name: str) -> Scene:
    """The paper's scene for a figure: fig2a, fig2b, fig3, fig4, fig5. Every other
    preset (the demo, the neighbours' containers) is ``utube.scenes.get(name)``: the
    error for one of them says so."""
    if name not in PRESETS:
        from ..catalogue import names

        others = [n for n in names() if n not in PRESETS]
        if name in others:
            raise ValueError(
                f"{name!r} is not one of the paper's figures (" + ", ".join(PRESETS) + "): "
                f"it is a preset of the catalogue, utube.scenes.get({name!r})"
            )
        raise ValueError(
            f"unknown preset {name!r}; the paper's are " + ", ".join(PRESETS) + "; the "
            "others, utube.scenes.get(name): " + ", ".join(others)
        )
    base = _base()
    if name == "fig2b":
        return base.replace(grains={"height_difference": 20.86})
    return base


def sweep_values(name: str) -> tuple[str, np.ndarray]:
    """(parameter, values) swept by a paper figure."""
    if name == "fig3":
        return "d_t", np.array([5.5, 7.0, 8.5, 10.0, 11.0, 12.5, 14.0, 15.5, 16.67])
    if name == "fig4":
        return "density", np.array([0.32, 0.5, 0.75, 1.0, 1.27, 1.6, 2.0, 2.5, 3.16])
    if name == "fig5":
        return "e_w", np.array([0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    raise ValueError(f"{name!r} is not a sweep; the sweeps are fig3, fig4, fig5")


def paper_point(name: str, value: float) -> Scene:
    """The scene of one point of a sweep (fig3: d_t with L_x from the paper's widths,
    N from the fill to L_y/2; fig4: grain density; fig5: e_w)."""
    base = paper(name)
    if name == "fig3":
        return base.replace(container={"d_t": float(value), "L_x": outer_width(float(value))})
    if name == "fig4":
        return base.replace(grains={"density": float(value)})
    if name == "fig5":
        return base.replace(walls={"e_w": float(value)})
    raise ValueError(f"{name!r} is not a sweep; the sweeps are fig3, fig4, fig5")


def demo() -> Scene:
    """A small U-tube for `utube demo`: a few hundred grains, the paper's contact law
    and drive, arms of width 8 and height 40, filled to 22 and started unbalanced
    (Delta y_0 = 6 d): whether and how fast Delta y relaxes shows in a short run. The
    recommended accuracy setting (docs/performance.md: dt_over_tcol = 0.02 with the
    predicted dashpot velocity, which gives dt = 1/3200 t0 = t_col/50.26), three times
    fewer steps than the paper's dt."""
    return _base().replace(
        container={"L_x": 8 * 2 + 13.7, "L_y": 40.0, "d_t": 8.0, "h_b": 8.0},
        grains={"fill_height": 22.0, "height_difference": 6.0},
        integrator={"dt_over_tcol": 0.02, "dashpot_velocity": "predicted"},
        output={"duration": 300.0, "sample_interval": 1.0},
    )


def akiyama2001() -> Scene:
    """Akiyama et al. (2001)'s partitioned box, in the paper's units: a closed box of two
    20 d chambers split by a 1 d wall that ends 5 d above the floor, filled to 40 d,
    with the paper's grains, contact law, rough walls and drive. (Their 2D soft-sphere
    snapshot gives no parameters: the sizes are our choice, docs/model.md.)"""
    return _base().replace(
        container=Container(
            kind="partitioned_box", L_x=41.0, L_y=100.0, h_b=5.0, partition_thickness=1.0
        ),
        grains={"fill_height": 40.0},
        output={"duration": 5000.0, "sample_interval": 10.0},
    )


def ohtsuki1998() -> Scene:
    """Ohtsuki et al. (1998)'s unequal partitioned container: chambers of 10 d and 20 d
    split by a 1 d wall ending 5 d above the floor, filled to 30 d with polydisperse
    discs (uniform, +-10 %), smooth (specular) walls, shaken by a triangular wave with
    the paper's frequency and peak acceleration Gamma = 1.64. (Their hard-disc model
    becomes our soft discs; the sizes are our choice, docs/model.md.)"""
    return _base().replace(
        container=Container(
            kind="partitioned_box", L_x=31.0, L_y=80.0, h_b=5.0, d_left=10.0, d_right=20.0
        ),
        grains={"fill_height": 30.0, "polydispersity": 0.1},
        walls={"model": "specular"},
        drive={"waveform": "triangular", "Gamma": 1.64},
        output={"duration": 5000.0, "sample_interval": 10.0},
    )


_CATALOGUE = {
    "fig2a": (
        lambda: paper("fig2a"),
        "the paper's fig. 2a: the 11 d U-tube filled to L_y/2, leveled",
    ),
    "fig2b": (
        lambda: paper("fig2b"),
        "the paper's fig. 2b: the same, started with Delta y_0 = 20.86 d",
    ),
    "fig3": (
        lambda: paper("fig3"),
        "the paper's fig. 3 base scene (the sweep changes d_t and L_x)",
    ),
    "fig4": (
        lambda: paper("fig4"),
        "the paper's fig. 4 base scene (the sweep changes the density)",
    ),
    "fig5": (lambda: paper("fig5"), "the paper's fig. 5 base scene (the sweep changes e_w)"),
    "demo": (demo, "a small U-tube (arms 8 d, 500 grains) started 6 d unbalanced: utube demo"),
    "akiyama2001": (
        akiyama2001,
        "Akiyama et al. 2001: a box split by a central wall with a 5 d "
        "gap below, two 20 d chambers",
    ),
    "ohtsuki1998": (
        ohtsuki1998,
        "Ohtsuki et al. 1998: unequal chambers (10 d, 20 d), smooth "
        "walls, polydisperse discs, triangular drive",
    ),
}


def register(catalogue) -> None:
    """Add the presets and the width rule ``"paper"`` to ``catalogue`` (``utube.catalogue``);
    the ``utube.presets`` entry point of pyproject.toml names this function."""
    for name, (factory, description) in _CATALOGUE.items():
        catalogue.register(name, factory, description)
    catalogue.register_width_rule("paper", outer_width)
