"""Do two builds of utube compute the same bits? Short runs of a few scenes, hashed.

    python benchmarks/bits_compare.py --python OLD_VENV/bin/python --python NEW_VENV/bin/python
    python benchmarks/bits_compare.py ... --change drive.tilt=0.0 --change gravity.tilt=-0.0

Each build runs in its own process (its own installed utube, cwd /) on each vector path
it has (UTUBE_SIMD): the paper's fig2a scene and a small shaken U-tube in several
readings (lab-frame and every-step rough walls, soft walls, specular, triangular drive,
predicted dashpot, rotation, polydisperse, two threads), and a shaken box, each from its
fill for a few thousand steps; the SHA-256 of the positions and velocities after them
is printed per build. ``--change SECTION.FIELD=VALUE`` (repeatable) is applied to every
scene of the last build only (a new option at its default, say): the check that a scene
not using a new option runs the bits it ran before. Not a timing (no pass/fail here):
the builds agree or the table shows where they do not.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

WORKER = r"""
import hashlib, json, sys
import numpy as np
import utube
from utube import _core
changes = json.loads(sys.argv[1])
small = utube.scenes.paper("fig2a").replace(
    container={"L_x": 21.0, "L_y": 30.0, "d_t": 6.0, "h_b": 6.0}, grains={"fill_height": 16.0})
box = utube.scenes.paper("fig2a").replace(
    container={"kind": "box", "L_x": 20.0, "L_y": 20.0, "h_b": None, "lid": True},
    grains={"fill_height": 8.0})
cases = {
    "fig2a": (utube.scenes.paper("fig2a"), {}, 3000, 1),
    "small": (small, {}, 20000, 1),
    "small, lab frame": (small, {"walls": {"frame": "lab"}}, 20000, 1),
    "small, lab, every step": (small, {"walls": {"frame": "lab", "trigger": "contact"}}, 20000, 1),
    "small, soft walls": (small, {"walls": {"model": "soft"}}, 20000, 1),
    "small, specular": (small, {"walls": {"model": "specular"}}, 20000, 1),
    "small, triangular": (small, {"drive": {"waveform": "triangular", "Gamma": 1.64}}, 20000, 1),
    "small, predicted": (small, {"integrator": {"dashpot_velocity": "predicted"}}, 20000, 1),
    "small, rotation": (small, {"grains": {"rotation": True}}, 20000, 1),
    "small, polydisperse": (small, {"grains": {"polydispersity": 0.1}}, 20000, 1),
    "small, two threads": (small, {}, 20000, 2),
    "box": (box, {}, 20000, 1),
}
out = {"utube": utube.__file__, "simd": _core.simd_default(), "hashes": {}}
for name, (scene, ch, steps, threads) in cases.items():
    scene = scene.replace(**ch) if ch else scene
    for key, value in changes.items():
        section, field = key.split(".")
        scene = scene.replace(**{section: {field: value}})
    sim = utube.Simulation(scene, seed=3, threads=threads if _core.openmp else 1)
    sim.step(steps)
    h = hashlib.sha256(np.ascontiguousarray(sim.positions).tobytes())
    h.update(np.ascontiguousarray(sim.velocities).tobytes())
    out["hashes"][name] = h.hexdigest()[:16]
print(json.dumps(out))
"""


HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import common  # noqa: E402


def _run(python: str, simd: str, changes: dict) -> dict:
    return common.run_in_build(python, WORKER, [json.dumps(changes)], {"UTUBE_SIMD": simd})


def _paths(python: str) -> list[str]:
    code = "import json; from utube import _core; print(json.dumps(_core.simd_available()))"
    return common.run_in_build(python, code, [], {"UTUBE_SIMD": None})


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--python", action="append", required=True, help="a Python with utube")
    p.add_argument(
        "--change",
        action="append",
        default=[],
        help="SECTION.FIELD=VALUE for every scene of the last build (repeatable)",
    )
    args = p.parse_args()
    changes = {}
    for c in args.change:
        key, _, value = c.partition("=")
        changes[key] = _value(value)
    paths = [set(_paths(py)) for py in args.python]
    common_paths = [q for q in _paths(args.python[0]) if all(q in s for s in paths)]
    same = True
    for simd in common_paths:
        results = [
            _run(py, simd, changes if k == len(args.python) - 1 else {})
            for k, py in enumerate(args.python)
        ]
        print(f"vector path {simd}:")
        for name in results[0]["hashes"]:
            row = [r["hashes"][name] for r in results]
            agree = len(set(row)) == 1
            same = same and agree
            print(f"  {name:26s} " + "  ".join(row) + ("" if agree else "  DIFFER"))
    print("builds:", ", ".join(args.python), "| changes to the last:", changes or "none")
    print("all the same bits" if same else "the bits differ")
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
