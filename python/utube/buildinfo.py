"""What this installation of utube runs on: ``utube.build_info()``."""

from __future__ import annotations

import functools
import os
import platform
import subprocess

__all__ = ["build_info", "cpu_info", "git_revision"]


@functools.cache
def git_revision() -> str:
    """``git rev-parse HEAD`` of the source tree this package was imported from, with
    ``-dirty`` if tracked files differ from it; for an installed copy, the revision
    recorded at build time (``utube._build_info``) if it was built from a clone;
    ``unknown`` otherwise."""
    pkg = os.path.dirname(os.path.realpath(__file__))

    def git(*args):
        out = subprocess.run(["git", "-C", pkg, *args], capture_output=True, text=True, timeout=10)
        if out.returncode != 0:
            raise OSError(out.stderr)
        return out.stdout.strip()

    try:
        top = git("rev-parse", "--show-toplevel")
        # A wheel installed into a virtual environment that sits inside some other
        # checkout would otherwise report that checkout's revision.
        if os.path.realpath(os.path.join(top, "python", "utube")) == pkg:
            rev = git("rev-parse", "HEAD")
            if git("status", "--porcelain", "--untracked-files=no"):
                rev += "-dirty"
            return rev
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        from ._build_info import GIT_REVISION
    except ImportError:
        return "unknown"
    return GIT_REVISION or "unknown"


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
    """The compiled engine and the machine: ``simd``, the vector path an engine runs by
    default ($UTUBE_SIMD if set, else the best this CPU runs; an error naming the
    choices if $UTUBE_SIMD names one it cannot), ``simd_available`` (the compiled paths
    this CPU runs, best first: "avx512" 8-lane packs, "avx2" 4-lane packs, "scalar" one
    grain at a time), ``simd_compiled`` (all paths in this build), ``slow_gathers``
    (whether this CPU is one the engine loads partners from records on, by default,
    rather than by gathers; docs/performance.md), ``openmp`` (threads
    in the time loop), ``version``, ``git_revision`` and ``cpu`` (``cpu_info()``).
    The paths are chosen at run time (docs/performance.md)."""
    from . import _core

    return {
        "simd": _core.simd_default(),
        "simd_available": list(_core.simd_available()),
        "simd_compiled": list(_core.simd_compiled()),
        "slow_gathers": bool(_core.slow_gathers()),
        "openmp": bool(_core.openmp),
        "version": _core.__version__,
        "git_revision": git_revision(),
        "cpu": cpu_info(),
        "cores": os.cpu_count(),
    }
