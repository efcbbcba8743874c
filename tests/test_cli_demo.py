"""`utube demo`: the README's main job, here shortened."""

import subprocess
import sys

from utube.cli import main


def test_demo_runs_and_writes_its_plot(tmp_path, capsys):
    assert main(["demo", "--duration", "2", "-o", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "Delta y" in out and "particle-steps/s" in out
    png = tmp_path / "utube_demo.png"
    assert png.exists() and png.stat().st_size > 10000


def test_console_script_is_installed():
    res = subprocess.run(
        [sys.executable, "-m", "utube.cli", "--version"], capture_output=True, text=True
    )
    assert res.returncode == 0 and "utube" in res.stdout


def test_demo_answers_its_question(tmp_path, capsys):
    """`utube demo` asks whether Delta y relaxes and how fast; it prints the answer: the
    relaxation fit when the data constrain it, else that the run is too short to tell,
    with the numbers."""
    import numpy as np

    from utube.cli.demo import answer
    from utube.series import TimeSeries

    assert main(["demo", "--duration", "2", "-o", str(tmp_path), "--no-progress"]) == 0
    assert "Answer: 2 t0 is too short to tell" in capsys.readouterr().out

    t = np.arange(0.0, 301.0)
    rng = np.random.default_rng(0)
    z = np.zeros(t.size, dtype=np.int64)

    def series(dy):
        return TimeSeries(t=t, dy=dy, n_left=z, n_right=z, kinetic_energy=0.0 * t)

    relaxed = answer(series(6.0 * np.exp(-t / 40.0) + 0.05 * rng.normal(size=t.size)))
    assert relaxed.startswith("Answer: Delta y went from +6")
    assert "falls to zero, within its error, with the time scale tau = 4" in relaxed
    slow = answer(series(6.0 - 0.002 * t + 0.05 * rng.normal(size=t.size)))
    assert slow.startswith("Answer: 300 t0 is too short to tell how fast it relaxes: Delta y")
    assert "the relaxation fit refuses (" in slow and "--duration 3000" in slow
    assert "explains" not in relaxed  # a clean relaxation: R^2 near 1, no caveat
    # a step of 0.9 d in the first 40 t0, then fluctuations (the demo's own run): the
    # fit's low R^2 is said, with what the run cannot tell
    step = series(5.1 + 0.9 * np.exp(-t / 20.0) + 0.35 * rng.normal(size=t.size))
    stepped = answer(step)
    assert "of the variance" in stepped and "not where it ends" in stepped, stepped


def test_the_readme_states_what_its_snippet_costs_and_on_which_cpu():
    import pathlib
    import re

    readme = re.sub(r"\s+", " ", (pathlib.Path(__file__).parents[1] / "README.md").read_text())
    said = readme[readme.index("series = sim.run(1000.0") :][:1200]
    assert re.search(r"measured with `time python -c '<the snippet>'` on \d{4}-\d\d-\d\d", said)
    assert re.search(r"\d+ s of CPU time .* on an AMD EPYC of family 26, model 2", said)
    assert "Skylake-SP" in said and "several times longer" in said
