"""utube against LAMMPS (pair_style gran/hooke, fix nve) on the same state.

    python benchmarks/lammps_compare.py [--repeats 3] [--lmp lmp] [--simd avx512,avx2,scalar]

Needs a LAMMPS binary (Debian: apt-get install lammps); the deck is
benchmarks/lammps/in.paper. Both codes start from the same grains, positions and
velocities of the paper scene (fig2a preset, settled, shaken for one drive period
T = 2 pi / 0.49) and run the same windows as benchmarks/throughput.py: the
compressed phase (1 t0 from T + 5.5, the most contacts per grain) and the full
period [T, 2T]. LAMMPS reports its loop time (and the time of its pair section
alone, the rate LAMMPS would reach if its walls, gravity variable and integration
were free); utube is timed around step(), on each vector path asked for (default: every
path this CPU runs, each with its default partner loads). Each round runs LAMMPS once
and then each utube path once, so the machine's noise falls on all alike.
Results: printed, and written to benchmarks/results/lammps.json.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import PERIOD, Snapshot, time_window  # noqa: E402

DECK = os.path.join(common.HERE, "lammps", "in.paper")
from throughput import COMPRESSED, paper_snapshots  # noqa: E402

import utube  # noqa: E402


def write_data(path, snap: Snapshot, scene):
    c = scene.container
    n = len(snap.pos)
    with open(path, "w") as fh:
        fh.write("utube paper scene\n\n")
        fh.write(f"{n} atoms\n1 atom types\n\n")
        fh.write(f"0 {c.L_x} xlo xhi\n0 {c.L_y} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        fh.write("Atoms # sphere\n\n")
        for i, (x, y) in enumerate(snap.pos):
            fh.write(f"{i + 1} 1 1.0 1.0 {float(x)!r} {float(y)!r} 0.0\n")
        fh.write("\nVelocities\n\n")
        for i, (vx, vy) in enumerate(snap.vel):
            fh.write(f"{i + 1} {float(vx)!r} {float(vy)!r} 0.0 0.0 0.0 0.0\n")


def run_lammps(lmp, data, t0, steps, scene, mass, repeats):
    c = scene.container
    rates = []
    for _ in range(repeats):
        cmd = [
            lmp,
            "-in",
            DECK,
            "-log",
            "none",
            "-var",
            "data",
            data,
            "-var",
            "mass",
            repr(mass),
            "-var",
            "t0",
            repr(t0),
            "-var",
            "steps",
            str(steps),
            "-var",
            "L_x",
            repr(c.L_x),
            "-var",
            "L_y",
            repr(c.L_y),
            "-var",
            "d_t",
            repr(c.d_t),
            "-var",
            "h_b",
            repr(c.bottom_height),
        ]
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
        rates.append((ns * na / t, ns * na / float(pair.group(1))))
    return np.array(rates)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--lmp", default=shutil.which("lmp") or "lmp")
    p.add_argument("--out", default=os.path.join(common.HERE, "results", "lammps.json"))
    p.add_argument(
        "--simd", default=None, help="comma-separated utube vector paths (default: all available)"
    )
    args = p.parse_args(argv)
    paths = args.simd.split(",") if args.simd else utube.build_info()["simd_available"]
    info = common.machine()
    print(common.machine_line(info), flush=True)
    scene = common.paper_scene()
    snaps = paper_snapshots()
    start, comp = snaps["period"], snaps["compressed"]
    sims = {
        p: utube.Simulation(scene, seed=0, positions=comp.pos, velocities=comp.vel, simd=p)
        for p in paths
    }
    sim = sims[paths[0]]
    n_period = int(round(PERIOD / sim.dt))
    mass = float(sim.masses[0])
    results = {
        "machine": info,
        "command": " ".join(sys.argv),
        "deck": "benchmarks/lammps/in.paper",
        "windows": [],
    }
    for name, snap, t0, steps in (
        ("compressed (1 t0 from T + 5.5)", comp, PERIOD + COMPRESSED, 10000),
        ("full period [T, 2T]", start, PERIOD, n_period),
    ):
        data = os.path.join(common.CACHE, f"lammps_{'comp' if snap is comp else 'period'}.data")
        write_data(data, snap, scene)
        lammps, timed = [], {p: [] for p in paths}
        contacts = float("nan")
        for r in range(args.repeats):
            lammps.append(run_lammps(args.lmp, data, t0, steps, scene, mass, 1)[0])
            for p in paths:
                tm = time_window(name, sims[p], snap, steps, 1, stats=r == 0, drive=True)
                if r == 0 and p == paths[0]:
                    contacts = tm.contacts_per_grain
                timed[p].append(tm.rates("wall")[0])
        both = np.array(lammps)
        lr, lp = both[:, 0], both[:, 1]
        ur = np.array(timed[paths[0]])
        row = {
            "window": name,
            "steps": steps,
            "N": sim.n_grains,
            "contacts_per_grain": contacts,
            "utube_path": paths[0],
            "paths": {
                p: {
                    "partner_loads": sims[p].partner_loads,
                    "rate_median": float(np.median(timed[p])),
                    "rate_min": float(np.min(timed[p])),
                    "rate_max": float(np.max(timed[p])),
                    "cycles_per_particle_step": float(
                        info["clock_ghz"] * 1e9 / np.median(timed[p])
                    ),
                    "ratio": float(np.median(timed[p]) / np.median(lr)),
                    "ratio_to_lammps_pair_only": float(np.median(timed[p]) / np.median(lp)),
                }
                for p in paths
            },
            "lammps_rate_median": float(np.median(lr)),
            "lammps_rate_min": float(lr.min()),
            "lammps_rate_max": float(lr.max()),
            "lammps_pair_only_rate_median": float(np.median(lp)),
            "utube_rate_median": float(np.median(ur)),
            "utube_rate_min": float(ur.min()),
            "utube_rate_max": float(ur.max()),
            "ratio": float(np.median(ur) / np.median(lr)),
            "ratio_to_lammps_pair_only": float(np.median(ur) / np.median(lp)),
        }
        results["windows"].append(row)
        print(
            f"{name:32s} LAMMPS {row['lammps_rate_median']:.3g} [{lr.min():.3g}-{lr.max():.3g}]"
            f"  utube {row['utube_rate_median']:.3g} [{ur.min():.3g}-{ur.max():.3g}]"
            f"  ratio {row['ratio']:.2f}; LAMMPS pair section alone "
            f"{row['lammps_pair_only_rate_median']:.3g}, ratio "
            f"{row['ratio_to_lammps_pair_only']:.2f}  (contacts/grain "
            f"{contacts:.2f})",
            flush=True,
        )
        for p, q in row["paths"].items():
            print(
                f"    utube {p} ({q['partner_loads']}): {q['rate_median']:.3g} "
                f"[{q['rate_min']:.3g}-{q['rate_max']:.3g}], "
                f"{q['cycles_per_particle_step']:.1f} cycles/p-step, {q['ratio']:.2f}x LAMMPS, "
                f"{q['ratio_to_lammps_pair_only']:.2f}x its pair section",
                flush=True,
            )
    results["machine"]["load_average_end"] = os.getloadavg()
    common.write_json(args.out, results)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
