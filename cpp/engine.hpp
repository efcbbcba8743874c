// The engine as the bindings see it: one interface over the copies of the engine
// compiled for each vector path (arch.hpp). A call through it is one virtual call per
// step() or per query, never per grain or per pair; the time loop runs inside.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "simulation.hpp"

namespace utube {

class EngineApi {
 public:
  virtual ~EngineApi() = default;
  virtual const char* simd() const = 0;  // the path this engine was compiled for
  virtual bool records() const = 0;      // partners from grain records, not gathers
  virtual bool sorted() const = 0;       // grains stored in cell order (Simulation's sort)
  virtual std::vector<std::uint32_t> slots() const = 0;  // where each grain is stored

  virtual const Config& config() const = 0;
  virtual int threads() const = 0;
  virtual void set_threads(int t) = 0;
  virtual bool monodisperse() const = 0;
  virtual bool friction() const = 0;
  virtual bool soft_walls() const = 0;
  virtual bool rotation() const = 0;
  virtual std::size_t memory_bytes() const = 0;

  virtual void step(std::uint64_t n_steps) = 0;
  virtual std::size_t n() const = 0;
  virtual double time() const = 0;
  virtual std::uint64_t step_count() const = 0;
  virtual std::uint64_t step_origin() const = 0;
  virtual void set_time_origin_here() = 0;
  virtual bool drive_enabled() const = 0;
  virtual void set_drive_enabled(bool on) = 0;

  virtual double* pos() = 0;  // [x..., y...], 2N
  virtual double* vel() = 0;
  virtual double* force() = 0;
  virtual double* omega() = 0;  // N, empty without rotation
  virtual double* torque() = 0;
  virtual const double* radius() const = 0;
  virtual const double* mass() const = 0;
  // The neighbour list's reference positions [x..., y...], empty before the first
  // build.
  virtual std::vector<double> reference_positions() const = 0;
  virtual void restore(const std::vector<double>& pos, const std::vector<double>& vel,
                       const std::vector<double>& force, const std::vector<double>& ref,
                       std::uint64_t step, std::uint64_t step0, const std::vector<double>& omega,
                       const std::vector<double>& torque, const std::vector<double>& gas_force) = 0;
  // [air] (air.hpp): the gas or null, its force on each grain [x..., y...] by id, the
  // step of its last gas step, and its state put back from a checkpoint.
  virtual const Gas* gas() const = 0;
  virtual Gas* gas() = 0;
  virtual const double* gas_force() const = 0;
  virtual std::uint64_t gas_step() const = 0;
  virtual void restore_gas(const std::vector<double>& p, const std::vector<double>& eps,
                           std::uint64_t step) = 0;

  virtual double kinetic_energy() const = 0;
  virtual double potential_energy() const = 0;
  virtual double contact_energy() const = 0;
  virtual double max_overlap() const = 0;
  virtual double max_wall_overlap() const = 0;
  virtual double peak_overlap() const = 0;
  virtual void reset_peak_overlap() = 0;
  virtual HeightDifference height_difference() const = 0;
  virtual std::vector<std::uint32_t> contacts() const = 0;
  virtual ContactForces contact_forces() const = 0;
  virtual void wall_candidates(std::vector<std::uint32_t>& grain,
                               std::vector<std::uint32_t>& wall) const = 0;
  virtual std::uint64_t neighbour_builds() const = 0;
  virtual std::size_t neighbour_pairs() const = 0;
  virtual std::size_t neighbour_slots() const = 0;
  virtual std::uint64_t wall_collisions() const = 0;
  virtual std::uint64_t wall_put_backs() const = 0;
#if UTUBE_PROFILING  // the profiling build's counters (profile.hpp)
  virtual const PhaseCycles& phase_cycles() const = 0;
  virtual void reset_phase_cycles(std::uint64_t stride) = 0;
#endif
};

// The factory each path's translation unit defines (UTUBE_DEFINE_ENGINE_FACTORY):
// container, config, positions, velocities, radii, masses, threads, records, sort.
using EngineMaker = std::unique_ptr<EngineApi>(const Container&, const Config&,
                                               const std::vector<double>&,
                                               const std::vector<double>&,
                                               const std::vector<double>&,
                                               const std::vector<double>&, int, bool, bool);
using EngineFactory = EngineMaker*;

UTUBE_ARCH_BEGIN

// The engine of this translation unit's path behind the interface.
class EngineImpl final : public EngineApi {
 public:
  EngineImpl(const Container& c, const Config& cfg, const std::vector<double>& pos,
             const std::vector<double>& vel, const std::vector<double>& radius,
             const std::vector<double>& mass, int threads, bool records, bool sort)
      : s_(c, cfg, pos, vel, radius, mass, threads, records, sort) {}
  const char* simd() const override { return UTUBE_ARCH_NAME; }
  bool records() const override { return s_.records(); }
  bool sorted() const override { return s_.sorted(); }
  std::vector<std::uint32_t> slots() const override { return s_.slots(); }
  const Config& config() const override { return s_.config(); }
  int threads() const override { return s_.threads(); }
  void set_threads(int t) override { s_.set_threads(t); }
  bool monodisperse() const override { return s_.monodisperse(); }
  bool friction() const override { return s_.friction(); }
  bool soft_walls() const override { return s_.soft_walls(); }
  bool rotation() const override { return s_.rotation(); }
  std::size_t memory_bytes() const override { return s_.memory_bytes(); }
  void step(std::uint64_t n_steps) override { s_.step(n_steps); }
  std::size_t n() const override { return s_.n(); }
  double time() const override { return s_.time(); }
  std::uint64_t step_count() const override { return s_.step_count(); }
  std::uint64_t step_origin() const override { return s_.step_origin(); }
  void set_time_origin_here() override { s_.set_time_origin_here(); }
  bool drive_enabled() const override { return s_.drive_enabled(); }
  void set_drive_enabled(bool on) override { s_.set_drive_enabled(on); }
  double* pos() override { return s_.pos(); }
  double* vel() override { return s_.vel(); }
  double* force() override { return s_.force(); }
  double* omega() override { return s_.omega(); }
  double* torque() override { return s_.torque(); }
  const double* radius() const override { return s_.radius(); }
  const double* mass() const override { return s_.mass(); }
  std::vector<double> reference_positions() const override { return s_.reference_positions(); }
  void restore(const std::vector<double>& pos, const std::vector<double>& vel,
               const std::vector<double>& force, const std::vector<double>& ref, std::uint64_t step,
               std::uint64_t step0, const std::vector<double>& omega,
               const std::vector<double>& torque, const std::vector<double>& gas_force) override {
    s_.restore(pos, vel, force, ref, step, step0, omega, torque, gas_force);
  }
  const Gas* gas() const override { return s_.gas(); }
  Gas* gas() override { return s_.gas(); }
  const double* gas_force() const override { return s_.gas_force(); }
  std::uint64_t gas_step() const override { return s_.gas_step(); }
  void restore_gas(const std::vector<double>& p, const std::vector<double>& eps,
                   std::uint64_t step) override {
    s_.restore_gas(p, eps, step);
  }
  double kinetic_energy() const override { return s_.kinetic_energy(); }
  double potential_energy() const override { return s_.potential_energy(); }
  double contact_energy() const override { return s_.contact_energy(); }
  double max_overlap() const override { return s_.max_overlap(); }
  double max_wall_overlap() const override { return s_.max_wall_overlap(); }
  double peak_overlap() const override { return s_.peak_overlap(); }
  void reset_peak_overlap() override { s_.reset_peak_overlap(); }
  HeightDifference height_difference() const override { return s_.height_difference(); }
  std::vector<std::uint32_t> contacts() const override { return s_.contacts(); }
  ContactForces contact_forces() const override { return s_.contact_forces(); }
  void wall_candidates(std::vector<std::uint32_t>& grain,
                       std::vector<std::uint32_t>& wall) const override {
    s_.wall_candidates(grain, wall);
  }
  std::uint64_t neighbour_builds() const override { return s_.neighbours().builds; }
  std::size_t neighbour_pairs() const override { return s_.neighbours().pairs; }
  std::size_t neighbour_slots() const override { return s_.neighbours().out_j.size(); }
  std::uint64_t wall_collisions() const override { return s_.wall_stats().collisions; }
  std::uint64_t wall_put_backs() const override { return s_.wall_stats().put_backs; }
#if UTUBE_PROFILING
  const PhaseCycles& phase_cycles() const override { return s_.phase_cycles(); }
  void reset_phase_cycles(std::uint64_t stride) override { s_.reset_phase_cycles(stride); }
#endif

 private:
  Simulation s_;
};

UTUBE_ARCH_END

}  // namespace utube

// Defines utube::make_engine_<path>, the factory of the including translation unit's
// path; each of bindings.cpp, engine_avx2.cpp and engine_avx512.cpp uses it once.
#define UTUBE_DEFINE_ENGINE_FACTORY                                                              \
  namespace utube {                                                                              \
  std::unique_ptr<EngineApi> UTUBE_CAT(make_engine_, UTUBE_ARCH)(                                \
      const Container& c, const Config& cfg, const std::vector<double>& pos,                     \
      const std::vector<double>& vel, const std::vector<double>& radius,                         \
      const std::vector<double>& mass, int threads, bool records, bool sort) {                   \
    return std::make_unique<EngineImpl>(c, cfg, pos, vel, radius, mass, threads, records, sort); \
  }                                                                                              \
  }
