"""utube against LAMMPS on the same work: a settled box of discs shaken for a period.

    python benchmarks/lammps_box.py [--rounds 5] [--lmp lmp] [--simd avx512,avx2,scalar]

The same-work deck of issue 28, beside benchmarks/lammps_compare.py (whose LAMMPS walls
come from a region, slow in LAMMPS, so that its ratio says more about LAMMPS's region
walls than about either engine): 1700 discs (d = 1, m = 1) settled by utube under plain
gravity in a closed 36 x 120 box (the issue's numbers; tests/test_validate.py's bed is
35.7 x 120.5), soft walls, the paper's contact law (k_n = 2e4, gamma_n = gamma_s = 20,
mu = 0.5, the dashpot on the half-step velocity, no rotation) for pairs and walls alike
(walls.e_w chosen so that the walls' gamma_n is the pairs' 20), skin 0.1, shaken in the
box's frame by the paper's drive g_eff = -(1 + A w^2 sin(w t)), A w^2 = 6.83 x 0.49^2 =
1.64, for one period T = 2 pi / 0.49 at dt = 1e-4. LAMMPS: benchmarks/lammps/in.box,
`pair_style gran/hooke` and `fix wall/gran hooke` planes at the same k_n, gamma_n,
gamma_s, mu, `neighbor 0.1 bin` rebuilt at half the skin, serial, one OpenMP thread;
its loop time is what it reports ("Loop time"), utube is timed around step() on each
vector path asked for (default: every path this CPU runs). Both start from the same
positions and velocities (written to a LAMMPS data file from utube's settled state).

Rounds alternate the order (LAMMPS first, then the utube paths; then the paths first,
then LAMMPS), so that a load that changes falls on both alike; the medians over the
rounds are compared, per second of wall time (what LAMMPS's loop time and
perf_counter give) and per second of CPU time (LAMMPS's "% CPU use" of its loop, the
process's CPU time for utube), which leaves out the time a shared machine's other work
held the core. Results: printed, and written to benchmarks/results/lammps_box.json.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import PERIOD, Snapshot, time_window  # noqa: E402

import utube  # noqa: E402
from utube import physics  # noqa: E402

DECK = os.path.join(common.HERE, "lammps", "in.box")
L_X, L_Y, N, SKIN = 36.0, 120.0, 1700, 0.1


def box_scene() -> utube.Scene:
    """The issue's box: 1700 discs of d = 1 and m = 1 (areal density 4 / pi) in a closed
    36 x 120 box, soft walls with the pairs' k_n, gamma_n, gamma_s and mu (e_w from
    gamma_n = 20 at m = 1), the paper's contact law and drive, dt = 1e-4, skin 0.1."""
    base = utube.scenes.paper("fig2a")
    k, gamma = base.contact.k_n, base.contact.gamma_n
    # m x'' = -k x - gamma m x' at m = 1: e = exp(-(gamma / 2) pi / sqrt(k - gamma^2 / 4))
    e_w = math.exp(-0.5 * gamma * math.pi / math.sqrt(k - 0.25 * gamma**2))
    return base.replace(
        container={"kind": "box", "L_x": L_X, "L_y": L_Y, "d_t": None, "h_b": None},
        grains={"n": N, "fill_height": None, "density": 4.0 / math.pi},
        walls={"model": "soft", "e_w": e_w},
        integrator={"dt": 1e-4, "dashpot_velocity": "half_step", "skin": SKIN},
    )


def write_data(path: str, snap: Snapshot) -> None:
    with open(path, "w") as fh:
        fh.write(f"utube box deck\n\n{len(snap.pos)} atoms\n1 atom types\n\n")
        fh.write(f"0 {L_X!r} xlo xhi\n0 {L_Y!r} ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n")
        for i, (x, y) in enumerate(snap.pos):
            fh.write(f"{i + 1} 1 1.0 1.0 {float(x)!r} {float(y)!r} 0.0\n")
        fh.write("\nVelocities\n\n")
        for i, (vx, vy) in enumerate(snap.vel):
            fh.write(f"{i + 1} {float(vx)!r} {float(vy)!r} 0.0 0.0 0.0 0.0\n")


def lammps_vars(scene: utube.Scene, mass: float, data: str, steps: int) -> dict:
    c, w = scene.contact, scene.walls
    return {
        "data": data,
        "mass": mass,
        "dt": scene.dt,
        "steps": steps,
        "skin": scene.integrator.skin,
        "L_x": scene.container.L_x,
        "L_y": scene.container.L_y,
        "k_n": c.k_n,
        "gamma_n": c.gamma_n,
        "gamma_s": c.gamma_s,
        "mu": c.mu,
        "k_w": scene.wall_k_n,
        "gamma_w": physics.soft_wall_gamma_n(scene.wall_k_n, w.e_w, mass),
        "gamma_ws": scene.wall_gamma_s,
        "mu_w": scene.wall_mu,
        "g": scene.gravity.g,
        "A": scene.drive.amplitude,
        "w": scene.drive.omega,
    }


def run_lammps(lmp: str, var: dict) -> dict:
    cmd = [lmp, "-in", DECK, "-log", "none"]
    for k, v in var.items():
        cmd += ["-var", k, repr(v) if isinstance(v, float) else str(v)]
    out = subprocess.run(
        cmd, capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"}
    )
    m = re.search(
        r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps with (\d+) atoms", out.stdout
    )
    if not m:
        raise RuntimeError("LAMMPS failed:\n" + out.stdout[-3000:] + out.stderr[-2000:])
    t, ns, na = float(m.group(1)), int(m.group(2)), int(m.group(3))
    pair = re.search(r"^Pair\s*\|\s*([0-9.eE+-]+)", out.stdout, re.M)
    builds = re.search(r"^Neighbor list builds = (\d+)", out.stdout, re.M)
    dangerous = re.search(r"^Dangerous builds = (\d+)", out.stdout, re.M)
    share = re.search(r"^([0-9.]+)% CPU use", out.stdout, re.M)  # of the loop's wall time
    cpu_share = float(share.group(1)) / 100.0 if share else float("nan")
    return {
        "rate": ns * na / t,
        "rate_cpu": ns * na / (t * cpu_share),
        "cpu_share": cpu_share,
        "pair_only_rate": ns * na / float(pair.group(1)),
        "seconds": t,
        "neighbour_builds": int(builds.group(1)) if builds else None,
        "dangerous_builds": int(dangerous.group(1)) if dangerous else None,
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--lmp", default=shutil.which("lmp") or "lmp")
    p.add_argument("--out", default=os.path.join(common.HERE, "results", "lammps_box.json"))
    p.add_argument(
        "--simd", default=None, help="comma-separated utube vector paths (default: all available)"
    )
    args = p.parse_args(argv)
    paths = args.simd.split(",") if args.simd else utube.build_info()["simd_available"]
    info = common.machine()
    print(common.machine_line(info), flush=True)
    scene = box_scene()
    bed = common.settled(scene, "box_1700_36x120")
    snap = Snapshot.take(bed)
    sims = {
        q: utube.Simulation(scene, seed=0, positions=snap.pos, velocities=snap.vel, simd=q)
        for q in paths
    }
    mass = float(bed.masses[0])
    steps = int(round(PERIOD / scene.dt))
    data = os.path.join(common.CACHE, "lammps_box.data")
    write_data(data, snap)
    var = lammps_vars(scene, mass, data, steps)
    lammps, timed, timed_cpu, builds = [], {q: [] for q in paths}, {q: [] for q in paths}, {}
    contacts = pairs = float("nan")
    for r in range(args.rounds):
        order = ["lammps", *paths] if r % 2 == 0 else [*paths, "lammps"]
        for who in order:
            if who == "lammps":
                lammps.append(run_lammps(args.lmp, var))
                continue
            sim = sims[who]
            b0 = sim.diagnostics().neighbour_builds
            tm = time_window("box", sim, snap, steps, 1, stats=False, drive=True)
            builds[who] = sim.diagnostics().neighbour_builds - b0
            timed[who].append(float(tm.rates("wall")[0]))
            timed_cpu[who].append(float(tm.rates("cpu")[0]))
        print(
            f"round {r + 1} (wall | CPU): LAMMPS {lammps[-1]['rate']:.3g} | "
            f"{lammps[-1]['rate_cpu']:.3g}  "
            + "  ".join(f"{q} {timed[q][-1]:.3g} | {timed_cpu[q][-1]:.3g}" for q in paths),
            flush=True,
        )
    contacts, pairs = common.contact_stats(sims[paths[0]], snap, steps)
    lr = np.array([x["rate"] for x in lammps])
    lp = np.array([x["pair_only_rate"] for x in lammps])
    lc = np.array([x["rate_cpu"] for x in lammps])
    results = {
        "machine": info,
        "command": " ".join(["python", "benchmarks/lammps_box.py", *sys.argv[1:]]),
        "deck": "benchmarks/lammps/in.box",
        "scene": {
            "N": N,
            "box": [L_X, L_Y],
            "mass": mass,
            "diameter": 1.0,
            "dt": scene.dt,
            "steps": steps,
            "skin": scene.integrator.skin,
            "drive_gamma": scene.drive.amplitude * scene.drive.omega**2,
            "lammps_vars": {k: v for k, v in var.items() if k != "data"},
        },
        "rounds": args.rounds,
        "contacts_per_grain": contacts,
        "pairs_per_grain": pairs,
        "lammps": {
            "rate_median": float(np.median(lr)),
            "rate_min": float(lr.min()),
            "rate_max": float(lr.max()),
            "pair_only_rate_median": float(np.median(lp)),
            "rate_cpu_median": float(np.median(lc)),
            "rates_cpu": lc.tolist(),
            "cpu_shares": [x["cpu_share"] for x in lammps],
            "neighbour_builds": lammps[0]["neighbour_builds"],
            "dangerous_builds": lammps[0]["dangerous_builds"],
            "rates": lr.tolist(),
        },
        "utube": {
            q: {
                "partner_loads": sims[q].partner_loads,
                "rate_median": float(np.median(timed[q])),
                "rate_min": float(np.min(timed[q])),
                "rate_max": float(np.max(timed[q])),
                "rates": timed[q],
                "ratio": float(np.median(timed[q]) / np.median(lr)),
                "rate_cpu_median": float(np.median(timed_cpu[q])),
                "rates_cpu": timed_cpu[q],
                "ratio_cpu": float(np.median(timed_cpu[q]) / np.median(lc)),
                "cycles_per_particle_step": float(info["clock_ghz"] * 1e9 / np.median(timed[q])),
                "neighbour_builds": builds[q],
            }
            for q in paths
        },
    }
    results["machine"]["load_average_end"] = os.getloadavg()
    print(
        f"LAMMPS {np.median(lr):.3g} [{lr.min():.3g}-{lr.max():.3g}] particle-steps/s "
        f"(per CPU second {np.median(lc):.3g}; pair section alone {np.median(lp):.3g}), "
        f"{lammps[0]['neighbour_builds']} list builds"
    )
    for q, row in results["utube"].items():
        print(
            f"utube {q} ({row['partner_loads']}): {row['rate_median']:.3g} "
            f"[{row['rate_min']:.3g}-{row['rate_max']:.3g}], {row['ratio']:.2f}x LAMMPS "
            f"(per CPU second {row['rate_cpu_median']:.3g}, {row['ratio_cpu']:.2f}x), "
            f"{row['cycles_per_particle_step']:.1f} cycles/p-step, "
            f"{row['neighbour_builds']} list builds"
        )
    print(f"contacts/grain {contacts:.2f}, listed pairs/grain {pairs:.2f}")
    common.write_json(args.out, results)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
