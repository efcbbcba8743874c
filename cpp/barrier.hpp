// A barrier for the threads of the time loop: spin briefly, then yield.
//
// The loop's threads meet a few times per step. OpenMP's own barrier either spins
// (fast on idle cores, but on a busy machine a spinning thread holds the core that
// the thread it waits for needs: a barrier then costs a scheduler time slice) or
// sleeps (a sleeping virtual CPU wakes in tens of microseconds, several times per
// step). Here a waiting thread spins for about 50 us, then yields the core at each
// look, so it neither burns a shared core nor falls asleep.
#pragma once
#include <atomic>
#include <thread>

namespace utube {

class Barrier {
 public:
  explicit Barrier(int n) : n_(n) {}

  // Returns when all n threads have called wait(); what each wrote before is
  // visible to all after.
  void wait() {
    if (n_ == 1) return;
    const unsigned phase = phase_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == n_) {
      arrived_.store(0, std::memory_order_relaxed);
      phase_.store(phase + 1, std::memory_order_release);
      return;
    }
    for (int k = 0; phase_.load(std::memory_order_acquire) == phase; ++k) {
      if (k < kSpins)
        pause();
      else
        std::this_thread::yield();
    }
  }

 private:
  static constexpr int kSpins = 1000;
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  const int n_;
  alignas(64) std::atomic<int> arrived_{0};
  alignas(64) std::atomic<unsigned> phase_{0};
};

}  // namespace utube
