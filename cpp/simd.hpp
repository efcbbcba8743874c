// Packs for the inner loops: doubles (VD), floats (VF), int32 indices (VI), 64-bit
// words (VU) and lane masks (Mask, bit k = lane k). The neighbour list groups grains
// in blocks of W = P, one pack a block (8 on avx512, 4 on avx2, 1 on the portable path).
//
// Three paths (arch.hpp says which one a translation unit compiles):
// - avx512 (F, VL, DQ: x86 CPUs since Skylake-SP): P = 8, a pack is one register and
//   masks are the mask registers;
// - avx2 (AVX2 + FMA: x86 CPUs since Haswell / Zen): P = 4, masks are vector compares
//   turned into bits;
// - scalar (anything else, and the reference): P = 1, plain C++ one grain at a time,
//   so the engine builds and gives the same physics on any machine.
// In the vector paths a row's pack of pairs is computed branch-free; a row with no
// pair in contact is skipped as a whole (its stored forces set to zero, or nothing
// stored where the in sums are scattered: avx2 with one thread). The paths
// round 1/sqrt differently (avx512: the 14-bit estimate and two Newton steps, avx2 and
// scalar: a square root and a division; avx2 sums a grain's in forces on their own), so
// their last bits differ; each path gives the same bits on every run and any number of
// threads.
//
// The engine builds with -ffp-contract=off: an expression rounds the same way in the
// pack code and in plain C++, so a step split across two step() calls gives the same
// bits as one call. Fused multiply-adds are written out where they are wanted (fmadd).
#pragma once
#include <cmath>
#include <cstdint>
#include <new>
#include <vector>

#include "arch.hpp"
#if UTUBE_SIMD_AVX512 || UTUBE_SIMD_AVX2
#include <immintrin.h>
#endif

namespace utube {

// Storage for arrays the kernels read a record or a pack at a time: 64-byte aligned,
// so that no 32-byte record or pack straddles two cache lines (a split load costs
// twice), whatever alignment the heap gives.
template <class T>
struct LineAligned {
  using value_type = T;
  LineAligned() = default;
  template <class U>
  LineAligned(const LineAligned<U>&) {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64)));
  }
  void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t(64)); }
  friend bool operator==(const LineAligned&, const LineAligned&) { return true; }
  friend bool operator!=(const LineAligned&, const LineAligned&) { return false; }
};
using AlignedDoubles = std::vector<double, LineAligned<double>>;

UTUBE_ARCH_BEGIN
namespace simd {

constexpr int P = UTUBE_SIMD_AVX512 ? 8 : (UTUBE_SIMD_AVX2 ? 4 : 1);  // grains per pack
// Grains per block of the list: one pack. On avx2 blocks of 8 (two packs) were 4 %
// faster with the one-pass pair loop, 1.4 % slower with its in sums scattered (each
// pack's rows padded to the longest of 8 lists, not of 4); the portable path's list is
// one row per partner of each grain (integrator.hpp, pair_row), with no padding.
constexpr int W = P;
using Mask = std::uint8_t;

inline constexpr Mask lanes_below(std::size_t k) {  // lanes 0..k-1 of a pack (k >= P: all)
  return k >= std::size_t(P) ? Mask((1u << P) - 1u) : Mask((1u << k) - 1u);
}
inline bool any(Mask m) { return m != 0; }

#if UTUBE_SIMD_AVX512

// Partners' positions and velocities by gathers, or from per-grain records (as avx2,
// below): the engine picks one when it is made (Simulation, partner_loads).
constexpr bool kRecords = true;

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
inline VD gather(const double* base, VI idx) { return {_mm512_i32gather_pd(idx.v, base, 8)}; }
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
// Lanes: a lane mask in the form compares give (here, as in the portable path, Mask).
using Lanes = Mask;
inline Lanes lanes(Mask m) { return m; }
inline Lanes less(VD a, VD b) { return a < b; }
inline Mask mask_bits(Lanes m) { return m; }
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

// The records at rec + off[0..7] (NeighbourList::out_rec) as four packs: two records
// a register, then the 4 x 4 transpose of each half and one two-source permute per pack.
inline void load_records(const double* rec, const std::int32_t* off, VD& x, VD& y, VD& vx, VD& vy) {
  const auto at = [&](int k) { return rec + off[k]; };
  const auto pair = [&](int k) {
    return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(at(k))),
                              _mm256_loadu_pd(at(k + 4)), 1);
  };
  const __m512d a0 = pair(0), a1 = pair(1), a2 = pair(2), a3 = pair(3);
  const __m512d t0 = _mm512_unpacklo_pd(a0, a1), t1 = _mm512_unpackhi_pd(a0, a1);
  const __m512d t2 = _mm512_unpacklo_pd(a2, a3), t3 = _mm512_unpackhi_pd(a2, a3);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  x = {_mm512_permutex2var_pd(t0, lo, t2)};
  vx = {_mm512_permutex2var_pd(t0, hi, t2)};
  y = {_mm512_permutex2var_pd(t1, lo, t3)};
  vy = {_mm512_permutex2var_pd(t1, hi, t3)};
}
// The records of 8 consecutive grains from their packs.
inline void store_records(double* rec, VD x, VD y, VD vx, VD vy) {
  // u0 = x0 y0 x2 y2 | x4 y4 x6 y6, u1 = x1 y1 x3 y3 | ..., u2, u3 the same for v.
  const __m512d u0 = _mm512_unpacklo_pd(x.v, y.v), u1 = _mm512_unpackhi_pd(x.v, y.v);
  const __m512d u2 = _mm512_unpacklo_pd(vx.v, vy.v), u3 = _mm512_unpackhi_pd(vx.v, vy.v);
  // Records 0, 2 | 4, 6 from (u0, u2), records 1, 3 | 5, 7 from (u1, u3).
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
  const __m512i hi = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  const __m512d e0 = _mm512_permutex2var_pd(u0, lo, u2);  // record 0 | record 2
  const __m512d e1 = _mm512_permutex2var_pd(u0, hi, u2);  // record 4 | record 6
  const __m512d o0 = _mm512_permutex2var_pd(u1, lo, u3);  // record 1 | record 3
  const __m512d o1 = _mm512_permutex2var_pd(u1, hi, u3);  // record 5 | record 7
  _mm256_storeu_pd(rec, _mm512_castpd512_pd256(e0));
  _mm256_storeu_pd(rec + 4, _mm512_castpd512_pd256(o0));
  _mm256_storeu_pd(rec + 8, _mm512_extractf64x4_pd(e0, 1));
  _mm256_storeu_pd(rec + 12, _mm512_extractf64x4_pd(o0, 1));
  _mm256_storeu_pd(rec + 16, _mm512_castpd512_pd256(e1));
  _mm256_storeu_pd(rec + 20, _mm512_castpd512_pd256(o1));
  _mm256_storeu_pd(rec + 24, _mm512_extractf64x4_pd(e1, 1));
  _mm256_storeu_pd(rec + 28, _mm512_extractf64x4_pd(o1, 1));
}

// Pair forces with records (integrator.hpp): an entry's (f_x, f_y) side by side. A
// row's 8 are stored as two permutes of (gx, gy); an in row's 8 are read back as eight
// 128-bit loads into two registers (entries 0 2 4 6 and 1 3 5 7) and one unpack per
// component, where two gathers would read 16 doubles one by one.
inline void store_pair_forces(double* pf, VD gx, VD gy) {
  const __m512i lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11);
  const __m512i hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
  _mm512_storeu_pd(pf, _mm512_permutex2var_pd(gx.v, lo, gy.v));
  _mm512_storeu_pd(pf + 8, _mm512_permutex2var_pd(gx.v, hi, gy.v));
}
inline void load_pair_forces(const double* pf, const std::int32_t* e, VD& fx, VD& fy) {
  const auto at = [&](int k) { return _mm_loadu_pd(pf + 2 * std::size_t(e[k])); };
  const auto four = [&](int k) {  // entries k, k + 2, k + 4, k + 6
    __m512d v = _mm512_castpd128_pd512(at(k));
    v = _mm512_insertf64x2(v, at(k + 2), 1);
    v = _mm512_insertf64x2(v, at(k + 4), 2);
    return _mm512_insertf64x2(v, at(k + 6), 3);
  };
  const __m512d p = four(0), q = four(1);
  fx = {_mm512_unpacklo_pd(p, q)};
  fy = {_mm512_unpackhi_pd(p, q)};
}

#elif UTUBE_SIMD_AVX2  // ---- AVX2 + FMA: 4 doubles a register --------------------------

// Partners' (x, y, v_x, v_y) by gathers, or from per-grain records of 4 doubles: one
// whole-vector load per partner and a 4 x 4 transpose in registers, for CPUs whose
// gathers are slow (the engine picks when it is made; simulation.hpp keeps the records
// equal to the arrays the gathers would read, so both give the same bits).
constexpr bool kRecords = true;

struct VD {
  __m256d v;
};
struct VF {
  __m128 v;
};
struct VI {
  __m128i v;
};

namespace detail {
// Lane masks as vectors (all ones in the lanes whose bit is set), for blends, masked
// loads and stores and gathers, which AVX2 takes as vectors: one load from a table of
// the 16 masks (a broadcast, an and and a compare cost three times the issue slots).
struct MaskTables {
  alignas(32) std::int64_t q[16][4];
  alignas(16) std::int32_t d[16][4];
  constexpr MaskTables() : q{}, d{} {
    for (int m = 0; m < 16; ++m)
      for (int k = 0; k < 4; ++k) {
        q[m][k] = (m >> k) & 1 ? -1 : 0;
        d[m][k] = (m >> k) & 1 ? -1 : 0;
      }
  }
};
inline constexpr MaskTables kMasks{};
inline __m256i mask64(Mask m) {
  return _mm256_load_si256(reinterpret_cast<const __m256i*>(kMasks.q[m & 15]));
}
inline __m128i mask32(Mask m) {
  return _mm_load_si128(reinterpret_cast<const __m128i*>(kMasks.d[m & 15]));
}
inline Mask bits(__m256d c) { return Mask(_mm256_movemask_pd(c)); }
inline Mask bits(__m128 c) { return Mask(_mm_movemask_ps(c)); }
}  // namespace detail

// ---- doubles ----------------------------------------------------------------------
inline VD broadcast(double a) { return {_mm256_set1_pd(a)}; }
inline VD load(const double* p) { return {_mm256_loadu_pd(p)}; }
// Masked loads and stores cost several times a plain one (the store most), and all but
// the last pack of the grains are whole: those take the plain ones.
inline VD load(const double* p, Mask m) {
  return m == 15 ? VD{_mm256_loadu_pd(p)} : VD{_mm256_maskload_pd(p, detail::mask64(m))};
}
inline void store(double* p, VD a) { _mm256_storeu_pd(p, a.v); }
inline void store(double* p, VD a, Mask m) {
  if (m == 15)
    _mm256_storeu_pd(p, a.v);
  else
    _mm256_maskstore_pd(p, detail::mask64(m), a.v);
}
inline VD gather(const double* base, VI idx, Mask m, VD other) {
  return {
      _mm256_mask_i32gather_pd(other.v, base, idx.v, _mm256_castsi256_pd(detail::mask64(m)), 8)};
}
inline VD gather(const double* base, VI idx) { return {_mm256_i32gather_pd(base, idx.v, 8)}; }
inline VD operator+(VD a, VD b) { return {_mm256_add_pd(a.v, b.v)}; }
inline VD operator-(VD a, VD b) { return {_mm256_sub_pd(a.v, b.v)}; }
inline VD operator*(VD a, VD b) { return {_mm256_mul_pd(a.v, b.v)}; }
inline VD operator/(VD a, VD b) { return {_mm256_div_pd(a.v, b.v)}; }
inline VD fmadd(VD a, VD b, VD c) { return {_mm256_fmadd_pd(a.v, b.v, c.v)}; }
inline VD fnmadd(VD a, VD b, VD c) { return {_mm256_fnmadd_pd(a.v, b.v, c.v)}; }
inline VD min(VD a, VD b) { return {_mm256_min_pd(a.v, b.v)}; }  // b where a is NaN
inline VD max(VD a, VD b) { return {_mm256_max_pd(a.v, b.v)}; }
inline VD abs(VD a) { return {_mm256_andnot_pd(_mm256_set1_pd(-0.0), a.v)}; }
inline Mask operator<(VD a, VD b) { return detail::bits(_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)); }
inline Mask operator>(VD a, VD b) { return detail::bits(_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)); }
inline Mask operator<=(VD a, VD b) { return detail::bits(_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)); }
inline VD select(Mask m, VD a, VD b) {
  return {_mm256_blendv_pd(b.v, a.v, _mm256_castsi256_pd(detail::mask64(m)))};
}
inline double reduce_min(VD a) {
  const __m128d h = _mm_min_pd(_mm256_castpd256_pd128(a.v), _mm256_extractf128_pd(a.v, 1));
  return _mm_cvtsd_f64(_mm_min_sd(h, _mm_unpackhi_pd(h, h)));
}
// sqrt(x) and 1/sqrt(x) by the square root and the division, each correctly rounded.
// AVX2 has no double estimate; a float estimate and a fourth-order series step (ten
// multiply-class operations and conversions on the two FMA pipes the rest of eq. 1
// needs) ran the pair kernel 9 % slower on Zen 5 than these two operations on the
// divider, which nothing else uses (BENCHMARKS.md, issue 28).
inline VD inv_sqrt(VD x) { return {_mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(x.v))}; }
inline void root_and_inverse(VD x, VD& r, VD& inv_r) {
  r = {_mm256_sqrt_pd(x.v)};
  inv_r = {_mm256_div_pd(_mm256_set1_pd(1.0), r.v)};
}

// ---- floats (4 lanes, the mixed-precision pair arithmetic) ---------------------------
inline VF to_float(VD a) { return {_mm256_cvtpd_ps(a.v)}; }
inline VD to_double(VF a) { return {_mm256_cvtps_pd(a.v)}; }
inline VF broadcast_f(float a) { return {_mm_set1_ps(a)}; }
inline VF operator+(VF a, VF b) { return {_mm_add_ps(a.v, b.v)}; }
inline VF operator-(VF a, VF b) { return {_mm_sub_ps(a.v, b.v)}; }
inline VF operator*(VF a, VF b) { return {_mm_mul_ps(a.v, b.v)}; }
inline VF operator/(VF a, VF b) { return {_mm_div_ps(a.v, b.v)}; }
inline VF fmadd(VF a, VF b, VF c) { return {_mm_fmadd_ps(a.v, b.v, c.v)}; }
inline VF fnmadd(VF a, VF b, VF c) { return {_mm_fnmadd_ps(a.v, b.v, c.v)}; }
inline VF min(VF a, VF b) { return {_mm_min_ps(a.v, b.v)}; }
inline VF max(VF a, VF b) { return {_mm_max_ps(a.v, b.v)}; }
inline VF abs(VF a) { return {_mm_andnot_ps(_mm_set1_ps(-0.0f), a.v)}; }
inline Mask operator>(VF a, VF b) { return detail::bits(_mm_cmp_ps(a.v, b.v, _CMP_GT_OQ)); }
inline VF select(Mask m, VF a, VF b) {
  return {_mm_blendv_ps(b.v, a.v, _mm_castsi128_ps(detail::mask32(m)))};
}
// Lanes: a lane mask kept as the vector a compare gives (all ones in a set lane), so
// that a select after a compare needs no trip through bits and the mask table.
struct Lanes {
  __m256d v;
};
inline Lanes lanes(Mask m) { return {_mm256_castsi256_pd(detail::mask64(m))}; }
inline Lanes less(VD a, VD b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LT_OQ)}; }
inline Mask mask_bits(Lanes m) { return detail::bits(m.v); }
// A lane mask is all ones or all zeros: and / andnot (any port) rather than blendv.
inline VD select(Lanes m, VD a, VD b) {
  return {_mm256_or_pd(_mm256_and_pd(m.v, a.v), _mm256_andnot_pd(m.v, b.v))};
}
// blendv reads a lane's sign bit only, and a set lane (all ones: a negative NaN)
// converts to a negative float NaN, a clear one to +0.
inline VF select(Lanes m, VF a, VF b) { return {_mm_blendv_ps(b.v, a.v, _mm256_cvtpd_ps(m.v))}; }
// Two Newton steps on the 12-bit estimate: 2^-24 and below, float's precision.
inline VF inv_sqrt(VF x) {
  const __m128 half_x = _mm_mul_ps(_mm_set1_ps(0.5f), x.v);
  const __m128 c = _mm_set1_ps(1.5f);
  __m128 y = _mm_rsqrt_ps(x.v);
  y = _mm_mul_ps(y, _mm_fnmadd_ps(_mm_mul_ps(half_x, y), y, c));
  y = _mm_mul_ps(y, _mm_fnmadd_ps(_mm_mul_ps(half_x, y), y, c));
  return {y};
}

// ---- int32 indices -------------------------------------------------------------------
inline VI load(const std::int32_t* p) {
  return {_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))};
}
inline Mask non_negative(VI a) {
  return detail::bits(_mm_castsi128_ps(_mm_cmpgt_epi32(a.v, _mm_set1_epi32(-1))));
}

// ---- 64-bit unsigned lanes, each holding a 32-bit word (the Philox generator) ---------
struct VU {
  __m256i v;
};
inline VU broadcast_u(std::uint64_t a) { return {_mm256_set1_epi64x(std::int64_t(a))}; }
inline VU load_u32(const std::uint32_t* p, Mask m) {  // zero-extended; 0 outside m
  return {_mm256_cvtepu32_epi64(
      _mm_maskload_epi32(reinterpret_cast<const int*>(p), detail::mask32(m)))};
}
inline VU mul32(VU a, std::uint32_t c) {
  return {_mm256_mul_epu32(a.v, _mm256_set1_epi64x(std::int64_t(c)))};
}
inline VU operator^(VU a, VU b) { return {_mm256_xor_si256(a.v, b.v)}; }
inline VU operator&(VU a, VU b) { return {_mm256_and_si256(a.v, b.v)}; }
inline VU shr(VU a, int k) { return {_mm256_srl_epi64(a.v, _mm_cvtsi32_si128(k))}; }
inline VU shl(VU a, int k) { return {_mm256_sll_epi64(a.v, _mm_cvtsi32_si128(k))}; }
// Exact below 2^53 (AVX2 has no 64-bit integer conversion): each 32-bit half placed
// in the mantissa of 2^52 (low) and 2^84 (high), the offsets taken off, the halves
// added, exactly, since the sum has at most 53 bits.
inline VD to_double(VU a) {
  const __m256i lo = _mm256_blend_epi32(a.v, _mm256_castpd_si256(_mm256_set1_pd(0x1.0p52)), 0xAA);
  const __m256i hi =
      _mm256_or_si256(_mm256_srli_epi64(a.v, 32), _mm256_castpd_si256(_mm256_set1_pd(0x1.0p84)));
  const __m256d h = _mm256_sub_pd(_mm256_castsi256_pd(hi), _mm256_set1_pd(0x1.0p84 + 0x1.0p52));
  return {_mm256_add_pd(h, _mm256_castsi256_pd(lo))};
}

// Round to nearest, ties to even (as std::nearbyint in the default mode).
inline VD round_nearest(VD a) {
  return {_mm256_round_pd(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)};
}
// table[k] for each lane holding a whole number k in [0, 8).
inline VD lookup8(const double* table, VD k) {
  return {_mm256_i32gather_pd(table, _mm256_cvttpd_epi32(k.v), 8)};
}
inline VD neg(VD a) { return {_mm256_xor_pd(a.v, _mm256_set1_pd(-0.0))}; }

// The records at rec + off[0..3] (NeighbourList::out_rec: an empty entry's is the far
// record, at rest) as four packs.
inline void load_records(const double* rec, const std::int32_t* off, VD& x, VD& y, VD& vx, VD& vy) {
  const auto at = [&](int k) { return rec + off[k]; };
  const __m256d r0 = _mm256_loadu_pd(at(0)), r1 = _mm256_loadu_pd(at(1));
  const __m256d r2 = _mm256_loadu_pd(at(2)), r3 = _mm256_loadu_pd(at(3));
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  x = {_mm256_permute2f128_pd(t0, t2, 0x20)};
  vx = {_mm256_permute2f128_pd(t0, t2, 0x31)};
  y = {_mm256_permute2f128_pd(t1, t3, 0x20)};
  vy = {_mm256_permute2f128_pd(t1, t3, 0x31)};
}
// The records of 4 consecutive grains from their packs (the inverse transpose).
inline void store_records(double* rec, VD x, VD y, VD vx, VD vy) {
  const __m256d t0 = _mm256_unpacklo_pd(x.v, y.v), t1 = _mm256_unpackhi_pd(x.v, y.v);
  const __m256d t2 = _mm256_unpacklo_pd(vx.v, vy.v), t3 = _mm256_unpackhi_pd(vx.v, vy.v);
  _mm256_storeu_pd(rec, _mm256_permute2f128_pd(t0, t2, 0x20));
  _mm256_storeu_pd(rec + 4, _mm256_permute2f128_pd(t1, t3, 0x20));
  _mm256_storeu_pd(rec + 8, _mm256_permute2f128_pd(t0, t2, 0x31));
  _mm256_storeu_pd(rec + 12, _mm256_permute2f128_pd(t1, t3, 0x31));
}

// Pair forces with records (integrator.hpp): an entry's (f_x, f_y) side by side. A
// row's 4 are stored as the 128-bit halves of two unpacks; an in row's 4 are read back
// as four 128-bit loads into two registers (entries 0 2 and 1 3) and one in-lane
// unpack per component, where two gathers would read 8 doubles one by one.
inline void store_pair_forces(double* pf, VD gx, VD gy) {
  const __m256d t0 = _mm256_unpacklo_pd(gx.v, gy.v), t1 = _mm256_unpackhi_pd(gx.v, gy.v);
  _mm_storeu_pd(pf, _mm256_castpd256_pd128(t0));
  _mm_storeu_pd(pf + 2, _mm256_castpd256_pd128(t1));
  _mm_storeu_pd(pf + 4, _mm256_extractf128_pd(t0, 1));
  _mm_storeu_pd(pf + 6, _mm256_extractf128_pd(t1, 1));
}
// Two doubles of each of the records at rec + off[0..3] (rec + 0: x, y; rec + 2: the
// velocity) as two packs: four 128-bit loads, where the whole record costs four 256-bit
// loads and a 4 x 4 transpose; a row out of contact needs only the positions.
inline void load_record_pairs(const double* rec, const std::int32_t* off, VD& a, VD& b) {
  const __m256d p = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(rec + off[0])),
                                         _mm_loadu_pd(rec + off[2]), 1);
  const __m256d q = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(rec + off[1])),
                                         _mm_loadu_pd(rec + off[3]), 1);
  a = {_mm256_unpacklo_pd(p, q)};
  b = {_mm256_unpackhi_pd(p, q)};
}
// Scattered sums (integrator.hpp): lane k's (f_x, f_y) subtracted from (Subtract) or
// added to the (x, y) pair at sums + off[k] / 2 (off: record offsets, 4 a grain), lane
// by lane.
constexpr bool kScatterIn = true;
template <bool Subtract>
inline void scatter_pairs(double* sums, const std::int32_t* off, VD gx, VD gy) {
  const __m256d t0 = _mm256_unpacklo_pd(gx.v, gy.v), t1 = _mm256_unpackhi_pd(gx.v, gy.v);
  const auto apply = [&](int k, __m128d f) {
    double* p = sums + (off[k] >> 1);
    const __m128d s = _mm_loadu_pd(p);
    _mm_storeu_pd(p, Subtract ? _mm_sub_pd(s, f) : _mm_add_pd(s, f));
  };
  apply(0, _mm256_castpd256_pd128(t0));
  apply(1, _mm256_castpd256_pd128(t1));
  apply(2, _mm256_extractf128_pd(t0, 1));
  apply(3, _mm256_extractf128_pd(t1, 1));
}
// Compaction (integrator.hpp, "contacts in full packs"): the lanes set in m moved to
// the front of v, in lane order (the rest are the next row's to overwrite).
namespace detail {
struct CompressTable {
  alignas(32) std::int32_t d[16][8];
  constexpr CompressTable() : d{} {
    for (int m = 0; m < 16; ++m) {
      int k = 0;
      for (int l = 0; l < 4; ++l)
        if ((m >> l) & 1) d[m][k++] = l;
    }
  }
};
inline constexpr CompressTable kCompress{};
}  // namespace detail
struct Compress {
  __m256i perm;
  explicit Compress(Mask m)
      : perm(_mm256_load_si256(reinterpret_cast<const __m256i*>(detail::kCompress.d[m & 15]))) {}
  void store(std::int32_t* out, __m128i v) const {
    _mm_storeu_si128(
        reinterpret_cast<__m128i*>(out),
        _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_zextsi128_si256(v), perm)));
  }
};
inline __m128i load_i32(const std::int32_t* p) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
}
inline __m128i iota_plus(std::int32_t a, std::int32_t step) {
  return _mm_add_epi32(_mm_set1_epi32(a), _mm_setr_epi32(0, step, 2 * step, 3 * step));
}
inline int popcount(Mask m) { return __builtin_popcount(unsigned(m)); }
// The (x, y) pairs of 4 consecutive grains as two packs, and zero again: four 128-bit
// loads, each the size of the scatter's stores, which may still be in flight (a wider
// load over two of them could not take their values forwarded).
inline void take_pairs(double* ins, VD& fx, VD& fy) {
  static constexpr std::int32_t kConsecutive[4] = {0, 2, 4, 6};
  load_record_pairs(ins, kConsecutive, fx, fy);
  _mm256_storeu_pd(ins, _mm256_setzero_pd());
  _mm256_storeu_pd(ins + 4, _mm256_setzero_pd());
}
inline void load_pair_forces(const double* pf, const std::int32_t* e, VD& fx, VD& fy) {
  const auto two = [&](int k) {  // entries k, k + 2
    return _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(pf + 2 * std::size_t(e[k]))),
                                _mm_loadu_pd(pf + 2 * std::size_t(e[k + 2])), 1);
  };
  const __m256d p = two(0), q = two(1);
  fx = {_mm256_unpacklo_pd(p, q)};
  fy = {_mm256_unpackhi_pd(p, q)};
}

#else  // ---- portable lanes ---------------------------------------------------------

constexpr bool kRecords = false;  // one grain at a time: plain loads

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
inline VD gather(const double* base, VI idx) { UTUBE_LANES(VD, base[idx.v[k]]); }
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
using Lanes = Mask;
inline Lanes lanes(Mask m) { return m; }
inline Lanes less(VD a, VD b) { return a < b; }
inline Mask mask_bits(Lanes m) { return m; }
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

#if !UTUBE_SIMD_AVX2 && !UTUBE_SIMD_AVX512
inline void load_records(const double*, const std::int32_t*, VD&, VD&, VD&, VD&) {}
inline void store_pair_forces(double*, VD, VD) {}
inline void load_pair_forces(const double*, const std::int32_t*, VD&, VD&) {}
inline void store_records(double*, VD, VD, VD, VD) {}
#endif
// r = sqrt(x) and inv_r = 1/sqrt(x) for eq. 1 (contact.hpp): from the inverse, r = x
// inv_r, where it is an estimate; avx2's (above) takes the root itself first.
#if !UTUBE_SIMD_AVX2
template <class R>
inline void root_and_inverse(R x, R& r, R& inv_r) {
  inv_r = inv_sqrt(x);
  r = x * inv_r;
}
#else
inline void root_and_inverse(VF x, VF& r, VF& inv_r) {
  inv_r = inv_sqrt(x);
  r = x * inv_r;
}
#endif
#if !UTUBE_SIMD_AVX2  // the scattered in sums are avx2's (integrator.hpp)
constexpr bool kScatterIn = false;
inline void load_record_pairs(const double*, const std::int32_t*, VD&, VD&) {}
template <bool Subtract>
inline void scatter_pairs(double*, const std::int32_t*, VD, VD) {}
inline void take_pairs(double*, VD&, VD&) {}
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

}  // namespace simd
UTUBE_ARCH_END
}  // namespace utube
