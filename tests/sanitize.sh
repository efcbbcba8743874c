#!/usr/bin/env bash
# The engine-facing tests under AddressSanitizer and UndefinedBehaviorSanitizer
# (README, "Checking the engine with sanitizers"). Builds utube with UTUBE_SANITIZE=ON
# into its own virtual environment and build folder, then runs the tests that drive the
# engine with the sanitizer runtimes preloaded into Python. Any report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${UTUBE_SANITIZE_VENV:-.venv-sanitize}
python3 -m venv "$venv"
. "$venv/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q scikit-build-core pybind11 cmeel-eigen
python -m pip install -q --no-build-isolation -C build-dir=build/sanitize \
    -C cmake.define.UTUBE_SANITIZE=ON -C cmake.build-type=RelWithDebInfo ".[test]"
asan=$(g++ -print-file-name=libasan.so)
ubsan=$(g++ -print-file-name=libubsan.so)
# Python itself is not built with ASan: its allocations look like leaks; the engine's
# memory errors are still caught.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
LD_PRELOAD="$asan:$ubsan" python -m pytest -q -p no:cacheprovider \
    tests/test_contact.py tests/test_walls.py tests/test_neighbours.py tests/test_fast_paths.py \
    tests/test_flight_energy.py tests/test_reproducibility.py tests/test_readings.py \
    tests/test_physics.py tests/test_io.py tests/test_simd.py tests/test_sort.py tests/test_air.py "$@"
