cmake_minimum_required(VERSION 3.18...3.31)
project(${SKBUILD_PROJECT_NAME} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(PYBIND11_FINDPYTHON ON)
find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

# Eigen: the system's if present, else the headers of the cmeel-eigen wheel that the
# build environment installed from PyPI, under <site-packages>/cmeel.prefix.
set(UTUBE_EIGEN_HINTS "")
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import os, cmeel; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), 'cmeel.prefix'))"
  OUTPUT_VARIABLE UTUBE_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(UTUBE_CMEEL_PREFIX)
  list(APPEND UTUBE_EIGEN_HINTS "${UTUBE_CMEEL_PREFIX}")
endif()
foreach(prefix IN LISTS CMAKE_PREFIX_PATH)
  list(APPEND UTUBE_EIGEN_HINTS "${prefix}/cmeel.prefix")
endforeach()
find_package(Eigen3 3.3 CONFIG REQUIRED NO_MODULE HINTS ${UTUBE_EIGEN_HINTS})
message(STATUS "Eigen3 from ${Eigen3_DIR}")

# Vector paths (cpp/arch.hpp): by default the extension carries the portable engine
# (bindings.cpp, baseline flags) and, on x86-64, AVX2 and AVX-512 copies in their own
# translation units, and picks one at run time by what the CPU has (UTUBE_SIMD forces
# one). UTUBE_NATIVE instead compiles one engine for the build machine (-march=native):
# a build that runs only there, and no faster than the dispatched one (BENCHMARKS.md).
option(UTUBE_NATIVE "One engine compiled for the build machine's CPU (-march=native), no dispatch" OFF)
# AddressSanitizer + UndefinedBehaviorSanitizer build of the engine, for the
# engine-facing tests (README, "Checking the engine with sanitizers").
option(UTUBE_SANITIZE "Build with ASan and UBSan (-O1 -g)" OFF)
option(UTUBE_OPENMP "Threads in the time loop (Simulation(..., threads=))" ON)
# Cycle counters by phase in the time loop (cpp/profile.hpp; benchmarks/phase_cycles.py):
# a separate build for measuring; off, the engine's code is that of a build without them.
option(UTUBE_PROFILE "Per-phase TSC counters in the time loop (x86; for benchmarks)" OFF)

# No link-time optimisation: the per-path translation units must stay apart (an inline
# function compiled with AVX-512 must never be picked for the portable code). For the
# same reason bindings.cpp, with the baseline flags, comes first on the link line: of
# the copies of a shared inline function (std::vector's, Eigen's) the linker keeps the
# first, the portable one. The gas (cpp/air.cpp) has one copy, with the baseline flags,
# shared by every path.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
set(UTUBE_DISPATCH OFF)
if(NOT UTUBE_NATIVE AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(UTUBE_DISPATCH ON)
endif()
if(UTUBE_DISPATCH)
  pybind11_add_module(_core cpp/bindings.cpp cpp/air.cpp cpp/engine_avx2.cpp cpp/engine_avx512.cpp)
  set_source_files_properties(cpp/engine_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  set_source_files_properties(cpp/engine_avx512.cpp PROPERTIES COMPILE_OPTIONS
                              "-mavx2;-mfma;-mavx512f;-mavx512vl;-mavx512dq")
  target_compile_definitions(_core PRIVATE UTUBE_HAVE_AVX2=1 UTUBE_HAVE_AVX512=1)
else()
  pybind11_add_module(_core cpp/bindings.cpp cpp/air.cpp)
endif()
message(STATUS "utube vector paths: dispatch ${UTUBE_DISPATCH}, native ${UTUBE_NATIVE}")
target_include_directories(_core PRIVATE cpp)
# Eigen's fixed-size types keep one layout in every translation unit, whatever the
# vector flags (Container is shared between them).
target_compile_definitions(_core PRIVATE EIGEN_MAX_STATIC_ALIGN_BYTES=16)
target_link_libraries(_core PRIVATE Eigen3::Eigen)
# -ffp-contract=off: no implicit fused multiply-adds, so an expression rounds the same
# in the vector kernels and in plain C++ (see cpp/simd.hpp).
target_compile_options(_core PRIVATE -O3 -Wall -Wextra -fno-math-errno -ffp-contract=off)
if(UTUBE_NATIVE)
  target_compile_options(_core PRIVATE -march=native)
endif()
if(UTUBE_SANITIZE)
  # Later options win: -O1 replaces -O3 for useful reports at a bearable speed.
  target_compile_options(_core PRIVATE -O1 -g -fno-omit-frame-pointer
                         -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  target_link_options(_core PRIVATE -fsanitize=address,undefined)
endif()
if(UTUBE_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
endif()
if(OpenMP_CXX_FOUND)
  target_link_libraries(_core PRIVATE OpenMP::OpenMP_CXX)
else()
  target_compile_options(_core PRIVATE -Wno-unknown-pragmas)
endif()
target_compile_definitions(_core PRIVATE UTUBE_VERSION="${SKBUILD_PROJECT_VERSION}")
if(UTUBE_PROFILE)
  target_compile_definitions(_core PRIVATE UTUBE_PROFILE=1)
endif()

install(TARGETS _core DESTINATION utube)

# The campaigns' sweep files, kept in docs/campaign/ (where the docs and `utube sweep
# docs/campaign/X.toml` name them), installed with the package so that `utube campaign
# NAME` runs from any folder (utube.paper.campaign.campaign_sources); a copy made at
# install time, not a second set in the source tree.
file(GLOB UTUBE_CAMPAIGN_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/docs/campaign/*.toml")
install(FILES ${UTUBE_CAMPAIGN_FILES} DESTINATION utube/paper/campaigns)

# The git revision of the source tree, when built from a clone, for the provenance
# every output file records (utube.buildinfo.git_revision reads it in an installed copy).
set(UTUBE_GIT_REVISION "")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${CMAKE_CURRENT_SOURCE_DIR}" rev-parse HEAD
                  OUTPUT_VARIABLE UTUBE_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${CMAKE_CURRENT_SOURCE_DIR}" status --porcelain
                          --untracked-files=no
                  OUTPUT_VARIABLE UTUBE_GIT_DIRTY OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(UTUBE_GIT_REVISION AND UTUBE_GIT_DIRTY)
    string(APPEND UTUBE_GIT_REVISION "-dirty")
  endif()
endif()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py"
     "\"\"\"Written at build time by CMakeLists.txt.\"\"\"\n\nGIT_REVISION = \"${UTUBE_GIT_REVISION}\"\n")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" DESTINATION utube)
