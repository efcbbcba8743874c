// The engine compiled for the avx512 path (CMakeLists.txt gives this file its flags;
// arch.hpp checks them). bindings.cpp picks it at run time when the CPU has avx512.
#include "engine.hpp"

static_assert(UTUBE_SIMD_AVX512, "engine_avx512.cpp must be compiled with the avx512 flags");

UTUBE_DEFINE_ENGINE_FACTORY
