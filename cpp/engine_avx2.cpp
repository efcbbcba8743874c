// The engine compiled for the avx2 path (CMakeLists.txt gives this file its flags;
// arch.hpp checks them). bindings.cpp picks it at run time when the CPU has avx2.
#include "engine.hpp"

static_assert(UTUBE_SIMD_AVX2, "engine_avx2.cpp must be compiled with the avx2 flags");

UTUBE_DEFINE_ENGINE_FACTORY
