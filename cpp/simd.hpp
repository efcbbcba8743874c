// Packs for the inner loops: doubles (VD), floats (VF), int32 indices (VI), 64-bit
// words (VU) and lane masks (Mask, bit k = lane k). The neighbour list groups grains
// in blocks of W = 8; a pack holds P of them.
//
// With AVX-512 (F, VL, DQ: any x86 CPU since Skylake-SP, built with -march=native)
// P = 8: a pack is one register, every operation one or two instructions, and the
// pair loop runs branch-free over a block's rows. Elsewhere P = 1: the same code runs
// one grain at a time in plain C++ and skips pairs not in contact by a branch, so the
// engine builds and gives the same physics on any machine (its last bits differ, as
// any build's may).
//
// The engine builds with -ffp-contract=off: an expression rounds the same way in the
// pack code and in plain C++, so a step split across two step() calls gives the same
// bits as one call. Fused multiply-adds are written out where they are wanted (fmadd).
#pragma once
#include <cmath>
#include <cstdint>

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
#define UTUBE_AVX512 1
#include <immintrin.h>
#else
#define UTUBE_AVX512 0
#endif

namespace utube::simd {

constexpr int W = 8;                     // grains per block of the neighbour list
constexpr int P = UTUBE_AVX512 ? 8 : 1;  // grains per pack
using Mask = std::uint8_t;

inline constexpr Mask lanes_below(std::size_t k) {  // lanes 0..k-1 of a pack (k >= P: all)
  return k >= std::size_t(P) ? Mask((1u << P) - 1u) : Mask((1u << k) - 1u);
}
inline bool any(Mask m) { return m != 0; }

#if UTUBE_AVX512

struct VD {
  __m512d v;
};
struct VF {
  __m256 v;
};
struct VI {
  __m256i v;
};

// ---- doubles ----------------------------------------------------------------------
inline VD broadcast(double a) { return {_mm512_set1_pd(a)}; }
inline VD load(const double* p) { return {_mm512_loadu_pd(p)}; }
inline VD load(const double* p, Mask m) { return {_mm512_maskz_loadu_pd(m, p)}; }
inline void store(double* p, VD a) { _mm512_storeu_pd(p, a.v); }
inline void store(double* p, VD a, Mask m) { _mm512_mask_storeu_pd(p, m, a.v); }
// Lanes in m read base[idx]; the others keep `other`.
inline VD gather(const double* base, VI idx, Mask m, VD other) {
  return {_mm512_mask_i32gather_pd(other.v, m, idx.v, base, 8)};
}
inline VD operator+(VD a, VD b) { return {_mm512_add_pd(a.v, b.v)}; }
inline VD operator-(VD a, VD b) { return {_mm512_sub_pd(a.v, b.v)}; }
inline VD operator*(VD a, VD b) { return {_mm512_mul_pd(a.v, b.v)}; }
inline VD operator/(VD a, VD b) { return {_mm512_div_pd(a.v, b.v)}; }
inline VD fmadd(VD a, VD b, VD c) { return {_mm512_fmadd_pd(a.v, b.v, c.v)}; }    // a b + c
inline VD fnmadd(VD a, VD b, VD c) { return {_mm512_fnmadd_pd(a.v, b.v, c.v)}; }  // c - a b
inline VD min(VD a, VD b) { return {_mm512_min_pd(a.v, b.v)}; }  // b where a is NaN
inline VD max(VD a, VD b) { return {_mm512_max_pd(a.v, b.v)}; }
inline VD abs(VD a) { return {_mm512_abs_pd(a.v)}; }
inline Mask operator<(VD a, VD b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ); }
inline Mask operator>(VD a, VD b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ); }
inline Mask operator<=(VD a, VD b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_LE_OQ); }
inline VD select(Mask m, VD a, VD b) { return {_mm512_mask_blend_pd(m, b.v, a.v)}; }
inline double reduce_min(VD a) { return _mm512_reduce_min_pd(a.v); }
// 1/sqrt(x) to double precision (a few ulp): the 14-bit estimate and two Newton
// steps, each squaring the relative error. Far cheaper than a square root and a
// division, which share one slow unit.
inline VD inv_sqrt(VD x) {
  const __m512d half_x = _mm512_mul_pd(_mm512_set1_pd(0.5), x.v);
  const __m512d c = _mm512_set1_pd(1.5);
  __m512d y = _mm512_rsqrt14_pd(x.v);
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(_mm512_mul_pd(half_x, y), y, c));
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(_mm512_mul_pd(half_x, y), y, c));
  return {y};
}

// ---- floats (8 lanes, the mixed-precision pair arithmetic) ---------------------------
inline VF to_float(VD a) { return {_mm512_cvtpd_ps(a.v)}; }
inline VD to_double(VF a) { return {_mm512_cvtps_pd(a.v)}; }
inline VF broadcast_f(float a) { return {_mm256_set1_ps(a)}; }
inline VF operator+(VF a, VF b) { return {_mm256_add_ps(a.v, b.v)}; }
inline VF operator-(VF a, VF b) { return {_mm256_sub_ps(a.v, b.v)}; }
inline VF operator*(VF a, VF b) { return {_mm256_mul_ps(a.v, b.v)}; }
inline VF operator/(VF a, VF b) { return {_mm256_div_ps(a.v, b.v)}; }
inline VF fmadd(VF a, VF b, VF c) { return {_mm256_fmadd_ps(a.v, b.v, c.v)}; }
inline VF fnmadd(VF a, VF b, VF c) { return {_mm256_fnmadd_ps(a.v, b.v, c.v)}; }
inline VF min(VF a, VF b) { return {_mm256_min_ps(a.v, b.v)}; }
inline VF max(VF a, VF b) { return {_mm256_max_ps(a.v, b.v)}; }
inline VF abs(VF a) { return {_mm256_andnot_ps(_mm256_set1_ps(-0.0f), a.v)}; }
inline Mask operator>(VF a, VF b) { return _mm256_cmp_ps_mask(a.v, b.v, _CMP_GT_OQ); }
inline VF select(Mask m, VF a, VF b) { return {_mm256_mask_blend_ps(m, b.v, a.v)}; }
// One Newton step on the 14-bit estimate: 2^-27, below float's 2^-24.
inline VF inv_sqrt(VF x) {
  const __m256 half_x = _mm256_mul_ps(_mm256_set1_ps(0.5f), x.v);
  __m256 y = _mm256_rsqrt14_ps(x.v);
  y = _mm256_mul_ps(y, _mm256_fnmadd_ps(_mm256_mul_ps(half_x, y), y, _mm256_set1_ps(1.5f)));
  return {y};
}

// ---- int32 indices -------------------------------------------------------------------
inline VI load(const std::int32_t* p) {
  return {_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p))};
}
inline Mask non_negative(VI a) { return _mm256_cmpge_epi32_mask(a.v, _mm256_setzero_si256()); }

// ---- 64-bit unsigned lanes, each holding a 32-bit word (the Philox generator) ---------
struct VU {
  __m512i v;
};
inline VU broadcast_u(std::uint64_t a) { return {_mm512_set1_epi64(std::int64_t(a))}; }
inline VU load_u32(const std::uint32_t* p, Mask m) {  // zero-extended; 0 outside m
  return {_mm512_cvtepu32_epi64(_mm256_maskz_loadu_epi32(m, p))};
}
inline VU mul32(VU a, std::uint32_t c) {  // full 64-bit products of the low words
  return {_mm512_mul_epu32(a.v, _mm512_set1_epi64(c))};
}
inline VU operator^(VU a, VU b) { return {_mm512_xor_si512(a.v, b.v)}; }
inline VU operator&(VU a, VU b) { return {_mm512_and_si512(a.v, b.v)}; }
inline VU shr(VU a, int k) { return {_mm512_srli_epi64(a.v, unsigned(k))}; }
inline VU shl(VU a, int k) { return {_mm512_slli_epi64(a.v, unsigned(k))}; }
inline VD to_double(VU a) { return {_mm512_cvtepu64_pd(a.v)}; }  // exact below 2^53

// Round to nearest, ties to even (as std::nearbyint in the default mode).
inline VD round_nearest(VD a) {
  return {_mm512_roundscale_pd(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)};
}
// table[k] for each lane holding a whole number k in [0, 8).
inline VD lookup8(const double* table, VD k) {
  return {_mm512_permutexvar_pd(_mm512_cvttpd_epi64(k.v), _mm512_loadu_pd(table))};
}
inline VD neg(VD a) { return {_mm512_xor_pd(a.v, _mm512_set1_pd(-0.0))}; }

#else  // ---- portable lanes ---------------------------------------------------------

struct VD {
  double v[P];
};
struct VF {
  float v[P];
};
struct VI {
  std::int32_t v[P];
};

#define UTUBE_LANES(T, expr)                   \
  T r;                                         \
  for (int k = 0; k < P; ++k) r.v[k] = (expr); \
  return r

inline VD broadcast(double a) { UTUBE_LANES(VD, a); }
inline VD load(const double* p) { UTUBE_LANES(VD, p[k]); }
inline VD load(const double* p, Mask m) { UTUBE_LANES(VD, (m >> k) & 1 ? p[k] : 0.0); }
inline void store(double* p, VD a) {
  for (int k = 0; k < P; ++k) p[k] = a.v[k];
}
inline void store(double* p, VD a, Mask m) {
  for (int k = 0; k < P; ++k)
    if ((m >> k) & 1) p[k] = a.v[k];
}
inline VD gather(const double* base, VI idx, Mask m, VD other) {
  UTUBE_LANES(VD, (m >> k) & 1 ? base[idx.v[k]] : other.v[k]);
}
inline VD operator+(VD a, VD b) { UTUBE_LANES(VD, a.v[k] + b.v[k]); }
inline VD operator-(VD a, VD b) { UTUBE_LANES(VD, a.v[k] - b.v[k]); }
inline VD operator*(VD a, VD b) { UTUBE_LANES(VD, a.v[k] * b.v[k]); }
inline VD operator/(VD a, VD b) { UTUBE_LANES(VD, a.v[k] / b.v[k]); }
inline VD fmadd(VD a, VD b, VD c) { UTUBE_LANES(VD, a.v[k] * b.v[k] + c.v[k]); }
inline VD fnmadd(VD a, VD b, VD c) { UTUBE_LANES(VD, c.v[k] - a.v[k] * b.v[k]); }
inline VD min(VD a, VD b) { UTUBE_LANES(VD, a.v[k] < b.v[k] ? a.v[k] : b.v[k]); }
inline VD max(VD a, VD b) { UTUBE_LANES(VD, a.v[k] > b.v[k] ? a.v[k] : b.v[k]); }
inline VD abs(VD a) { UTUBE_LANES(VD, std::fabs(a.v[k])); }
inline Mask mask_of(const bool* b) {
  Mask m = 0;
  for (int k = 0; k < P; ++k) m |= Mask(b[k] ? 1u << k : 0u);
  return m;
}
#define UTUBE_CMP(T, op)                                 \
  inline Mask operator op(T a, T b) {                    \
    bool c[P];                                           \
    for (int k = 0; k < P; ++k) c[k] = a.v[k] op b.v[k]; \
    return mask_of(c);                                   \
  }
UTUBE_CMP(VD, <)
UTUBE_CMP(VD, >)
UTUBE_CMP(VD, <=)
inline VD select(Mask m, VD a, VD b) { UTUBE_LANES(VD, (m >> k) & 1 ? a.v[k] : b.v[k]); }
inline double reduce_min(VD a) {
  double r = a.v[0];
  for (int k = 1; k < P; ++k) r = a.v[k] < r ? a.v[k] : r;
  return r;
}
inline VD inv_sqrt(VD x) { UTUBE_LANES(VD, 1.0 / std::sqrt(x.v[k])); }

inline VF to_float(VD a) { UTUBE_LANES(VF, float(a.v[k])); }
inline VD to_double(VF a) { UTUBE_LANES(VD, double(a.v[k])); }
inline VF broadcast_f(float a) { UTUBE_LANES(VF, a); }
inline VF operator+(VF a, VF b) { UTUBE_LANES(VF, a.v[k] + b.v[k]); }
inline VF operator-(VF a, VF b) { UTUBE_LANES(VF, a.v[k] - b.v[k]); }
inline VF operator*(VF a, VF b) { UTUBE_LANES(VF, a.v[k] * b.v[k]); }
inline VF operator/(VF a, VF b) { UTUBE_LANES(VF, a.v[k] / b.v[k]); }
inline VF fmadd(VF a, VF b, VF c) { UTUBE_LANES(VF, a.v[k] * b.v[k] + c.v[k]); }
inline VF fnmadd(VF a, VF b, VF c) { UTUBE_LANES(VF, c.v[k] - a.v[k] * b.v[k]); }
inline VF min(VF a, VF b) { UTUBE_LANES(VF, a.v[k] < b.v[k] ? a.v[k] : b.v[k]); }
inline VF max(VF a, VF b) { UTUBE_LANES(VF, a.v[k] > b.v[k] ? a.v[k] : b.v[k]); }
inline VF abs(VF a) { UTUBE_LANES(VF, std::fabs(a.v[k])); }
UTUBE_CMP(VF, >)
inline VF select(Mask m, VF a, VF b) { UTUBE_LANES(VF, (m >> k) & 1 ? a.v[k] : b.v[k]); }
inline VF inv_sqrt(VF x) { UTUBE_LANES(VF, 1.0f / std::sqrt(x.v[k])); }

inline VI load(const std::int32_t* p) { UTUBE_LANES(VI, p[k]); }
inline Mask non_negative(VI a) {
  bool c[P];
  for (int k = 0; k < P; ++k) c[k] = a.v[k] >= 0;
  return mask_of(c);
}

struct VU {
  std::uint64_t v[P];
};
inline VU broadcast_u(std::uint64_t a) { UTUBE_LANES(VU, a); }
inline VU load_u32(const std::uint32_t* p, Mask m) { UTUBE_LANES(VU, (m >> k) & 1 ? p[k] : 0u); }
inline VU mul32(VU a, std::uint32_t c) { UTUBE_LANES(VU, (a.v[k] & 0xFFFFFFFFu) * c); }
inline VU operator^(VU a, VU b) { UTUBE_LANES(VU, a.v[k] ^ b.v[k]); }
inline VU operator&(VU a, VU b) { UTUBE_LANES(VU, a.v[k] & b.v[k]); }
inline VU shr(VU a, int s) { UTUBE_LANES(VU, a.v[k] >> s); }
inline VU shl(VU a, int s) { UTUBE_LANES(VU, a.v[k] << s); }
inline VD to_double(VU a) { UTUBE_LANES(VD, double(a.v[k])); }
inline VD round_nearest(VD a) { UTUBE_LANES(VD, std::nearbyint(a.v[k])); }
inline VD lookup8(const double* table, VD i) { UTUBE_LANES(VD, table[int(i.v[k])]); }
inline VD neg(VD a) { UTUBE_LANES(VD, -a.v[k]); }
#undef UTUBE_CMP
#undef UTUBE_LANES

#endif

// The same operations on one double, for code written once over double and VD.
// fmadd here rounds twice, as the portable lanes do (the scalar code is the soft walls
// and the rough walls' directions, never the pair kernel).
inline double fmadd(double a, double b, double c) { return a * b + c; }
inline double fnmadd(double a, double b, double c) { return c - a * b; }
inline double min(double a, double b) { return a < b ? a : b; }
inline double max(double a, double b) { return a > b ? a : b; }
inline double abs(double a) { return std::fabs(a); }
inline double round_nearest(double a) { return std::nearbyint(a); }
inline double lookup8(const double* table, double k) { return table[int(k)]; }
inline double neg(double a) { return -a; }
template <class U>
inline U splat_u(std::uint64_t a);
template <>
inline std::uint64_t splat_u<std::uint64_t>(std::uint64_t a) {
  return a;
}
template <>
inline VU splat_u<VU>(std::uint64_t a) {
  return broadcast_u(a);
}
inline std::uint64_t mul32(std::uint64_t a, std::uint32_t c) { return (a & 0xFFFFFFFFu) * c; }
inline std::uint64_t shr(std::uint64_t a, int k) { return a >> k; }
inline std::uint64_t shl(std::uint64_t a, int k) { return a << k; }
inline double to_double(std::uint64_t a) { return double(a); }

// Precision-generic helpers: the contact law is written once over a pack type R
// (VD: double, VF: float) and these pick the broadcast of its scalar type.
template <class R>
struct Real;
template <>
struct Real<double> {
  using scalar = double;
  static double splat(double a) { return a; }
};
template <>
struct Real<VD> {
  using scalar = double;
  static VD splat(double a) { return broadcast(a); }
  static VD from(VD a) { return a; }
  static VD to_double(VD a) { return a; }
};
template <>
struct Real<VF> {
  using scalar = float;
  static VF splat(double a) { return broadcast_f(float(a)); }
  static VF from(VD a) { return to_float(a); }
  static VD to_double(VF a) { return simd::to_double(a); }
};

}  // namespace utube::simd
