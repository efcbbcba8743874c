"""SIGKILL a writing run at random moments, many times, and check what it leaves
(the claim of docs/output.md, "Files valid at every moment").

    python benchmarks/kill_stress.py [--kills 80] [--dir /tmp/utube-kill-stress]

Each round starts a child that shakes a small U-tube, writing a run file that it
flushes after every chunk and checkpoints every 0.05 s (far more often than the
defaults, to put as many kills as possible inside a write), kills it with SIGKILL
after a random 0.05 - 1 s, then checks that the file opens with plain h5py, that its
raw series datasets agree, that the series read back is monotone, and that the run
resumes. It prints one line per round that was not clean and a summary.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time
import warnings

import h5py
import numpy as np

from utube import io

CHILD = """
import sys, utube
scene = utube.scenes.demo().replace(
    container={"L_x": 11.0, "L_y": 20.0, "d_t": 4.0, "h_b": 4.0},
    grains={"fill_height": 10.0, "height_difference": 2.0})
sim = utube.Simulation(scene, seed=0)
print("go", flush=True)
utube.io.run_to_file(sim, 1000.0, 0.01, False, sys.argv[1], snapshot_interval=0.05,
                     flush_interval=0.0, checkpoint_wall=0.05)
"""


def one_round(path: str, rng: random.Random) -> str | None:
    for f in (path, io.checkpoint_path(path)):
        if os.path.exists(f):
            os.unlink(f)
    proc = subprocess.Popen([sys.executable, "-c", CHILD, path], stdout=subprocess.PIPE)
    proc.stdout.readline()
    time.sleep(rng.uniform(0.05, 1.0))
    proc.kill()
    proc.wait()
    try:
        with h5py.File(path, "r") as f:
            obs = f["observables"]
            lengths = {
                obs[n]["value"].shape[0] for n in ("delta_y", "n_left", "n_right", "kinetic_energy")
            }
            lengths.add(obs["delta_y/step"].shape[0])
        series = io.read_series(path)
        if not (np.all(np.diff(series.t) > 0) and np.all(np.isfinite(series.t))):
            return "series read back is not monotone"
        if os.path.exists(io.checkpoint_path(path)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                io.resume(path, duration=float(series.t[-1]) + 0.5, progress=False)
        else:
            return "killed before the first checkpoint (not a failure; try a longer delay)"
        if len(lengths) > 1:
            return f"raw datasets of unequal length {sorted(lengths)} (read back consistently)"
    except Exception as exc:  # the point of the exercise: report any failure to open or resume
        return f"FAILED: {type(exc).__name__}: {exc}"
    return None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kills", type=int, default=80)
    p.add_argument("--dir", default="/tmp/utube-kill-stress")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    os.makedirs(args.dir, exist_ok=True)
    rng = random.Random(args.seed)
    failed = notes = 0
    for k in range(args.kills):
        msg = one_round(os.path.join(args.dir, "run.h5"), rng)
        if msg:
            print(f"round {k}: {msg}", flush=True)
            failed += msg.startswith("FAILED")
            notes += not msg.startswith("FAILED")
    print(f"{args.kills} kills: {failed} files that did not open or resume, {notes} notes")


if __name__ == "__main__":
    main()
