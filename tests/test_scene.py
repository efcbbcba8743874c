"""Scene validation (every bad field names itself and its range), TOML, replace()."""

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
        ({"integrator": {"dt_over_tcol": 0.01}}, "integrator.dt", "not both"),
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
