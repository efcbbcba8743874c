"""Plots: the tube coloured by speed or arm, Delta y with fits, sweeps, animations."""

import re

import numpy as np
import pytest
from PIL import Image

import utube
from utube.analysis import plotting


@pytest.fixture(scope="module")
def frames(tiny_scene):
    sim = utube.Simulation(tiny_scene, seed=0)
    sim.settle()
    pos, vel, times = [], [], []
    for _ in range(4):
        sim.step(5000)
        pos.append(sim.positions.copy())
        vel.append(sim.velocities.copy())
        times.append(sim.t)
    return sim, np.array(pos), np.array(vel), np.array(times)


def test_draw_tube_colours(frames):
    from matplotlib.figure import Figure

    sim, pos, vel, _ = frames
    fig = Figure()
    ax = fig.add_subplot()
    plotting.draw_tube(sim, ax=ax, color_by="speed")
    coll = ax.collections[-1]
    np.testing.assert_allclose(coll.get_array(), np.hypot(*sim.velocities.T))
    ax2 = Figure().add_subplot()
    plotting.draw_tube(sim.scene, positions=pos[0], ax=ax2, color_by="arm")
    arms = np.asarray(ax2.collections[-1].get_array())
    c = sim.scene.container
    left = (pos[0][:, 1] >= c.bottom_height) & (pos[0][:, 0] < c.L_x / 2)
    assert np.all(arms[left] == 0.0) and np.all(arms[pos[0][:, 1] < c.bottom_height] == 0.5)
    with pytest.raises(ValueError, match="color_by"):
        plotting.draw_tube(sim, ax=Figure().add_subplot(), color_by="mass")


def test_plot_series_with_fit_and_sweep():
    from matplotlib.figure import Figure

    t = np.arange(0.0, 5000.0, 10.0)
    rng = np.random.default_rng(0)
    z = np.zeros(t.size, dtype=np.int64)
    series = utube.TimeSeries(
        t=t,
        dy=11 * (1 - np.exp(-t / 800)) + rng.normal(0, 0.3, t.size),
        n_left=z,
        n_right=z,
        kinetic_energy=0 * t,
    )
    fit = utube.fit_growth(series)
    ax = plotting.plot_series(series, ax=Figure().add_subplot(), fit=fit)
    lines = ax.get_lines()
    np.testing.assert_array_equal(lines[0].get_ydata(), series.dy)
    np.testing.assert_allclose(lines[1].get_ydata(), fit.curve(lines[1].get_xdata()))
    assert fit.label in [t.get_text() for t in ax.get_legend().get_texts()]
    ax = plotting.plot_sweep(
        [5.5, 11, 16.7], [0.5, 9.0, 0.7], [0.2, 1.0, 0.3], ax=Figure().add_subplot(), xlabel="d_t"
    )
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), [0.5, 9.0, 0.7])


def test_animate_gif(frames, tmp_path):
    sim, pos, vel, times = frames
    out = plotting.animate(
        sim.scene,
        pos,
        tmp_path / "run.gif",
        times=times,
        velocities=vel,
        color_by="speed",
        fps=5,
        dpi=40,
    )
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == len(pos)
    with pytest.raises(ValueError, match=r"\(S, N, 2\)"):
        plotting.animate(sim.scene, pos[0], tmp_path / "x.gif")
    with pytest.raises(ValueError, match=".gif or .mp4"):
        plotting.animate(sim.scene, pos, tmp_path / "x.avi")


def test_animate_mp4_needs_ffmpeg(frames, tmp_path):
    from matplotlib import animation

    sim, pos, _, _ = frames
    if animation.writers.is_available("ffmpeg"):
        out = plotting.animate(sim.scene, pos, tmp_path / "run.mp4", dpi=40)
        assert (tmp_path / "run.mp4").stat().st_size > 0 and out.endswith(".mp4")
    else:
        with pytest.raises(RuntimeError, match="ffmpeg"):
            plotting.animate(sim.scene, pos, tmp_path / "run.mp4")


def test_run_file_fit_and_animation(tiny_scene, tmp_path):
    """The run-file paths: a fit straight from run.h5 (utube.io.read_series) and an
    animation of its snapshots (utube.io.read_scene, utube.io.read_snapshots)."""
    scene = tiny_scene.replace(grains={"height_difference": 1.5}, output={"snapshot_interval": 1.0})
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    path = tmp_path / "run.h5"
    series = sim.run(12.0, sample_interval=0.5, progress=False, out=str(path))
    np.testing.assert_array_equal(utube.io.read_series(path).dy, series.dy)
    for fit in (utube.fit_relaxation, utube.fit_growth):
        try:
            from_file = fit(str(path))
        except utube.FitError as exc:
            with pytest.raises(utube.FitError, match=re.escape(str(exc))):
                fit(series)
        else:
            assert from_file.values == fit(series).values
    out = plotting.animate_run(path, tmp_path / "run.gif", fps=5, dpi=40)
    with Image.open(out) as im:
        assert im.n_frames == len(utube.io.read_snapshots(path)[0]) >= 12
