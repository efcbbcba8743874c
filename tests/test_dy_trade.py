"""benchmarks/dy_trade.py's effects table (the dt trade on the effects themselves) on
made-up summaries: the differences, their combined errors and the 2-s.e. verdict."""

import csv
import importlib.util
import math
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _module():
    spec = importlib.util.spec_from_file_location(
        "dy_trade", os.path.join(ROOT, "benchmarks", "dy_trade.py")
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _write(path, rows):
    cols = ["reading", "runs", "failed", "dy_late_mean", "dy_late_stderr"]
    cols += ["dy_late_abs_mean", "dy_late_abs_stderr"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(dict(zip(cols, r)))


def test_effects_table_compares_each_effect_with_its_campaign(tmp_path):
    mod = _module()
    # arms: t_col/25 -6.0 +- 0.3, t_col/50 -6.5 +- 0.4: 0.5 against 2 x 0.5: holds.
    _write(tmp_path / "arms_utube_summary.csv", [("arms_8p5_13p5", 3, 0, -6.0, 0.3, 6.0, 0.3)])
    # tilt: 3.0 apart with a combined error of 0.5: 6 s.e., does not hold.
    _write(tmp_path / "mechanisms_tilt_summary.csv", [("drive_tilt_3", 3, 0, -3.7, 0.3, 3.7, 0.3)])
    _write(
        tmp_path / "dt_trade_effects_summary.csv",
        [
            ("arms_8p5_13p5", 3, 0, -6.5, 0.4, 6.5, 0.4),
            ("drive_tilt_3", 3, 1, -6.7, 0.4, 6.7, 0.4),
        ],
    )
    text, verdicts = mod.effects_table(str(tmp_path))
    assert verdicts == {"arms_8p5_13p5": True, "drive_tilt_3": False}
    assert f"+0.50 ± {math.hypot(0.3, 0.4):.2f}" in text
    assert "+3.00 ± 0.50" in text and "-3.00 ± 0.50" in text
    assert "3 (1 failed)" in text
    # the air setting has neither summary here: two rows that say so, no verdict
    assert text.count("(not run yet)") == 2


def test_onset_times_finds_the_first_sample_at_the_level(tmp_path):
    import h5py
    import numpy as np

    mod = _module()
    t = np.arange(0.0, 4001.0, 10.0)
    with h5py.File(tmp_path / "air_tall_series.h5", "w") as h:
        for k, (reading, seed, rate) in enumerate(
            [("air_200um_1atm_w025", 0, 0.005), ("air_200um_1atm_w025", 1, 0.0), ("dry", 0, 1.0)]
        ):
            g = h.create_group(f"runs/{k:03d}")
            g.attrs["reading"], g.attrs["seed"] = reading, seed
            g["t"] = t
            g["dy"] = -rate * t  # |Delta y| = rate t: 10 d at t = 10 / rate
    times = mod.onset_times(str(tmp_path), "air_tall", "air_200um_1atm_w025", level=10.0)
    assert times == {0: 2000.0, 1: None}
