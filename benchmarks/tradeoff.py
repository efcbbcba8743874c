"""The speed/accuracy trade: cost (wall time per t0 of the paper scene) against the
errors that the integration settings make.

    python benchmarks/tradeoff.py            # the full study (about 20 min on one core)
    python benchmarks/tradeoff.py --quick    # fewer seeds, shorter runs (a few minutes)

Settings (one change at a time from the paper's contact law, double precision and
the half-step dashpot velocity):
  dt/t_col = 1/200, 1/100, 1/50, 1/20, 1/10            (t_col: the true binary time)
  the same with the predicted dashpot velocity
  k_n softened 2, 4, 8, 16 x at dt/t_col = 1/100, gamma_n / sqrt(softening) (the same
      restitution; gamma_s, mu unchanged)
  mixed precision at dt/t_col = 1/100 and 1/20
Errors, each measured on its own small system:
  restitution, contact time  two discs head-on at v_n = 1, against utube.restitution
                             and utube.contact_time with the reduced mass
  max overlap                the paper's U-tube (fig2a) settled under gravity, the
                             largest overlap averaged over 10 snapshots 0.1 t0 apart
                             (a physical change, not an error: softening raises it)
  energy drift               an elastic gas (gamma_n = gamma_s = mu = 0, e_w = 1) of
                             80 grains in a 20 x 20 box with gravity, over 20 t0
  Delta y                    the demo U-tube (485 grains, Delta y_0 = 6) shaken for
                             `--duration` t0, an ensemble of `--seeds` seeds: the
                             ensemble mean of Delta y over the run against the finest
                             setting (dt/t_col = 1/200), with its standard error
  cost                       wall seconds per t0 for the paper scene, timed over one
                             drive period from the shaken state (throughput.py),
                             the faster of two repeats
Results: benchmarks/results/tradeoff.json, tradeoff.md (table) and tradeoff.png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import PERIOD, Snapshot, advance_to, settled  # noqa: E402

import utube  # noqa: E402

BASE = utube.scenes.paper("fig2a")
K0, G0 = BASE.contact.k_n, BASE.contact.gamma_n


@dataclass
class Setting:
    name: str
    dt_over_tcol: float
    soften: float = 1.0
    precision: str = "double"
    dashpot: str = "half_step"
    results: dict = field(default_factory=dict)

    def apply(self, scene: utube.Scene, elastic: bool = False) -> utube.Scene:
        k_n = scene.contact.k_n / self.soften
        contact = {"k_n": k_n}
        if not elastic:
            contact["gamma_n"] = scene.contact.gamma_n / math.sqrt(self.soften)
        return scene.replace(
            contact=contact,
            integrator={
                "dt": None,
                "dt_over_tcol": self.dt_over_tcol,
                "precision": self.precision,
                "dashpot_velocity": self.dashpot,
            },
        )


def settings():
    out = []
    for r in (200, 100, 50, 20, 10):
        out.append(Setting(f"dt=t_col/{r}", 1 / r))
    for r in (200, 100, 50, 20, 10):
        out.append(Setting(f"dt=t_col/{r} predicted", 1 / r, dashpot="predicted"))
    for s in (2, 4, 8, 16):
        out.append(Setting(f"k_n/{s}, dt=t_col/100", 1 / 100, soften=s))
    for r in (100, 20):
        out.append(Setting(f"dt=t_col/{r} mixed", 1 / r, precision="mixed"))
    return out


# ---- the error measurements --------------------------------------------------------
def two_disc(setting: Setting):
    box = utube.Scene(
        container=utube.Container(kind="box", L_x=10.0, L_y=10.0),
        contact=BASE.contact,
        gravity=utube.Gravity(g=0.0),
        drive=utube.Drive(waveform="none"),
        walls=utube.Walls(model="specular", e_w=1.0),
    )
    scene = setting.apply(box)
    gap, v_n = 0.003, 1.0
    x0 = 5.0 - 0.5 - gap / 2
    sim = utube.Simulation(
        scene, positions=[[x0, 5.0], [10.0 - x0, 5.0]], velocities=[[v_n / 2, 0.0], [-v_n / 2, 0.0]]
    )
    dt = sim.dt

    def frame():
        p, v = sim.positions, sim.velocities
        return float(p[1, 0] - p[0, 0]), float(v[0, 0] - v[1, 0])

    r, vn = frame()
    before = t_in = None
    for k in range(200000):
        sim.step(1)
        r2, vn2 = frame()
        if r >= 1.0 > r2:
            before, t_in = vn, (k + (r - 1.0) / (r - r2)) * dt
        if r < 1.0 <= r2 and before is not None:
            t_out = (k + (1.0 - r) / (r2 - r)) * dt
            m_r = scene.grains.mass / 2
            eps = utube.restitution(scene.contact.k_n, scene.contact.gamma_n, m_r)
            t_col = utube.contact_time(scene.contact.k_n, scene.contact.gamma_n, m_r)
            return {
                "restitution": -vn2 / before,
                "restitution_true": eps,
                "restitution_error": -vn2 / before / eps - 1.0,
                "contact_time": t_out - t_in,
                "contact_time_true": t_col,
                "contact_time_error": (t_out - t_in) / t_col - 1.0,
            }
        r, vn = r2, vn2
    raise RuntimeError("the discs did not separate")


def settled_overlap(setting: Setting, samples: int = 10):
    """Largest overlap in the settled paper column, averaged over `samples` snapshots
    0.1 t0 apart after settling (a single snapshot picks up the wall jiggle)."""
    scene = setting.apply(BASE)
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    sim.drive_enabled = False
    n = int(round(0.1 / sim.dt))
    m = []
    for _ in range(samples):
        sim.step(n)
        m.append(sim.max_overlap())
    return {"max_overlap_settled": float(np.mean(m)), "max_overlap_settled_sd": float(np.std(m))}


def elastic_gas(setting: Setting, duration: float):
    box = utube.Scene(
        container=utube.Container(kind="box", L_x=20.0, L_y=20.0),
        contact=utube.Contact(k_n=K0, gamma_n=0.0, gamma_s=0.0, mu=0.0),
        walls=utube.Walls(model="rough", e_w=1.0),
        drive=utube.Drive(waveform="none"),
        gravity=utube.Gravity(g=1.0),
    )
    scene = setting.apply(box, elastic=True)
    rng = np.random.default_rng(11)
    gx, gy = np.meshgrid(np.arange(8) * 2.2 + 2.0, np.arange(10) * 1.8 + 1.5)
    pos = np.stack([gx.ravel(), gy.ravel()], axis=1) + rng.uniform(-0.2, 0.2, (80, 2))
    vel = rng.normal(0.0, 1.0, (80, 2))
    sim = utube.Simulation(scene, seed=0, positions=pos, velocities=vel)
    e0 = sim.total_energy()
    n = int(round(duration / sim.dt))
    sim.step(n)
    return {
        "energy_drift": (sim.total_energy() - e0) / e0,
        "gas_wall_collisions": sim.diagnostics().wall_collisions,
    }


def delta_y_ensemble(setting: Setting, seeds: int, duration: float, sample: float = 5.0):
    scene = setting.apply(utube.scenes.demo())
    curves = []
    for seed in range(seeds):
        sim = utube.Simulation(scene, seed=seed)
        sim.settle()
        sim.drive_enabled = True
        ys = []
        n_sample = int(round(sample / sim.dt))
        for _ in range(int(round(duration / sample))):
            sim.step(n_sample)
            ys.append(sim.height_difference())
        curves.append(ys)
    return np.array(curves)  # seeds x samples


_SHAKEN = []


def shaken_state() -> Snapshot:
    """The paper scene settled and shaken for one drive period (computed once)."""
    if not _SHAKEN:
        ref = settled(common.paper_scene(), "fig2a_settled")
        advance_to(ref, PERIOD)
        _SHAKEN.append(Snapshot.take(ref))
    return _SHAKEN[0]


def cost_per_t0(setting: Setting, repeats: int = 2):
    """Wall seconds per t0 of the paper scene over one drive period (the fastest of
    `repeats`: the machine is shared, the slower ones carry its noise)."""
    scene = setting.apply(BASE)
    snap = shaken_state()
    sim = utube.Simulation(scene, seed=0, positions=snap.pos, velocities=snap.vel)
    sim.step(1)
    sim.set_time_origin()
    start = Snapshot.take(sim)
    n = int(round(PERIOD / sim.dt))
    walls, cpus = [], []
    for _ in range(repeats):
        start.put(sim)
        w, c = time.perf_counter(), time.process_time()
        sim.step(n)
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    wall, cpu = min(walls), min(cpus)
    return {
        "cost_s_per_t0": wall / (n * sim.dt),
        "cost_cpu_s_per_t0": cpu / (n * sim.dt),
        "dt": sim.dt,
        "ns_per_particle_step": wall / (n * sim.n_grains) * 1e9,
    }


# ---- the study ---------------------------------------------------------------------
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--seeds", type=int, default=None)
    p.add_argument("--duration", type=float, default=None, help="Delta y runs, t0")
    p.add_argument("--outdir", default=os.path.join(common.HERE, "results"))
    p.add_argument(
        "--from-json",
        action="store_true",
        help="only redraw the table and plot from outdir/tradeoff.json",
    )
    args = p.parse_args(argv)
    if args.from_json:
        with open(os.path.join(args.outdir, "tradeoff.json")) as fh:
            data = json.load(fh)
        rows = [
            Setting(
                d["name"],
                d["dt_over_tcol"],
                d["soften"],
                d["precision"],
                d["dashpot"],
                {
                    k: v
                    for k, v in d.items()
                    if k not in ("name", "dt_over_tcol", "soften", "precision", "dashpot")
                },
            )
            for d in data["settings"]
        ]
        write_outputs(rows, data["seeds"], data["duration"], data["gas_time"], args.outdir)
        return
    seeds = args.seeds or (3 if args.quick else 8)
    duration = args.duration or (40.0 if args.quick else 150.0)
    gas_time = 5.0 if args.quick else 20.0
    info = common.machine()
    print(
        f"{info['date']}  {info['cpu']}, load {info['load_average']}; Delta y ensemble: "
        f"{seeds} seeds x {duration:g} t0",
        flush=True,
    )
    rows = settings()
    curves = {}
    for s in rows:
        t0 = time.time()
        s.results.update(two_disc(s))
        s.results.update(settled_overlap(s))
        s.results.update(elastic_gas(s, gas_time))
        curves[s.name] = delta_y_ensemble(s, seeds, duration)
        s.results.update(cost_per_t0(s))
        print(f"{s.name:26s} done in {time.time() - t0:.0f} s", flush=True)
    ref = curves[rows[0].name]  # the finest: dt = t_col/200
    for s in rows:
        c = curves[s.name]
        mean_s, mean_r = c.mean(axis=1), ref.mean(axis=1)  # per-seed run averages
        s.results["delta_y_mean"] = float(mean_s.mean())
        s.results["delta_y_mean_se"] = float(mean_s.std(ddof=1) / math.sqrt(len(mean_s)))
        diff = mean_s.mean() - mean_r.mean()
        se = math.sqrt(mean_s.var(ddof=1) / len(mean_s) + mean_r.var(ddof=1) / len(mean_r))
        s.results["delta_y_diff"] = float(diff) if s is not rows[0] else 0.0
        s.results["delta_y_diff_se"] = float(se) if s is not rows[0] else 0.0
        s.results["delta_y_curve_mean"] = c.mean(axis=0).tolist()
    os.makedirs(args.outdir, exist_ok=True)
    data = {
        "machine": info,
        "command": " ".join(sys.argv),
        "seeds": seeds,
        "duration": duration,
        "gas_time": gas_time,
        "settings": [
            {
                "name": s.name,
                "dt_over_tcol": s.dt_over_tcol,
                "soften": s.soften,
                "precision": s.precision,
                "dashpot": s.dashpot,
                **s.results,
            }
            for s in rows
        ],
    }
    common.write_json(os.path.join(args.outdir, "tradeoff.json"), data)
    write_outputs(rows, seeds, duration, gas_time, args.outdir)


def write_outputs(rows, seeds, duration, gas_time, outdir):
    table = markdown(rows, seeds, duration, gas_time)
    with open(os.path.join(outdir, "tradeoff.md"), "w") as fh:
        fh.write(table)
    print(table)
    plot(rows, os.path.join(outdir, "tradeoff.png"))


def markdown(rows, seeds, duration, gas_time) -> str:
    head = (
        "| setting | dt (t0) | cost, wall (cpu) s/t0 | restitution err | t_col err | "
        f"max overlap (settled) | energy drift ({gas_time:g} t0) | "
        f"Delta y - finest ({seeds} seeds x {duration:g} t0) |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for s in rows:
        r = s.results
        dy = (
            "reference"
            if s is rows[0]
            else f"{r['delta_y_diff']:+.2f} +- {r['delta_y_diff_se']:.2f}"
        )
        lines.append(
            f"| {s.name} | {r['dt']:.3g} | {r['cost_s_per_t0']:.3g} "
            f"({r['cost_cpu_s_per_t0']:.3g}) | "
            f"{r['restitution_error']:+.2%} | {r['contact_time_error']:+.2%} | "
            f"{r['max_overlap_settled']:.2%} | {r['energy_drift']:+.2e} | {dy} |"
        )
    return head + "\n".join(lines) + "\n"


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("restitution_error", "|restitution error|", True),
        ("contact_time_error", "|contact time error|", True),
        ("max_overlap_settled", "max overlap, settled (d)", True),
        ("energy_drift", "|energy drift|, elastic gas", True),
        ("delta_y_diff", "|Delta y - finest| (d)", False),
    ]
    from matplotlib.ticker import NullFormatter

    fig, grid = plt.subplots(2, 3, figsize=(13, 8))
    axes = grid.ravel()[: len(panels)]
    grid.ravel()[-1].axis("off")
    groups = {
        "dt": ("half_step", "double", 1.0),
        "predicted": ("predicted", "double", 1.0),
        "mixed": ("half_step", "mixed", 1.0),
        "soft": ("half_step", "double", None),
    }
    styles = {"dt": "o-", "predicted": "s--", "mixed": "^:", "soft": "d-."}
    for ax, (key, label, logy) in zip(axes, panels):
        for g, (dash, prec, soft) in groups.items():
            sel = [
                s
                for s in rows
                if s.dashpot == dash
                and s.precision == prec
                and (
                    (soft is None and (s.soften > 1 or s is rows[1]))
                    or (soft is not None and s.soften == soft)
                )
            ]
            if not sel:
                continue
            x = [s.results["cost_s_per_t0"] for s in sel]
            y = [abs(s.results[key]) for s in sel]
            ax.plot(
                x,
                y,
                styles[g],
                label={
                    "dt": "dt/t_col 1/200..1/10",
                    "predicted": "predicted dashpot v",
                    "mixed": "mixed precision",
                    "soft": "k_n softened 1..16x",
                }[g],
            )
            if key == "delta_y_diff":
                ax.errorbar(
                    x,
                    y,
                    yerr=[s.results["delta_y_diff_se"] for s in sel],
                    fmt="none",
                    ecolor="gray",
                )
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel("cost: wall s per t0 (paper scene)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    grid.ravel()[-1].legend(handles, labels, loc="center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
