// Neighbour search: a Verlet half list with a skin, built from a cell grid, laid out
// for the W-lane pair loop.
//
// Pairs (i, j) with r_ij < (d_i + d_j)/2 + skin are listed once, under the lower
// index i. The list stays valid until some grain has moved more than skin/2 from
// where it was at the build (then no unlisted pair can have come into contact).
//
// Layout. Grains are taken in blocks of W consecutive indices (grain i is lane
// i % W of block i / W; indices here are the engine's slots, which CellOrder below
// keeps in an order where neighbours sit at nearby indices).
//   out:  block b owns slot rows out_start[b] .. out_start[b+1]-1; entry
//         row * W + lane is the s-th partner j > i of that lane's grain, or -1.
//         A pair's force is stored at the same entry (the j-side pair buffer).
//   in:   the transpose: entry row * W + lane of block b's in rows is the out entry
//         of a pair (k, i) with k < i, i that lane's grain, or, for an empty entry,
//         out_j.size(): one past the out entries, where the pair buffer keeps a zero,
//         so the in rows are read without a mask.
//   reach[b]: the last block holding an out partner of block b (b if none): a block
//         shares pairs with blocks b .. reach[b] only, which is what lets threads
//         sweep their own ranges of blocks (simulation.hpp).
// So the force on i is the sum over its out row entries, minus the stored forces of
// its in entries, each in a fixed order: the sums do not depend on how blocks are
// shared between threads.
//
// Builds are a pure function of the reference positions: the same positions give the
// same list in the same order, which is what makes checkpoint restarts bit-identical.
// The build may be called from inside an OpenMP parallel region by every thread of
// the team (its loops are orphaned work-sharing constructs), or from serial code.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "simd.hpp"

namespace utube {
UTUBE_ARCH_BEGIN

// A grid of nx x ny cells covering [lo, hi], cells no smaller than `cell`.
struct CellGrid {
  long nx = 1, ny = 1;
  double lo_x = 0, lo_y = 0, inv_cx = 1, inv_cy = 1;
  CellGrid() = default;
  CellGrid(double x0, double y0, double x1, double y1, double cell)
      : nx(std::max<long>(1, long((x1 - x0) / cell))),
        ny(std::max<long>(1, long((y1 - y0) / cell))),
        lo_x(x0),
        lo_y(y0),
        inv_cx(double(nx) / (x1 - x0)),
        inv_cy(double(ny) / (y1 - y0)) {}
  std::uint32_t index(double px, double py) const {
    // Clamp: a grain outside the grid (only in a run that is going bad) still gets a
    // cell, so the build never reads out of bounds; the run's checks report it.
    const double fx = std::floor((px - lo_x) * inv_cx), fy = std::floor((py - lo_y) * inv_cy);
    long cx = std::isfinite(fx) ? long(std::clamp(fx, -1.0, double(nx))) : 0;
    long cy = std::isfinite(fy) ? long(std::clamp(fy, -1.0, double(ny))) : 0;
    cx = std::clamp(cx, 0L, nx - 1);
    cy = std::clamp(cy, 0L, ny - 1);
    return std::uint32_t(cy * nx + cx);
  }
};

// The order grains are stored in when sorting (Simulation's `sort`): strips kStrip
// cells of the grid wide, strip after strip; within a strip, bands a quarter of a
// cell high, bottom to top; within a band, by x (then id). That is close to sorting
// by height, which suits the half list: every grain then has about half its
// neighbours later in the order (those above it), so the W lanes of a block need
// about as many rows each and the list is little padded; and a grain's partners lie
// a few bands of its strip away, in L1. The strips keep that window small in wide
// containers (128 cells, about 150 d: narrower strips' edges padded the list of a
// settled wide box by 6 %).
// Measured on the paper scene after 1000 t0 of shaking, whose grain ids the mixing
// has scattered: 3.0 list slots per grain against 4.3 unsorted, 1.31x faster
// (BENCHMARKS.md). Ordering by whole cells, or by cells along a Hilbert curve, padded
// the list to 3.9-4.6 slots and was slower than no sort on fresh states.
// The order is a function of the positions and ids only, so a restored state finds
// it again.
class CellOrder {
 public:
  static constexpr long kStrip = 128;  // cells
  static constexpr long kBands = 4;    // per cell row

  // new_id[s] = the grain (id) to store in slot s; slot_of[g] = where grain g is now,
  // x, y indexed by slot.
  void order(const CellGrid& grid, const double* x, const double* y,
             const std::vector<std::uint32_t>& slot_of, std::vector<std::uint32_t>& new_id) {
    const std::size_t n = slot_of.size();
    const long bands = grid.ny * kBands, strips = (grid.nx + kStrip - 1) / kStrip;
    const auto bin = [&](double v, double lo, double scale, long count) {
      const double f = std::floor((v - lo) * scale);
      return std::isfinite(f) ? long(std::clamp(f, 0.0, double(count - 1))) : 0L;
    };
    key_.resize(n);
    start_.assign(std::size_t(strips * bands) + 1, 0);
    for (std::size_t g = 0; g < n; ++g) {
      const std::uint32_t s = slot_of[g];
      const long strip = bin(x[s], grid.lo_x, grid.inv_cx, grid.nx) / kStrip;
      key_[g] = std::uint32_t(strip * bands + bin(y[s], grid.lo_y, grid.inv_cy * kBands, bands));
      ++start_[key_[g] + 1];
    }
    for (std::size_t k = 0; k + 1 < start_.size(); ++k) start_[k + 1] += start_[k];
    new_id.resize(n);
    fill_.assign(start_.begin(), start_.end() - 1);
    for (std::size_t g = 0; g < n; ++g) new_id[fill_[key_[g]]++] = std::uint32_t(g);
    const auto x_of = [&](std::uint32_t g) {
      const double v = x[slot_of[g]];
      return std::isfinite(v) ? v : 0.0;  // a run going bad still sorts; its checks report it
    };
    for (std::size_t k = 0; k + 1 < start_.size(); ++k)
      std::sort(new_id.begin() + start_[k], new_id.begin() + start_[k + 1],
                [&](std::uint32_t a, std::uint32_t b) {
                  const double xa = x_of(a), xb = x_of(b);
                  return xa < xb || (xa == xb && a < b);
                });
  }
  std::size_t memory_bytes() const {
    return 4 * (key_.capacity() + start_.capacity() + fill_.capacity());
  }

 private:
  std::vector<std::uint32_t> key_, start_, fill_;
};

class NeighbourList {
 public:
  static constexpr int W = simd::W;
  std::size_t n = 0, n_blocks = 0, pairs = 0;
  std::vector<std::uint32_t> out_start, in_start;  // n_blocks + 1 row offsets
  std::vector<std::int32_t> out_j, in_entry;       // rows * W entries (empty: see above)
  std::vector<std::uint32_t> reach;                // n_blocks
  // With `records` (set by the engine when partners come from its grain records):
  // out_rec[e] = 4 j, the offset of out entry e's partner record, or 4 n (the far
  // record) for an empty entry, so the pair loop loads a record without a test.
  bool records = false;
  std::vector<std::int32_t> out_rec;
  std::vector<double> ref;  // reference positions [x..., y...] of the last build
  std::uint64_t builds = 0;
  // The in rows are built with the list when wanted (the engine says: not by a run
  // whose sweep scatters its in sums, integrator.hpp), else on demand.
  bool in_rows_wanted = true;
  void ensure_in_rows() {
    if (!in_rows_ready_) build_transpose();
  }

  // Grid covering [lo, hi] with cells no smaller than the largest cutoff.
  void build(const double* x, const double* y, const double* radius, std::size_t n_grains,
             double skin, double lo_x, double lo_y, double hi_x, double hi_y) {
#pragma omp single
    {
      n = n_grains;
      n_blocks = (n + W - 1) / W;
      double r_max = 0.0;
      for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, radius[i]);
      grid_ = CellGrid(lo_x, lo_y, hi_x, hi_y, 2.0 * r_max + skin);
      nx_ = grid_.nx;
      ny_ = grid_.ny;
      // Counting sort of grains into cells (stable: grains of a cell in index order).
      cell_of_.resize(n);
      cell_start_.assign(std::size_t(nx_ * ny_) + 1, 0);
      for (std::size_t i = 0; i < n; ++i) {
        cell_of_[i] = grid_.index(x[i], y[i]);
        ++cell_start_[cell_of_[i] + 1];
      }
      for (std::size_t c = 0; c < std::size_t(nx_ * ny_); ++c) cell_start_[c + 1] += cell_start_[c];
      sorted_.resize(n);
      fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
      for (std::size_t i = 0; i < n; ++i) sorted_[fill_[cell_of_[i]]++] = std::uint32_t(i);
      // Room for each grain's partners: every grain of its 3 x 3 cells.
      cand_start_.resize(n + 1);
      cand_start_[0] = 0;
      for (std::size_t i = 0; i < n; ++i) cand_start_[i + 1] = cand_start_[i] + candidates(i);
      cand_.resize(cand_start_[n]);
      count_.assign(n, 0);
      out_start.assign(n_blocks + 1, 0);
    }
    // Partners of each grain, found once (scan), then laid out in rows.
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i)
      count_[i] = scan(i, x, y, radius, skin, cand_.data() + cand_start_[i]);
#pragma omp single
    {
      for (std::size_t b = 0; b < n_blocks; ++b) {
        std::uint32_t rows = 0;
        for (std::size_t i = b * W; i < std::min(n, (b + 1) * W); ++i)
          rows = std::max(rows, count_[i]);
        out_start[b + 1] = out_start[b] + rows;
      }
      out_j.assign(std::size_t(out_start[n_blocks]) * W, -1);
      out_rec.resize(records ? out_j.size() : 0);
      reach.resize(n_blocks);
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      std::int32_t* row0 = out_j.data() + std::size_t(out_start[i / W]) * W + i % W;
      const std::int32_t* found = cand_.data() + cand_start_[i];
      for (std::uint32_t s = 0; s < count_[i]; ++s) row0[std::size_t(s) * W] = found[s];
    }
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < n_blocks; ++b) {
      std::int32_t last = std::int32_t(b * W);
      for (std::size_t e = std::size_t(out_start[b]) * W; e < std::size_t(out_start[b + 1]) * W;
           ++e) {
        last = std::max(last, out_j[e]);
        if (records) out_rec[e] = 4 * (out_j[e] < 0 ? std::int32_t(n) : out_j[e]);
      }
      reach[b] = std::uint32_t(last) / W;
    }
#pragma omp single
    {
      if (in_rows_wanted) {
        build_transpose();
      } else {
        in_rows_ready_ = false;
        pairs = std::size_t(
            std::count_if(out_j.begin(), out_j.end(), [](std::int32_t j) { return j >= 0; }));
      }
      ref.resize(2 * n);
      std::copy(x, x + n, ref.begin());
      std::copy(y, y + n, ref.begin() + std::ptrdiff_t(n));
      ++builds;
    }
  }

  // Calls f(i, j) for every listed pair, in list order.
  template <class F>
  void for_each_pair(F&& f) const {
    for (std::size_t b = 0; b < n_blocks; ++b)
      for (std::uint32_t row = out_start[b]; row < out_start[b + 1]; ++row)
        for (int lane = 0; lane < W; ++lane) {
          const std::int32_t j = out_j[std::size_t(row) * W + std::size_t(lane)];
          if (j >= 0) f(b * W + std::size_t(lane), std::size_t(j));
        }
  }

  std::size_t memory_bytes() const {
    return 4 * (out_start.capacity() + in_start.capacity() + out_j.capacity() + out_rec.capacity() +
                in_entry.capacity() + reach.capacity() + cell_of_.capacity() +
                cand_start_.capacity() + cand_.capacity() + cell_start_.capacity() +
                sorted_.capacity() + fill_.capacity() + count_.capacity() + in_count_.capacity()) +
           8 * ref.capacity();
  }

 private:
  // The grains of grain i's 3 x 3 cells.
  std::uint32_t candidates(std::size_t i) const {
    const long ci = long(cell_of_[i]);
    const long cx = ci % nx_, cy = ci / nx_;
    std::uint32_t k = 0;
    for (long yy = std::max(cy - 1, 0L); yy <= std::min(cy + 1, ny_ - 1); ++yy) {
      const long x0 = std::max(cx - 1, 0L), x1 = std::min(cx + 1, nx_ - 1);
      k += cell_start_[std::size_t(yy * nx_ + x1) + 1] - cell_start_[std::size_t(yy * nx_ + x0)];
    }
    return k;
  }

  // Writes the partners j > i of grain i within the cutoff to out, in a fixed order
  // (cells row by row, grains of a cell by index); returns how many. Branch-free: each
  // candidate is written and kept only if it qualifies (about half of the candidates
  // do, in no pattern a branch predictor could learn), so out needs room for all of
  // them (candidates(i)). A row of cells is one run of sorted_.
  std::uint32_t scan(std::size_t i, const double* x, const double* y, const double* radius,
                     double skin, std::int32_t* out) const {
    const long ci = long(cell_of_[i]);
    const long cx = ci % nx_, cy = ci / nx_;
    const double xi = x[i], yi = y[i], ri = radius[i];
    std::uint32_t s = 0;
    for (long yy = std::max(cy - 1, 0L); yy <= std::min(cy + 1, ny_ - 1); ++yy) {
      const long x0 = std::max(cx - 1, 0L), x1 = std::min(cx + 1, nx_ - 1);
      const std::uint32_t k1 = cell_start_[std::size_t(yy * nx_ + x1) + 1];
      for (std::uint32_t k = cell_start_[std::size_t(yy * nx_ + x0)]; k < k1; ++k) {
        const std::uint32_t j = sorted_[k];
        const double dx = xi - x[j], dy = yi - y[j];
        const double cut = ri + radius[j] + skin;
        out[s] = std::int32_t(j);
        s += std::uint32_t((j > i) & (dx * dx + dy * dy < cut * cut));
      }
    }
    return s;
  }

  // The in rows: out entries grouped by their partner j, each group in entry order,
  // which is the order the sweep reaches them (block by block, row by row, lane by
  // lane; a block is one pack): so an in sum read back from the pair buffer adds the
  // forces in the order of a sweep that scatters them (integrator.hpp), the same bits.
  void build_transpose() {
    in_count_.assign(n, 0);
    pairs = 0;
    for (const std::int32_t j : out_j)
      if (j >= 0) {
        ++in_count_[std::size_t(j)];
        ++pairs;
      }
    in_start.assign(n_blocks + 1, 0);
    for (std::size_t b = 0; b < n_blocks; ++b) {
      std::uint32_t rows = 0;
      for (std::size_t i = b * W; i < std::min(n, (b + 1) * W); ++i)
        rows = std::max(rows, in_count_[i]);
      in_start[b + 1] = in_start[b] + rows;
    }
    in_entry.assign(std::size_t(in_start[n_blocks]) * W, std::int32_t(out_j.size()));
    std::fill(in_count_.begin(), in_count_.end(), 0);
    for (std::size_t e = 0; e < out_j.size(); ++e) {
      const std::int32_t j = out_j[e];
      if (j < 0) continue;
      const std::size_t row = in_start[std::size_t(j) / W] + in_count_[std::size_t(j)]++;
      in_entry[row * W + std::size_t(j) % W] = std::int32_t(e);
    }
    in_rows_ready_ = true;
  }
  bool in_rows_ready_ = false;

  CellGrid grid_;
  long nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> cell_of_, cell_start_, sorted_, fill_, count_, in_count_;
  std::vector<std::uint32_t> cand_start_;  // where each grain's partners go in cand_
  std::vector<std::int32_t> cand_;
};

UTUBE_ARCH_END
}  // namespace utube
