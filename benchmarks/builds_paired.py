"""Two (or more) builds of utube timed on the very same work, window by window.

    python benchmarks/builds_paired.py --python OLD_VENV/bin/python --python NEW_VENV/bin/python
    python benchmarks/builds_paired.py ... --change '{"drive": {"tilt": 3.0}}'  # a third case

For a machine shared with other work, where builds_compare.py's rounds (half a minute
per build) see the load change under them: each build runs in its own process, kept
alive, from the same cached state of the fig2a preset (benchmarks/.cache, made by
throughput.py's paper_snapshots), and the driver hands out short windows in turn
(old, new, then new, old, ...): ``--steps`` steps each, first over whole drive periods from
the period's start (every build steps the same state through the same windows: the same
bits, so window k is the same work in each), then the compressed window (restored each
time). The ratio of each window's two times is what is reported, as the median and
quartiles over the windows: the load changes little within a pair of windows a fraction
of a second long. Both the wall time and the process's CPU time are reported (the CPU
time leaves out the time other processes hold the core). ``--change`` (JSON scene changes) adds a case: the last build with
that change, its windows paired with the first build's (not the same work, but the same
state and drive). Results: printed, and written to ``--out`` (JSON) if given.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

# Reads commands from stdin: "period N" steps the running period state by N, "compressed
# N" restores the compressed state and steps it by N; answers the seconds the steps took.
WORKER = r"""
import json, sys, time
import numpy as np
import utube
d = np.load(sys.argv[1])
changes = json.loads(sys.argv[2])
scene = utube.scenes.paper("fig2a")
if changes:
    scene = scene.replace(**changes)

def state(name):
    a = {f: d[name + "_" + f] for f in ("pos", "vel", "force", "ref", "step", "step0")}
    return utube.SimState(positions=a["pos"], velocities=a["vel"], forces=a["force"],
                          reference_positions=a["ref"], step=int(a["step"]),
                          step_origin=int(a["step0"]), drive_enabled=True)

period = utube.Simulation(scene, seed=0)
period.set_state(state("period"))
compressed = utube.Simulation(scene, seed=0)
print("ready", flush=True)
for line in sys.stdin:
    what, n = line.split()
    if what == "hash":  # of the period run's state: the builds did the same work
        import hashlib
        print(hashlib.sha256(period.positions.tobytes() + period.velocities.tobytes())
              .hexdigest()[:16], flush=True)
        continue
    sim = period if what == "period" else compressed
    if what == "compressed":
        sim.set_state(state("compressed"))
    w, c = time.perf_counter(), time.process_time()
    sim.step(int(n))
    print(time.perf_counter() - w, time.process_time() - c, flush=True)
"""


class Worker:
    def __init__(self, python: str, snaps: str, changes: dict):
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # each build's own installed utube
        self.proc = subprocess.Popen(
            [python, "-c", WORKER, snaps, json.dumps(changes)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            cwd="/",
        )
        assert self.proc.stdout.readline().strip() == "ready"

    def time(self, what: str, steps: int) -> tuple[float, float]:
        """(wall, CPU) seconds of one window."""
        self.proc.stdin.write(f"{what} {steps}\n")
        self.proc.stdin.flush()
        wall, cpu = self.proc.stdout.readline().split()
        return float(wall), float(cpu)

    def state_hash(self) -> str:
        self.proc.stdin.write("hash 0\n")
        self.proc.stdin.flush()
        return self.proc.stdout.readline().strip()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    sys.path.insert(0, HERE)
    import common
    from throughput import paper_snapshots

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--python", action="append", required=True, help="a Python with utube")
    p.add_argument("--label", action="append", default=None, help="a name per --python")
    p.add_argument("--change", default=None, help="JSON scene changes for an extra case")
    p.add_argument("--steps", type=int, default=4000, help="steps per window")
    p.add_argument("--periods", type=int, default=2, help="drive periods of windows")
    p.add_argument("--compressed", type=int, default=20, help="compressed windows")
    p.add_argument("--out", default=None, help="results JSON")
    args = p.parse_args()
    labels = args.label or [f"build {k}" for k in range(len(args.python))]
    paper_snapshots()
    snaps = os.path.join(common.CACHE, "fig2a_snapshots.npz")
    cases = [(lab, py, {}) for lab, py in zip(labels, args.python)]
    if args.change:
        cases.append((f"{labels[-1]}: {args.change}", args.python[-1], json.loads(args.change)))
    workers = [Worker(py, snaps, ch) for _, py, ch in cases]
    n_period = int(round(args.periods * common.PERIOD / common.paper_scene().dt / args.steps))
    times = {w: [[] for _ in cases] for w in ("period", "compressed")}
    for what, count in (("period", n_period), ("compressed", args.compressed)):
        for i in range(count):
            got = [(0.0, 0.0)] * len(workers)
            # Turns alternate (old, new, new, old, ...): a load that grows or falls
            # within a window pair favours neither build.
            for k in range(len(workers)) if i % 2 == 0 else reversed(range(len(workers))):
                got[k] = workers[k].time(what, args.steps)
            for k, t in enumerate(got):
                times[what][k].append(t)
    hashes = [worker.state_hash() for worker in workers]
    for worker in workers:
        worker.close()
    same_work = len(set(hashes[: len(args.python)])) == 1
    print("the builds' period states after the windows:", ", ".join(hashes), end="")
    print(" (the same work)" if same_work else " (NOT the same bits: not the same work)")
    result = {"machine": common.machine(), "steps": args.steps, "same_work": same_work}
    result["cases"] = {}
    for what in times:
        base = np.array(times[what][0])
        for k, (label, _, changes) in enumerate(cases):
            t = np.array(times[what][k])
            row = result["cases"].setdefault(label, {"changes": changes})
            line = f"{label:44s} {what:10s} {len(t):3d} windows of {args.steps} steps:"
            for j, clock in enumerate(("wall", "cpu")):
                q = base[:, j] / t[:, j]  # > 1: faster than the first build
                quart = [float(np.quantile(q, 0.25)), float(np.quantile(q, 0.75))]
                row.setdefault(what, {"windows": len(t)})[clock] = {
                    "median_seconds": float(np.median(t[:, j])),
                    "speed_vs_first_median": float(np.median(q)),
                    "speed_vs_first_quartiles": quart,
                }
                line += (
                    f" {clock} {np.median(t[:, j]):.3f} s, {np.median(q):.3f}x "
                    f"[{quart[0]:.3f}-{quart[1]:.3f}];"
                )
            print(line + f" (speed against {cases[0][0]}: median [quartiles])")
    m = result["machine"]
    print(
        f"date {m['date']} cpu {m['cpu']} family {m['cpu_family']} model {m['cpu_model']} "
        f"stepping {m['cpu_stepping']} clock {m['clock_ghz']:.2f} GHz"
    )
    if args.out:
        common.write_json(args.out, result)


if __name__ == "__main__":
    main()
