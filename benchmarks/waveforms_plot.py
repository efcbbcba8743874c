"""The effective gravity and the tube's motion of each drive waveform, at the paper's
frequency and peak acceleration (docs/model.md, "The drive"):

    python benchmarks/waveforms_plot.py     # writes docs/figures/waveforms.png

The curves are the engine's own g_eff(t) and tube velocity (``engine_config.drive``)."""

from __future__ import annotations

import math
import os

import numpy as np

import utube
from utube.analysis.plotting import _pyplot

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    w = 0.49
    T = 2 * math.pi / w
    t = np.linspace(0, 2 * T, 1001)
    for waveform, style in (("sine", "-"), ("triangular", "--")):
        scene = utube.scenes.paper("fig2a").replace(drive={"waveform": waveform, "Gamma": 1.64})
        d = utube.Simulation(scene, seed=0).engine_config.drive
        label = f"{waveform}: A = {scene.drive.amplitude:.3g} d, Gamma = {scene.drive.Gamma:.3g}"
        ax1.plot(t / T, [d.g_eff(x) for x in t], style, label=label)
        ax2.plot(t / T, [d.tube_velocity(x) for x in t], style, label=waveform)
    ax1.axhline(0, color="0.5", lw=0.5)
    ax1.axhline(-1, color="0.7", lw=0.5, ls=":")
    ax1.set_ylabel(r"$g_{eff}$ / $g$ (tube frame)")
    ax1.set_title(
        r"The drive at $\omega$ = 0.49 / $t_0$, peak acceleration 1.64 g: grains fly "
        r"where $g_{eff} > 0$",
        fontsize=9,
    )
    ax1.legend(fontsize=8)
    ax2.axhline(0, color="0.5", lw=0.5)
    ax2.set_ylabel(r"tube velocity / $\sqrt{g d}$ (lab)")
    ax2.set_xlabel(r"$t$ / $T$")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(HERE, "..", "docs", "figures", "waveforms.png")
    fig.savefig(path, dpi=90)
    print("wrote", os.path.normpath(path))


if __name__ == "__main__":
    main()
