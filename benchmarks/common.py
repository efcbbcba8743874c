"""Shared pieces of the benchmarks: scenes, settled states (cached), timing, machine.

Settled states are cached under benchmarks/.cache/ (not committed; delete it to
start over). Timings are medians with min-max over repeats of the very same work:
each repeat restores the engine state at the start of the window (bit-identical
trajectories), so repeats differ only by the machine's noise.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import time
from dataclasses import dataclass, field

import numpy as np

import utube

HERE = os.path.dirname(os.path.abspath(__file__))
CACHE = os.path.join(HERE, ".cache")
PERIOD = 2 * math.pi / 0.49  # the paper's drive period, t0


# ---- other builds -----------------------------------------------------------------------
def run_in_build(python: str, code: str, args: list[str], env: dict | None = None) -> dict:
    """Run ``code`` with another build's Python (its own installed utube: no PYTHONPATH,
    from /), with the variables of ``env`` set (None: unset), and return the JSON its
    last line of output holds."""
    run_env = dict(os.environ)
    run_env.pop("PYTHONPATH", None)
    for key, value in (env or {}).items():
        if value is None:
            run_env.pop(key, None)
        else:
            run_env[key] = value
    out = subprocess.run(
        [python, "-c", code, *args],
        capture_output=True,
        text=True,
        env=run_env,
        cwd="/",
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---- scenes ----------------------------------------------------------------------------
def paper_scene(**integrator) -> utube.Scene:
    scene = utube.scenes.paper("fig2a")
    return scene.replace(integrator=integrator) if integrator else scene


def wide_box(n: int, **integrator) -> utube.Scene:
    """A closed box as tall as the paper's tube (L_y = 120.5), as wide as it takes for n
    grains to fill it to the paper's fill height L_y/2 (the lattice holds 1.152 grains
    per unit area), with the paper's grains, contact law, walls and drive."""
    fill = 120.5 / 2
    width = n / (fill * 2 / (math.sqrt(3) * 1.001**2)) + 1.0
    base = utube.scenes.paper("fig2a")
    scene = base.replace(
        container={"kind": "box", "L_x": round(width, 2), "L_y": 120.5}, grains={"n": int(n)}
    )
    return scene.replace(integrator=integrator) if integrator else scene


def settled(
    scene: utube.Scene, key: str, max_time: float | None = None, seed: int = 0, threads: int = 1
) -> utube.Simulation:
    """A Simulation of `scene` settled under plain gravity (cached by `key`)."""
    os.makedirs(CACHE, exist_ok=True)
    path = os.path.join(CACHE, f"{key}.npz")
    if os.path.exists(path):
        d = np.load(path)
        sim = utube.Simulation(
            scene, seed=seed, positions=d["pos"], velocities=d["vel"], threads=threads
        )
        sim.step(1)  # forces and list of the state, so that snapshots are complete
        sim.set_time_origin()
        return sim
    sim = utube.Simulation(scene, seed=seed, threads=threads)
    sim.settle(max_time=max_time)
    np.savez(path, pos=np.array(sim.positions), vel=np.array(sim.velocities))
    return settled(scene, key, max_time, seed, threads)


# ---- engine snapshots: the same window, repeated ----------------------------------------
@dataclass
class Snapshot:
    pos: np.ndarray
    vel: np.ndarray
    force: np.ndarray
    ref: np.ndarray
    step: int
    step0: int

    @classmethod
    def take(cls, sim: utube.Simulation) -> Snapshot:
        st = sim.get_state()
        return cls(
            st.positions, st.velocities, st.forces, st.reference_positions, st.step, st.step_origin
        )

    def put(self, sim: utube.Simulation) -> None:
        """Back to this state (the drive as the simulation has it now)."""
        sim.set_state(
            utube.SimState(
                positions=self.pos,
                velocities=self.vel,
                forces=self.force,
                reference_positions=self.ref,
                step=int(self.step),
                step_origin=int(self.step0),
                drive_enabled=sim.drive_enabled,
            )
        )


def advance_to(sim: utube.Simulation, t: float, drive: bool = True) -> None:
    """Step (drive on or off) until the time since the start of shaking reaches t."""
    sim.drive_enabled = drive
    n = int(round((t - sim.t) / sim.dt))
    if n > 0:
        sim.step(n)


@dataclass
class Timing:
    name: str
    n_grains: int
    steps: int
    wall: list = field(default_factory=list)  # seconds per repeat
    cpu: list = field(default_factory=list)
    contacts_per_grain: float = float("nan")
    pairs_per_grain: float = float("nan")
    extra: dict = field(default_factory=dict)

    def rates(self, which="wall"):
        t = np.array(self.wall if which == "wall" else self.cpu)
        return self.n_grains * self.steps / t

    def summary(self) -> dict:
        out = {
            "name": self.name,
            "N": self.n_grains,
            "steps": self.steps,
            "contacts_per_grain": self.contacts_per_grain,
            "pairs_per_grain": self.pairs_per_grain,
            **self.extra,
        }
        for which in ("wall", "cpu"):
            r = self.rates(which)
            ns = 1e9 / r
            out[which] = {
                "rate_median": float(np.median(r)),
                "rate_min": float(r.min()),
                "rate_max": float(r.max()),
                "ns_per_particle_step": float(np.median(ns)),
                "ns_per_particle_step_min": float(ns.min()),
                "ns_per_particle_step_max": float(ns.max()),
                "ns_per_contact": float(np.median(ns) / self.contacts_per_grain),
            }
        return out

    def line(self) -> str:
        s = self.summary()
        w, c = s["wall"], s["cpu"]
        return (
            f"{self.name:34s} N={self.n_grains:7d}  wall {w['rate_median']:.3g} p-steps/s "
            f"[{w['rate_min']:.3g}-{w['rate_max']:.3g}] = {w['ns_per_particle_step']:.2f} ns "
            f"({w['ns_per_contact']:.2f} ns/contact)  cpu {c['rate_median']:.3g} "
            f"[{c['rate_min']:.3g}-{c['rate_max']:.3g}]  contacts/grain "
            f"{self.contacts_per_grain:.2f}"
        )


def contact_stats(sim: utube.Simulation, snap: Snapshot, steps: int, samples: int = 8):
    """Mean contacts and listed pairs per grain over a window (untimed pass)."""
    snap.put(sim)
    chunk = max(1, steps // samples)
    c, p = [], []
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.step(k)
        done += k
        c.append(len(sim.contacts()) / sim.n_grains)
        p.append(sim.diagnostics().neighbour_pairs / sim.n_grains)
    return float(np.mean(c)), float(np.mean(p))


@dataclass
class Window:
    """`steps` steps of `sim` from `snap`, drive on or off."""

    name: str
    sim: utube.Simulation
    snap: Snapshot
    steps: int
    drive: bool = True


def time_windows(windows: list, repeats: int, stats: bool = True) -> list:
    """Time each window `repeats` times (the same trajectory each time), round robin:
    every round times every window once, so that the machine's noise (a shared
    machine) spreads over all of them alike."""
    timings = [Timing(w.name, w.sim.n_grains, w.steps) for w in windows]
    for _ in range(repeats):
        for w, tm in zip(windows, timings):
            w.sim.drive_enabled = w.drive
            w.snap.put(w.sim)
            w0, c0 = time.perf_counter(), time.process_time()
            w.sim.step(w.steps)
            tm.cpu.append(time.process_time() - c0)
            tm.wall.append(time.perf_counter() - w0)
    if stats:
        for w, tm in zip(windows, timings):
            w.sim.drive_enabled = w.drive
            tm.contacts_per_grain, tm.pairs_per_grain = contact_stats(w.sim, w.snap, w.steps)
    return timings


def time_window(
    name: str,
    sim: utube.Simulation,
    snap: Snapshot,
    steps: int,
    repeats: int,
    stats: bool = True,
    drive: bool | None = None,
) -> Timing:
    """Time `steps` steps from `snap`, `repeats` times (the same trajectory each time)."""
    drive = sim.drive_enabled if drive is None else drive
    return time_windows([Window(name, sim, snap, steps, drive)], repeats, stats)[0]


# ---- machine ------------------------------------------------------------------------------
def clock_ghz() -> float:
    """The core's clock now (GHz), from a chain of dependent integer adds (one a cycle on
    every x86 and Arm core), best of five: machines of one kind differ by 3x in it, and
    a figure in cycles per particle-step compares them."""
    return float(utube._core.clock_ghz())


def machine() -> dict:
    info = utube.build_info()
    cpu = info["cpu"]  # as /proc/cpuinfo reports it (utube.buildinfo.cpu_info)
    flags = cpu["flags"]
    if not (cpu["vendor"] or flags):
        isa = "unknown"
    else:
        isa = "avx512" if "avx512f" in flags else ("avx2" if "avx2" in flags else "other")
    try:
        commit = subprocess.run(
            ["git", "-C", HERE, "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        commit = ""
    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cpu": cpu["model_name"] or "unknown",
        "cpu_vendor": cpu["vendor"],
        "cpu_family": cpu["family"],
        "cpu_model": cpu["model"],
        "cpu_stepping": cpu["stepping"],
        "isa": isa,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "utube": utube.__version__,
        "simd": info["simd"],  # the engine's vector path in this process
        "simd_available": info["simd_available"],
        "clock_ghz": clock_ghz(),
        "openmp": bool(utube._core.openmp),
        "commit": commit,
        "load_average": os.getloadavg(),
    }


def write_json(path: str, data) -> None:
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1, default=float)


def machine_line(info: dict) -> str:
    """The header line a benchmark prints: date, CPU (vendor, family, model, stepping,
    clock) and load, from ``machine()``."""
    return (
        f"{info['date']}  {info['cpu']} ({info['cpu_vendor']} family {info['cpu_family']} "
        f"model {info['cpu_model']} stepping {info['cpu_stepping']}, clock "
        f"{info['clock_ghz']:.2f} GHz), load {info['load_average']}"
    )
