#!/usr/bin/env bash
# The kernels on every path this machine can build and run, against the x86 scalar
# build: tests/cpp/kernel_check.cpp compiled with the baseline flags, with AVX2 + FMA
# and with AVX-512 (run where the CPU has them), and for aarch64 with Debian's
# g++-aarch64-linux-gnu, run under qemu-user. Each build's forces must agree with the
# scalar build's to 1e-12 of the largest force, its positions after 400 steps to
# 1e-9 d and its velocities to 1e-7 d/t0, with the same number of wall collisions;
# the x86 vector builds run a second time with partners from grain records, which must
# give their gather runs' bits. Every build runs again with a tilted drive and tube
# (kernel_check's "tilted"), compared with the scalar build's tilted run alike.
# Then the installed extension itself under qemu-x86_64 posing as CPUs without
# AVX-512 (Haswell) and without AVX2 (Nehalem): an engine made with no path asked for
# must run the best path that CPU has, and forcing a missing one must be a clear error.
# Fails (exit 1) on a mismatch, and on a missing aarch64 toolchain or qemu-x86_64
# unless UTUBE_CROSS=skip is set (.ci/run installs them with apt).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
py="${PYTHON:-python3}"
eigen="$("$py" -c "import cmeel, os; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), 'cmeel.prefix', 'include', 'eigen3'))")"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
flags=(-std=c++17 -O3 -ffp-contract=off -fno-math-errno -I"$root/cpp" -I"$eigen" -DEIGEN_MAX_STATIC_ALIGN_BYTES=16)
# The engine links the gas (cpp/air.cpp), which the kernels' check does not run.
src=("$here/kernel_check.cpp" "$root/cpp/air.cpp")

g++ "${flags[@]}" "${src[@]}" -o "$out/scalar"
"$out/scalar" > "$out/scalar.txt"
"$out/scalar" tilted > "$out/scalar-tilted.txt"
runs=()
if grep -qw avx2 /proc/cpuinfo && grep -qw fma /proc/cpuinfo; then
  g++ "${flags[@]}" -mavx2 -mfma "${src[@]}" -o "$out/avx2"
  "$out/avx2" > "$out/avx2.txt" && "$out/avx2" records > "$out/avx2-records.txt"
  "$out/avx2" tilted > "$out/avx2-tilted.txt"
  "$out/avx2" tilted records > "$out/avx2-tilted-records.txt"
  runs+=(avx2 avx2-records avx2-tilted avx2-tilted-records)
fi
if grep -qw avx512f /proc/cpuinfo && grep -qw avx512vl /proc/cpuinfo && grep -qw avx512dq /proc/cpuinfo; then
  g++ "${flags[@]}" -mavx2 -mfma -mavx512f -mavx512vl -mavx512dq "${src[@]}" -o "$out/avx512"
  "$out/avx512" > "$out/avx512.txt" && "$out/avx512" records > "$out/avx512-records.txt"
  "$out/avx512" tilted > "$out/avx512-tilted.txt"
  "$out/avx512" tilted records > "$out/avx512-tilted-records.txt"
  runs+=(avx512 avx512-records avx512-tilted avx512-tilted-records)
fi
if command -v aarch64-linux-gnu-g++ > /dev/null && command -v qemu-aarch64 > /dev/null; then
  aarch64-linux-gnu-g++ "${flags[@]}" -static "${src[@]}" -o "$out/aarch64"
  qemu-aarch64 "$out/aarch64" > "$out/aarch64.txt"
  qemu-aarch64 "$out/aarch64" tilted > "$out/aarch64-tilted.txt"
  runs+=(aarch64 aarch64-tilted)
elif [ "${UTUBE_CROSS:-}" != skip ]; then
  echo "cross_check: no aarch64-linux-gnu-g++ / qemu-aarch64 (apt install g++-aarch64-linux-gnu qemu-user)" >&2
  exit 1
fi

"$py" - "$out" "${runs[@]}" <<'PY'
import sys
out, runs = sys.argv[1], sys.argv[2:]

def read(name):
    d = {}
    for line in open(f"{out}/{name}.txt"):
        f = line.split()
        if f[0] == "path":
            d["path"] = f[1]
        elif f[0] == "wall_collisions":
            d["wall_collisions"] = int(f[1])
        else:
            d.setdefault(f[0], []).append(float.fromhex(f[2]))
    return d

refs = {"": read("scalar"), "tilted": read("scalar-tilted")}
bad = False
for name in runs:
    ref = refs["tilted" if "-tilted" in name else ""]
    fmax = max(abs(v) for v in ref["force"])
    got = read(name)
    err = {k: max(abs(a - b) for a, b in zip(ref[k], got[k])) for k in ("force", "pos", "vel")}
    same = all(ref[k] == got[k] for k in ("force", "pos", "vel"))
    ok = (err["force"] <= 1e-12 * fmax and err["pos"] <= 1e-9 and err["vel"] <= 1e-7
          and got["wall_collisions"] == ref["wall_collisions"])
    bad |= not ok
    print(f"{name:20s} (path {got['path']}): force {err['force'] / fmax:.1e} of the largest, "
          f"positions {err['pos']:.1e} d, velocities {err['vel']:.1e} d/t0 after 400 steps, "
          f"wall collisions {got['wall_collisions']} (scalar {ref['wall_collisions']})"
          f"{', bit-identical' if same else ''}: {'ok' if ok else 'MISMATCH'}")
for name in runs:
    if name.endswith("-records"):
        a, b = read(name[: -len("-records")]), read(name)
        same = all(a[k] == b[k] for k in ("force", "pos", "vel"))
        bad |= not same
        print(f"{name}: {'the bits of the gathers' if same else 'DIFFERS from the gathers'}")
sys.exit(1 if bad else 0)
PY

if command -v qemu-x86_64 > /dev/null; then
  # OpenBLAS (NumPy's) is told the emulated CPU: a host may set OPENBLAS_CORETYPE for its
  # own CPU (Haswell on a Zen 5 here), and Haswell kernels die of an illegal instruction
  # on an emulated Nehalem, in NumPy's linear algebra, before utube is reached.
  for want in "Haswell avx2" "Nehalem scalar"; do
    set -- $want
    got="$(OPENBLAS_CORETYPE="$1" qemu-x86_64 -cpu "$1" "$(command -v "$py")" -c "
import utube
sim = utube.Simulation(utube.scenes.demo())
sim.step(200)
print(sim.simd)" 2> /dev/null)"
    echo "a $1 CPU (qemu-x86_64): the default engine runs '$got' (expected '$2')"
    [ "$got" = "$2" ] || exit 1
  done
  err="$(OPENBLAS_CORETYPE=Haswell UTUBE_SIMD=avx512 qemu-x86_64 -cpu Haswell "$(command -v "$py")" -c "
import utube
utube.Simulation(utube.scenes.demo())" 2>&1 || true)"
  echo "$err" | grep -q "UTUBE_SIMD='avx512': this CPU lacks avx512 (it runs: avx2, scalar)" ||
    { echo "forcing avx512 on a Haswell CPU: no clear error: $err" >&2; exit 1; }
  echo "a Haswell CPU with UTUBE_SIMD=avx512: a clear error"
elif [ "${UTUBE_CROSS:-}" != skip ]; then
  echo "cross_check: no qemu-x86_64 (apt install qemu-user)" >&2
  exit 1
fi
