// Counter-based random numbers for wall collisions (Philox4x32-10, Salmon et al.,
// SC'11). A draw is a pure function of (seed, step, grain, wall): the generator's
// whole state is the seed plus the step counter, so runs are bit-identical whatever
// the order or thread in which collisions are processed, and a checkpoint that
// stores (seed, step) resumes the stream exactly.
#pragma once
#include <cstdint>

#include "simd.hpp"

namespace utube {
UTUBE_ARCH_BEGIN

// Written once over the word type U: std::uint64_t for one stream, simd::VU for W
// streams at once (each 64-bit lane holds a 32-bit word); both give the same bits.
struct Philox4x32 {
  template <class U>
  static inline void generate(U& c0, U& c1, U& c2, U& c3, std::uint64_t key64) {
    using namespace simd;
    const U lo_mask = splat_u<U>(0xFFFFFFFFu);
    std::uint32_t k0 = std::uint32_t(key64), k1 = std::uint32_t(key64 >> 32);
    for (int round = 0; round < 10; ++round) {
      const U p0 = mul32(c0, 0xD2511F53u), p1 = mul32(c2, 0xCD9E8D57u);
      const U n0 = shr(p1, 32) ^ c1 ^ splat_u<U>(k0), n2 = shr(p0, 32) ^ c3 ^ splat_u<U>(k1);
      c1 = p1 & lo_mask;
      c3 = p0 & lo_mask;
      c0 = n0;
      c2 = n2;
      k0 += 0x9E3779B9u;
      k1 += 0xBB67AE85u;
    }
  }

  // Uniform in [0, 1) with 53 random bits from the first two words.
  template <class U>
  static inline auto to_unit(U r0, U r1) {
    using namespace simd;
    const U bits = (shl(r0, 21) ^ shr(r1, 11)) & splat_u<U>((std::uint64_t(1) << 53) - 1);
    return to_double(bits) * Real<decltype(to_double(bits))>::splat(0x1.0p-53);
  }

  // The draw for (seed, step, grain, wall).
  static inline double uniform(std::uint64_t seed, std::uint64_t step, std::uint32_t grain,
                               std::uint32_t wall) {
    std::uint64_t c0 = std::uint32_t(step), c1 = std::uint32_t(step >> 32), c2 = grain, c3 = wall;
    generate(c0, c1, c2, c3, seed);
    return to_unit(c0, c1);
  }
};

UTUBE_ARCH_END
}  // namespace utube
