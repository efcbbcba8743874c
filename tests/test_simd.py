"""The engine's vector paths (avx512, avx2, scalar) give the same physics.

The extension carries one engine per path and picks one at run time
(docs/performance.md). Each path must give the scalar path's forces to round-off on
dense random packings, repeat its own bits run to run and at any thread count, and
follow the same trajectory as the others over a short window (they differ in the last
bits: the paths round 1/sqrt differently). A path the build or the CPU lacks is a clear
error. Timing is not tested here (benchmarks/).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import box_scene, small_utube

import utube
from utube import _core

PATHS = list(_core.simd_available())
VECTOR_PATHS = [p for p in PATHS if p != "scalar"]


def dense_packing(rng, n_side=14, spacing=0.97, polydispersity=0.0):
    """A jittered triangular lattice compressed to ~3 % overlap: every grain has up to
    six contacts at random depths and angles. Random velocities, so the dashpots and
    the Coulomb cap (some pairs slide past mu |F_n|) are all exercised."""
    rows = []
    for r in range(n_side):
        for c in range(n_side):
            rows.append((0.8 + spacing * (c + 0.5 * (r % 2)), 0.8 + spacing * np.sqrt(3) / 2 * r))
    rows = rows[:-3]  # 193 grains: the last pack of every path is partial (masked)
    pos = np.array(rows) + rng.uniform(-0.015, 0.015, (len(rows), 2))
    vel = rng.normal(0.0, 1.0, pos.shape)
    diam = 1.0 + polydispersity * rng.uniform(-1.0, 1.0, len(pos))
    return pos, vel, diam


def forces(scene, pos, vel, diam, simd, seed=0):
    sim = utube.Simulation(
        scene, seed=seed, positions=pos, velocities=vel, diameters=diam, simd=simd
    )
    assert sim.simd == simd
    sim._engine.prepare()
    out = [np.array(sim.forces)]
    if scene.grains.rotation:
        out.append(np.array(sim._engine.torques))
    return out, sim


CASES = {
    "paper law": {},
    "polydisperse": {"polydispersity": 0.1},
    "frictionless": {"contact": {"mu": 0.0}},
    "predicted dashpot": {"integrator": {"dashpot_velocity": "predicted"}},
    "rotation": {"grains": {"rotation": True}},
    "soft walls": {"walls": {"model": "soft"}},
}


@pytest.mark.parametrize("simd", VECTOR_PATHS)
@pytest.mark.parametrize("case", list(CASES))
def test_every_path_gives_the_scalar_forces(simd, case):
    """Same state, forces from each path: equal to the scalar path's to 1e-12 of the
    largest force (measured: up to 4e-14; fused multiply-adds and the 1/sqrt differ between paths)."""
    changes = dict(CASES[case])
    poly = changes.pop("polydispersity", 0.0)
    scene = box_scene(L=16.0, g=1.0)
    if changes:
        scene = scene.replace(**changes)
    rng = np.random.default_rng(7)
    pos, vel, diam = dense_packing(rng, polydispersity=poly)
    if case == "soft walls":  # press the bottom row into the floor
        pos[:, 1] -= 0.3
    ref, sim = forces(scene, pos, vel, diam, "scalar")
    got, _ = forces(scene, pos, vel, diam, simd)
    assert 2 * len(sim.contacts()) > 3 * len(pos)  # dense: over three contacts a grain
    for a, b in zip(ref, got):
        scale = np.abs(a).max()
        assert scale > 10.0
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale)
    if case == "soft walls":
        assert sim.max_wall_overlap() > 0


@pytest.mark.parametrize("simd", VECTOR_PATHS)
def test_mixed_precision_paths_agree_to_float_precision(simd):
    """Mixed precision computes each pair in float; the float 1/sqrt estimates differ
    between paths, so the forces agree to float precision, not to the bit."""
    scene = box_scene(L=16.0, g=1.0, precision="mixed")
    pos, vel, diam = dense_packing(np.random.default_rng(8))
    (ref,), _ = forces(scene, pos, vel, diam, "scalar")
    (got,), _ = forces(scene, pos, vel, diam, simd)
    scale = np.abs(ref).max()
    assert 0 < np.abs(got - ref).max() <= 8 * np.finfo(np.float32).eps * scale or np.array_equal(
        got, ref
    )


# The time loop's scenes: the paper's law, and the same with a tilted drive and tube
# (x terms in every kick, the lab-frame wall rule with the tube's velocity along u).
RUNS = {
    "untilted": {},
    "tilted": {"drive": {"tilt": 3.0}, "gravity": {"tilt": -2.0}, "walls": {"frame": "lab"}},
}


def run_state(simd, threads=1, steps=1500, run="untilted"):
    scene = small_utube(integrator={"dashpot_velocity": "predicted"}, **RUNS[run])
    sim = utube.Simulation(scene, seed=5, threads=threads, simd=simd)
    sim.step(steps)
    return sim


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("simd", PATHS)
def test_every_path_repeats_its_bits(simd, run):
    """Run to run and at one or two threads, a path gives the same bits."""
    a = run_state(simd, run=run)
    b = run_state(simd, threads=2 if _core.openmp else 1, run=run)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    assert a.diagnostics().wall_collisions == b.diagnostics().wall_collisions > 0


@pytest.mark.parametrize("run", list(RUNS))
@pytest.mark.parametrize("simd", VECTOR_PATHS)
def test_paths_follow_the_same_trajectory(simd, run):
    """Settling grains with rough-wall collisions, 1500 steps: the paths' positions
    agree to 1e-9 d (measured ~1e-13: round-off grows slowly in a settling bed), and
    the wall collisions, drawn from the same random stream, are the same."""
    a, b = run_state("scalar", run=run), run_state(simd, run=run)
    assert np.abs(a.positions - b.positions).max() < 1e-9
    assert a.diagnostics().wall_collisions == b.diagnostics().wall_collisions


def test_default_path_is_the_best_available():
    assert PATHS[-1] == "scalar" and PATHS == [p for p in _core.simd_compiled() if p in PATHS]
    info = utube.build_info()
    expected = os.environ.get("UTUBE_SIMD") or PATHS[0]
    assert info["simd"] == expected == utube.Simulation(small_utube()).simd
    assert info["simd_available"] == PATHS


def test_an_unknown_or_missing_path_is_a_clear_error():
    with pytest.raises(ValueError, match="simd = 'neon' is not available.*scalar"):
        utube.Simulation(small_utube(), simd="neon")
    with pytest.raises(TypeError, match="simd"):
        utube.Simulation(small_utube(), simd=4)
    missing = [p for p in _core.simd_compiled() if p not in PATHS]
    for p in missing:  # a path compiled in but not run by this CPU
        with pytest.raises(ValueError, match=f"this CPU lacks {p}"):
            _core.Engine(*engine_args(), simd=p)


def engine_args():
    from utube.simulation import engine_config

    sim = utube.Simulation(small_utube())
    return (
        sim.container,
        engine_config(sim.scene, 0),
        sim.positions,
        sim.velocities,
        0.5 * sim.diameters,
        sim.masses,
    )


def test_utube_simd_forces_a_path_or_fails_clearly():
    """$UTUBE_SIMD picks the path of every engine; a wrong value stops at the first
    engine (or build_info) with the choices named."""
    code = "import utube; print(utube.build_info()['simd'], utube.Simulation(utube.scenes.demo()).simd)"
    env = dict(os.environ, UTUBE_SIMD="scalar")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.split() == ["scalar", "scalar"], out.stderr
    env["UTUBE_SIMD"] = "sse9"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0
    assert "UTUBE_SIMD='sse9' is not a vector path of this build" in out.stderr
    assert "scalar" in out.stderr.splitlines()[-1]


def test_a_run_file_records_the_path(tmp_path):
    import h5py

    sim = utube.Simulation(utube.scenes.demo(), simd=PATHS[-1])
    sim.run(0.01, sample_interval=0.005, out=tmp_path / "run.h5", progress=False)
    with h5py.File(tmp_path / "run.h5") as f:
        segments = [s.decode() if isinstance(s, bytes) else s for s in f.attrs["utube_segments"]]
    assert segments and all(f"vector path {PATHS[-1]}" in s for s in segments)


@pytest.mark.parametrize("simd", VECTOR_PATHS)
@pytest.mark.parametrize("case", ["paper law", "polydisperse", "soft walls", "mixed", "tilted"])
def test_records_give_the_bits_of_gathers(simd, case):
    """Partners from grain records (the layout for CPUs with slow gathers) hold the
    very numbers the gathers read, kept up to date through drifts and wall collisions,
    across list rebuilds: the same bits, not just the same physics."""
    changes = {
        "paper law": {},
        "polydisperse": {"grains": {"polydispersity": 0.1}},
        "soft walls": {"walls": {"model": "soft"}},
        "mixed": {"integrator": {"precision": "mixed"}},
        "tilted": RUNS["tilted"],
    }[case]
    scene = small_utube(**changes)
    sims = {}
    for loads in ("gather", "records"):
        sim = utube.Simulation(scene, seed=4, simd=simd, partner_loads=loads)
        assert sim.partner_loads == loads
        sim.step(2500)
        sim.velocities[0] += 0.01  # a write through the view: the records follow it
        sim.step(500)
        sims[loads] = sim
    a, b = sims["gather"], sims["records"]
    assert a.diagnostics().neighbour_builds >= 2
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    np.testing.assert_array_equal(a.forces, b.forces)


def test_partner_loads_are_validated():
    with pytest.raises(ValueError, match="partner_loads = 'rows' is invalid"):
        utube.Simulation(small_utube(), partner_loads="rows")
    with pytest.raises(ValueError, match="needs a vector path"):
        utube.Simulation(small_utube(), simd="scalar", partner_loads="records")
    auto = utube.Simulation(small_utube())
    for simd in VECTOR_PATHS:  # auto: records on avx2 (measured faster), gathers on avx512
        sim = utube.Simulation(small_utube(), simd=simd, partner_loads="auto")
        want = simd == "avx2" or _core.slow_gathers()
        assert sim.partner_loads == ("records" if want else "gather")
    fast = {"avx2": True, "avx512": _core.slow_gathers(), "scalar": False}[auto.simd]
    expected = "records" if fast else "gather"
    if not os.environ.get("UTUBE_LOADS"):
        assert auto.partner_loads == expected
