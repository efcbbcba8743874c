// Neighbour search: a Verlet half list with a skin, built from a cell grid.
//
// Pairs (i, j) with r_ij < (d_i + d_j)/2 + skin are listed once, under the lower
// index i. The list stays valid until some grain has moved more than skin/2 from
// where it was at the build (then no unlisted pair can have come into contact).
// Builds are a pure function of the reference positions: the same positions give the
// same list in the same order, which is what makes checkpoint restarts bit-identical.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace utube {

class NeighbourList {
 public:
  std::vector<std::uint32_t> start;  // n + 1 offsets into nbr
  std::vector<std::uint32_t> nbr;    // j > i for every entry under i
  std::vector<double> ref;           // reference positions [x..., y...] of the last build
  std::uint64_t builds = 0;

  // Grid covering [lo, hi] with cells no smaller than the largest cutoff.
  void build(const double* x, const double* y, const double* radius, std::size_t n,
             double skin, double lo_x, double lo_y, double hi_x, double hi_y) {
    double r_max = 0.0;
    for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, radius[i]);
    const double cell = 2.0 * r_max + skin;
    nx_ = std::max<long>(1, long((hi_x - lo_x) / cell));
    ny_ = std::max<long>(1, long((hi_y - lo_y) / cell));
    lo_x_ = lo_x;
    lo_y_ = lo_y;
    inv_cx_ = double(nx_) / (hi_x - lo_x);
    inv_cy_ = double(ny_) / (hi_y - lo_y);

    // Counting sort of grains into cells (stable: grains of a cell in index order).
    cell_of_.resize(n);
    cell_start_.assign(std::size_t(nx_ * ny_) + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      cell_of_[i] = cell_index(x[i], y[i]);
      ++cell_start_[cell_of_[i] + 1];
    }
    for (std::size_t c = 0; c < std::size_t(nx_ * ny_); ++c) cell_start_[c + 1] += cell_start_[c];
    sorted_.resize(n);
    fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted_[fill_[cell_of_[i]]++] = std::uint32_t(i);

    start.assign(n + 1, 0);
    nbr.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const long ci = long(cell_of_[i]);
      const long cx = ci % nx_, cy = ci / nx_;
      for (long oy = -1; oy <= 1; ++oy) {
        const long yy = cy + oy;
        if (yy < 0 || yy >= ny_) continue;
        for (long ox = -1; ox <= 1; ++ox) {
          const long xx = cx + ox;
          if (xx < 0 || xx >= nx_) continue;
          const std::size_t c = std::size_t(yy * nx_ + xx);
          for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
            const std::uint32_t j = sorted_[k];
            if (j <= i) continue;
            const double dx = x[i] - x[j], dy = y[i] - y[j];
            const double cut = radius[i] + radius[j] + skin;
            if (dx * dx + dy * dy < cut * cut) nbr.push_back(j);
          }
        }
      }
      start[i + 1] = std::uint32_t(nbr.size());
    }
    ref.resize(2 * n);
    std::copy(x, x + n, ref.begin());
    std::copy(y, y + n, ref.begin() + n);
    ++builds;
  }

 private:
  std::uint32_t cell_index(double px, double py) const {
    // Clamp: a grain outside the grid (only in a run that is going bad) still gets a
    // cell, so the build never reads out of bounds; the run's checks report it.
    const double fx = std::floor((px - lo_x_) * inv_cx_), fy = std::floor((py - lo_y_) * inv_cy_);
    long cx = std::isfinite(fx) ? long(std::clamp(fx, -1.0, double(nx_))) : 0;
    long cy = std::isfinite(fy) ? long(std::clamp(fy, -1.0, double(ny_))) : 0;
    cx = std::clamp(cx, 0L, nx_ - 1);
    cy = std::clamp(cy, 0L, ny_ - 1);
    return std::uint32_t(cy * nx_ + cx);
  }

  long nx_ = 1, ny_ = 1;
  double lo_x_ = 0, lo_y_ = 0, inv_cx_ = 1, inv_cy_ = 1;
  std::vector<std::uint32_t> cell_of_, cell_start_, sorted_, fill_;
};

}  // namespace utube
