"""Markdown tables from the JSON results of the benchmarks (for BENCHMARKS.md).

python benchmarks/report.py [benchmarks/results]
"""

from __future__ import annotations

import json
import os
import sys


def load(d, name):
    path = os.path.join(d, name)
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        return json.load(fh)


def machine_line(m):
    ids = ""
    if m.get("cpu_family"):
        ids = (
            f"{m.get('cpu_vendor', '')} family {m['cpu_family']} model {m.get('cpu_model', '')} "
            f"stepping {m.get('cpu_stepping', '')}, "
        )
    if m.get("clock_ghz"):
        ids += f"clock {m['clock_ghz']:.2f} GHz (dependent adds), "
    if m.get("simd"):
        ids += f"engine path {m['simd']}, "
    return (
        f"{m['date']}, {m['cpu']} ({m['isa']}, {m['cores']} cores), {ids}commit {m['commit']}, "
        f"load average {m['load_average'][0]:.2f} at start, "
        f"{m.get('load_average_end', [float('nan')])[0]:.2f} at end"
    )


def throughput(r):
    out = [
        f"Machine: {machine_line(r['machine'])}",
        f"Command: `{r['command']}`",
        "",
        "| window | N | steps | particle-steps/s, median [min-max] (wall) | ns/particle-step "
        "[min-max] | cycles/particle-step | contacts/grain | ns/contact | cpu p-steps/s "
        "median [min-max] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ghz = r["machine"].get("clock_ghz", float("nan"))
    for t in r["timings"]:
        w, c = t["wall"], t["cpu"]
        extra = ""
        if "speedup" in t:
            extra = (
                f" (speed-up {t['speedup']:.2f}x, bit-identical: {t['bit_identical_to_1_thread']})"
            )
        out.append(
            f"| {t['name']}{extra} | {t['N']} | {t['steps']} | {w['rate_median']:.3g} "
            f"[{w['rate_min']:.3g}-{w['rate_max']:.3g}] | "
            f"{w['ns_per_particle_step']:.2f} [{w['ns_per_particle_step_min']:.2f}-"
            f"{w['ns_per_particle_step_max']:.2f}] | {w['ns_per_particle_step'] * ghz:.1f} | "
            f"{t['contacts_per_grain']:.2f} | "
            f"{w['ns_per_contact']:.2f} | {c['rate_median']:.3g} "
            f"[{c['rate_min']:.3g}-{c['rate_max']:.3g}] |"
        )
    if "memory" in r:
        m = r["memory"]
        out += [
            "",
            f"Memory, N = {m['N']}: resident-set growth {m['rss_per_grain']:.0f} B/grain "
            f"({m['rss_after_steps'] / 2**20:.1f} MiB after building and 200 steps); the "
            f"engine's buffers {m['engine_bytes_per_grain']:.0f} B/grain; "
            f"{m['list_slots_per_grain']:.2f} list entries (with padding) per grain.",
        ]
    if "parallel" in r:
        p = r["parallel"]
        out += [
            "",
            f"Two independent runs at once: {p['concurrent_rates'][0]:.3g} and "
            f"{p['concurrent_rates'][1]:.3g} p-steps/s, aggregate {p['aggregate_rate']:.3g} "
            f"= {p['speedup']:.2f}x one run alone ({p['single_rate']:.3g}).",
        ]
    return "\n".join(out)


def lammps(r):
    out = [
        f"Machine: {machine_line(r['machine'])}",
        f"Command: `{r['command']}`; deck `{r['deck']}`",
        "",
        "| window | contacts/grain | LAMMPS p-steps/s median [min-max] | LAMMPS pair section "
        "alone | utube median [min-max] | utube / LAMMPS | utube / LAMMPS pair alone |",
        "|---|---|---|---|---|---|---|",
    ]
    for w in r["windows"]:
        out.append(
            f"| {w['window']} | {w['contacts_per_grain']:.2f} | "
            f"{w['lammps_rate_median']:.3g} [{w['lammps_rate_min']:.3g}-"
            f"{w['lammps_rate_max']:.3g}] | {w['lammps_pair_only_rate_median']:.3g} | "
            f"{w['utube_rate_median']:.3g} [{w['utube_rate_min']:.3g}-"
            f"{w['utube_rate_max']:.3g}] | {w['ratio']:.2f} | "
            f"{w['ratio_to_lammps_pair_only']:.2f} |"
        )
    return "\n".join(out)


def lammps_box(r):
    """benchmarks/lammps_box.py: the same-work box deck, per utube path."""
    lm = r["lammps"]
    out = [
        f"Machine: {machine_line(r['machine'])}",
        f"Command: `{r['command']}`; deck `{r['deck']}`; {r['rounds']} rounds",
        "",
        "| code | p-steps/s (wall) median [min-max] | per CPU second | / LAMMPS (wall) | "
        "/ LAMMPS (CPU) | list builds |",
        "|---|---|---|---|---|---|",
        f"| LAMMPS | {lm['rate_median']:.3g} [{lm['rate_min']:.3g}-{lm['rate_max']:.3g}] | "
        f"{lm['rate_cpu_median']:.3g} | 1 | 1 | {lm['neighbour_builds']} |",
    ]
    for q, u in r["utube"].items():
        out.append(
            f"| utube {q} ({u['partner_loads']}) | {u['rate_median']:.3g} [{u['rate_min']:.3g}-"
            f"{u['rate_max']:.3g}] | {u['rate_cpu_median']:.3g} | {u['ratio']:.2f} | "
            f"{u['ratio_cpu']:.2f} | {u['neighbour_builds']} |"
        )
    return "\n".join(out)


PHASES = (
    ("list", "list build (re-sort + list)"),
    ("pairs", "pair forces"),
    ("soft_walls", "soft walls"),
    ("hard_walls", "hard walls"),
    ("update", "integration (update)"),
    ("serial", "serial part of a step"),
    ("call", "step() entry and exit"),
    ("sampling", "the loop's sampling"),
)


def phase_cycles(r):
    """benchmarks/phase_cycles.py: TSC ticks per particle-step by phase, per path."""
    paths = list(r["paths"])
    g = r["tsc_ghz"]
    out = [
        f"Machine: {machine_line(r['machine'])}; TSC {g:.3f} GHz",
        f"Command: `{r['command']}`; {r['rounds']} rounds",
        "",
        "| phase | " + " | ".join(f"{q}: ticks (ns)" for q in paths) + " |",
        "|---|" + "---|" * len(paths),
    ]
    for key, name in PHASES:
        row = [r["paths"][q]["ticks_per_particle_step"][key] for q in paths]
        out.append(f"| {name} | " + " | ".join(f"{x:.2f} ({x / g:.2f})" for x in row) + " |")
    for key, name in (
        ("profiled_coarse", "total (profiling build, CPU time)"),
        ("default_build", "total (default build, CPU time)"),
    ):
        row = [r["paths"][q]["totals_ticks_per_particle_step"][key] for q in paths]
        out.append(f"| **{name}** | " + " | ".join(f"{x:.2f} ({x / g:.2f})" for x in row) + " |")
    return "\n".join(out)


def stability(r):
    out = [
        f"Machine: {machine_line(r['machine'])}",
        f"Command: `{r['command']}`",
        "",
        "| bed | N | dashpot v | m | k_n | gamma | overdamped | documented limit (t0) | "
        "stable up to | first failure |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in r["cases"]:
        out.append(
            f"| {c['bed']} | {c['N']} | {c['dashpot']} | {c['mass']:.3g} | {c['k_n']:g} | "
            f"{c['gamma']:g} | {'yes' if c['overdamped'] else 'no'} | "
            f"{c['documented_limit']:.3g} | "
            f"{c['largest_stable_factor_below_first_failure']}x | "
            f"{c['first_unstable_factor']}x |"
        )
    return "\n".join(out)


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "results")
    for name, fn in (
        ("throughput.json", throughput),
        ("lammps.json", lammps),
        ("lammps_box.json", lammps_box),
        ("phase_cycles.json", phase_cycles),
        ("stability_limit.json", stability),
    ):
        r = load(d, name)
        if r is not None:
            print(f"## {name}\n\n{fn(r)}\n")
    t = os.path.join(d, "tradeoff.md")
    if os.path.exists(t):
        print("## tradeoff.md\n\n" + open(t).read())


if __name__ == "__main__":
    main()
