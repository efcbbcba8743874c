"""Scene validation (every bad field names itself and its range), TOML, replace()."""

import numpy as np
import pytest

import utube
from utube import Scene, SceneError


@pytest.mark.parametrize(
    "changes, field, allowed",
    [
        ({"container": {"L_x": -1.0}}, "container.L_x", "> 0"),
        ({"container": {"L_y": 0.0}}, "container.L_y", "> 0"),
        ({"container": {"d_t": 0.0}}, "container.d_t", "> 0"),
        ({"container": {"d_t": 20.0}}, "container.d_t", "< 17.85"),
        ({"container": {"d_t": 0.8}}, "container.d_t", "largest grain diameter"),
        ({"container": {"h_b": 130.0}}, "container.h_b", "< 120.5"),
        ({"container": {"kind": "sphere"}}, "container.kind", "'utube', 'box'"),
        ({"grains": {"diameter": -1.0}}, "grains.diameter", "> 0"),
        ({"grains": {"density": 0.0}}, "grains.density", "> 0"),
        ({"grains": {"n": 0}}, "grains.n", ">= 1"),
        ({"grains": {"n": 2.5}}, "grains.n", "whole number"),
        ({"grains": {"n": 100000}}, "grains.n", "<= "),
        ({"grains": {"fill_height": 200.0}}, "grains.fill_height", "L_y = 120.5"),
        ({"grains": {"fill_height": 5.0}}, "grains.fill_height", "> h_b"),
        ({"grains": {"polydispersity": 0.7}}, "grains.polydispersity", "<= 0.5"),
        ({"contact": {"k_n": 0.0}}, "contact.k_n", "> 0"),
        ({"contact": {"gamma_n": -1.0}}, "contact.gamma_n", ">= 0"),
        ({"contact": {"mu": -0.1}}, "contact.mu", ">= 0"),
        ({"walls": {"e_w": 1.5}}, "walls.e_w", ">= 0 and <= 1"),
        ({"walls": {"e_w": -0.1}}, "walls.e_w", ">= 0 and <= 1"),
        ({"walls": {"model": "sticky"}}, "walls.model", "'rough', 'specular'"),
        ({"drive": {"amplitude": -1.0}}, "drive.amplitude", ">= 0"),
        ({"drive": {"waveform": "square"}}, "drive.waveform", "'sine', 'triangular', 'none'"),
        ({"gravity": {"g": -1.0}}, "gravity.g", ">= 0"),
        ({"integrator": {"dt": 0.0}}, "integrator.dt", "> 0"),
        ({"integrator": {"dt": 0.05}}, "integrator.dt", "stability limit"),
        ({"integrator": {"dt": None, "dt_over_tcol": 2.0}}, "integrator.dt_over_tcol", "<= 1"),
        ({"integrator": {"dt": 1e-4, "dt_over_tcol": 0.01}}, "integrator.dt", "not both"),
        ({"integrator": {"skin": 0.0}}, "integrator.skin", "> 0"),
        ({"integrator": {"max_overlap": 1.0}}, "integrator.max_overlap", "< 1"),
        (
            {"integrator": {"dashpot_velocity": "full"}},
            "integrator.dashpot_velocity",
            "'half_step'",
        ),
        ({"output": {"sample_interval": 0.0}}, "output.sample_interval", "> 0"),
        ({"settle": {"max_time": -1.0}}, "settle.max_time", "> 0"),
    ],
)
def test_invalid_field_names_field_and_range(changes, field, allowed):
    with pytest.raises(SceneError) as exc:
        utube.scenes.paper("fig2a").replace(**changes)
    assert field in str(exc.value)
    assert allowed in str(exc.value)


def test_non_numbers_and_nan_are_refused():
    with pytest.raises(SceneError, match="contact.k_n .*must be a number"):
        Scene(contact={"k_n": "stiff"})
    with pytest.raises(SceneError, match="contact.k_n .*finite"):
        Scene(contact={"k_n": float("nan")})


def test_height_difference_out_of_reach():
    with pytest.raises(SceneError, match=r"grains.height_difference .*must lie in"):
        utube.Simulation(utube.scenes.paper("fig2a").replace(grains={"height_difference": 80.0}))
    with pytest.raises(SceneError, match="grains.height_difference"):
        Scene(container={"kind": "box"}, grains={"height_difference": 1.0})


def test_toml_round_trip(tmp_path):
    scene = utube.scenes.paper("fig2b").replace(e_w=0.6, integrator={"skin": 0.25})
    path = tmp_path / "scene.toml"
    scene.to_toml(path)
    assert Scene.from_toml(path) == scene
    assert Scene.from_toml(scene.to_toml()) == scene


def test_toml_unknown_keys_and_sections_are_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nk_n = 1000.0\nstiffness = 3\n")
    with pytest.raises(
        SceneError, match=r"contact.stiffness: unknown key; the keys of \[contact\] are k_n"
    ):
        Scene.from_toml(bad)
    bad.write_text("[walls]\ne_w = 0.5\n[colour]\nred = 1\n")
    with pytest.raises(SceneError, match=r"\[colour\]: unknown section"):
        Scene.from_toml(bad)
    bad.write_text("[walls\ne_w = 0.5\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        Scene.from_toml(bad)


def test_toml_defaults_and_alias():
    scene = Scene.from_toml(
        "[walls]\nrestitution = 0.5\n[container]\nkind = 'box'\nL_x = 10.0\nL_y = 10.0\n"
    )
    assert scene.walls.e_w == 0.5 and scene.container.kind == "box"
    assert scene.contact == utube.Contact()


def test_replace_is_immutable_and_checks():
    scene = utube.scenes.paper("fig2a")
    other = scene.replace(d_t=5.5, L_x=23.1, density=0.32)
    assert scene.container.d_t == 11.0 and other.container.d_t == 5.5
    assert other.grains.density == 0.32
    with pytest.raises(AttributeError):
        scene.contact = None
    with pytest.raises(SceneError, match="not a section or field"):
        scene.replace(colour="red")


def test_setting_one_time_step_form_clears_the_other():
    """dt and dt_over_tcol are alternatives: a preset with dt, given dt_over_tcol, uses
    the fraction (as a TOML table with only the fraction does), and back."""
    fig2a = utube.scenes.paper("fig2a")
    by_fraction = fig2a.replace(integrator={"dt_over_tcol": 0.02})
    assert by_fraction.integrator.dt is None and by_fraction.integrator.dt_over_tcol == 0.02
    back = by_fraction.replace(dt=1e-4)
    assert back.integrator.dt == 1e-4 and back.integrator.dt_over_tcol is None
    assert Scene.from_toml(by_fraction.to_toml()) == by_fraction


def test_dt_from_a_fraction_of_t_col_is_a_whole_fraction_of_t0():
    """Scene.dt from dt_over_tcol is the largest 1/k t0 not above dt_over_tcol x t_col,
    k a multiple of 100 for steps of 1e-3 t0 or less: at the recommended 0.02 of the
    paper's t_col = 0.015708 t0, 1/dt_max = 3183.1 and k = 3200 (dt = 3.125e-4 t0, the
    campaigns' hand-picked dt); durations in whole t0 and in hundredths of t0 are whole
    numbers of steps."""
    from utube.timing import snap_dt, steps

    scene = utube.scenes.paper("fig2a").replace(integrator={"dt_over_tcol": 0.02})
    x = 1.0 / (0.02 * scene.t_col)
    assert 3183 < x < 3184
    assert scene.dt == 1.0 / 3200 == 3.125e-4
    assert scene.dt <= 0.02 * scene.t_col
    assert steps(2000.0, scene.dt, "duration") == 2000 * 3200
    assert steps(0.01, scene.dt, "sample_interval") == 32
    # already a whole fraction: kept; just above one by round-off: kept too
    assert snap_dt(1.0 / 3100) == 1.0 / 3100
    assert snap_dt(1.0 / 3100.0000000001) == 1.0 / 3100
    # coarse steps (above 1e-3 t0): any whole k; a step above 1 t0 becomes 1 t0
    assert snap_dt(0.03) == 1.0 / 34
    assert snap_dt(2.5) == 1.0
    for dt_max in np.geomspace(1e-5, 1.0, 97):  # never above dt_max, never 10 % below
        dt = snap_dt(dt_max)
        assert dt <= dt_max * (1 + 1e-12)
        assert dt >= (0.9 if dt_max <= 1e-3 else 0.5) * dt_max
        k = round(1.0 / dt)
        assert dt == 1.0 / k and (k % 100 == 0 or dt_max > 1e-3)
        assert steps(7.0, dt, "duration") == 7 * k
    with pytest.raises(ValueError, match="dt_max"):
        snap_dt(0.0)
    # a dt given by hand is used as it is, with today's error for a duration off its grid
    hand = scene.replace(dt=3.1415e-4)
    assert hand.dt == 3.1415e-4
    with pytest.raises(ValueError, match="not a whole number of time steps"):
        steps(2000.0, hand.dt, "duration")


def test_a_scene_at_the_recommended_accuracy_runs_for_2000_t0():
    """dt_over_tcol = 0.02, then Simulation.run(2000.0): no 'not a whole number of time
    steps' error (6.4 million steps, so on a bed of a few grains to stay cheap)."""
    scene = utube.scenes.paper("fig2a").replace(
        container={"L_x": 5.0, "d_t": 2.0, "h_b": 2.0, "L_y": 8.0},
        grains={"fill_height": 3.5},
        integrator={"dt_over_tcol": 0.02, "dashpot_velocity": "predicted"},
    )
    sim = utube.Simulation(scene, seed=0)
    series = sim.run(2000.0, sample_interval=500.0, progress=False)
    assert sim.t == pytest.approx(2000.0, abs=1e-9)
    assert list(series.t) == pytest.approx([0.0, 500.0, 1000.0, 1500.0, 2000.0])
