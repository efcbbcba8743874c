"""Why the wider arm rises, in fields (issue 27, 2 d); docs/arms_fields.md): the
phase-averaged granular temperature and pressure in each arm of the paper's U-tube
(fig2a, leveled start, dt = t_col/25 with the predicted dashpot velocity, as
docs/campaign/arms.toml), plumb and symmetric, and with arms of 8.5 d (left) and 13.5 d
(right) of the same outer width and partition.

Each run settles, shakes for ``--duration`` t0, and samples the coarse-grained fields
(``utube.analysis.fields``: Gaussian of w = 1 d cut at 3 w on a grid of 1 d) every
``--interval`` t0 over the last ``--window`` t0, into ``--bins`` bins of the drive's
phase, in ``--blocks`` consecutive blocks (one FieldWriter each). Kept per run, in
benchmarks/.cache/arms_fields/: each arm's fields averaged across its width, away from
its walls by ``--margin`` d (rows of the grid's y), per block and phase bin, and the run's
series (Delta y of the centres of mass and dy_surface). The summary (the numbers at the
bend's height, h_b + 2 to h_b + 4 in each arm; the weight of each arm's bed above it;
the hydrostatic check) goes to benchmarks/results/arms_fields.json, the figure to
docs/figures/arms_fields.png.

    nice -n 5 python benchmarks/arms_fields.py --workers 2   # 4 runs of 4000 t0: ~10 core-min
    python benchmarks/arms_fields.py --replot                   # the report from the cache
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from multiprocessing import Pool

import numpy as np

import utube
from utube.analysis import fields
from utube.fill import arm_ranges

HERE = os.path.dirname(os.path.abspath(__file__))
CACHE = os.path.join(HERE, ".cache", "arms_fields")
SETTINGS = {
    "symmetric": None,
    "arms_8p5_13p5": {"d_left": 8.5, "d_right": 13.5},
}
LABELS = {"symmetric": "plumb, arms 11 | 11 d", "arms_8p5_13p5": "arms 8.5 | 13.5 d"}
Q = {name: k for k, name in enumerate(fields.QUANTITIES)}
BEND = (2.0, 4.0)  # the bend's band: h_b + 2 to h_b + 4 (d)


def scene_for(setting: str):
    scene = utube.scenes.paper("fig2a").replace(
        integrator={"dt_over_tcol": 0.04, "dashpot_velocity": "predicted"}
    )
    if SETTINGS[setting]:
        scene = scene.replace(container=SETTINGS[setting])
    return scene


def cpu() -> str:
    info = {}
    try:
        for line in open("/proc/cpuinfo"):
            if ":" in line:
                k, v = (s.strip() for s in line.split(":", 1))
                info.setdefault(k, v)
    except OSError:
        return platform.processor() or "?"
    return (
        f"{info.get('model name', '?')} (family {info.get('cpu family', '?')}, model "
        f"{info.get('model', '?')}, stepping {info.get('stepping', '?')})"
    )


def arm_columns(run: dict, arms, margin: float) -> list[np.ndarray]:
    """The grid's columns inside each arm, ``margin`` d away from its walls."""
    x0l, x1l, x0r, x1r, _ = arms
    x = run["x"]
    return [
        np.flatnonzero((x >= a + margin - 1e-9) & (x <= b - margin + 1e-9))
        for a, b in ((x0l, x1l), (x0r, x1r))
    ]


def one_run(job: dict) -> str:
    """Run one (setting, seed) and write its cache file; returns the file's path."""
    setting, seed = job["setting"], job["seed"]
    cpu0 = time.process_time()
    scene = scene_for(setting)
    sim = utube.Simulation(scene, seed=seed)
    sim.threads = 1
    sim.settle()
    arms = arm_ranges(scene)
    grid = fields.Grid.over(sim, spacing=1.0)
    kernel = fields.Kernel("gaussian", job["width"])
    series = [sim.run(job["duration"] - job["window"], sample_interval=10.0, progress=False)]
    span = job["window"] / job["blocks"]
    blocks, counts, seconds = [], [], 0.0
    for _ in range(job["blocks"]):
        w = fields.FieldWriter(grid, kernel, phase_bins=job["bins"])
        series.append(sim.run(span, sample_interval=job["interval"], progress=False, writers=[w]))
        blocks.append(w.phase_average.values.astype(np.float32))  # (bins, 11, ny, nx)
        counts.append(w.phase_average.samples)
        seconds += w.seconds
    t = np.concatenate([s.t for s in series])
    dy = np.concatenate([s.dy for s in series])
    dys = np.concatenate([s.dy_surface for s in series])
    nl = np.concatenate([s.n_left for s in series])
    nr = np.concatenate([s.n_right for s in series])
    path = os.path.join(CACHE, f"{setting}_s{seed}.npz")
    np.savez_compressed(
        path,
        values=np.array(blocks),  # (blocks, bins, 11, ny, nx): each block's phase average
        x=grid.x,
        counts=np.array(counts),
        y=grid.y,
        arms=np.array(arms),
        t=t,
        dy=dy,
        dy_surface=dys,
        n_left=nl,
        n_right=nr,
        cpu_seconds=time.process_time() - cpu0,
        field_seconds=seconds,
        n_grains=sim.n_grains,
        simd=sim.simd,
        job=json.dumps(job),
    )
    return path


# ---- the report --------------------------------------------------------------------------
def derived(raw: np.ndarray) -> dict:
    """Temperature, pressure and stresses from averaged raw quantities (..., 11, ny)."""

    def q(name):
        return raw[..., Q[name], :]

    kxx, kyy = q("kinetic_stress_xx"), q("kinetic_stress_yy")
    cxx, cyy = q("contact_stress_xx"), q("contact_stress_yy")
    with np.errstate(invalid="ignore", divide="ignore"):
        temp = -(kxx + kyy) / (2 * q("number_density"))
    return {
        "density": q("density"),
        "temperature": temp,
        "pressure": -(kxx + kyy + cxx + cyy) / 2,
        "kinetic_pressure": -(kxx + kyy) / 2,
        "p_yy": -(kyy + cyy),
        "p_xx": -(kxx + cxx),
    }


def load(setting: str, seed: int) -> dict:
    z = np.load(os.path.join(CACHE, f"{setting}_s{seed}.npz"))
    return {k: z[k] for k in z.files}


def weight_above(rho: np.ndarray, y: np.ndarray, y_b: float) -> np.ndarray:
    """int_{y_b}^{top} rho g dy (g = 1) along the last axis, rows 1 d apart (trapezoid,
    the band's edge interpolated)."""
    fine = np.linspace(y_b, y[-1], int(round((y[-1] - y_b) * 20)) + 1)
    out = np.apply_along_axis(lambda r: np.trapezoid(np.interp(fine, y, r), fine), -1, rho)
    return out


def run_numbers(run: dict, margin: float) -> dict:
    """One run's numbers: per arm (narrow/left first) at the bend and profiles, the
    fields averaged across each arm ``margin`` d away from its walls."""
    cols = arm_columns(run, run["arms"], margin)
    vals = np.nan_to_num(run["values"].astype(float))  # empty bins: no weight below
    prof = np.stack([vals[..., c].mean(axis=-1) for c in cols], axis=1)
    counts, y = run["counts"], run["y"]
    h_b = float(run["arms"][4])
    band = (y >= h_b + BEND[0]) & (y <= h_b + BEND[1])
    y_b = h_b + 0.5 * (BEND[0] + BEND[1])
    wts = counts[:, None, :, None, None].astype(float)  # blocks, arm, bins
    # time average: raw quantities weighted by samples over blocks and bins
    mean = (prof * wts).sum(axis=(0, 2)) / wts.sum(axis=(0, 2))  # (arm, 11, ny)
    by_bin = (prof * wts).sum(axis=0) / wts.sum(axis=0)  # (arm, bins, 11, ny)
    by_block = (prof * wts).sum(axis=2) / wts.sum(axis=2)  # (blocks, arm, 11, ny)
    out = {"y": y, "h_b": h_b, "y_b": y_b}
    out["profile"] = derived(mean)
    out["bend"] = {
        k: v[..., 0] for k, v in derived(mean[..., band].mean(-1, keepdims=True)).items()
    }
    out["bend_by_bin"] = {
        k: v[..., 0] for k, v in derived(by_bin[..., band].mean(-1, keepdims=True)).items()
    }
    out["bend_by_block"] = {
        k: v[..., 0] for k, v in derived(by_block[..., band].mean(-1, keepdims=True)).items()
    }
    out["weight"] = weight_above(mean[:, Q["density"], :], y, y_b)  # (arm,)
    # along the bottom channel: the rows margin d clear of its floor and of the
    # partition's underside, every column margin d clear of the outer walls
    x = run["x"]
    rows = (y >= margin - 1e-9) & (y <= h_b - margin + 1e-9)
    xs = (x >= margin - 1e-9) & (x <= x[-1] + x[0] - margin + 1e-9)
    time_mean = (vals * counts[:, :, None, None, None]).sum(axis=(0, 1)) / counts.sum()
    out["x"] = x[xs]
    # the mass flux along the channel under the partition, by phase (m0/(d t0))
    x0, x1 = run["arms"][1], run["arms"][2]
    mid = (x >= x0 - 1e-9) & (x <= x1 + 1e-9)
    cnt = counts.sum(axis=0)[:, None, None]
    bins_mean = (vals * counts[:, :, None, None, None]).sum(axis=0) / np.maximum(cnt, 1)[..., None]
    out["channel_jx_by_bin"] = bins_mean[:, Q["momentum_x"]][:, rows][:, :, mid].mean(axis=(1, 2))
    # the channel below each arm (the arm's columns, the channel's rows)
    out["foot"] = {
        k: v[..., 0] for k, v in derived(mean[..., rows].mean(-1, keepdims=True)).items()
    }
    out["foot_by_bin"] = {
        k: v[..., 0] for k, v in derived(by_bin[..., rows].mean(-1, keepdims=True)).items()
    }
    out["channel"] = derived(time_mean[:, rows][:, :, xs].mean(axis=1))  # (nx,)
    out["weight_by_block"] = weight_above(by_block[:, :, Q["density"], :], y, y_b)
    window = run["t"] >= run["t"][-1] - json.loads(str(run["job"]))["window"]
    # signed towards the right arm (the wider one): right minus left
    out["dy_cm"] = float(-run["dy"][window].mean())
    out["dy_surface"] = float(-np.nanmean(run["dy_surface"][window]))
    excess = run["n_right"] - run["n_left"]  # grains moved into the right arm since t = 0
    out["moved"] = float((excess[window] - excess[0]).mean() / 2)
    return out


def mean_err(values) -> tuple[float, float]:
    """Mean over seeds and its standard error (for 2 seeds: half their difference)."""
    a = np.asarray(values, dtype=float)
    if len(a) < 2:
        return float(a.mean()), math.nan
    return float(a.mean()), float(a.std(ddof=1) / math.sqrt(len(a)))


def summary(runs: dict, seeds: list[int], margin: float) -> dict:
    res = {}
    for setting in SETTINGS:
        nums = [run_numbers(runs[setting, s], margin) for s in seeds]
        r = {"seeds": seeds, "h_b": nums[0]["h_b"], "y_bend": nums[0]["y_b"]}
        for arm, name in enumerate(("left", "right")):
            a = {}
            for key in ("temperature", "pressure", "kinetic_pressure", "p_yy", "p_xx", "density"):
                a[key] = mean_err([n["bend"][key][arm] for n in nums])
                bins = np.array([n["bend_by_bin"][key][arm] for n in nums])  # seeds, bins
                a[key + "_by_bin"] = [mean_err(bins[:, k]) for k in range(bins.shape[1])]
            for key in ("temperature", "pressure", "p_xx", "p_yy"):
                a["channel_" + key] = mean_err([n["foot"][key][arm] for n in nums])
            a["weight_above"] = mean_err([n["weight"][arm] for n in nums])
            a["wall_excess"] = mean_err([n["bend"]["p_yy"][arm] - n["weight"][arm] for n in nums])
            r[name] = a
        # differences, left (narrow) minus right (wide), per seed
        for key in ("temperature", "pressure", "p_yy", "p_xx"):
            r["d_" + key] = mean_err([n["bend"][key][0] - n["bend"][key][1] for n in nums])
            blocks = np.concatenate(
                [n["bend_by_block"][key][:, 0] - n["bend_by_block"][key][:, 1] for n in nums]
            )
            r["d_" + key + "_blocks"] = mean_err(blocks)
        r["d_channel_p_xx"] = mean_err([n["foot"]["p_xx"][0] - n["foot"]["p_xx"][1] for n in nums])
        r["d_channel_p_xx_by_bin"] = [
            mean_err(
                [n["foot_by_bin"]["p_xx"][0][k] - n["foot_by_bin"]["p_xx"][1][k] for n in nums]
            )
            for k in range(len(nums[0]["foot_by_bin"]["p_xx"][0]))
        ]
        jx = np.array([n["channel_jx_by_bin"] for n in nums])
        r["channel_jx_by_bin"] = [mean_err(jx[:, k]) for k in range(jx.shape[1])]
        r["d_weight"] = mean_err([n["weight"][1] - n["weight"][0] for n in nums])
        r["dy_cm"] = mean_err([n["dy_cm"] for n in nums])
        r["dy_surface"] = mean_err([n["dy_surface"] for n in nums])
        r["moved"] = mean_err([n["moved"] for n in nums])
        rho = [
            np.mean([n["bend"]["density"][0], n["bend"]["density"][1]]) for n in nums
        ]  # the bed's density at the bend, both arms
        r["rho_bend"] = mean_err(rho)
        r["rho_g_dh"] = mean_err([rh * n["dy_surface"] for rh, n in zip(rho, nums)])
        r["per_seed"] = [
            {
                "seed": s,
                "T": [float(v) for v in n["bend"]["temperature"]],
                "p": [float(v) for v in n["bend"]["pressure"]],
                "p_yy": [float(v) for v in n["bend"]["p_yy"]],
                "weight_above": [float(v) for v in n["weight"]],
                "dy_cm": n["dy_cm"],
                "dy_surface": n["dy_surface"],
            }
            for s, n in zip(seeds, nums)
        ]
        res[setting] = r
    return res


def figure(runs: dict, seeds: list[int], margin: float, path: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 4, figsize=(19, 8.5), constrained_layout=True)
    styles = {"symmetric": ("0.45", "0.1"), "arms_8p5_13p5": ("tab:red", "tab:blue")}
    for setting in SETTINGS:
        nums = [run_numbers(runs[setting, s], margin) for s in seeds]
        y = nums[0]["y"]
        c_l, c_r = styles[setting]
        for arm, (color, side) in enumerate(((c_l, "left"), (c_r, "right"))):
            if setting == "symmetric":
                lab = f"symmetric, {side} arm (11 d)"
                ls = "--" if arm == 0 else ":"
            else:
                lab = f"8.5 | 13.5: {'narrow (8.5 d)' if arm == 0 else 'wide (13.5 d)'}"
                ls = "-"
            for j, key in enumerate(("temperature", "pressure")):
                vals = np.array([n["profile"][key][arm] for n in nums])
                m = vals.mean(0)
                ax[0, j].plot(m, y, ls=ls, color=color, label=lab)
                ax[0, j].fill_betweenx(y, vals.min(0), vals.max(0), color=color, alpha=0.2, lw=0)
            for j, key in ((0, "temperature"), (1, "pressure")):
                b = np.array([n["bend_by_bin"][key][arm] for n in nums])  # seeds, bins
                ph = (np.arange(b.shape[1]) + 0.5) / b.shape[1] * 360
                ax[1, j].errorbar(
                    ph + (arm - 0.5) * 6 + (setting == "symmetric") * 3,
                    b.mean(0),
                    yerr=np.abs(b[0] - b[-1]) / 2 if len(b) > 1 else None,
                    fmt="o" + ls if ls != ":" else "s:",
                    color=color,
                    ms=4,
                    capsize=2,
                    label=lab,
                )
            # the weight above each height against p_yy: the walls' share
            dens = np.array([n["profile"]["density"][arm] for n in nums]).mean(0)
            w = np.array([weight_above(dens, y, yy) if yy < y[-1] else 0.0 for yy in y])
            pyy = np.array([n["profile"]["p_yy"][arm] for n in nums]).mean(0)
            ax[0, 2].plot(pyy, y, ls=ls, color=color, label=f"{lab}: P_yy")
            ax[0, 2].plot(w, y, ls=ls, color=color, lw=3.0, alpha=0.3)
            ax[1, 2].plot(dens, y, ls=ls, color=color, label=lab)
        # the channel: one curve per setting (drawn once, with the left arm's colour)
        x = nums[0]["x"]
        for j, key in ((0, "p_xx"), (1, "temperature")):
            vals = np.array([n["channel"][key] for n in nums])
            color = c_r if setting == "symmetric" else "tab:purple"
            lab = LABELS[setting]
            ax[j, 3].plot(
                x, vals.mean(0), color=color, ls="--" if setting == "symmetric" else "-", label=lab
            )
            ax[j, 3].fill_between(x, vals.min(0), vals.max(0), color=color, alpha=0.2, lw=0)
    for j in (0, 1):
        for xv in (8.5, 35.7 - 13.5):
            ax[j, 3].axvline(xv, color="tab:purple", lw=0.6, ls=":")
        for xv in (11.0, 35.7 - 11.0):
            ax[j, 3].axvline(xv, color="0.3", lw=0.6, ls=":")
        ax[j, 3].set_xlabel("x along the channel (d); dotted: the partition's ends")
        ax[j, 3].legend(fontsize=8)
    ax[0, 3].set_ylabel("P_xx = -sigma_xx in the channel (m0 g/d)")
    ax[1, 3].set_ylabel("T in the channel (m0 g d)")
    ax[0, 3].set_title(f"P_xx along the channel ({margin:g} d from its walls)")
    ax[1, 3].set_title("temperature along the channel")
    h_b = run_numbers(runs["symmetric", seeds[0]], margin)["h_b"]
    for a in list(ax[0, :3]) + [ax[1, 2]]:
        a.axhspan(h_b + BEND[0], h_b + BEND[1], color="gold", alpha=0.3, lw=0)
        a.axhline(h_b, color="k", lw=0.6)
        a.set_ylabel("height y (d)")
        a.set_ylim(0, 75)
    ax[0, 0].set_xlabel("granular temperature T (m0 g d)")
    ax[0, 1].set_xlabel("pressure p = -tr(sigma)/2 (m0 g/d)")
    ax[0, 2].set_xlabel("P_yy = -sigma_yy (thin) and the weight above, int rho g dy (pale)")
    ax[1, 2].set_xlabel("density rho (m0/d^2)")
    ax[0, 0].set_title("T along the arms (time average; band: seeds' range)")
    ax[0, 1].set_title("p along the arms (channel below the black line)")
    ax[0, 2].set_title("P_yy against the bed's weight above (m0 g/d)")
    ax[1, 2].set_title("density along the arms")
    for j, key in ((0, "T"), (1, "p")):
        ax[1, j].set_xlabel("drive phase omega t mod 360 (degrees; tube at -A sin)")
        ax[1, j].set_ylabel(f"{key} at the bend (h_b + 2 to h_b + 4)")
        ax[1, j].set_xticks(range(0, 361, 45))
        ax[1, j].set_title(f"{key} at the bend by phase (bars: seeds' spread / 2)")
    ax[0, 0].legend(fontsize=8, loc="upper right")
    ax[1, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=100)


def fmt(me, nd=2) -> str:
    return f"{me[0]:.{nd}f} +- {me[1]:.{nd}f}"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=4000.0, help="t0 of shaking per run")
    p.add_argument("--window", type=float, default=1000.0, help="last t0 with fields")
    p.add_argument("--blocks", type=int, default=4)
    p.add_argument("--interval", type=float, default=0.4, help="t0 between field samples")
    p.add_argument("--bins", type=int, default=8)
    p.add_argument("--width", type=float, default=1.0, help="Gaussian kernel's w (d)")
    p.add_argument("--margin", type=float, default=2.0, help="d away from the arms' walls")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--replot", action="store_true", help="the report from the cache only")
    p.add_argument("-o", "--output", default=os.path.join(HERE, "results", "arms_fields.json"))
    p.add_argument(
        "--figure", default=os.path.join(HERE, "..", "docs", "figures", "arms_fields.png")
    )
    args = p.parse_args()
    os.makedirs(CACHE, exist_ok=True)
    jobs = [
        {
            "setting": s,
            "seed": seed,
            "duration": args.duration,
            "window": args.window,
            "blocks": args.blocks,
            "interval": args.interval,
            "bins": args.bins,
            "width": args.width,
        }
        for seed in args.seeds
        for s in SETTINGS
    ]
    if not args.replot:
        wall = time.perf_counter()
        with Pool(args.workers) as pool:
            for path in pool.imap_unordered(one_run, jobs):
                print(f"wrote {path} ({time.perf_counter() - wall:.0f} s)", flush=True)
    runs = {(j["setting"], j["seed"]): load(j["setting"], j["seed"]) for j in jobs}
    job = json.loads(str(runs[jobs[0]["setting"], jobs[0]["seed"]]["job"]))
    res = summary(runs, args.seeds, args.margin)
    cpu_s = sum(float(r["cpu_seconds"]) for r in runs.values())
    field_s = sum(float(r["field_seconds"]) for r in runs.values())
    res["protocol"] = {
        **{k: job[k] for k in ("duration", "window", "blocks", "interval", "bins", "width")},
        "margin": args.margin,
        "kernel": "gaussian, cut at 3 w",
        "grid": "1 d",
        "bend_band": f"h_b + {BEND[0]:g} to h_b + {BEND[1]:g}",
        "cpu": cpu(),
        "simd": str(runs[jobs[0]["setting"], jobs[0]["seed"]]["simd"]),
        "cpu_seconds_total": cpu_s,
        "field_seconds_total": field_s,
        "utube": utube.__version__,
    }
    with open(args.output, "w") as f:
        json.dump(res, f, indent=1)
    for setting in SETTINGS:
        r = res[setting]
        print(f"== {setting} ({len(args.seeds)} seeds), bend y = {r['y_bend']:g} d")
        for arm in ("left", "right"):
            a = r[arm]
            print(
                f"  {arm:5s}: T {fmt(a['temperature'], 4)}  p {fmt(a['pressure'])}  "
                f"P_yy {fmt(a['p_yy'])}  P_xx {fmt(a['p_xx'])}  W above {fmt(a['weight_above'])}"
                f"  P_yy - W {fmt(a['wall_excess'])}  rho {fmt(a['density'], 3)}"
            )
            print(
                f"         channel below it: T {fmt(a['channel_temperature'], 3)}  "
                f"p {fmt(a['channel_pressure'])}  P_xx {fmt(a['channel_p_xx'])}  "
                f"P_yy {fmt(a['channel_p_yy'])}"
            )
        print(
            f"  left - right: dT {fmt(r['d_temperature'], 4)} (blocks {fmt(r['d_temperature_blocks'], 4)})"
            f"  dp {fmt(r['d_pressure'])} (blocks {fmt(r['d_pressure_blocks'])})"
            f"  dP_yy {fmt(r['d_p_yy'])}  dP_xx {fmt(r['d_p_xx'])}"
            f"  channel dP_xx {fmt(r['d_channel_p_xx'])}"
        )
        print(
            "  channel j_x under the partition by phase bin: "
            + ", ".join(f"{m:.3f}+-{e:.3f}" for m, e in r["channel_jx_by_bin"])
        )
        print(
            "  channel dP_xx by phase bin: "
            + ", ".join(f"{m:.1f}+-{e:.1f}" for m, e in r["d_channel_p_xx_by_bin"])
        )
        print(
            f"  right - left: dy_cm {fmt(r['dy_cm'])}  dy_surface {fmt(r['dy_surface'])}  "
            f"W_r - W_l {fmt(r['d_weight'])}  rho_bend g dh {fmt(r['rho_g_dh'])}  "
            f"grains moved {fmt(r['moved'], 1)}"
        )
    print(f"CPU {cpu_s:.0f} s in all ({field_s:.0f} s coarse-graining); {cpu()}")
    title = (
        f"fig2a U-tube, leveled, dt = t_col/25 (predicted dashpot velocity): plumb symmetric "
        f"and arms 8.5 | 13.5 d; seeds {args.seeds}\nfields over t = "
        f"{job['duration'] - job['window']:g}-{job['duration']:g} t0, every {job['interval']:g}"
        f" t0, {job['bins']} phase bins; Gaussian w = {job['width']:g} d, grid 1 d; "
        f"across each arm {args.margin:g} d from its walls"
    )
    figure(runs, args.seeds, args.margin, args.figure, title)
    print(f"wrote {args.output} and {args.figure}")


if __name__ == "__main__":
    main()
