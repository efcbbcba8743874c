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

option(UTUBE_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer build of the engine, for the
# engine-facing tests (README, "Checking the engine with sanitizers").
option(UTUBE_SANITIZE "Build with ASan and UBSan (-O1 -g)" OFF)
option(UTUBE_OPENMP "Threads in the time loop (Simulation(..., threads=))" ON)

pybind11_add_module(_core cpp/bindings.cpp)
target_include_directories(_core PRIVATE cpp)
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

install(TARGETS _core DESTINATION utube)

# The git revision of the source tree, when built from a clone, for the provenance
# every output file records (utube.files.git_revision reads it in an installed copy).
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
