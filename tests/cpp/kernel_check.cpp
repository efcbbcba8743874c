// The pair kernel and the rough-wall rule of whatever vector path this file is
// compiled for (cpp/arch.hpp picks it from the flags), on a fixed dense packing in a
// shaken box (partners by gathers, or from grain records with the argument
// "records"; with "tilted", a tilted drive and tube and the lab-frame wall rule, so
// the kicks' x terms run): prints the path, the forces at the start, then positions,
// velocities and the wall collision count after 400 steps, as hex floats (exact). cross_check.sh
// compiles it for each x86 path and for aarch64 (run under qemu-user) and compares
// every build's numbers with the x86 scalar build's.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "simulation.hpp"

using namespace utube;

int main(int argc, char** argv) {
  // "records": partners from grain records (vector paths), else by gathers.
  bool records = false, tilted = false;
  for (int k = 1; k < argc; ++k) {
    records = records || std::string(argv[k]) == "records";
    tilted = tilted || std::string(argv[k]) == "tilted";
  }
  // A jittered triangular lattice at 3 % overlap with random velocities (a fixed
  // 64-bit LCG, so every build sees the same numbers), next to the floor and walls.
  const int side = 12;
  const double spacing = 0.97, L = 14.0;
  std::uint64_t state = 12345;
  auto uniform = [&] {  // in [-1, 1)
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) * 0x1.0p-52 - 1.0;
  };
  std::vector<double> x, y, vx, vy, radius, mass;
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c) {
      x.push_back(0.52 + spacing * (c + 0.5 * (r % 2)) + 0.01 * uniform());
      y.push_back(0.52 + spacing * 0.8660254037844386 * r + 0.01 * uniform());
      vx.push_back(uniform());
      vy.push_back(uniform());
      const double d = 1.0 + 0.05 * uniform();
      radius.push_back(0.5 * d);
      mass.push_back(0.25 * M_PI * d * d);
    }
  const std::size_t n = x.size();
  std::vector<double> pos(x), vel(vx);
  pos.insert(pos.end(), y.begin(), y.end());
  vel.insert(vel.end(), vy.begin(), vy.end());

  Config cfg{};
  cfg.contact = ContactParams{20000.0, 20.0, 20.0, 0.5, DashpotMass::Reduced};
  cfg.walls =
      WallParams{WallModel::Rough, 0.9, WallFrame::Tube, WallTrigger::Approach, 20000.0, 20.0, 0.5};
  cfg.drive = Drive{1.0, 0.1, 4.0, true, Waveform::Sine};
  if (tilted) {
    cfg.drive.tilt = 10.0;
    cfg.drive.gravity_tilt = -5.0;
    cfg.walls.frame = WallFrame::Lab;
  }
  cfg.arms = Arms{false, 0, 0, 0, 0, 0};
  cfg.dt = 1e-4;
  cfg.skin = 0.2;
  cfg.max_overlap = 0.2;
  cfg.dashpot = DashpotVelocity::Predicted;
  cfg.precision = Precision::Double;
  cfg.specialise = true;
  cfg.seed = 7;
  cfg.rotation = false;
  Simulation sim(Container::box(L, L), cfg, pos, vel, radius, mass, 1, records);

  std::printf("path %s\n", UTUBE_ARCH_NAME);
  sim.step(0);
  for (std::size_t i = 0; i < 2 * n; ++i) std::printf("force %zu %a\n", i, sim.force()[i]);
  sim.step(400);
  for (std::size_t i = 0; i < 2 * n; ++i) std::printf("pos %zu %a\n", i, sim.pos()[i]);
  for (std::size_t i = 0; i < 2 * n; ++i) std::printf("vel %zu %a\n", i, sim.vel()[i]);
  std::printf("wall_collisions %llu\n", (unsigned long long)sim.wall_stats().collisions);
  return 0;
}
