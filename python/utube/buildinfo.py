"""What this installation of utube runs on: ``utube.build_info()``."""

from __future__ import annotations

import os
import platform

__all__ = ["build_info", "cpu_info"]


def cpu_info() -> dict:
    """The CPU as the operating system reports it: vendor, family, model, stepping and
    model name (Linux: /proc/cpuinfo; elsewhere what ``platform`` knows), and its
    vector extensions among avx512f, avx2, fma, neon."""
    info = {
        "vendor": "",
        "family": "",
        "model": "",
        "stepping": "",
        "model_name": "",
        "machine": platform.machine(),
        "flags": [],
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key, value = key.strip(), value.strip()
                if not line.strip():
                    break  # the first processor is enough
                if key == "vendor_id":
                    info["vendor"] = value
                elif key == "cpu family":
                    info["family"] = value
                elif key == "model":
                    info["model"] = value
                elif key == "stepping":
                    info["stepping"] = value
                elif key == "model name":
                    info["model_name"] = value
                elif key in ("flags", "Features"):
                    have = set(value.split())
                    info["flags"] = [
                        f for f in ("avx512f", "avx2", "fma", "asimd", "neon") if f in have
                    ]
    except OSError:
        info["model_name"] = platform.processor()
    return info


def build_info() -> dict:
    """The compiled engine and the machine: ``simd``, the vector path the engine runs
    ("avx512": 8-lane packs; "scalar": one grain at a time, the portable build),
    ``simd_available`` (the paths this CPU could run, of those this build has),
    ``openmp`` (threads in the time loop), ``version``, ``git_revision`` and ``cpu``
    (``cpu_info()``). The path is chosen when the engine is compiled (``-march=native``
    by default, docs/performance.md)."""
    from . import _core
    from .files import git_revision

    cpu = cpu_info()
    simd = "avx512" if _core.avx512 else "scalar"
    available = (["avx512"] if "avx512f" in cpu["flags"] and _core.avx512 else []) + ["scalar"]
    return {
        "simd": simd,
        "simd_available": available,
        "openmp": bool(_core.openmp),
        "version": _core.__version__,
        "git_revision": git_revision(),
        "cpu": cpu,
        "cores": os.cpu_count(),
    }
