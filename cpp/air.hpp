// Interstitial gas (air.model = "darcy"): a coarse-grained isothermal ideal gas that
// flows through the grains by Darcy's law, after McNamara, Flekkoy and Maloy, Phys. Rev.
// E 61, 4054 (2000). docs/model.md ("Interstitial air") derives the equations and
// states every choice; this header is the gas as the time loop sees it, air.cpp the
// numerics.
//
// Units: lengths d, times t0, pressure p = P / P0 (P0 the ambient pressure, air.pressure).
// A disc of diameter d_i stands for a sphere of that diameter in a layer one grain
// diameter d deep, so a grain's volume is V_i = pi d_i^3 / 6 (d^3) and the solid volume
// fraction of a region of area A is s = sum V_i / A (2/3 of the area fraction for one
// size). The gas fraction (porosity) is eps = 1 - s.
//
// Per gas step of length dt_g (every air.gas_every grain steps), on a grid of cells c of
// volume V_c (open area times d), with s and the solid velocity u deposited from the
// grains by a smooth kernel:
//   (eps'_c p'_c - eps_c p_c) V_c / dt_g = - sum_f [ (eps p)_upwind (u_f . n_f) l_f ]
//                                         + sum_f Lambda kappa_f pbar_f (l_f / delta_f)
//                                             (p'_n - p'_c)
// (mass conservation of the gas in finite volumes: the gas carried with the grains,
// explicit, upwind; the Darcy flux relative to them, implicit, its coefficient pbar_f
// taken at the start of the step), with Lambda = P0 t0 / mu and kappa (d^2) from the
// solid fraction by Carman-Kozeny. Each grain then feels
//   F_i = - m_i Pi grad(p) / s,   Pi = P0 / (rho_s g d),
// grad(p) and s interpolated to the grain with its deposition weights: the pressure
// gradient on the mixture, shared among the grains by volume (an inertialess gas
// passes all of it to them).
//
// The gas code runs in one thread, in a translation unit of its own compiled with the
// baseline flags, so every vector path and thread count gives the same gas bits.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "walls.hpp"

namespace utube {

enum class AirModel : int { None = 0, Darcy = 1 };
// two_way: the grains feel the gas; one_way: the gas follows the grains and its force
// is computed (for diagnostics and error studies) but not applied.
enum class AirCoupling : int { TwoWay = 0, OneWay = 1 };

// What the engine is told of [air] (utube.simulation.engine_config): only
// dimensionless numbers; the physical scales stay in the Scene.
struct AirParams {
  AirModel model;
  AirCoupling coupling;
  double pressure_number;   // Pi = P0 / (rho_s g d): the pressure over a grain's weight per area
  double diffusion_number;  // Lambda = P0 t0 / mu: the gas's Darcy diffusion number
  double cell_size;         // d: the grid's target spacing
  std::uint32_t every;      // a gas step every `every` grain steps
};

// A gas step that went bad (non-finite or negative pressure, a failed factorisation);
// the engine turns it into a SimulationError that says when.
struct GasFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Permeability (d^2) at solid fraction s: Carman-Kozeny, with the Stokes limit of a
// dilute cell (air.cpp).
double air_permeability(double s);

// The grains as the gas sees them, in the engine's slot order.
struct GrainView {
  std::size_t n;
  const double *x, *y, *vx, *vy, *radius, *mass;
};

class Gas {
 public:
  Gas(const Container& c, const AirParams& p, std::size_t n_grains);
  ~Gas();
  Gas(const Gas&) = delete;
  Gas& operator=(const Gas&) = delete;

  // Take the grains' porosity where they are now as the gas's (a new state, or one a
  // user wrote), and their forces (fx, fy: N each) from the pressure as it is.
  void anchor(const GrainView& g, double* fx, double* fy);
  // Advance the pressure by dt_g (t0) to the grains where they are now, then their
  // forces. Throws GasFailure.
  void advance(const GrainView& g, double dt_g, double* fx, double* fy);

  // ---- the grid (row-major, y then x: cell (i, j) is j * nx + i) ---------------------
  std::size_t nx() const;
  std::size_t ny() const;
  const std::vector<double>& edges_x() const;        // nx + 1 grid lines (d)
  const std::vector<double>& edges_y() const;        // ny + 1
  const std::vector<double>& open_fraction() const;  // part of each cell inside the outline
  std::size_t n_fluid() const;                       // cells in the solve

  // ---- the state ------------------------------------------------------------------
  // p = P / P0 per cell (NaN outside the gas); the porosity eps of the last deposition
  // (NaN outside the gas; empty before the first).
  const double* pressure() const;
  const std::vector<double>& porosity() const;
  // Gas mass, sum eps_c p_c V_c (P0 d^3 / (R T)).
  double mass() const;
  // Pressure written from outside (tests, initial conditions): the gas cells' values,
  // each finite and > 0; the others are ignored.
  void set_pressure(const std::vector<double>& p);
  // Checkpoints: the pressure and porosity as pressure() and porosity() give them.
  void restore(const std::vector<double>& p, const std::vector<double>& eps);
  std::size_t memory_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace utube
