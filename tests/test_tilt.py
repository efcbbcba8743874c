"""Tilted shaking and a tube that is not plumb: ``drive.tilt`` and ``gravity.tilt``
(docs/model.md, "Tilted shaking and a tube that is not plumb").

The tube moves along u = (sin alpha, cos alpha) and gravity is g (sin beta, -cos beta),
both angles from the tube's axis, positive towards the right arm (+x). Tested here: the
scene fields (validation, TOML, replace, run files, checkpoints, older files), that an
untilted scene runs the untilted code (tilt 0 and -0 give the default's bits, a tilt of
1e-9 degrees does not), free flight against the closed form and velocity Verlet's own
error, the potential energy of tilted gravity, and the lab-frame wall rule with the
tube's velocity along u, applied by hand.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import box_scene, small_utube
from io_scenes import small_scene

import utube
from utube import SceneError, _core, io

EPS = np.finfo(float).eps


def _bits(sim) -> bytes:
    return (
        np.ascontiguousarray(sim.positions).tobytes()
        + np.ascontiguousarray(sim.velocities).tobytes()
    )


# ---- the scene fields ------------------------------------------------------------------
@pytest.mark.parametrize("section", ["drive", "gravity"])
@pytest.mark.parametrize("value", [95.0, 90, -90.0, -1e300, math.nan, math.inf, -math.inf])
def test_a_tilt_out_of_range_is_a_one_line_error_naming_the_field(section, value):
    with pytest.raises(SceneError) as err:
        utube.scenes.paper("fig2a").replace(**{section: {"tilt": value}})
    msg = str(err.value)
    assert msg == f"{section}.tilt = {value!r} is invalid: must be in (-90, 90) degrees"
    assert "\n" not in msg


@pytest.mark.parametrize("value", ["3", True, None])
def test_a_tilt_that_is_not_a_number_is_refused(value):
    with pytest.raises(SceneError, match=r"^drive\.tilt = .* must be a number in \(-90, 90\)"):
        utube.scenes.paper("fig2a").replace(drive={"tilt": value})


def test_tilts_default_to_zero_and_travel_through_toml_and_replace(tmp_path):
    base = utube.scenes.paper("fig2a")
    assert base.drive.tilt == 0.0 and base.gravity.tilt == 0.0
    tilted = base.replace(drive={"tilt": 2}, gravity={"tilt": -1.5})
    assert tilted.drive.tilt == 2.0 and isinstance(tilted.drive.tilt, float)
    assert tilted.gravity.tilt == -1.5
    path = tmp_path / "tilted.toml"
    tilted.to_toml(path)
    assert utube.Scene.from_toml(path) == tilted
    assert utube.Scene.from_toml(tilted.to_toml()) != base
    # "tilt" names a field of two sections: replace() asks which.
    with pytest.raises(SceneError, match="tilt: ambiguous, a field of drive and gravity"):
        base.replace(tilt=1.0)
    # The engine is told both, in degrees.
    drive = utube.Simulation(tilted, seed=0).engine_config.drive
    assert (drive.tilt, drive.gravity_tilt) == (2.0, -1.5)


def _without_tilt(toml: str) -> str:
    """The scene's TOML as a build before the tilts wrote it."""
    lines = [ln for ln in toml.splitlines() if not ln.startswith("tilt =")]
    assert len(lines) == len(toml.splitlines()) - 2
    return "\n".join(lines) + "\n"


def test_an_older_scene_without_tilts_is_todays_scene_at_zero():
    """The sweep keeps a finished run file when its scene compares equal to the job's
    (io.scene_difference): a file written before the tilts must still compare equal."""
    scene = utube.scenes.paper("fig2a")
    old = utube.Scene.from_toml(_without_tilt(scene.to_toml()))
    assert old == scene
    assert io.scene_difference(old, scene) is None
    assert io.scene_difference(old, scene.replace(drive={"tilt": -0.0})) is None
    assert io.scene_difference(old, scene.replace(drive={"tilt": 0.5})) == (
        "drive.tilt = 0.0 in the file, 0.5 given"
    )


def test_an_older_run_file_reads_back_equal_and_resumes(tmp_path):
    """A run file whose stored scene has no tilt fields (as before them): its scene is
    today's with both tilts 0, and it resumes."""
    scene = small_scene()
    out = tmp_path / "old.h5"
    utube.Simulation(scene, seed=2).run(0.2, sample_interval=0.1, progress=False, out=out)
    with h5py.File(out, "r+") as f:
        p = f["parameters"]
        p.attrs["scene_toml"] = _without_tilt(p.attrs["scene_toml"])
        del p["scene/drive"].attrs["tilt"], p["scene/gravity"].attrs["tilt"]
    got, seed = io.read_scene(out)
    assert got == scene and seed == 2 and io.scene_difference(got, scene) is None
    sim, _ = io.resume(out, duration=0.3, progress=False)
    assert sim.scene == scene


def test_tilted_runs_carry_their_tilts_and_resume_bit_identically(tmp_path):
    """Run files and checkpoints hold both tilts; a tilted run cut in two and resumed
    from its checkpoint gives the bits of the uncut run."""
    scene = small_scene(drive={"tilt": 3.0}, gravity={"tilt": -2.0}, walls={"frame": "lab"})
    sim = utube.Simulation(scene, seed=4)
    sim.settle()
    ckpt = tmp_path / "settled.ckpt"
    sim.save_checkpoint(ckpt)
    whole = tmp_path / "whole.h5"
    io.run_to_file(utube.Simulation.load_checkpoint(ckpt), 2.0, 0.1, False, whole)
    part = tmp_path / "part.h5"
    io.run_to_file(utube.Simulation.load_checkpoint(ckpt), 1.0, 0.1, False, part)
    assert io.read_scene(part) == (scene, 4)
    with h5py.File(part, "r") as f:
        assert f["parameters/scene/drive"].attrs["tilt"] == 3.0
        assert f["parameters/scene/gravity"].attrs["tilt"] == -2.0
    assert utube.Simulation.load_checkpoint(ckpt).scene == scene
    resumed, _ = io.resume(part, duration=2.0, progress=False)
    assert resumed.diagnostics().wall_collisions > 0
    ref = io.read_snapshots(whole)
    assert (
        _bits(resumed)
        == np.ascontiguousarray(ref[1][-1]).tobytes() + np.ascontiguousarray(ref[2][-1]).tobytes()
    )


# ---- tilt 0 is the untilted code -------------------------------------------------------
SCENES = {
    "paper-like U-tube": lambda: small_utube(),
    "paper-like U-tube, lab frame": lambda: small_utube(walls={"frame": "lab"}),
    "paper-like U-tube, soft walls": lambda: small_utube(walls={"model": "soft"}),
    "shaken box": lambda: box_scene(L=12.0, g=1.0, drive=True).replace(
        grains={"fill_height": 6.0}, walls={"frame": "lab"}
    ),
}


@pytest.mark.parametrize("name", list(SCENES))
def test_zero_tilt_runs_the_untilted_bits(name):
    """The untilted code skips the x terms of the field and of the lab-frame tube
    velocity (it does not add zeros): tilts of 0.0 and -0.0 give the default's bits
    (BENCHMARKS and the report compare the default with the build before the tilts),
    and a tilt of 1e-9 degrees of either kind gives other bits, so this can fail."""
    base = SCENES[name]()
    steps = 4000

    def run(**changes):
        sim = utube.Simulation(base.replace(**changes) if changes else base, seed=6)
        sim.step(steps)
        assert sim.diagnostics().wall_collisions > 0 or base.walls.model == "soft"
        return _bits(sim)

    ref = run()
    for zero in (0.0, -0.0, 0):
        assert run(drive={"tilt": zero}, gravity={"tilt": zero}) == ref
    assert run(drive={"tilt": 1e-9}) != ref
    assert run(gravity={"tilt": 1e-9}) != ref


# ---- free flight against the closed form -------------------------------------------------
A, W = 6.83, 0.49  # the paper's drive (the box scene's default)


def flight(dt, alpha, beta, T=2.0):
    """One disc in free flight in a big shaken box (no wall reached), tilted drive and
    gravity: (position, velocity) minus the closed form, and Verlet's leading-order
    errors of both.

    In the tube frame the disc's acceleration is a(t) = g (sin b, -cos b) - A w^2
    sin(w t) u, u = (sin alpha, cos alpha), so
        v(t) = v0 + g t (sin b, -cos b) - A w (1 - cos w t) u,
        r(t) = r0 + v0 t + g t^2/2 (sin b, -cos b) - A (w t - sin w t) u.
    Velocity Verlet with an explicit a(t): the velocity is the trapezoid rule on a,
    error dt^2/12 (a'(T) - a'(0)); each drift has the local error -dt^3/6 a', so the
    position's error is -dt^2/12 (a(T) - a(0) + T a'(0)) (both plus O(dt^4)). A
    constant part of a (gravity) is integrated exactly: only round-off."""
    scene = box_scene(L=200.0, dt=dt, g=1.0, drive=True).replace(
        drive={"tilt": alpha}, gravity={"tilt": beta}
    )
    r0, v0 = np.array([100.0, 100.0]), np.array([0.7, 3.0])
    sim = utube.Simulation(scene, positions=[r0], velocities=[v0])
    n = int(round(T / dt))
    sim.step(n)
    t = sim.t
    a, b = math.radians(alpha), math.radians(beta)
    g_dir, u = np.array([math.sin(b), -math.cos(b)]), np.array([math.sin(a), math.cos(a)])
    r = r0 + v0 * t + 0.5 * t**2 * g_dir - A * (W * t - math.sin(W * t)) * u
    v = v0 + t * g_dir - A * W * (1.0 - math.cos(W * t)) * u

    def acc(s):
        return g_dir - A * W**2 * math.sin(W * s) * u

    def jerk(s):
        return -A * W**3 * math.cos(W * s) * u

    lead_v = dt**2 / 12 * (jerk(t) - jerk(0.0))
    lead_r = -(dt**2) / 12 * (acc(t) - acc(0.0) + t * jerk(0.0))
    # Round-off: each of the n kicks and drifts rounds to half an ulp of the value
    # it writes (|r| < 110, |v| < 6 here); 4x that as the margin.
    tol_r, tol_v = 4 * n * EPS * 110.0, 4 * n * EPS * 6.0
    return sim.positions[0] - r, sim.velocities[0] - v, lead_r, lead_v, tol_r, tol_v


@pytest.mark.parametrize(
    "alpha, beta",
    [(20.0, 0.0), (0.0, 10.0), (-15.0, 25.0)],
    ids=["drive tilt", "gravity tilt", "both"],
)
@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_free_flight_under_tilts_follows_the_closed_form(alpha, beta, dt):
    """The error of each component is velocity Verlet's own, to 1e-3 of it (the next
    term is O(dt^4), a millionth of it here) plus round-off: the x motion under a
    tilted drive carries the drive's error times sin(alpha), under tilted gravity alone
    it is exact to round-off, and y carries cos(alpha) of it."""
    er, ev, lead_r, lead_v, tol_r, tol_v = flight(dt, alpha, beta)
    assert np.abs(lead_r).max() > 100 * tol_r  # the error is well above round-off
    np.testing.assert_allclose(er, lead_r, rtol=1e-3, atol=tol_r)
    np.testing.assert_allclose(ev, lead_v, rtol=1e-3, atol=tol_v)
    if alpha == 0.0:  # a vertical drive leaves x to gravity: exact but for round-off
        assert lead_r[0] == 0.0 and abs(er[0]) < tol_r and abs(ev[0]) < tol_v


def test_tilted_gravity_energy_is_conserved_in_flight():
    """Without the drive, tilted gravity is a constant force, which Verlet integrates
    exactly: kinetic + m g (y cos b - x sin b) keeps its value to round-off, and the
    potential is that formula."""
    beta = 30.0
    scene = box_scene(L=200.0, dt=1e-3, g=1.0).replace(gravity={"tilt": beta})
    sim = utube.Simulation(scene, positions=[[60.0, 100.0]], velocities=[[-2.0, 4.0]])
    b = math.radians(beta)
    e0 = sim.total_energy()
    sim.step(5000)
    x, y = sim.positions[0]
    m = sim.masses[0]
    assert sim.potential_energy() == pytest.approx(
        m * (y * math.cos(b) - x * math.sin(b)), rel=1e-14
    )
    # pulled towards +x (positive tilt points right): x = x0 + v_x t + g sin(b) t^2 / 2
    assert x == pytest.approx(60.0 - 2.0 * 5.0 + 0.5 * math.sin(b) * 25.0, abs=1e-10)
    assert abs(sim.total_energy() - e0) < 5000 * 8 * EPS * abs(m * 110.0)


# ---- the lab-frame wall rule sees the tube's velocity along u --------------------------------
def _lab_hit(model, start, vel, alpha, beta=0.0, e_w=1.0, seed=0):
    """One disc of a shaken box with tilted drive and gravity hits a wall under the
    lab-frame rule: the half-step velocity the rule saw, the one it gave (both in the
    tube frame, recovered from the full-step velocities around the hit), the tube's
    lab velocity V(t + dt/2) u at that half step, and the step counter before it."""
    scene = box_scene(dt=1e-3, g=1.0, wall_model=model, e_w=e_w, n=1, drive=True)
    scene = scene.replace(walls={"frame": "lab"}, drive={"tilt": alpha}, gravity={"tilt": beta})
    sim = utube.Simulation(scene, positions=[start], velocities=[vel], seed=seed)
    a, b = math.radians(alpha), math.radians(beta)
    u = np.array([math.sin(a), math.cos(a)])

    def acc(t):
        return np.array([math.sin(b), -math.cos(b)]) - A * W**2 * math.sin(W * t) * u

    dt, h = scene.dt, scene.dt / 2
    for _ in range(3000):
        t, v, k = sim.t, np.array(sim.velocities[0]), sim.step_count
        hits = sim.diagnostics().wall_collisions
        sim.step(1)
        if sim.diagnostics().wall_collisions > hits:
            v_half = v + h * acc(t)
            v_after = np.array(sim.velocities[0]) - h * acc(t + dt)
            return v_half, v_after, -A * W * math.cos(W * (t + h)) * u, k
    raise AssertionError("no wall hit")


@pytest.mark.parametrize("e_w", [1.0, 0.6])
def test_specular_lab_rule_uses_both_components_of_the_tube_velocity(e_w):
    """v'_lab = v_lab - (1 + e_w) (v_lab . n) n with v_lab = v + V u: on the left wall
    (n = +x) the x part of V u enters, on the floor (n = +y) the y part."""
    for start, vel, n in (([0.9, 5.0], [-1.0, 0.0], [1.0, 0.0]), ([5.0, 0.9], [0.3, -1.0], [0, 1])):
        v, v_after, V, _ = _lab_hit("specular", start, vel, alpha=20.0, beta=5.0, e_w=e_w)
        n = np.array(n, dtype=float)
        assert abs(V @ n) > 0.3  # the tube moves across this wall: the frames differ
        lab = v + V
        np.testing.assert_allclose(v_after, lab - (1 + e_w) * (lab @ n) * n - V, rtol=1e-12)


def test_rough_lab_rule_uses_the_tube_velocity_along_u():
    """The rough rule in the lab frame: v' = e_w |v + V u| (cos theta t + sin theta n)
    - V u, with theta from the engine's stream for this (seed, step, grain, wall) (the
    left wall of a box is wall 3: tangent -y, normal +x)."""
    e_w, seed = 0.8, 5
    v, v_after, V, k = _lab_hit("rough", [0.9, 5.0], [-1.0, 0.0], alpha=20.0, e_w=e_w, seed=seed)
    assert abs(V[0]) > 0.3
    c, s = _core.rough_directions(seed, k + 1, [0], [3])  # the stream of the step begun
    t_w, n_w = np.array([0.0, -1.0]), np.array([1.0, 0.0])
    speed = e_w * math.hypot(*(v + V))
    np.testing.assert_allclose(v_after, speed * (c[0] * t_w + s[0] * n_w) - V, rtol=1e-12)
