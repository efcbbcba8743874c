// Counter-based random numbers for wall collisions (Philox4x32-10, Salmon et al.,
// SC'11). A draw is a pure function of (seed, step, grain, wall): the generator's
// whole state is the seed plus the step counter, so runs are bit-identical whatever
// the order or thread in which collisions are processed, and a checkpoint that
// stores (seed, step) resumes the stream exactly.
#pragma once
#include <array>
#include <cstdint>

namespace utube {

struct Philox4x32 {
  using Block = std::array<std::uint32_t, 4>;

  static inline void mulhilo(std::uint32_t a, std::uint32_t b, std::uint32_t& hi,
                             std::uint32_t& lo) {
    const std::uint64_t p = std::uint64_t(a) * std::uint64_t(b);
    hi = std::uint32_t(p >> 32);
    lo = std::uint32_t(p);
  }

  static inline Block generate(Block ctr, std::uint64_t key64) {
    std::uint32_t k0 = std::uint32_t(key64), k1 = std::uint32_t(key64 >> 32);
    for (int round = 0; round < 10; ++round) {
      std::uint32_t hi0, lo0, hi1, lo1;
      mulhilo(0xD2511F53u, ctr[0], hi0, lo0);
      mulhilo(0xCD9E8D57u, ctr[2], hi1, lo1);
      ctr = {hi1 ^ ctr[1] ^ k0, lo1, hi0 ^ ctr[3] ^ k1, lo0};
      k0 += 0x9E3779B9u;
      k1 += 0xBB67AE85u;
    }
    return ctr;
  }

  // Uniform double in [0, 1) with 53 random bits.
  static inline double uniform(std::uint64_t seed, std::uint64_t step, std::uint32_t grain,
                               std::uint32_t wall) {
    const Block r = generate({std::uint32_t(step), std::uint32_t(step >> 32), grain, wall}, seed);
    const std::uint64_t bits = (std::uint64_t(r[0]) << 21) ^ std::uint64_t(r[1] >> 11);
    return double(bits & ((std::uint64_t(1) << 53) - 1)) * 0x1.0p-53;
  }
};

}  // namespace utube
