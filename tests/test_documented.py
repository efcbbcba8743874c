"""The numbers the documentation prints, recomputed and found in the page that prints
them (as it prints them: the digits shown). A change of the code that moves one, or an
edit of the page that misquotes it, fails here."""

import math
import pathlib
import re

import numpy as np
import pytest

import utube
from utube import physics

DOCS = pathlib.Path(__file__).parents[1] / "docs"
K_N, GAMMA = 20000.0, 20.0
M = physics.grain_mass(1.27)


def page(name) -> str:
    """A page of docs/ with its line breaks and runs of spaces as single spaces."""
    return re.sub(r"\s+", " ", (DOCS / name).read_text())


def assert_printed(name, text):
    assert text in page(name), f"docs/{name} does not say: {text!r}"


def test_the_contact_law_numbers_of_docs_model():
    """docs/model.md, "Collision time and restitution", and the dashpot-mass reading."""
    t_col, eps = utube.contact_time(K_N, GAMMA, M / 2), utube.restitution(K_N, GAMMA, M / 2)
    t_pap, e_pap = utube.contact_time_paper(K_N, GAMMA, M), utube.restitution_paper(K_N, GAMMA, M)
    assert_printed("model.md", f"rho = 1.27 gives m = {M:.3f}")
    assert_printed(
        "model.md",
        f"t_col = {t_col:.4g} t0 and eps_n = {eps:.3g}; the paper's form gives "
        f"{t_pap:.3g} t0 and {e_pap:.3g}",
    )
    assert_printed("model.md", f"The paper's dt = 1e-4 t0 is t_col/{t_col / 1e-4:.0f}")
    # dashpot_mass = "grain": contact_time / restitution with 2 gamma_n
    t_g, e_g = utube.contact_time(K_N, 2 * GAMMA, M / 2), utube.restitution(K_N, 2 * GAMMA, M / 2)
    assert_printed("model.md", f"({t_g:.3g} t0 and {e_g:.2g} for the paper's grains;")
    # soft walls at e_w = 0.9
    g_w = physics.soft_wall_gamma_n(K_N, 0.9, M)
    t_w = math.pi / math.sqrt(K_N / M - g_w**2 / 4)
    assert_printed("model.md", f"e_w = 0.9 gives gamma_w = {g_w:.2g} / t0 and t_c = {t_w:.3g} t0")


def test_the_stability_limits_of_docs_model_and_performance():
    """docs/model.md: the paper's limit 5.3e-3 t0, 53 times its dt; docs/performance.md:
    the recommended setting's dt (t_col/50, predicted dashpot velocity), its ratio to the
    paper's dt and to its own limit."""
    paper = utube.scenes.paper("fig2a")
    limit = paper.stability_limit
    assert_printed(
        "model.md",
        f"the limit is {limit * 1e3:.1f}e-3 t0, {limit / paper.dt:.0f} times the paper's dt",
    )
    rec = paper.replace(
        integrator={"dt": None, "dt_over_tcol": 0.02, "dashpot_velocity": "predicted"}
    )
    assert_printed(
        "performance.md",
        f"dt = {rec.dt * 1e4:.1f}e-4 t0, {rec.dt / paper.dt:.1f} times the paper's 1e-4",
    )
    assert_printed(
        "performance.md",
        f"({rec.stability_limit * 1e3:.1f}e-3 t0 for these parameters) is "
        f"{math.floor(rec.stability_limit / rec.dt):.0f} times further",
    )


def test_the_fill_numbers_of_docs_model():
    """docs/model.md, "Fill and settling" and the round bottom: N for the paper's tube
    filled to L_y/2 (flat and round bottom), the bend's facets."""
    paper = utube.scenes.paper("fig2a")
    assert paper.grains.n is None  # derived from the fill height
    n_flat = utube.Simulation(paper, seed=0).n_grains
    assert_printed("model.md", f"For the paper's tube this gives N = {n_flat}")
    round_bottom = paper.replace(container={"bottom": "round", "h_b": None})
    n_round = utube.Simulation(round_bottom, seed=0).n_grains
    assert_printed("model.md", f"(N = {n_round} for the paper's tube filled to L_y/2")
    assert (n_flat, n_round) == (1610, 1472)  # README and docs/reproduction.md quote 1610

    c = round_bottom.container
    outline, _, _ = utube.simulation.make_container(round_bottom).arrays()
    xc = c.L_x / 2
    below = outline[outline[:, 1] < xc + 1e-9]
    r = np.hypot(below[:, 0] - xc, below[:, 1] - xc)
    facets = []
    for R in (c.L_x / 2, c.L_x / 2 - c.d_t):
        n = int(np.isclose(r, R, atol=1e-12).sum()) - 1
        facets.append(
            f"{n} {'facets ' if not facets else ''}of {2 * R * math.sin(math.pi / (2 * n)):.2f} d"
        )
    assert_printed(
        "model.md",
        f"{facets[0]} for the outer wall of the paper's tube (L_x = {c.L_x:g}) and "
        f"{facets[1]} for the partition",
    )


def test_the_triangular_drive_peak_of_docs_model():
    sine = utube.scenes.paper("fig2a")
    tri = sine.replace(drive={"waveform": "triangular"})
    ratio = tri.drive.Gamma / sine.drive.Gamma
    assert ratio == pytest.approx(12 / math.pi**2, rel=1e-12)
    assert_printed("model.md", f"12 A w^2 / pi^2 ({ratio:.2f} times the sine's)")


# An all-caps name with an underscore (DEFAULT_TIME): the shape a placeholder for a
# measured value takes in a draft. A real one (UTUBE_SIMD, ULP_FACTOR) is a name the
# project's code or build defines or reads; a placeholder is in no file but the pages.
_CAPS = re.compile(r"(?<![\w-])[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+\b")  # not -DNAME (CMake)
_CODE = ("python", "cpp", "tests", "benchmarks", ".ci", "CMakeLists.txt", "pyproject.toml")


def _code_text(repo: pathlib.Path) -> str:
    here = pathlib.Path(__file__).resolve()
    parts = []
    for name in _CODE:
        root = repo / name
        paths = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        for p in paths:
            if p.resolve() != here and p.suffix not in (".so", ".h5", ".png", ".npz"):
                parts.append(p.read_text(encoding="utf-8", errors="ignore"))
    return "\n".join(parts)


def placeholders(pages: dict[str, str], code: str) -> list[str]:
    """The all-caps tokens of ``pages`` (name -> text) that no code file names."""
    return sorted(
        {f"{name}: {tok}" for name, text in pages.items() for tok in _CAPS.findall(text)}
        - {f"{name}: {tok}" for name, text in pages.items() for tok in _CAPS.findall(code)}
    )


def test_no_page_holds_an_unfilled_placeholder():
    """README.md and every page of docs/ hold no placeholder for a value left to measure
    (issue 29: "DEFAULT_README", "VALIDATE_TIME" were printed to new users)."""
    repo = DOCS.parent
    pages = {"README.md": (repo / "README.md").read_text(encoding="utf-8")}
    for p in sorted(DOCS.rglob("*.md")):
        pages[str(p.relative_to(repo))] = p.read_text(encoding="utf-8")
    assert placeholders(pages, _code_text(repo)) == []


def test_the_placeholder_check_finds_one():
    """The check above can fail: a page with a made-up placeholder beside real names."""
    page_text = "the suite takes DEFAULT_TIME; set UTUBE_SIMD=scalar"
    assert placeholders({"p.md": page_text}, "os.environ['UTUBE_SIMD']") == ["p.md: DEFAULT_TIME"]
