// Gravity plus the vertical drive, seen in the tube's frame.
//
// Sine (the paper): the tube moves as y_tube(t) = -A sin(w t), so its acceleration is
// A w^2 sin(w t) and every grain feels g_eff(t) = -(g + A w^2 sin(w t)) along y.
// Triangular: the tube's acceleration is a triangle wave of the same phase and period,
// a0 tri(w t) with tri(x) = (2/pi) asin(sin x); its motion then has the amplitude
// A = a0 pi^2 / (12 w^2) (the Fourier series of the twice-integrated triangle), so for
// a given A the peak acceleration is a0 = 12 A w^2 / pi^2, 1.22 times the sine's.
// In both, the tube's velocity has zero mean: it oscillates about a fixed point.
// t = 0 is the start of shaking. Units: A in d, w in 1/t0, g in d/t0^2.
#pragma once
#include <cmath>

namespace utube {

enum class Waveform : int { Sine = 0, Triangle = 1 };

struct Drive {
  double g;          // d/t0^2
  double amplitude;  // A, d
  double omega;      // w, 1/t0
  bool enabled;      // false: plain gravity (settling, box checks)
  Waveform waveform;

  // Peak acceleration of the tube (d/t0^2).
  double peak_acceleration() const {
    return waveform == Waveform::Triangle ? 12.0 * amplitude * omega * omega / (M_PI * M_PI)
                                          : amplitude * omega * omega;
  }

  double g_eff(double t) const {
    if (!enabled) return -g;
    if (waveform == Waveform::Triangle)
      return -(g + peak_acceleration() * (2.0 / M_PI) * std::asin(std::sin(omega * t)));
    return -(g + amplitude * omega * omega * std::sin(omega * t));
  }
  // The tube's own velocity in the lab, dy_tube/dt (zero mean): what turns a velocity
  // in the tube's frame into one in the lab (walls.frame = "lab"). Sine: -A w cos(w t).
  // Triangular: (a0/w) F(x), x = w t, F' = tri, F = x^2/pi - pi/4 on [-pi/2, pi/2] and
  // pi/4 - (x - pi)^2/pi on [pi/2, 3pi/2], periodic.
  double tube_velocity(double t) const {
    if (!enabled) return 0.0;
    if (waveform == Waveform::Triangle) {
      const double x = std::remainder(omega * t - 0.5 * M_PI, 2.0 * M_PI) + 0.5 * M_PI;
      const double F = x <= 0.5 * M_PI ? x * x / M_PI - 0.25 * M_PI
                                       : 0.25 * M_PI - (x - M_PI) * (x - M_PI) / M_PI;
      return peak_acceleration() / omega * F;
    }
    return -amplitude * omega * std::cos(omega * t);
  }
};

}  // namespace utube
