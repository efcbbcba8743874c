// Cycle counters of the time loop's phases, for the profiling build only
// (docs/performance.md, "Where the time goes"; benchmarks/phase_cycles.py reads them).
//
// CMake's UTUBE_PROFILE=ON defines UTUBE_PROFILE=1. Without it (the default, and every
// shipped build) UTUBE_PROF(...) expands to nothing, UTUBE_PROFILING is 0 and this
// file declares nothing else: the engine's code, and so its bits, are those of a build
// without it (the extension is byte for byte the same).
//
// Two kinds of counter, read from the time-stamp counter (TSC):
// - coarse phases, each timed whole at its boundaries every step with a plain rdtsc
//   (a few per step against the tens of thousands of cycles a step takes): the
//   neighbour list (re-sort and build), the fused sweep over the packs (pair forces,
//   soft walls and the update, pack by pack), the hard walls' pass, the serial part of
//   a step, the start, entry pass and end of a step() call, and the call as a whole;
// - fine phases inside the sweep, which are interleaved pack by pack and too short to
//   time at every pack (a fenced TSC read costs tens of cycles, a pack a few hundred):
//   one pack in `stride` is timed at its inner boundaries (lfence-fenced reads), the
//   sampled pack moving over the grains from step to step, and the sweep's coarse
//   total is split in the proportions of the samples (stride 0: no samples).
// Counts are those of thread 0 (one thread: everything); the fine samples are taken
// only with one thread.
#pragma once
#include <cstdint>

#if defined(UTUBE_PROFILE) && UTUBE_PROFILE
#define UTUBE_PROFILING 1
#if !(defined(__x86_64__) || defined(__i386__))
#error "UTUBE_PROFILE reads the x86 time-stamp counter"
#endif
#include <x86intrin.h>

#include <algorithm>
#include <vector>
#define UTUBE_PROF(...) __VA_ARGS__
#else
#define UTUBE_PROFILING 0
#define UTUBE_PROF(...)
#endif

#if UTUBE_PROFILING
namespace utube {

// Coarse phases (timed whole): the start of a step() call (the views' check, and a new
// state's list and forces), its entry pass (the first kick and drift), the list's
// re-sort and build, the sweep, the hard walls' pass, the serial part of each step,
// the end of the call (the views written), and the call as a whole (unfiltered).
enum class Prof : int {
  Pre,
  Entry,
  ListSort,
  ListBuild,
  Sweep,
  HardWalls,
  Serial,
  Post,
  Call,
  // The portable path's update pass (integrator.hpp, update_range), inside the sweep:
  // timed whole, as it is not interleaved with the pairs there.
  Update,
  Count
};
inline const char* const kProfNames[] = {"pre",   "entry",      "list_sort", "list_build",
                                         "sweep", "hard_walls", "serial",    "post",
                                         "call",  "update"};
// Fine phases of a sampled pack: its out pairs (pair_pack), its soft walls, its in pairs
// (the partners' forces read back, finish_pack) and its update (kicks, drift, records).
enum class Fine : int { PairsOut, SoftWalls, PairsIn, Update, Count };
inline const char* const kFineNames[] = {"pairs_out", "soft_walls", "pairs_in", "update"};

inline std::uint64_t tsc() { return __rdtsc(); }
inline std::uint64_t tsc_fenced() {
  _mm_lfence();
  const std::uint64_t t = __rdtsc();
  _mm_lfence();
  return t;
}

// One phase's intervals. On a machine shared with other work the process is taken off
// its core now and then, for a time slice (a millisecond or more), and the TSC runs on:
// an interval longer than 4 times the phase's shortest so far plus 2^18 ticks (0.1 ms at
// 2.6 GHz; a step of the paper scene takes about 0.02 ms, a list build 0.1 ms) is counted
// apart as `dropped`; readers credit each dropped interval with the mean of the kept
// ones. (Interrupts, microseconds, stay in.)
struct Interval {
  std::uint64_t sum = 0, n = 0, dropped_sum = 0, dropped_n = 0;
  std::uint64_t shortest = ~std::uint64_t(0);
  void add(std::uint64_t d, std::uint64_t cap) {
    if (d > cap) {
      dropped_sum += d;
      ++dropped_n;
    } else {
      sum += d;
      ++n;
    }
  }
  void add(std::uint64_t d) {
    add(d, shortest == ~std::uint64_t(0) ? shortest : 4 * shortest + (std::uint64_t(1) << 18));
    shortest = d < shortest ? d : shortest;
  }
};

struct PhaseCycles {
  Interval coarse[int(Prof::Count)];
  Interval fine[int(Fine::Count)];
  std::uint64_t samples = 0;  // packs sampled
  std::uint64_t sampled_grains = 0;
  std::uint64_t steps = 0;  // time steps taken by step() calls
  std::uint64_t calls = 0;  // step() calls
  std::uint64_t stride = 61;
  std::uint64_t pack = 0;  // packs swept, for the sampling
  bool on = false;         // the pack now swept is sampled
  std::uint64_t last = 0;

  void add(Prof p, std::uint64_t t0) {
    const std::uint64_t d = tsc() - t0;
    if (p == Prof::Call)
      coarse[int(p)].add(d, ~std::uint64_t(0));
    else
      coarse[int(p)].add(d);
  }
  void begin_pack(std::size_t grains) {
    on = stride != 0 && ++pack % stride == 0;
    if (on) {
      ++samples;
      sampled_grains += grains;
      last = tsc_fenced();
    }
  }
  void mark(Fine f) {  // a pack's phase: never 65536 ticks unless interrupted
    if (!on) return;
    const std::uint64_t t = tsc_fenced();
    fine[int(f)].add(t - last, 65536);
    last = t;
  }
  void end_pack() {
    mark(Fine::Update);
    on = false;
  }
  void reset(std::uint64_t new_stride) {
    *this = PhaseCycles{};
    stride = new_stride;
  }
};

// The counters the kernels of integrator.hpp mark (set by the running Simulation for
// its sweep, with one thread; null otherwise).
inline PhaseCycles* g_probe = nullptr;
inline void probe_mark(Fine f) {
  if (g_probe != nullptr) g_probe->mark(f);
}

// The TSC ticks an empty interval between two fenced reads shows (the median of many):
// what each fine interval over-counts.
inline double tsc_empty_interval() {
  std::vector<std::uint64_t> d(4096);
  for (auto& x : d) {
    const std::uint64_t a = tsc_fenced();
    x = tsc_fenced() - a;
  }
  std::nth_element(d.begin(), d.begin() + 2048, d.end());
  return double(d[2048]);
}

}  // namespace utube
#endif
