"""The cell sort against none: the same windows from the same states, the engine with
``sort="cells"`` and with ``sort="off"``, timed round robin in one run.

    python benchmarks/sort_compare.py                  # all states (about 10 min)
    python benchmarks/sort_compare.py --quick          # N <= 20000, fewer repeats

States (cached under benchmarks/.cache/)
  paper fresh     the paper scene's compressed window (benchmarks/throughput.py), the
                  grains still near the order the fill gave them.
  paper mixed     the same bed after MIX t0 more of shaking: what a campaign run
                  (4000 t0) spends most of its time in.
  box N           wide boxes of the paper's fill height (throughput.py's scaling case),
                  settled, drive off; "shuffled": the same bed with the grain ids
                  permuted at random, the limit of a bed mixed for ever.
Results: printed, and written to benchmarks/results/sort_compare.json.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
from common import PERIOD, Snapshot, Window, machine, settled, time_windows  # noqa: E402
from throughput import paper_snapshots  # noqa: E402

import utube  # noqa: E402

MIX = 1000.0  # t0 of shaking between "paper fresh" and "paper mixed"
SORTS = ("cells", "off")


def mixed_paper_snapshot() -> Snapshot:
    path = os.path.join(common.CACHE, f"fig2a_mixed{int(MIX)}.npz")
    scene = common.paper_scene()
    if not os.path.exists(path):
        snap = paper_snapshots()["compressed"]
        sim = utube.Simulation(scene, seed=0, positions=snap.pos, velocities=snap.vel)
        snap.put(sim)
        # A whole number of drive periods later: the same phase of the drive.
        sim.step(int(round(PERIOD * round(MIX / PERIOD) / sim.dt)))
        s = Snapshot.take(sim)
        np.savez(
            path, **{f: getattr(s, f) for f in ("pos", "vel", "force", "ref", "step", "step0")}
        )
    d = np.load(path)
    return Snapshot(d["pos"], d["vel"], d["force"], d["ref"], int(d["step"]), int(d["step0"]))


def shuffled(snap: Snapshot, seed: int = 1) -> Snapshot:
    p = np.random.default_rng(seed).permutation(len(snap.pos))
    return Snapshot(snap.pos[p], snap.vel[p], snap.force[p], snap.ref[p], snap.step, snap.step0)


def windows_for(name: str, scene, snap: Snapshot, steps: int, drive: bool) -> list:
    out = []
    for sort in SORTS:
        sim = utube.Simulation(scene, seed=0, positions=snap.pos, velocities=snap.vel, sort=sort)
        out.append(Window(f"{name}, sort={sort}", sim, snap, steps, drive))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--out", default=os.path.join(common.HERE, "results", "sort_compare.json"))
    args = p.parse_args()
    repeats = 3 if args.quick else args.repeats
    info = machine()
    ghz = info["clock_ghz"]
    print(info)
    windows = []
    scene = common.paper_scene()
    fresh = paper_snapshots()["compressed"]
    windows += windows_for("paper fresh", scene, fresh, 10000, True)
    windows += windows_for(f"paper mixed ({MIX:g} t0)", scene, mixed_paper_snapshot(), 10000, True)
    for n in (1700, 20000) if args.quick else (1700, 20000, 200000):
        box = common.wide_box(n)
        base = settled(box, f"box{n}_settled", max_time=5.0)
        snap = Snapshot.take(base)
        steps = min(10000, max(500, int(2e8 / n) // 100 * 100))
        windows += windows_for(f"box {n} settled", box, snap, steps, False)
        windows += windows_for(f"box {n} shuffled", box, shuffled(snap), steps, False)
    timings = time_windows(windows, repeats, stats=False)
    rows = []
    for k in range(0, len(timings), 2):
        on, off = timings[k].summary(), timings[k + 1].summary()
        ratio = off["wall"]["ns_per_particle_step"] / on["wall"]["ns_per_particle_step"]
        rows.append({"cells": on, "off": off, "speed_up": ratio})
        ns_on, ns_off = on["wall"]["ns_per_particle_step"], off["wall"]["ns_per_particle_step"]
        print(
            f"{timings[k].name:40s} {ns_on:6.2f} ns ({ns_on * ghz:5.1f} cycles)  "
            f"off {ns_off:6.2f} ns ({ns_off * ghz:5.1f} cycles)  sort gains {ratio:.2f}x"
        )
    common.write_json(args.out, {"machine": info, "repeats": repeats, "rows": rows})


if __name__ == "__main__":
    main()
