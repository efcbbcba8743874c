"""Time the paper windows with any build of the engine, old ones included.

    python benchmarks/engine_windows.py path/to/_core.cpython-*.so [--repeats 5]

Loads the given extension module in place of utube._core and times the compressed
and full-period windows of benchmarks/throughput.py from the same cached snapshots
(run throughput.py once first), through the Engine API that every version has
(constructor, restore, step). Used to measure the first engine (commit 848eba4)
against the current one in the same session: build that commit with
`pip wheel --no-build-isolation --no-deps -w /tmp/old .` and pass its _core*.so.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("core", help="path of a _core extension module")
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    spec = importlib.util.spec_from_file_location("utube._core", args.core)
    core = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(core)
    sys.modules["utube._core"] = core
    import utube
    from utube.simulation import Simulation

    scene = utube.scenes.paper("fig2a")
    params = Simulation._params(type("S", (), {"scene": scene, "seed": 0})())
    for key in ("precision",):
        params.pop(key, None)
    d = np.load(os.path.join(HERE, ".cache", "fig2a_snapshots.npz"))
    c = scene.container
    cont = core.Container.utube(c.L_x, c.L_y, c.d_t, c.bottom_height, c.lid)
    n = len(d["compressed_pos"])
    period = int(round(2 * np.pi / 0.49 / scene.dt))
    for name, key, steps in (
        ("compressed (1 t0 from T+5.5)", "compressed", 10000),
        ("full period [T, 2T]", "period", period),
    ):
        eng = core.Engine(
            cont,
            params,
            d[f"{key}_pos"],
            d[f"{key}_vel"],
            np.full(n, 0.5),
            np.full(n, utube.physics.grain_mass(scene.grains.density)),
        )
        rates = []
        for _ in range(args.repeats):
            eng.restore(
                d[f"{key}_pos"],
                d[f"{key}_vel"],
                d[f"{key}_force"],
                d[f"{key}_ref"],
                int(d[f"{key}_step"]),
                int(d[f"{key}_step0"]),
            )
            t = time.perf_counter()
            eng.step(steps)
            rates.append(n * steps / (time.perf_counter() - t))
        r = np.array(rates)
        print(
            f"{name:30s} {np.median(r):.3g} particle-steps/s [{r.min():.3g}-{r.max():.3g}]"
            f"  ({args.core})"
        )


if __name__ == "__main__":
    main()
