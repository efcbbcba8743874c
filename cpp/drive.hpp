// Gravity plus the vertical drive, seen in the tube's frame.
//
// Sine (the paper): the tube moves as y_tube(t) = -A sin(w t), so its acceleration is
// A w^2 sin(w t) and every grain feels g_eff(t) = -(g + A w^2 sin(w t)) along y.
// Triangular: the tube's acceleration is a triangle wave of the same phase and period,
// a0 tri(w t) with tri(x) = (2/pi) asin(sin x); its motion then has the amplitude
// A = a0 pi^2 / (12 w^2) (the Fourier series of the twice-integrated triangle), so for
// a given A the peak acceleration is a0 = 12 A w^2 / pi^2, 1.22 times the sine's.
// In both, the tube's velocity has zero mean: it oscillates about a fixed point.
//
// Tilts (docs/model.md): the tube moves along the unit vector u = (sin alpha, cos alpha)
// (drive.tilt = alpha, from the tube's axis y, positive towards +x, the right arm), A
// and Gamma measured along u, so every grain feels -a(t) u; gravity is
// g (sin beta, -cos beta) (gravity.tilt = beta, positive towards +x). With both zero the
// field is the untilted one, computed by the untilted expressions: no x term exists,
// so an untilted scene runs the bits it ran before the tilts.
// t = 0 is the start of shaking. Units: A in d, w in 1/t0, g in d/t0^2, tilts in degrees.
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
  double tilt = 0.0;          // alpha, degrees: the drive's direction u from the tube's axis
  double gravity_tilt = 0.0;  // beta, degrees: gravity's direction from -y

  // Peak acceleration of the tube (d/t0^2).
  double peak_acceleration() const {
    return waveform == Waveform::Triangle ? 12.0 * amplitude * omega * omega / (M_PI * M_PI)
                                          : amplitude * omega * omega;
  }

  // -0.0 counts as zero, as in the scene.
  bool tilted() const { return tilt != 0.0 || gravity_tilt != 0.0; }

  // The tube's acceleration along u, a(t) (d/t0^2).
  double tube_acceleration(double t) const {
    if (!enabled) return 0.0;
    if (waveform == Waveform::Triangle)
      return peak_acceleration() * (2.0 / M_PI) * std::asin(std::sin(omega * t));
    return amplitude * omega * omega * std::sin(omega * t);
  }

  // The acceleration every free grain has in the tube's frame, y component:
  // -(g + a(t)) untilted, -(g cos beta + a(t) cos alpha) tilted.
  double g_eff(double t) const {
    if (!tilted()) return enabled ? -(g + tube_acceleration(t)) : -g;
    return -(g * std::cos(rad(gravity_tilt)) + tube_acceleration(t) * std::cos(rad(tilt)));
  }
  // Its x component, g sin beta - a(t) sin alpha: zero, and never used, untilted.
  double g_eff_x(double t) const {
    return g * std::sin(rad(gravity_tilt)) - tube_acceleration(t) * std::sin(rad(tilt));
  }
  // The tube's own velocity in the lab along u, dy_tube/dt untilted (zero mean): what
  // turns a velocity in the tube's frame into one in the lab (walls.frame = "lab"), as
  // tube_velocity(t) u. Sine: -A w cos(w t).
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
  // u, the direction the tube moves along (its lab velocity is tube_velocity(t) u).
  double u_x() const { return std::sin(rad(tilt)); }
  double u_y() const { return std::cos(rad(tilt)); }

  static double rad(double degrees) { return degrees * (M_PI / 180.0); }
};

}  // namespace utube
