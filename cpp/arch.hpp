// Which vector path this translation unit compiles, from the instruction sets its
// compiler flags allow, and the namespace that keeps each path's engine apart.
//
// The extension holds several copies of the engine, one per path, each in its own
// translation unit compiled with that path's flags (CMakeLists.txt): bindings.cpp
// with the baseline flags (the portable "scalar" path), engine_avx2.cpp with AVX2 +
// FMA, engine_avx512.cpp with AVX-512 F/VL/DQ. Everything that depends on the path
// (simd packs, kernels, the neighbour list, the Simulation class) lives in the inline
// namespace utube::UTUBE_ARCH, so the copies never share a symbol; what every path
// shares (Container, Config, the parameter structs, EngineApi) stays in utube. The
// engine is picked when it is made (bindings.cpp, make_engine), never in a loop.
#pragma once

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
#define UTUBE_ARCH avx512
#define UTUBE_SIMD_AVX512 1
#define UTUBE_SIMD_AVX2 0
#elif defined(__AVX2__) && defined(__FMA__)
#define UTUBE_ARCH avx2
#define UTUBE_SIMD_AVX512 0
#define UTUBE_SIMD_AVX2 1
#else
#define UTUBE_ARCH scalar
#define UTUBE_SIMD_AVX512 0
#define UTUBE_SIMD_AVX2 0
#endif

#define UTUBE_STR2(a) #a
#define UTUBE_STR(a) UTUBE_STR2(a)
#define UTUBE_CAT2(a, b) a##b
#define UTUBE_CAT(a, b) UTUBE_CAT2(a, b)
#define UTUBE_ARCH_NAME UTUBE_STR(UTUBE_ARCH)
#define UTUBE_ARCH_BEGIN inline namespace UTUBE_ARCH {
#define UTUBE_ARCH_END }
