"""The highest grain in a short trial of the paper's U-tube shaken at low frequency: what
docs/campaign/air_tall.toml chose its height from.

    python benchmarks/tall_tube_trial.py [L_y] [seeds] [duration]

The paper's tube (fig2a) open at the top, filled to the paper's 60.25 d whatever its
height, shaken at w = 0.25 / t0 and Gamma = 1.64 (amplitude 26 d), dry, leveled, at
dt = t_col/25: per seed the highest grain centre over the run, sampled every 0.05 t0.
Measured 2026-12-24 on an AMD EPYC family 26 model 2 stepping 1 (Zen 5, AVX-512 path),
L_y = 400, 3 seeds x 500 t0: 122.2, 140.9 and 179.5 d (a single run each: its bits, and
so its maximum, depend on the CPU's vector path).
"""

import sys

import utube


def main(L_y=400.0, seeds=3, duration=500.0):
    base = utube.scenes.paper("fig2a")
    scene = base.replace(
        container={"L_y": L_y, "lid": False},
        grains={"fill_height": base.container.L_y / 2},
        drive={"omega": 0.25, "Gamma": 1.64},
        integrator={"dt_over_tcol": 0.04, "dashpot_velocity": "predicted"},
    )
    every = int(round(0.05 / scene.dt))
    print(f"L_y = {L_y:g} d, drive amplitude {scene.drive.amplitude:.2f} d, dt = {scene.dt:g} t0")
    for seed in range(seeds):
        sim = utube.Simulation(scene, seed=seed)
        sim.settle()
        top, t_top = -1.0, 0.0
        while sim.t < duration:
            sim.step(every)
            y = float(sim.positions[:, 1].max())
            if y > top:
                top, t_top = y, sim.t
        print(f"seed {seed}: highest grain centre {top:.1f} d at t = {t_top:.0f} t0", flush=True)


if __name__ == "__main__":
    main(*(float(a) if k != 1 else int(a) for k, a in enumerate(sys.argv[1:])))
