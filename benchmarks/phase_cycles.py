"""Where the time goes: TSC ticks per particle-step by phase of the time loop, per path.

    python benchmarks/phase_cycles.py --profile-build /tmp/wt-g-prof-pkg [--rounds 3]
        [--t0 50 --t1 200] [--default-build python] [--simd avx512,avx2,scalar]

The window of issue 28: the leveled paper U-tube (fig2a preset) at dt = t_col/50
(integrator.dt_over_tcol = 0.02), settled, shaken from t = 0, timed over t = 50-200 t0
of shaking through Simulation.run (sampled every 1 t0, its default), from one state at
t = 50 (made once on the best path, cached in benchmarks/.cache) on every vector path.

Needs the profiling build (CMake -DUTUBE_PROFILE=ON, cpp/profile.hpp): a folder holding a
utube package whose _core is that build (docs/performance.md, "Where the time goes",
says how to make it). Worker processes, kept alive, run each build: the profiling build
twice, with its coarse counters only (stride 0) and with one pack in 61 sampled for the
split of the sweep, and the default build (--default-build, a folder to put on
PYTHONPATH; default: this checkout's python/) for the same window without counters. Each
round runs every path in each of the three modes, the order reversed every other round;
medians over the rounds are reported.

Phases (per particle-step; TSC ticks, and ns at the TSC's rate):
- list: the neighbour list's rebuilds (the re-sort by cell, and the build of the list
  and the wall candidates);
- pairs, soft walls, update: the fused sweep over the packs, timed whole at every step
  (coarse run), split in the proportions of the sampled packs (fine run) less the ticks
  an empty interval between two fenced reads shows;
- hard walls: the rough walls' collision pass after each drift;
- serial: the serial part of each step (reductions, the runaway check, the drive's
  g_eff);
- call: the rest of step() (its entry pass, the views' check and copies);
- sampling: the rest of Simulation.run (its samples, writers and chunking): the run's
  CPU time (time.thread_time, in ticks at the TSC's rate) less the phases above.
The machine may be shared: an interval the process spent off its core is dropped and
credited with its phase's mean (cpp/profile.hpp), and the totals are CPU time, not wall
time (both are recorded).
Results: printed, and written to benchmarks/results/phase_cycles.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
STRIDE = 61  # one pack in 61 sampled: a prime, so the sampled pack walks over the grains

# Reads "PATH STRIDE" lines (STRIDE -1: no counters, the default build), answers JSON.
WORKER = r"""
import json, sys, time
import numpy as np
import utube
d = np.load(sys.argv[1])
duration = float(sys.argv[2])
scene = utube.scenes.paper("fig2a").replace(integrator={"dt": None, "dt_over_tcol": 0.02})
core = utube._core
prof = bool(getattr(core, "profile", False))
state = utube.SimState(positions=d["pos"], velocities=d["vel"], forces=d["force"],
                       reference_positions=d["ref"], step=int(d["step"]),
                       step_origin=int(d["step0"]), drive_enabled=True)
sims = {}
tsc_ghz = None
if prof:
    t, w = core.tsc(), time.perf_counter()
    time.sleep(0.5)
    tsc_ghz = (core.tsc() - t) / (time.perf_counter() - w) / 1e9
print(json.dumps({"profile": prof, "tsc_ghz": tsc_ghz,
                  "empty": core.tsc_empty_interval() if prof else None}), flush=True)
for line in sys.stdin:
    path, stride = line.split()
    stride = int(stride)
    if path not in sims:  # and a short run first, untimed: the run loop's first call
        sims[path] = utube.Simulation(scene, seed=0, simd=path)
        sims[path].set_state(state)
        sims[path].run(1.0, sample_interval=1.0, progress=False)
    sim = sims[path]
    sim.set_state(state)
    sim._engine.prepare()
    if prof:
        sim._engine.reset_phase_cycles(max(stride, 0))
    b0 = sim.diagnostics().neighbour_builds
    t0, w0, c0 = core.tsc() if prof else 0, time.perf_counter(), time.thread_time()
    sim.run(duration, sample_interval=1.0, progress=False)
    wall, cpu = time.perf_counter() - w0, time.thread_time() - c0
    out = {"wall": wall, "cpu": cpu, "n": sim.n_grains, "steps": sim.step_count - int(d["step"]),
           "builds": sim.diagnostics().neighbour_builds - b0}
    if prof:
        out["ticks"] = core.tsc() - t0
        out["phases"] = sim._engine.phase_cycles()
    out["clock_ghz"] = core.clock_ghz()  # the core's clock just after (dependent adds)
    print(json.dumps(out), flush=True)
"""


class Worker:
    def __init__(self, pythonpath: str, state: str, duration: float):
        env = {**os.environ, "PYTHONPATH": pythonpath, "OMP_NUM_THREADS": "1"}
        env.pop("UTUBE_SIMD", None)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", WORKER, state, repr(duration)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            cwd="/",
        )
        self.info = json.loads(self.proc.stdout.readline())

    def run(self, path: str, stride: int) -> dict:
        self.proc.stdin.write(f"{path} {stride}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def window_state(t0: float) -> str:
    """The settled fig2a bed at dt = t_col/50, shaken to t0 on the best path (cached)."""
    sys.path.insert(0, HERE)
    import common

    path = os.path.join(common.CACHE, f"fig2a_tcol50_t{t0:g}.npz")
    if os.path.exists(path):
        return path
    scene = common.paper_scene(dt=None, dt_over_tcol=0.02)
    sim = common.settled(scene, "fig2a_tcol50")
    common.advance_to(sim, t0)
    st = sim.get_state()
    np.savez(
        path,
        pos=st.positions,
        vel=st.velocities,
        force=st.forces,
        ref=st.reference_positions,
        step=st.step,
        step0=st.step_origin,
    )
    return path


def window_info(t0: float, t1: float) -> dict:
    """The window's description, as the results' JSON records it."""
    return {
        "scene": "fig2a, integrator.dt_over_tcol = 0.02",
        "t0": t0,
        "t1": t1,
        "sample_interval": 1.0,
    }


def per_step(x: float, r: dict) -> float:
    return x / (r["n"] * r["steps"])


def work(v: dict) -> float:
    """A phase's ticks with each interval that the process spent off its core (dropped)
    credited with the mean of the kept ones."""
    return v["sum"] + (v["dropped_n"] * v["sum"] / v["n"] if v["n"] else 0.0)


COARSE = ("pre", "entry", "list_sort", "list_build", "sweep", "hard_walls", "serial", "post")


def summarise(coarse: list, fine: list, plain: list, tsc_ghz: float, empty: float) -> dict:
    """Median ticks per particle-step of each phase (coarse runs), the sweep split in the
    fine runs' proportions, the loop's sampling as the rest of the run's CPU time, and
    the totals of the three modes (CPU time, in ticks)."""

    def med(rows, f):
        return float(np.median([f(r) for r in rows]))

    def c(*names):
        return lambda r: per_step(sum(work(r["phases"]["coarse"][k]) for k in names), r)

    def cpu(r):
        return r["cpu"] * tsc_ghz * 1e9

    fracs = []
    for r in fine:
        f = r["phases"]["fine"]
        # per sampled pack: each phase's mean kept interval, less an empty interval's
        # ticks, times its intervals (kept and dropped) per pack
        net = {
            k: max(v["sum"] / max(v["n"], 1) - empty, 0.0) * (v["n"] + v["dropped_n"])
            for k, v in f.items()
        }
        total = sum(net.values())
        fracs.append({k: v / total for k, v in net.items()})
    frac = {k: float(np.median([x[k] for x in fracs])) for k in fracs[0]}
    norm = sum(frac.values())
    frac = {k: v / norm for k, v in frac.items()}
    sweep = med(coarse, c("sweep"))
    # The portable path of builds since issue 28 updates a range after its pairs
    # (integrator.hpp, update_range), timed whole as the coarse "update" inside the
    # sweep: the sampled grains' phases then split the rest of the sweep.
    update = None
    if coarse[0]["phases"]["coarse"].get("update", {}).get("n", 0):
        update = med(coarse, c("update"))
        rest = sum(v for k, v in frac.items() if k != "update")
        frac = {k: (0.0 if k == "update" else v / rest) for k, v in frac.items()}
    pair_sweep = sweep - update if update is not None else sweep
    phases = {
        "list": med(coarse, c("list_sort", "list_build")),
        "list_sort": med(coarse, c("list_sort")),
        "list_build": med(coarse, c("list_build")),
        "pairs": pair_sweep * (frac["pairs_out"] + frac["pairs_in"]),
        "pairs_out": pair_sweep * frac["pairs_out"],
        "pairs_in": pair_sweep * frac["pairs_in"],
        "soft_walls": pair_sweep * frac["soft_walls"],
        "update": update if update is not None else sweep * frac["update"],
        "sweep": sweep,
        "hard_walls": med(coarse, c("hard_walls")),
        "serial": med(coarse, c("serial")),
        "call": med(coarse, c("pre", "entry", "post")),
        "sampling": med(coarse, lambda r: per_step(cpu(r), r) - c(*COARSE)(r)),
    }
    dropped = med(
        coarse,
        lambda r: (
            sum(r["phases"]["coarse"][k]["dropped_n"] for k in COARSE)
            / sum(
                r["phases"]["coarse"][k]["n"] + r["phases"]["coarse"][k]["dropped_n"]
                for k in COARSE
            )
        ),
    )
    totals = {
        "profiled_coarse": med(coarse, lambda r: per_step(cpu(r), r)),
        "profiled_fine": med(fine, lambda r: per_step(cpu(r), r)),
        "default_build": med(plain, lambda r: per_step(cpu(r), r)),
        "profiled_coarse_wall": med(coarse, lambda r: per_step(r["wall"] * tsc_ghz * 1e9, r)),
        "default_build_wall": med(plain, lambda r: per_step(r["wall"] * tsc_ghz * 1e9, r)),
    }
    r0 = coarse[0]
    clock = max(r["clock_ghz"] for r in coarse + fine + plain)
    return {
        "core_clock_ghz": clock,
        "core_cycles_per_particle_step": {k: v / tsc_ghz * clock for k, v in phases.items()},
        "ticks_per_particle_step": phases,
        "sweep_fractions": frac,
        "totals_ticks_per_particle_step": totals,
        "default_build_rate_median_cpu": med(plain, lambda r: r["n"] * r["steps"] / r["cpu"]),
        "default_build_rate_median_wall": med(plain, lambda r: r["n"] * r["steps"] / r["wall"]),
        "cpu_share_median": med(coarse + fine + plain, lambda r: r["cpu"] / r["wall"]),
        "dropped_interval_fraction": dropped,
        "samples_per_fine_run": int(np.median([r["phases"]["samples"] for r in fine])),
        "neighbour_builds": int(np.median([r["builds"] for r in coarse])),  # per window
        "N": r0["n"],
        "steps": r0["steps"],
        "coarse_runs": [r["phases"] for r in coarse],
        "fine_runs": [r["phases"] for r in fine],
        "plain_runs": [{k: r[k] for k in ("wall", "cpu")} for r in plain],
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile-build", required=True, help="folder holding the profiling utube")
    p.add_argument("--default-build", default=os.path.join(ROOT, "python"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--t0", type=float, default=50.0)
    p.add_argument("--t1", type=float, default=200.0)
    p.add_argument("--simd", default=None, help="comma-separated paths (default: all available)")
    p.add_argument("--out", default=os.path.join(HERE, "results", "phase_cycles.json"))
    args = p.parse_args(argv)
    sys.path.insert(0, HERE)
    import common

    info = common.machine()
    paths = args.simd.split(",") if args.simd else info["simd_available"]
    print(common.machine_line(info), flush=True)
    state = window_state(args.t0)
    duration = args.t1 - args.t0
    prof = Worker(os.path.abspath(args.profile_build), state, duration)
    plain = Worker(os.path.abspath(args.default_build), state, duration)
    if not prof.info["profile"]:
        raise SystemExit(f"{args.profile_build}: its utube is not a profiling build")
    if plain.info["profile"]:
        raise SystemExit(f"{args.default_build}: its utube is a profiling build")
    tsc_ghz, empty = prof.info["tsc_ghz"], prof.info["empty"]
    print(f"TSC {tsc_ghz:.4f} GHz, empty fenced interval {empty:.0f} ticks", flush=True)
    runs = {q: {"coarse": [], "fine": [], "plain": []} for q in paths}
    modes = [("coarse", prof, 0), ("fine", prof, STRIDE), ("plain", plain, -1)]
    for r in range(args.rounds):
        order = [(q, m) for q in paths for m in modes]
        if r % 2:
            order.reverse()
        for q, (mode, worker, stride) in order:
            out = worker.run(q, stride)
            runs[q][mode].append(out)
            print(
                f"round {r + 1} {q:7s} {mode:6s} {out['n'] * out['steps'] / out['cpu']:.3g} "
                f"particle-steps per CPU second ({out['cpu'] / out['wall']:.0%} of a core)",
                flush=True,
            )
    prof.close()
    plain.close()
    results = {
        "machine": info,
        "command": " ".join(["python", "benchmarks/phase_cycles.py", *sys.argv[1:]]),
        "window": window_info(args.t0, args.t1),
        "rounds": args.rounds,
        "stride": STRIDE,
        "tsc_ghz": tsc_ghz,
        "empty_fenced_interval_ticks": empty,
        "paths": {},
    }
    for q in paths:
        s = summarise(runs[q]["coarse"], runs[q]["fine"], runs[q]["plain"], tsc_ghz, empty)
        results["paths"][q] = s
        t = s["ticks_per_particle_step"]
        tot = s["totals_ticks_per_particle_step"]
        print(
            f"{q}: "
            + ", ".join(
                f"{k} {t[k]:.2f}"
                for k in (
                    "list",
                    "pairs",
                    "soft_walls",
                    "update",
                    "hard_walls",
                    "serial",
                    "call",
                    "sampling",
                )
            )
            + f"; total {tot['profiled_coarse']:.2f} (fine run {tot['profiled_fine']:.2f}, "
            f"default build {tot['default_build']:.2f}) ticks/particle-step",
            flush=True,
        )
    results["machine"]["load_average_end"] = os.getloadavg()
    common.write_json(args.out, results)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
