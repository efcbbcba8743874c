// The engine: state, the time loop (velocity Verlet), forces and wall collisions.
//
// State is a structure of arrays. Positions and velocities each live in one buffer
// of 2N doubles, all x then all y, so Python sees them as (N, 2) views with strides
// (8, 8N) and the inner loops read unit-stride x and y streams. Grain i is row i for
// the whole run: the engine never reorders its arrays.
//
// One step (kick-drift-kick, the LAMMPS form):
//   v += dt/2 a(t);  r += dt v;  wall collisions;  rebuild the list if needed;
//   a(t+dt) from r(t+dt) and the velocity the dashpot sees;  v += dt/2 a(t+dt).
// The dashpot and friction see either the half-step velocity v(t+dt/2) ("half_step",
// as LAMMPS) or the prediction v(t+dt/2) + dt/2 a(t) ("predicted", second-order
// accurate for the damping terms). The choice is a template switch, as is friction.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact.hpp"
#include "drive.hpp"
#include "neighbour.hpp"
#include "walls.hpp"

namespace utube {

// A run that went bad: non-finite values, runaway overlap, a grain out of the box.
struct SimulationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class DashpotVelocity : int { HalfStep = 0, Predicted = 1 };

struct Arms {  // the two arms of a U-tube, for Delta y (SPEC 3)
  bool defined = false;
  double left_x0 = 0, left_x1 = 0, right_x0 = 0, right_x1 = 0, y0 = 0;
};

struct Config {
  ContactParams contact;
  WallParams walls;
  Drive drive;
  Arms arms;
  double dt = 1e-4;       // t0
  double skin = 0.2;      // d
  double max_overlap = 0.5;  // runaway limit, as a fraction of d_ij
  DashpotVelocity dashpot = DashpotVelocity::HalfStep;
  std::uint64_t seed = 0;
};

struct HeightDifference {
  double dy;
  std::uint64_t n_left, n_right;
};

class Simulation {
 public:
  Simulation(Container container, Config cfg, const std::vector<double>& pos,
             const std::vector<double>& vel, const std::vector<double>& radius,
             const std::vector<double>& mass)
      : c_(std::move(container)), cfg_(cfg), n_(radius.size()) {
    if (pos.size() != 2 * n_ || vel.size() != 2 * n_ || mass.size() != n_)
      throw std::invalid_argument("positions, velocities, radii and masses disagree in length");
    pos_ = pos;
    vel_ = vel;
    radius_ = radius;
    mass_ = mass;
    inv_mass_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) inv_mass_[i] = 1.0 / mass_[i];
    force_.assign(2 * n_, 0.0);
    pred_.assign(2 * n_, 0.0);
    friction_ = cfg_.contact.mu > 0.0 && cfg_.contact.gamma_s > 0.0;
  }

  // ---- state -------------------------------------------------------------------
  std::size_t n() const { return n_; }
  double* pos() { return pos_.data(); }
  double* vel() { return vel_.data(); }
  double* force() { return force_.data(); }
  const double* radius() const { return radius_.data(); }
  const double* mass() const { return mass_.data(); }
  const Container& container() const { return c_; }
  const Config& config() const { return cfg_; }
  const NeighbourList& neighbours() const { return nl_; }
  const std::vector<WallCandidate>& wall_candidates() const { return wall_cand_; }
  const WallStats& wall_stats() const { return wall_stats_; }

  std::uint64_t step_count() const { return step_; }
  std::uint64_t step_origin() const { return step0_; }
  double time() const { return double(std::int64_t(step_ - step0_)) * cfg_.dt; }
  void set_time_origin_here() { step0_ = step_; }
  void set_drive_enabled(bool on) { cfg_.drive.enabled = on; }
  bool drive_enabled() const { return cfg_.drive.enabled; }

  // Restore a saved state exactly (checkpoints): forces and the neighbour list's
  // reference positions are part of it, so stepping on is bit-identical.
  void restore(const std::vector<double>& pos, const std::vector<double>& vel,
               const std::vector<double>& force, const std::vector<double>& ref,
               std::uint64_t step, std::uint64_t step0) {
    if (pos.size() != 2 * n_ || vel.size() != 2 * n_ || force.size() != 2 * n_ ||
        ref.size() != 2 * n_)
      throw std::invalid_argument("checkpoint arrays do not match the number of grains");
    pos_ = pos;
    vel_ = vel;
    force_ = force;
    step_ = step;
    step0_ = step0;
    rebuild_from(ref.data(), ref.data() + n_);
    remember_state();
    dirty_ = false;
  }

  // ---- the time loop -------------------------------------------------------------
  void step(std::uint64_t n_steps) {
    if (user_changed_state()) dirty_ = true;
    if (dirty_) {
      check_finite();
      rebuild_from(pos_.data(), pos_.data() + n_);
      compute_forces_dispatch(vel_.data(), vel_.data() + n_);
      dirty_ = false;
    }
    const bool pred = cfg_.dashpot == DashpotVelocity::Predicted;
    if (friction_) {
      pred ? run<true, true>(n_steps) : run<true, false>(n_steps);
    } else {
      pred ? run<false, true>(n_steps) : run<false, false>(n_steps);
    }
    remember_state();
  }

  // ---- observables -----------------------------------------------------------------
  double kinetic_energy() const {
    double e = 0.0;
    for (std::size_t i = 0; i < n_; ++i)
      e += mass_[i] * (vel_[i] * vel_[i] + vel_[n_ + i] * vel_[n_ + i]);
    return 0.5 * e;
  }
  double potential_energy() const {  // plain gravity, tube frame, zero at y = 0
    double e = 0.0;
    for (std::size_t i = 0; i < n_; ++i) e += mass_[i] * pos_[n_ + i];
    return cfg_.drive.g * e;
  }
  // Elastic energy stored in contacts (k_n/2 overlap^2 summed over pairs).
  double contact_energy() const {
    double e = 0.0;
    for_each_contact([&](std::size_t, std::size_t, double overlap, double) {
      e += 0.5 * cfg_.contact.k_n * overlap * overlap;
    });
    return e;
  }
  HeightDifference height_difference() const {
    const Arms& a = cfg_.arms;
    if (!a.defined) return {NAN, 0, 0};
    double sl = 0, sr = 0;
    std::uint64_t nl = 0, nr = 0;
    for (std::size_t i = 0; i < n_; ++i) {
      const double x = pos_[i], y = pos_[n_ + i];
      if (y < a.y0) continue;
      if (x >= a.left_x0 && x <= a.left_x1) {
        sl += y;
        ++nl;
      } else if (x >= a.right_x0 && x <= a.right_x1) {
        sr += y;
        ++nr;
      }
    }
    const double dy = (nl && nr) ? sl / double(nl) - sr / double(nr) : NAN;
    return {dy, nl, nr};
  }
  // Overlapping pairs (i < j) from the neighbour list at the current positions.
  std::vector<std::uint32_t> contacts() const {
    std::vector<std::uint32_t> out;
    for_each_contact([&](std::size_t i, std::size_t j, double, double) {
      out.push_back(std::uint32_t(i));
      out.push_back(std::uint32_t(j));
    });
    return out;
  }
  // Largest (d_ij - r_ij) / d_ij seen by the force loop since the last reset.
  double peak_overlap() const { return 1.0 - std::sqrt(peak_ratio2_); }
  void reset_peak_overlap() { peak_ratio2_ = 1.0; }

  double max_overlap() const {  // largest (d_ij - r_ij) / d_ij now
    double m = 0.0;
    for_each_contact([&](std::size_t, std::size_t, double overlap, double d_ij) {
      m = std::fmax(m, overlap / d_ij);
    });
    return m;
  }

 private:
  template <class F>
  void for_each_contact(F&& f) const {
    const double* x = pos_.data();
    const double* y = pos_.data() + n_;
    if (nl_.start.size() != n_ + 1) return;
    for (std::size_t i = 0; i < n_; ++i) {
      for (std::uint32_t k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
        const std::uint32_t j = nl_.nbr[k];
        const double dx = x[i] - x[j], dy = y[i] - y[j];
        const double d_ij = radius_[i] + radius_[j];
        const double r2 = dx * dx + dy * dy;
        if (r2 < d_ij * d_ij) f(i, j, d_ij - std::sqrt(r2), d_ij);
      }
    }
  }

  template <bool Friction, bool Predicted>
  void run(std::uint64_t n_steps) {
    const double dt = cfg_.dt, h = 0.5 * dt;
    const double lim2 = 0.25 * cfg_.skin * cfg_.skin;
    double* x = pos_.data();
    double* y = pos_.data() + n_;
    double* vx = vel_.data();
    double* vy = vel_.data() + n_;
    double* fx = force_.data();
    double* fy = force_.data() + n_;
    const double* im = inv_mass_.data();
    const double* rx = nl_.ref.data();
    const double* ry = nl_.ref.data() + n_;

    for (std::uint64_t s = 0; s < n_steps; ++s) {
      const double g0 = cfg_.drive.g_eff(time());
      double max_d2 = 0.0, sum_d2 = 0.0;  // the sum carries any NaN, which fmax drops
      for (std::size_t i = 0; i < n_; ++i) {
        vx[i] += h * fx[i] * im[i];
        vy[i] += h * (fy[i] * im[i] + g0);
        x[i] += dt * vx[i];
        y[i] += dt * vy[i];
        const double ddx = x[i] - rx[i], ddy = y[i] - ry[i];
        const double d2 = ddx * ddx + ddy * ddy;
        max_d2 = std::fmax(max_d2, d2);
        sum_d2 += d2;
      }
      const bool nan_seen = !std::isfinite(sum_d2);
      ++step_;
      for (const WallCandidate& wc : wall_cand_) {
        const std::uint32_t i = wc.grain;
        if (collide_wall(c_, cfg_.walls, cfg_.seed, step_, i, wc.wall, x[i], y[i], vx[i], vy[i],
                         radius_[i], wall_stats_)) {
          const double ddx = x[i] - rx[i], ddy = y[i] - ry[i];
          max_d2 = std::fmax(max_d2, ddx * ddx + ddy * ddy);
        }
      }
      if (nan_seen || !(max_d2 <= lim2)) {
        check_finite();
        rebuild_from(x, y);
        rx = nl_.ref.data();
        ry = nl_.ref.data() + n_;
      }
      if constexpr (Predicted) {
        double* px = pred_.data();
        double* py = pred_.data() + n_;
        for (std::size_t i = 0; i < n_; ++i) {
          px[i] = vx[i] + h * fx[i] * im[i];
          py[i] = vy[i] + h * fy[i] * im[i];
        }
        compute_forces<Friction>(px, py);
      } else {
        compute_forces<Friction>(vx, vy);
      }
      const double g1 = cfg_.drive.g_eff(time());
      for (std::size_t i = 0; i < n_; ++i) {
        vx[i] += h * fx[i] * im[i];
        vy[i] += h * (fy[i] * im[i] + g1);
      }
    }
  }

  void compute_forces_dispatch(const double* vx, const double* vy) {
    friction_ ? compute_forces<true>(vx, vy) : compute_forces<false>(vx, vy);
  }

  // The pair loop, written once around the contact law.
  template <bool Friction>
  void compute_forces(const double* vx, const double* vy) {
    const double* x = pos_.data();
    const double* y = pos_.data() + n_;
    double* fx = force_.data();
    double* fy = force_.data() + n_;
    std::fill(force_.begin(), force_.end(), 0.0);
    const ContactParams p = cfg_.contact;
    const double* r = radius_.data();
    const double* m = mass_.data();
    const double over_lim = cfg_.max_overlap;
    double min_ratio2 = 1.0;  // smallest r_ij^2 / d_ij^2 over contacts: the peak overlap
    for (std::size_t i = 0; i < n_; ++i) {
      const double xi = x[i], yi = y[i], vxi = vx[i], vyi = vy[i], ri = r[i], mi = m[i];
      double fxi = 0.0, fyi = 0.0;
      for (std::uint32_t k = nl_.start[i], e = nl_.start[i + 1]; k < e; ++k) {
        const std::uint32_t j = nl_.nbr[k];
        const double dx = xi - x[j], dy = yi - y[j];
        const double d_ij = ri + r[j];
        const double r2 = dx * dx + dy * dy;
        if (r2 >= d_ij * d_ij) continue;
        const double m_r = mi * m[j] / (mi + m[j]);
        double fx_ij, fy_ij;
        contact_force<Friction>(p, dx, dy, vxi - vx[j], vyi - vy[j], r2, d_ij, m_r, fx_ij, fy_ij);
        fxi += fx_ij;
        fyi += fy_ij;
        fx[j] -= fx_ij;
        fy[j] -= fy_ij;
        min_ratio2 = std::fmin(min_ratio2, r2 / (d_ij * d_ij));
      }
      fx[i] += fxi;
      fy[i] += fyi;
    }
    peak_ratio2_ = std::fmin(peak_ratio2_, min_ratio2);
    if (min_ratio2 < (1.0 - over_lim) * (1.0 - over_lim)) report_runaway();
  }

  [[noreturn]] void report_runaway() const {
    std::size_t bi = 0, bj = 0;
    double worst = -1.0;
    for_each_contact([&](std::size_t i, std::size_t j, double overlap, double d_ij) {
      if (overlap / d_ij > worst) {
        worst = overlap / d_ij;
        bi = i;
        bj = j;
      }
    });
    std::ostringstream msg;
    msg << "runaway overlap at step " << step_ << " (t = " << time() << "): grains " << bi
        << " and " << bj << " overlap by " << worst << " of their contact distance, above the "
        << "limit integrator.max_overlap = " << cfg_.max_overlap
        << " (time step too large for k_n, or grains driven into each other)";
    throw SimulationError(msg.str());
  }

  void check_finite() const {
    const double pad = 1.0 + cfg_.skin;
    for (std::size_t i = 0; i < n_; ++i) {
      const double x = pos_[i], y = pos_[n_ + i], vx = vel_[i], vy = vel_[n_ + i];
      if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(vx) && std::isfinite(vy))) {
        std::ostringstream msg;
        msg << "non-finite state at step " << step_ << " (t = " << time() << "): grain " << i
            << " has position (" << x << ", " << y << ") and velocity (" << vx << ", " << vy
            << ")";
        throw SimulationError(msg.str());
      }
      if (x < c_.lo.x() - pad || x > c_.hi.x() + pad || y < c_.lo.y() - pad ||
          y > c_.hi.y() + pad) {
        std::ostringstream msg;
        msg << "grain " << i << " left the container at step " << step_ << " (t = " << time()
            << "): position (" << x << ", " << y << ")";
        throw SimulationError(msg.str());
      }
    }
  }

  void rebuild_from(const double* x, const double* y) {
    nl_.build(x, y, radius_.data(), n_, cfg_.skin, c_.lo.x(), c_.lo.y(), c_.hi.x(), c_.hi.y());
    build_wall_candidates(c_, x, y, radius_.data(), n_, cfg_.skin, wall_cand_);
  }

  void remember_state() {
    last_pos_ = pos_;
    last_vel_ = vel_;
  }
  bool user_changed_state() const {
    return last_pos_.size() != pos_.size() ||
           std::memcmp(last_pos_.data(), pos_.data(), pos_.size() * sizeof(double)) != 0 ||
           std::memcmp(last_vel_.data(), vel_.data(), vel_.size() * sizeof(double)) != 0;
  }

  Container c_;
  Config cfg_;
  std::size_t n_;
  std::vector<double> pos_, vel_, force_, pred_, radius_, mass_, inv_mass_;
  std::vector<double> last_pos_, last_vel_;  // to notice writes through the NumPy views
  NeighbourList nl_;
  std::vector<WallCandidate> wall_cand_;
  WallStats wall_stats_;
  std::uint64_t step_ = 0, step0_ = 0;
  double peak_ratio2_ = 1.0;
  bool friction_ = true;
  bool dirty_ = true;
};

}  // namespace utube
