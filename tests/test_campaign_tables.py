"""The campaign's published tables (docs/campaign/*_summary.csv, quoted in
docs/reproduction.md, and *_runs.csv) are what their series files give: every row
recomputed from the stored series with the package's own estimates and fits, string
for string."""

import csv
import pathlib

import pytest

from utube.sweeps import load_results, load_spec, summarise

CAMPAIGN = pathlib.Path(__file__).parents[1] / "docs" / "campaign"


def _results(prefix):
    """The campaign's runs as JobResults, rebuilt from its series file alone."""
    return load_results(CAMPAIGN / f"{prefix}_series.h5")


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("prefix", ["readings", "leveled", "dt_trade_ohtsuki"])
def test_campaign_tables_are_recomputed_from_their_series_files(prefix):
    spec = load_spec(CAMPAIGN / f"{prefix}.toml")
    results = _results(prefix)
    jobs = [r.job for r in results]
    assert len(results) == len(spec.jobs())  # every run of the sweep file is in the file
    summary = _csv(CAMPAIGN / f"{prefix}_summary.csv")
    rows = summarise(spec, jobs, results)
    assert [r["reading"] for r in rows] == [r["reading"] for r in summary]
    for row, published in zip(rows, summary):
        assert set(row) == set(published)
        for col, value in published.items():
            if col.startswith("fit_") and not col.endswith("_note"):
                # curve_fit stops at its relative tolerance (xtol = 1e-8), so another
                # machine's BLAS and SciPy land within ~1e-8 of the published fit (measured:
                # 7e-9); 1e-6 is a hundred times that and far below every stated error.
                assert float(row[col]) == pytest.approx(float(value), rel=1e-6, nan_ok=True), (
                    row["reading"],
                    col,
                )
            else:  # means and standard errors: the same arithmetic, the same digits
                assert row[col] == value, (row["reading"], col)
    # each run's late means and their errors (runs.csv), as the summary's come from them;
    # an error's inefficiency g is an FFT's autocorrelation, whose round-off differs
    # between FFT builds (measured: 3e-16 of it), so errors are held to 1e-9
    runs = _csv(CAMPAIGN / f"{prefix}_runs.csv")
    assert len(runs) == len(results)
    for res, published in zip(results, runs):
        sat, surf = res.saturation, res.surface
        assert published["seed"] == str(res.job.seed)
        assert published["status"] == res.status
        if sat is None:  # nothing sampled: no estimates
            assert published["dy_late"] == published["dy_late_stderr"] == "nan"
            continue
        assert published["dy_late"] == repr(sat.value)
        assert float(published["dy_late_stderr"]) == pytest.approx(
            sat.stderr, rel=1e-9, nan_ok=True
        )
        assert published["window_from"] == repr(sat.t_from)
        assert published["dy_surface_late"] == repr(surf.value)
        assert float(published["dy_surface_late_stderr"]) == pytest.approx(
            surf.stderr, rel=1e-9, nan_ok=True
        )


def test_a_note_with_commas_is_quoted_not_rewritten(tmp_path, monkeypatch):
    """summary.csv keeps a fit's note as the fit says it, commas and all: the csv writer
    quotes the field, and the readers (csv.DictReader here, the campaign's tables) get
    it back whole."""
    import textwrap

    import utube
    from utube import cli
    from utube.analysis import FitError, fits

    def refuse(t, dy, **kw):
        raise FitError("no fit, for a reason, here; and more")

    monkeypatch.setattr(fits, "fit_relaxation", refuse)
    utube.scenes.paper("fig2a").replace(
        container={"L_x": 12.0, "L_y": 16.0, "d_t": 4.0, "h_b": 3.0}, grains={"fill_height": 9.0}
    ).to_toml(tmp_path / "tiny.toml")
    (tmp_path / "sw.toml").write_text(
        textwrap.dedent("""
        base = "tiny.toml"
        seeds = 1
        duration = 2.0
        sample_interval = 0.5
        output = "out"
        workers = 1
        [variants.plain]
    """)
    )
    assert cli.main(["sweep", str(tmp_path / "sw.toml"), "--no-progress"]) == 0
    (row,) = _csv(tmp_path / "out" / "summary.csv")
    assert row["fit_note"].endswith("no fit, for a reason, here; and more")
    assert '"' + row["fit_note"] + '"' in (tmp_path / "out" / "summary.csv").read_text()


@pytest.mark.parametrize("name", ["mechanisms", "figures", "air", "arms"])
def test_a_campaign_rerun_on_its_finished_files_rewrites_its_tables_unchanged(name, tmp_path):
    """`utube campaign NAME --report-only` on the committed sweep outputs writes the
    committed joined tables byte for byte (issue 26: a rerun on finished files changes
    nothing): the tables are what the package computes from what is committed."""
    import shutil

    from utube.paper.campaign import write_campaign

    for p in CAMPAIGN.iterdir():
        if p.suffix in (".csv", ".h5", ".toml"):
            shutil.copy(p, tmp_path / p.name)
    paths = write_campaign(name, str(tmp_path))
    for kind, path in paths.items():
        if path.endswith(".csv"):
            published = (CAMPAIGN / pathlib.Path(path).name).read_text(encoding="utf-8")
            assert pathlib.Path(path).read_text(encoding="utf-8") == published, (name, kind)
