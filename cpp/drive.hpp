// Gravity plus the vertical drive, seen in the tube's frame.
// The tube moves as y_tube(t) = -A sin(w t), so its acceleration is A w^2 sin(w t)
// and every grain feels g_eff(t) = -(g + A w^2 sin(w t)) along y. t = 0 is the start
// of shaking. Units: A in d, w in 1/t0, g in d/t0^2.
#pragma once
#include <cmath>

namespace utube {

struct Drive {
  double g = 1.0;
  double amplitude = 0.0;  // A
  double omega = 0.0;      // w
  bool enabled = false;    // false: plain gravity (settling, box checks)

  double g_eff(double t) const {
    if (!enabled) return -g;
    return -(g + amplitude * omega * omega * std::sin(omega * t));
  }
};

}  // namespace utube
