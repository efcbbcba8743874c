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


def test_the_readme_s_notebook_command_names_the_extras_it_needs():
    """The README's command runs the notebooks with `[notebooks]`, which holds what
    `jupyter nbconvert --execute` needs (nbconvert, ipykernel); a notebook that imports
    gsd or freud is named with `[viz]`, which holds them."""
    import re

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    root = pathlib.Path(__file__).parent.parent
    readme = re.sub(r"\s+", " ", (root / "README.md").read_text())
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert 'pip install ".[notebooks]" && jupyter nbconvert --to notebook --execute' in readme
    names = {re.split(r"[<>=\[;]", d)[0] for d in extras["notebooks"]}
    assert {"nbconvert", "ipykernel"} <= names
    for path in NOTEBOOKS:
        text = path.read_text()
        if '"import gsd' in text or '"import freud' in text:
            assert f"`notebooks/{path.name}` also needs the `[viz]` extra" in readme
            viz = {re.split(r"[<>=\[;]", d)[0] for d in extras["viz"]}
            assert {"gsd", "freud-analysis"} <= viz
