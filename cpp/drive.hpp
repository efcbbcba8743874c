// Gravity plus the vertical drive, seen in the tube's frame.
// The tube moves as y_tube(t) = -A sin(w t), so its acceleration is A w^2 sin(w t)
// and every grain feels g_eff(t) = -(g + A w^2 sin(w t)) along y. t = 0 is the start
// of shaking. Units: A in d, w in 1/t0, g in d/t0^2.
#pragma once
#include <cmath>

namespace utube {

struct Drive {
  double g;          // d/t0^2
  double amplitude;  // A, d
  double omega;      // w, 1/t0
  bool enabled;      // false: plain gravity (settling, box checks)

  double g_eff(double t) const {
    if (!enabled) return -g;
    return -(g + amplitude * omega * omega * std::sin(omega * t));
  }
  // The tube's own velocity in the lab, dy_tube/dt = -A w cos(w t): what turns a
  // velocity in the tube's frame into one in the lab (walls.frame = "lab").
  double tube_velocity(double t) const {
    if (!enabled) return 0.0;
    return -amplitude * omega * std::cos(omega * t);
  }
};

}  // namespace utube
