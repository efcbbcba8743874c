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
