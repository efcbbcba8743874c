"""The explicit stability limit, measured: a settled bed at dt = f x the documented
limit (utube.stability_limit, packing factor 3), for f from 0.5 to 4.

    python benchmarks/stability_limit.py [--steps 20000] [--dashpot half_step]

Beds: the paper's U-tube (fig2a preset, N = 1610), and a small box column (L_x = 8,
filled to 8 d, 68 grains) for the paper's parameters and each (mass, k_n,
gamma_n = gamma_s) corner of the paper's Table 1. Each is settled under gravity at a
safe dt, then run at each f for `steps` steps (or at least 5 periods of the stiffest
mode) from the same settled state, with integrator.check_stability = false (the
scene would refuse such a dt). "stable": no SimulationError (NaN, runaway overlap
> 0.5, grain out of the box) and peak overlap below 5 %. The kinetic energy is
reported too: a bed at rest on rough walls jiggles at about g dt, so it grows with
dt even where the integration is stable. Results: printed, and written to
benchmarks/results/stability_limit.json.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import utube  # noqa: E402

FACTORS = (0.5, 0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2, 1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0)


def column(mass, k_n, gamma, dashpot):
    density = mass / (math.pi / 4)
    return utube.Scene(
        container=utube.Container(kind="box", L_x=8.0, L_y=16.0),
        grains=utube.Grains(fill_height=8.0, density=density),
        contact=utube.Contact(k_n=k_n, gamma_n=gamma, gamma_s=gamma, mu=0.5),
        walls=utube.Walls(model="rough", e_w=0.9),
        drive=utube.Drive(waveform="none"),
        integrator=utube.Integrator(
            dt=min(1e-4, 0.2 * utube.stability_limit(k_n, gamma, gamma, mass / 2, dashpot)),
            dashpot_velocity=dashpot,
        ),
    )


def run_at(sim, dt, steps):
    scene = sim.scene.replace(
        integrator={"dt": dt, "check_stability": False}, drive={"waveform": "none"}
    )
    eng = utube.Simulation(scene, seed=0, positions=sim.positions, velocities=sim.velocities)
    try:
        eng.step(steps)
    except utube.SimulationError as exc:
        return False, str(exc).split(":")[0]
    ke = eng.kinetic_energy() / eng.n_grains
    peak = eng.peak_overlap()
    ok = peak < 0.05
    return ok, f"KE/grain {ke:.2e}, peak overlap {peak:.3f}"


def measure(mass, k_n, gamma, dashpot, steps, paper=False):
    if paper:  # the paper's U-tube (fig2a preset, N = 1610), settled
        scene = common.paper_scene(dashpot_velocity=dashpot)
        sim = common.settled(scene, "fig2a_settled")
    else:
        scene = column(mass, k_n, gamma, dashpot)
        sim = utube.Simulation(scene, seed=0)
        sim.settle(max_time=30.0)
    limit = utube.stability_limit(k_n, gamma, gamma, mass / 2, dashpot)
    pair = utube.stability_limit(k_n, gamma, gamma, mass / 2, dashpot, packing=False)
    w_max = math.sqrt(3 * k_n / (mass / 2))
    rows = []
    for f in FACTORS:
        dt = f * limit
        n = max(steps, int(5 * 2 * math.pi / w_max / dt))
        ok, why = run_at(sim, dt, n)
        rows.append({"factor": f, "dt": dt, "steps": n, "stable": ok, "detail": why})
    stable = [r["factor"] for r in rows if r["stable"]]
    first_bad = next((r["factor"] for r in rows if not r["stable"]), None)
    return {
        "bed": "paper U-tube" if paper else "box column",
        "mass": mass,
        "k_n": k_n,
        "gamma": gamma,
        "dashpot": dashpot,
        "N": sim.n_grains,
        "overdamped": gamma**2 / 4 >= k_n / (mass / 2),
        "documented_limit": limit,
        "pair_limit": pair,
        "largest_stable_factor_below_first_failure": max(
            [f for f in stable if first_bad is None or f < first_bad], default=None
        ),
        "first_unstable_factor": first_bad,
        "rows": rows,
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--dashpot", default="half_step,predicted")
    p.add_argument("--out", default=os.path.join(common.HERE, "results", "stability_limit.json"))
    args = p.parse_args(argv)
    m_paper = 1.27 * math.pi / 4
    cases = [(m_paper, 20000.0, 20.0, True), (m_paper, 20000.0, 20.0, False)]
    cases += [
        (m, k, g, False) for m in (0.25, 2.5) for k in (7989.0, 199992.0) for g in (7.98, 1974.0)
    ]
    out = {"machine": common.machine(), "command": " ".join(sys.argv), "cases": []}
    for dashpot in args.dashpot.split(","):
        for mass, k_n, gamma, paper in cases:
            r = measure(mass, k_n, gamma, dashpot, args.steps, paper)
            out["cases"].append(r)
            marks = " ".join(
                f"{row['factor']:g}{'+' if row['stable'] else 'x'}" for row in r["rows"]
            )
            print(
                f"{dashpot:9s} {r['bed']:12s} N={r['N']:4d} m={mass:.3g} k_n={k_n:g} "
                f"gamma={gamma:g}"
                f"{' (overdamped)' if r['overdamped'] else ''}: documented limit "
                f"{r['documented_limit']:.3g} (pair {r['pair_limit']:.3g}); stable up to "
                f"{r['largest_stable_factor_below_first_failure']}x, first failure at "
                f"{r['first_unstable_factor']}x   [{marks}]",
                flush=True,
            )
    common.write_json(args.out, out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
