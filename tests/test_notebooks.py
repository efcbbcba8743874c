"""Every notebook runs top to bottom (quick preset, test-sized duration and points)."""

import pathlib

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((pathlib.Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))


def test_notebooks_are_found_and_stripped():
    assert {p.name for p in NOTEBOOKS} >= {
        "explore.ipynb",
        "figure2.ipynb",
        "figure3.ipynb",
        "figure4.ipynb",
        "figure5.ipynb",
        "analysis_freud.ipynb",
        "air.ipynb",
    }
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.outputs and cell.execution_count is None, (
                    f"{path.name}: outputs kept"
                )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("UTUBE_NOTEBOOK_DURATION", "3")
    monkeypatch.setenv("UTUBE_NOTEBOOK_POINTS", "1")
    monkeypatch.setenv("UTUBE_NOTEBOOK_OUTDIR", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]
    assert not errors
    if path.stem.startswith("figure"):
        n = path.stem[-1]
        assert (tmp_path / f"fig{n}.png").exists() and (tmp_path / f"fig{n}_data.csv").exists()
    elif path.stem == "air":
        assert (tmp_path / "air_pressure.png").exists()
    elif path.stem == "analysis_freud":
        assert (tmp_path / "freud_run.gsd").exists() and (tmp_path / "freud_hexatic.png").exists()
    else:
        assert (tmp_path / "explore.gif").exists()
