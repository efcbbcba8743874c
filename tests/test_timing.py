"""Durations in t0 turned into whole numbers of steps, and the plan of a run
(utube.timing): what each accepts and refuses, and when things happen."""

import dataclasses
import math

import pytest

from utube import timing
from utube.timing import Grid, plan, steps, steps_near


def test_positive_is_keyword_only():
    with pytest.raises(TypeError):
        steps(1.0, 0.1, "d", True)


def test_steps_counts_whole_steps():
    assert steps(1.0, 1e-4, "d") == 10000
    assert steps(0, 0.1, "d") == 0
    assert steps(0.3, 0.1, "d") == 3  # 0.3 / 0.1 = 2.9999999999999996: rounded, not cut
    assert type(steps(2, 0.5, "d")) is int
    assert steps(1e6, 1e-4, "d") == 10**10  # a long run: the 1e-9 tolerance is relative


@pytest.mark.parametrize(
    "value, positive, match",
    [
        ("1.0", False, r"^d = '1.0' is invalid: must be a number of t0$"),
        (True, False, r"^d = True is invalid: must be a number of t0$"),
        (math.nan, False, r"^d = nan is invalid: must be a finite number of t0$"),
        (math.inf, False, r"^d = inf is invalid: must be a finite number of t0$"),
        (-0.1, False, r"^d = -0.1 is invalid: must be >= 0 t0$"),
        (0.0, True, r"^d = 0.0 is invalid: must be > 0 t0$"),
        (0.15, False, r"^d = 0.15 is not a whole number of time steps dt = 0.1$"),
        (1e-12, True, r"^d = 1e-12 is shorter than one time step dt = 0.1$"),
    ],
)
def test_steps_refuses_with_the_name_and_the_value(value, positive, match):
    with pytest.raises(ValueError, match=match):
        steps(value, 0.1, "d", positive=positive)


def test_steps_tolerance_is_1e9_of_the_value():
    dt = 0.1
    assert steps(1000.0 + 5e-7, dt, "d") == 10000  # within 1e-9 x 1000
    with pytest.raises(ValueError, match="not a whole number"):
        steps(1000.0 + 5e-6, dt, "d")
    with pytest.raises(ValueError, match="not a whole number"):
        steps(0.5 * dt, dt, "d")  # half a step: rounds to 0, which is 5e-2 away
    assert steps(dt * (1 + 5e-10), dt, "d", positive=True) == 1  # the scale is max(v, dt)


def test_steps_near():
    assert steps_near(0.04, 0.1) == 0  # no minimum unless asked
    assert steps_near(0.5, 0.1) == 5
    assert steps_near(0.26, 0.1) == 3
    assert steps_near(0.0, 0.1, minimum=1) == 1
    assert steps_near(2.0, 0.1, minimum=1) == 20
    assert type(steps_near(1, 0.5)) is int


def test_grid_next_events():
    g = Grid(start=100, sample=10, snapshot=25, end=160, checkpoint=40)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.end = 200  # a plan does not change under a running loop
    assert [g.next_sample(s) for s in (100, 101, 109, 110, 155)] == [110, 110, 110, 120, 160]
    assert [g.next_snapshot(s) for s in (100, 124, 125, 150)] == [125, 125, 150, 160]
    assert [g.next_checkpoint(s) for s in (100, 139, 140, 159)] == [140, 140, 160, 160]
    never = Grid(start=0, sample=5, snapshot=0, end=30)
    assert never.next_snapshot(0) == 30 and never.next_checkpoint(0) is None


def test_plan_builds_the_grid_and_names_each_argument():
    g = plan(0.5, 8, 10.0, 1.0, snapshot_interval=2.5, checkpoint_every=5.0)
    assert g == Grid(start=8, sample=2, snapshot=5, end=28, checkpoint=10)
    assert plan(0.5, 0, 1.0, 0.5) == Grid(start=0, sample=1, snapshot=0, end=2, checkpoint=0)
    for kwargs, name in (
        ({"duration": -1.0}, "duration"),
        ({"sample_interval": 0.0}, "sample_interval"),
        ({"snapshot_interval": 0.3}, "snapshot_interval"),
        ({"snapshot_interval": 0.0}, "snapshot_interval"),  # 0 is not "only at the ends"
        ({"checkpoint_every": 0.0}, "checkpoint_every"),
    ):
        args = {"duration": 10.0, "sample_interval": 1.0, **kwargs}
        with pytest.raises(ValueError, match=rf"^{name} = "):
            plan(0.5, 0, **args)
    with pytest.raises(ValueError, match=r"^run\.sample = 0"):
        plan(0.5, 0, 10.0, 0, names={"sample_interval": "run.sample"})
    assert timing.__all__ == ["steps", "steps_near", "snap_dt", "SNAP_DIVISOR", "Grid", "plan"]
