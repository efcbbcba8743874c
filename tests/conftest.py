"""Shared builders for the physics tests. Units: d = g = m0 = 1."""

from __future__ import annotations

import numpy as np
import pytest

import utube


def pytest_addoption(parser):
    parser.addoption(
        "--validate",
        action="store_true",
        default=False,
        help="also run the long statistical validation tests (marker 'validate')",
    )


def pytest_collection_modifyitems(config, items):
    """Long validation runs are deselected (not skipped) unless --validate is given."""
    if config.getoption("--validate"):
        return
    long_runs = [item for item in items if "validate" in item.keywords]
    if long_runs:
        config.hook.pytest_deselected(items=long_runs)
        items[:] = [item for item in items if "validate" not in item.keywords]


def box_scene(
    L=10.0,
    dt=1e-4,
    g=0.0,
    k_n=20000.0,
    gamma_n=20.0,
    gamma_s=20.0,
    mu=0.5,
    e_w=0.9,
    wall_model="rough",
    drive=False,
    dashpot="half_step",
    density=1.27,
    n=None,
    **integrator,
):
    """A closed box, by default with gravity and drive off: for two-body and flight checks."""
    return utube.Scene(
        container=utube.Container(kind="box", L_x=L, L_y=L),
        grains=utube.Grains(n=n, density=density),
        contact=utube.Contact(k_n=k_n, gamma_n=gamma_n, gamma_s=gamma_s, mu=mu),
        walls=utube.Walls(model=wall_model, e_w=e_w),
        drive=utube.Drive(waveform="sine" if drive else "none"),
        gravity=utube.Gravity(g=g),
        integrator=utube.Integrator(dt=dt, dashpot_velocity=dashpot, **integrator),
    )


def small_utube(**changes) -> utube.Scene:
    """A U-tube of a few hundred grains with the paper's contact law and drive."""
    scene = utube.scenes.paper("fig2a").replace(
        container={"L_x": 21.0, "L_y": 30.0, "d_t": 6.0, "h_b": 6.0},
        grains={"fill_height": 16.0},
    )
    return scene.replace(**changes) if changes else scene


class Pair:
    """Two discs approaching head-on along x (relative speed v_n), sliding along y
    (relative speed v_s), about the point (x_c, L_y/2) (default: the box's centre);
    measures the relative velocity in the frame of the line of centres at the last step
    before contact and the first step after it."""

    def __init__(self, scene, v_n=1.0, v_s=0.0, gap=0.003, x_c=None):
        x_c = scene.container.L_x / 2 if x_c is None else x_c
        y0 = scene.container.L_y / 2
        pos = np.array([[x_c - 0.5 - gap / 2, y0], [x_c + 0.5 + gap / 2, y0]])
        vel = np.array([[v_n / 2, v_s / 2], [-v_n / 2, -v_s / 2]])
        self.sim = utube.Simulation(scene, positions=pos, velocities=vel)

    def frame(self):
        p, v = self.sim.positions, self.sim.velocities
        d = p[0] - p[1]
        r = float(np.hypot(*d))
        n = d / r
        dv = v[0] - v[1]
        v_n = float(dv @ n)
        return r, v_n, float(np.hypot(*(dv - v_n * n)))

    def collide(self, max_steps=100000):
        """Returns (before, after, t_contact): (v_n, |v_s|) around the contact and its
        duration from the linearly interpolated crossings of r = d."""
        dt = self.sim.dt
        before = t_in = None
        r, v_n, v_s = self.frame()
        for k in range(max_steps):
            self.sim.step(1)
            r2, v_n2, v_s2 = self.frame()
            if r >= 1.0 > r2:
                before = (v_n, v_s)
                t_in = (k + (r - 1.0) / (r - r2)) * dt
            if r < 1.0 <= r2 and before is not None:
                t_out = (k + (1.0 - r) / (r2 - r)) * dt
                return before, (v_n2, v_s2), t_out - t_in
            r, v_n, v_s = r2, v_n2, v_s2
        raise AssertionError("the discs did not separate")


@pytest.fixture(scope="session")
def tiny_scene():
    """A 72-grain U-tube with the paper's contact law and drive: settles in ~1 s (the
    analysis tests run whole jobs, settling included, many times)."""
    return utube.scenes.paper("fig2a").replace(
        container={"L_x": 12.0, "L_y": 16.0, "d_t": 4.0, "h_b": 3.0},
        grains={"fill_height": 9.0},
    )
