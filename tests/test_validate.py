"""The long statistical validation runs (``pytest --validate``; docs/testing.md): each
re-derives a number the documentation prints, from more samples than the default run
can afford. The Table 1 corners (tests/test_stability.py) are validation runs too."""

from __future__ import annotations

import math
import os
import shutil
import subprocess

import numpy as np
import pytest
from conftest import Pair, box_scene
from scipy import stats
from test_flight_energy import gas_energy_drift
from test_walls import shoot_at_floor

import utube
from utube import physics

pytestmark = pytest.mark.validate

M = physics.grain_mass(1.27)
K_N, GAMMA = 20000.0, 20.0
T_COL = utube.contact_time(K_N, GAMMA, M / 2)
EPS = utube.restitution(K_N, GAMMA, M / 2)
HERE = os.path.dirname(os.path.abspath(__file__))


# ---- restitution and contact time over entry phases -------------------------------------
def _entry_phases(dt, n, dashpot):
    """n head-on collisions at v_n = 1 whose contacts begin at the midpoints of n equal
    parts of a step: (restitution / EPS - 1, duration / T_COL - 1) for each."""
    scene = box_scene(dt=dt, gamma_s=0.0, mu=0.0, dashpot=dashpot)
    out = []
    for phase in (np.arange(n) + 0.5) / n:
        before, after, t_contact = Pair(scene, gap=0.002 + phase * dt).collide()
        out.append((-after[0] / before[0] / EPS - 1, t_contact / T_COL - 1))
    return np.array(out)


# docs/model.md, "Time integration", at dt = t_col/100 and t_col/100.5 (1024 phases):
# (dashpot, t_col/dt) -> (restitution bias, its rms over phases, contact-time bias), in %
BIASES = {
    ("half_step", 100.0): (-0.012, 0.086, -0.083),
    ("predicted", 100.0): (-0.0075, 0.020, -0.0038),
    ("half_step", 100.5): (-0.012, 0.15, -0.082),
    ("predicted", 100.5): (-0.0073, 0.16, -0.0038),
}


@pytest.mark.parametrize("dashpot, n", list(BIASES))
def test_restitution_and_contact_time_biases_over_entry_phases(dashpot, n):
    """The signed biases docs/model.md prints, from 1024 entry phases. The error of one
    collision is a sawtooth of its entry phase with jumps of about 2 gamma_n dt where the
    exit crosses a step, so the mean of N midpoint samples is off by up to about
    2 gamma_n dt / N: 6e-6 here (the 8 phases of the default test would be off by up to
    8e-4, which is what an earlier version of the page printed). The tolerances are the
    printed digits: half a unit of the last one, plus that sampling error."""
    err = _entry_phases(T_COL / n, 1024, dashpot)
    bias, rms, t_bias = BIASES[dashpot, n]
    sampling = 2 * GAMMA * (T_COL / n) / 1024
    assert 100 * err[:, 0].mean() == pytest.approx(bias, abs=_half_unit(bias) + 100 * sampling)
    assert 100 * err[:, 0].std() == pytest.approx(rms, abs=_half_unit(rms))
    assert 100 * err[:, 1].mean() == pytest.approx(t_bias, abs=_half_unit(t_bias))


def _half_unit(printed: float) -> float:
    """Half a unit of the last of two significant digits of a printed number."""
    return 0.5 * 10 ** (math.floor(math.log10(abs(printed))) - 1)


def test_restitution_bias_orders_over_entry_phases():
    """The half-step bias is first order in dt, the predicted one second order
    (docs/model.md), measured with 512 phases at t_col/50.5, t_col/100.5, t_col/200.5
    (the ratios of successive biases: 1.87 and 1.84 half-step, 3.9 predicted)."""
    bias = {}
    for dashpot in ("half_step", "predicted"):
        for n in (50.5, 100.5, 200.5):
            bias[dashpot, n] = _entry_phases(T_COL / n, 512, dashpot)[:, 0].mean()
    for a, b in ((50.5, 100.5), (100.5, 200.5)):
        assert 1.6 < bias["half_step", a] / bias["half_step", b] < 2.3
        assert 3.3 < bias["predicted", a] / bias["predicted", b] < 4.7


# ---- the rough wall's angles ---------------------------------------------------------------
def test_rough_wall_angles_are_uniform_at_1e5_draws():
    """docs/model.md, "Rough walls": theta uniform in [0, pi] from Philox. 1e5 wall hits
    from random directions: Kolmogorov-Smirnov (D is 0.0043 at p = 0.05: a law off by
    half a percent anywhere is seen), a chi^2 over 100 bins, the first two moments to
    4 standard errors, and no correlation between successive draws (lag 1, to 4
    standard errors, 1/sqrt(n) each)."""
    n = 100_000
    _, after, angle = shoot_at_floor(0.9, n, seed=2024)
    assert np.all((angle >= 0) & (angle <= np.pi))
    assert stats.kstest(angle, stats.uniform(loc=0, scale=np.pi).cdf).pvalue > 1e-3
    counts, _ = np.histogram(angle, bins=100, range=(0, np.pi))
    assert stats.chisquare(counts).pvalue > 1e-3
    u = angle / np.pi
    assert abs(u.mean() - 0.5) < 4 * math.sqrt(1 / 12 / n)
    assert abs(u.var() - 1 / 12) < 4 * math.sqrt(1 / 180 / n)  # var of (u - 1/2)^2 is 1/180
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 4 / math.sqrt(n)


# ---- the elastic gas ---------------------------------------------------------------------------
def test_elastic_gas_drift_is_first_order_over_32_seeds():
    """docs/model.md, "Time integration": an elastic gas (81 grains, gravity, e_w = 1)
    drifts by -0.09 % over 20 t0 at dt = 1e-4, linearly in dt. Over 32 seeds the mean's
    standard error is 8 % of it (0.007 %), so the order is held to [0.85, 1.2] and the
    drift at the paper's dt to 0.02 %, about 3 standard errors (measured: order 1.01,
    -0.094 %)."""
    dts = [4e-4, 2e-4, 1e-4, 5e-5]
    means = []
    for dt in dts:
        drifts = [gas_energy_drift(dt, seed=seed)[0] for seed in range(32)]
        means.append(float(np.mean(drifts)))
    slope = np.polyfit(np.log(dts), np.log(np.abs(means)), 1)[0]
    assert 0.85 < slope < 1.2, (slope, means)
    assert 100 * means[2] == pytest.approx(-0.09, abs=0.02)


# ---- the explicit stability limit in the paper's bed --------------------------------------------
@pytest.fixture(scope="module")
def paper_bed():
    sim = utube.Simulation(utube.scenes.paper("fig2a"), seed=0)
    sim.settle()
    return sim


@pytest.mark.parametrize(
    "dashpot, stable, runaway", [("half_step", 1.05, 1.2), ("predicted", 1.1, 1.3)]
)
def test_stability_limit_measured_in_the_papers_bed(paper_bed, dashpot, stable, runaway):
    """docs/performance.md, "Stability limit, measured": the paper's settled bed
    (N = 1610) at f times utube.stability_limit for 20000 steps is stable up to 1.05x
    (predicted: 1.1x): no SimulationError and a peak overlap below the 5 % d that
    benchmarks/stability_limit.py counts as stable (measured 3.3 % and 3.0 %), and it runs
    away (an overlap past max_overlap = 0.5 d, a SimulationError) at 1.2x (predicted:
    1.3x; 1.2x ran away after 7700 steps here, not within 20000 on another machine). In
    between the peak overlap passes 5 % on some machines and not on others (half-step at
    1.1x: 4.3 % here, 6.3 % on the machine of BENCHMARKS.md), so that is not tested."""
    scene = paper_bed.scene.replace(integrator={"dashpot_velocity": dashpot})
    limit = scene.stability_limit

    def stable_at(f):
        bed = utube.Simulation(
            scene.replace(
                integrator={"dt": f * limit, "check_stability": False}, drive={"waveform": "none"}
            ),
            seed=0,
            positions=paper_bed.positions,
            velocities=paper_bed.velocities,
        )
        bed.step(20000)
        return bed.peak_overlap() < 0.05

    assert stable_at(stable)
    with pytest.raises(utube.SimulationError, match="runaway overlap"):
        stable_at(runaway)


# ---- a shaken bed against LAMMPS ----------------------------------------------------------------
LMP = shutil.which("lmp")
DECK = os.path.join(HERE, "lammps", "in.shaken_bed")


def _bed_scene():
    """1700 discs in a closed box of the paper's outer width and height, soft walls
    (gran/hooke walls in LAMMPS), the paper's contact law and drive, half-step dashpot
    velocity (LAMMPS's)."""
    return utube.scenes.paper("fig2a").replace(
        container={"kind": "box", "L_x": 35.7, "L_y": 120.5, "d_t": None, "h_b": None},
        grains={"n": 1700, "fill_height": None},
        walls={"model": "soft"},
        integrator={"dashpot_velocity": "half_step"},
    )


def _write_data(path, sim):
    c = sim.scene.container
    with open(path, "w") as fh:
        fh.write(f"utube shaken bed\n\n{sim.n_grains} atoms\n1 atom types\n\n")
        fh.write(
            f"0 {c.L_x!r} xlo xhi\n0 {c.L_y!r} ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n"
        )
        for i, (x, y) in enumerate(sim.positions):
            fh.write(f"{i + 1} 1 1.0 1.0 {float(x)!r} {float(y)!r} 0.0\n")
        fh.write("\nVelocities\n\n")
        for i, (vx, vy) in enumerate(sim.velocities):
            fh.write(f"{i + 1} {float(vx)!r} {float(vy)!r} 0.0 0.0 0.0 0.0\n")


def _lammps(tmp_path, sim, steps, every):
    s = sim.scene
    data, out = tmp_path / "bed.data", tmp_path / "bed.samples"
    _write_data(data, sim)
    mass = float(sim.masses[0])
    var = {
        "data": data,
        "out": out,
        "mass": mass,
        "dt": s.dt,
        "steps": steps,
        "every": every,
        "L_x": s.container.L_x,
        "L_y": s.container.L_y,
        "k_n": s.contact.k_n,
        "gamma_n": s.contact.gamma_n,
        "gamma_s": s.contact.gamma_s,
        "mu": s.contact.mu,
        "k_w": s.wall_k_n,
        "gamma_w": physics.soft_wall_gamma_n(s.wall_k_n, s.walls.e_w, mass),
        "gamma_ws": s.wall_gamma_s,
        "mu_w": s.wall_mu,
        "g": s.gravity.g,
        "A": s.drive.amplitude,
        "w": s.drive.omega,
    }
    cmd = [LMP, "-in", DECK, "-log", "none", "-screen", "none"]
    for k, v in var.items():
        cmd += ["-var", k, v if isinstance(v, str) else repr(v) if isinstance(v, float) else str(v)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env), out


# Why 100: the two codes' round-off differs at every step (their sums run in other
# orders), not once at the start, and a discrepancy of a few ulps per step in the forces
# is a seed of a few ulps; a seed that is k ulps grows to about k times the one-ulp
# envelope, so 100 allows seeds of up to ~100 ulps (measured on the AVX-512, AVX2 and
# scalar paths of one Zen 5: LAMMPS at most 1.2 times the envelope, docs/testing.md).
# A physics difference is far outside it: LAMMPS's gamma_n 1 % off gives 8.6e4 times the
# envelope in the kinetic energy and 1.2e5 in the centre of mass.
ULP_FACTOR = 100.0


def _one_ulp_run(sim, every, samples):
    """From ``sim``'s state, on its own vector path, every position moved up by one ulp:
    (t, y_cm, KE) every ``every`` steps for ``samples`` samples. ``sim`` is untouched."""
    other = utube.Simulation(sim.scene, seed=0, simd=sim.simd)
    other.set_state(sim.get_state())
    pos = other.positions
    pos[:] = np.nextafter(pos, np.inf)
    out = []
    for _ in range(samples):
        other.step(every)
        out.append((other.t, float(other.positions[:, 1].mean()), other.kinetic_energy()))
    return np.array(out)


def _gap(a, b, relative):
    """|a - b|, relative to b when ``relative``; a floor of one ulp of a's scale keeps a
    ratio to a zero envelope (two runs still bit for bit) finite."""
    gap = np.abs(a - b) / (np.abs(b) if relative else 1.0)
    scale = 1.0 if relative else np.abs(a).max()
    return np.maximum(gap, np.finfo(float).eps * scale)


def _period_means(t, y, period, n_bins):
    """Per drive period, the mean of y in each of n_bins phase bins: (periods, bins)."""
    k = np.floor(t / period).astype(int)
    b = np.minimum((np.mod(t, period) / period * n_bins).astype(int), n_bins - 1)
    out = np.full((k.max() + 1, n_bins), np.nan)
    for p in range(k.max() + 1):
        for j in range(n_bins):
            sel = (k == p) & (b == j)
            if sel.any():
                out[p, j] = y[sel].mean()
    return out


@pytest.mark.skipif(LMP is None, reason="LAMMPS (lmp) is not installed: apt-get install lammps")
def test_a_shaken_bed_against_lammps(tmp_path):
    """A whole shaken bed, utube against LAMMPS gran/hooke from the same state (the bed
    settled by utube): 1700 discs in a closed 35.7 x 120.5 box, soft walls, the paper's
    contact law and drive, shaken for 7 periods (T = 2 pi / 0.49 = 12.8 t0); the centre
    of mass height and the kinetic energy every 0.05 t0.

    Until the bed first takes off (g_eff < 0 until w t = pi + asin(1/Gamma), t = 7.7
    t0) it is pressed down and the two codes differ by their round-off only, which the
    contacts amplify. How much they amplify it is measured here, not assumed: the same
    state with every position moved by one ulp, run on utube's own path over the same
    window, gives the envelope a round-off seed grows to (its running maximum); LAMMPS
    must stay within ULP_FACTOR of it at every sample (docs/testing.md quotes both on
    each host and path). After take-off and landing the trajectories part
    chaotically (1e-6 by 12 t0), so from then on what is compared is the bed's state by
    phase: both quantities averaged over each eighth of a period, period by period; over
    periods 2-7 the two codes' means agree in every phase bin within 4 standard errors of
    their difference, taken from the period-to-period scatter."""
    scene = _bed_scene()
    sim = utube.Simulation(scene, seed=0)
    assert sim.n_grains == 1700
    sim.settle()
    period = 2 * math.pi / scene.drive.omega
    every = 500  # 0.05 t0
    steps = every * int(math.ceil(7 * period / (every * scene.dt)))
    proc, out = _lammps(tmp_path, sim, steps, every)
    seeded = _one_ulp_run(sim, every, int(math.ceil(7.0 / (every * scene.dt))))
    try:
        ours = []
        for _ in range(steps // every):
            sim.step(every)
            ours.append((sim.t, float(sim.positions[:, 1].mean()), sim.kinetic_energy()))
        log, _ = proc.communicate(timeout=3600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, log.decode()[-3000:]
    theirs = np.loadtxt(out, comments="#")
    theirs = theirs[theirs[:, 0] > 0]  # step, y_cm, KE; from the first sample after 0
    ours = np.array(ours)
    assert len(theirs) == len(ours)
    np.testing.assert_allclose(theirs[:, 0] * scene.dt, ours[:, 0], rtol=1e-12)
    t = ours[:, 0]
    early = t < 7.0  # pressed down: the same trajectory to round-off
    n = int(early.sum())
    assert len(seeded) >= n
    seeded = seeded[:n]
    for col, rel in ((1, False), (2, True)):
        envelope = np.maximum.accumulate(_gap(ours[:n, col], seeded[:, col], rel))
        gap = _gap(ours[:n, col], theirs[:n, col], rel)
        worst = np.argmax(gap / envelope)
        assert np.all(gap <= ULP_FACTOR * envelope), (
            f"column {col}: LAMMPS differs by {gap[worst]:.3g} at t = {t[worst]:.2f}, "
            f"{gap[worst] / envelope[worst]:.3g} times what one ulp grows to by then "
            f"({envelope[worst]:.3g})"
        )
    for col in (1, 2):
        a = _period_means(t, ours[:, col], period, 8)[1:7]
        b = _period_means(t, theirs[:, col], period, 8)[1:7]
        diff = a.mean(axis=0) - b.mean(axis=0)
        err = np.sqrt((a.var(axis=0, ddof=1) + b.var(axis=0, ddof=1)) / len(a))
        assert np.all(np.abs(diff) < 4 * err), (col, diff, err)
