"""Small scenes shared by the run-file tests."""

from __future__ import annotations

import utube

# A U-tube of 82 grains with the paper's contact law, drive and dt = 1e-4: a few t0
# take a fraction of a second, yet grains hit the rough walls (the random stream
# matters) and the drive matters.
SMALL = dict(
    container={"kind": "utube", "L_x": 11.0, "L_y": 20.0, "d_t": 4.0, "h_b": 4.0},
    grains={"fill_height": 10.0, "height_difference": 2.0},
    settle={"max_time": 2.0, "min_time": 0.5},
    output={"duration": 4.0, "sample_interval": 0.1},
    integrator={"dt": 1e-4, "dashpot_velocity": "half_step"},  # the paper's dt
)


def small_scene(**changes) -> utube.Scene:
    scene = utube.scenes.demo().replace(**SMALL)
    return scene.replace(**changes) if changes else scene


def blow_up_scene() -> utube.Scene:
    """dt = 0.008 t0, 80 times the paper's and 1.5 times the stability limit of a
    bed with k_n = 20000, let through on purpose: the packed grains' fastest mode
    explodes within a few steps. Settling is one step, so the blow-up happens while
    shaking, after a few samples."""
    return small_scene(
        integrator={"dt": 0.008, "check_stability": False},
        settle={"max_time": 0.008, "min_time": 0.0},
        output={"sample_interval": 0.008, "duration": 4.0},
    )
