// The gas of air.hpp: its grid, the deposition of the grains, the implicit pressure
// step (Eigen's sparse LDL^T) and the force on each grain. docs/model.md
// ("Interstitial air") gives the equations and the choices; the comments here say how
// they are discretised.
#include "air.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace utube {

namespace {

// Cells with less of their area inside the container than this are left out of the gas
// (a sliver a curved wall cuts off; straight walls lie on cell faces).
constexpr double kMinOpen = 1e-3;
// The solid fraction's cap: a kernel estimate can pile up more solid in a cell than
// spheres can fill (random close packing ~0.64, a hexagonal monolayer 2/3 * 0.907).
constexpr double kMaxSolid = 0.7;
// Below this solid fraction a cell counts as empty: its permeability is the Stokes
// limit's at this fraction (finite, for the solve; no grain is there to feel it).
constexpr double kMinSolid = 1e-4;

// Permeability (d^2) at solid fraction s: Carman-Kozeny, eps^3 d^2 / (180 s^2), but no
// more than d^2 / (18 s), the value at which the drag on each grain, V mu u / (kappa s),
// is Stokes's 3 pi mu d u: a dilute cell's grains each feel Stokes drag instead of
// Carman-Kozeny's, which vanishes with s (the two cross near s = 0.07).
double permeability(double s) {
  s = std::clamp(s, kMinSolid, kMaxSolid);
  const double eps = 1.0 - s;
  return std::min(eps * eps * eps / (180.0 * s * s), 1.0 / (18.0 * s));
}

// One axis of the grid: intervals between break points, each split into equal cells.
struct Axis {
  std::vector<double> b;           // break points, b.front() = lo, b.back() = hi
  std::vector<std::size_t> first;  // first cell of each interval
  std::vector<double> h;           // cell size in each interval
  std::vector<double> edges;       // every grid line
  std::vector<double> size;        // every cell's size

  std::size_t n() const { return size.size(); }
  // Fractional cell index of v (cell i holds [i, i + 1)), or -1 outside the grid.
  double index(double v) const {
    if (!(v >= b.front() && v < b.back())) return -1.0;
    std::size_t k = 0;
    while (k + 2 < b.size() && v >= b[k + 1]) ++k;
    return double(first[k]) + (v - b[k]) / h[k];
  }
};

// Break points lo, hi and `at` (the coordinates of the outline's axis-aligned edges),
// those closer than a twentieth of a cell to the previous one dropped (their wall then
// cuts a cell), each interval split into cells as close to `target` as fit.
Axis make_axis(std::vector<double> at, double lo, double hi, double target) {
  at.push_back(lo);
  at.push_back(hi);
  std::sort(at.begin(), at.end());
  const double gap = 0.05 * target;
  Axis a;
  for (const double v : at) {
    if (v < lo || v > hi) continue;
    if (a.b.empty() || v - a.b.back() >= gap) a.b.push_back(v);
  }
  if (a.b.back() != hi) {
    if (a.b.size() > 1)
      a.b.back() = hi;
    else
      a.b.push_back(hi);
  }
  for (std::size_t k = 0; k + 1 < a.b.size(); ++k) {
    const double len = a.b[k + 1] - a.b[k];
    const std::size_t n = std::max<std::size_t>(1, std::size_t(std::lround(len / target)));
    a.first.push_back(a.size.size());
    a.h.push_back(len / double(n));
    for (std::size_t m = 0; m < n; ++m) {
      a.edges.push_back(a.b[k] + double(m) * a.h.back());
      a.size.push_back(a.h.back());
    }
  }
  a.edges.push_back(hi);
  return a;
}

struct Clipped {
  double area, cx, cy;
};

// The part of the outline inside the rectangle [x0, x1] x [y0, y1]: the outline clipped
// by the rectangle's four half-planes (Sutherland-Hodgman; an outline that is not convex
// may leave zero-area bridges, which change neither the area nor the centroid).
Clipped clip(const std::vector<Vec2>& outline, double x0, double x1, double y0, double y1) {
  std::vector<Vec2> in = outline, out;
  const auto pass = [&](int axis, double value, bool keep_above) {
    out.clear();
    const std::size_t m = in.size();
    for (std::size_t k = 0; k < m; ++k) {
      const Vec2& cur = in[k];
      const Vec2& prev = in[(k + m - 1) % m];
      const bool ci = keep_above ? cur[axis] >= value : cur[axis] <= value;
      const bool pi = keep_above ? prev[axis] >= value : prev[axis] <= value;
      if (ci != pi) {
        const double t = (value - prev[axis]) / (cur[axis] - prev[axis]);
        Vec2 q = prev + t * (cur - prev);
        q[axis] = value;
        out.push_back(q);
      }
      if (ci) out.push_back(cur);
    }
    std::swap(in, out);
  };
  pass(0, x0, true);
  if (!in.empty()) pass(0, x1, false);
  if (!in.empty()) pass(1, y0, true);
  if (!in.empty()) pass(1, y1, false);
  double a2 = 0.0, cx = 0.0, cy = 0.0;
  for (std::size_t k = 0, m = in.size(); k < m; ++k) {
    const Vec2& p = in[k];
    const Vec2& q = in[(k + 1) % m];
    const double w = p.x() * q.y() - q.x() * p.y();
    a2 += w;
    cx += (p.x() + q.x()) * w;
    cy += (p.y() + q.y()) * w;
  }
  if (!(a2 > 0.0)) return {0.0, 0.5 * (x0 + x1), 0.5 * (y0 + y1)};
  return {0.5 * a2, cx / (3.0 * a2), cy / (3.0 * a2)};
}

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Whether segments pq and ab meet (touching counts).
bool meet(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
  const Vec2 r = q - p, s = b - a, ap = a - p;
  const double den = cross(r, s);
  if (std::fabs(den) <=
      1e-14 * r.norm() * s.norm()) {  // parallel: meet if collinear and overlapping
    if (std::fabs(cross(ap, r)) > 1e-12 * r.norm() * (1.0 + ap.norm())) return false;
    const double rr = r.squaredNorm();
    const double t0 = ap.dot(r) / rr, t1 = (b - p).dot(r) / rr;
    return std::max(t0, t1) >= 0.0 && std::min(t0, t1) <= 1.0;
  }
  const double t = cross(ap, s) / den, u = cross(ap, r) / den, e = 1e-12;
  return t >= -e && t <= 1.0 + e && u >= -e && u <= 1.0 + e;
}

// Whether pq meets any edge of the outline (walls and open edges alike).
bool meets_outline(const Container& c, const Vec2& p, const Vec2& q) {
  const std::size_t m = c.outline.size();
  for (std::size_t k = 0; k < m; ++k)
    if (meet(p, q, c.outline[k], c.outline[(k + 1) % m])) return true;
  return false;
}

double distance_to_outline(const Container& c, const Vec2& p) {
  double best = INFINITY;
  const std::size_t m = c.outline.size();
  for (std::size_t k = 0; k < m; ++k) {
    const Vec2& a = c.outline[k];
    const Vec2 ab = c.outline[(k + 1) % m] - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (p - (a + t * ab)).norm());
  }
  return best;
}

// Length of the segment pq inside the outline: cut where it meets the outline's edges,
// each piece in or out by its midpoint (a piece along an edge counts as out: a face on
// a wall passes no gas).
double inside_length(const Container& c, const Vec2& p, const Vec2& q) {
  std::vector<double> ts = {0.0, 1.0};
  const Vec2 r = q - p;
  const std::size_t m = c.outline.size();
  for (std::size_t k = 0; k < m; ++k) {
    const Vec2& a = c.outline[k];
    const Vec2& b = c.outline[(k + 1) % m];
    const Vec2 s = b - a;
    const double den = cross(r, s);
    if (den == 0.0) {
      for (const Vec2& e : {a, b}) {
        const double t = (e - p).dot(r) / r.squaredNorm();
        if (t > 0.0 && t < 1.0) ts.push_back(t);
      }
      continue;
    }
    const double t = cross(a - p, s) / den, u = cross(a - p, r) / den;
    if (t > 0.0 && t < 1.0 && u >= 0.0 && u <= 1.0) ts.push_back(t);
  }
  std::sort(ts.begin(), ts.end());
  double len = 0.0;
  const double scale = r.norm();
  for (std::size_t k = 0; k + 1 < ts.size(); ++k) {
    if (ts[k + 1] - ts[k] <= 1e-12) continue;
    const Vec2 mid = p + 0.5 * (ts[k] + ts[k + 1]) * r;
    if (inside_outline(c, mid.x(), mid.y()) && distance_to_outline(c, mid) > 1e-9 * scale)
      len += (ts[k + 1] - ts[k]) * scale;
  }
  return len;
}

}  // namespace

double air_permeability(double s) { return permeability(s); }

struct Gas::Impl {
  AirParams prm;
  Container c;
  Axis ax, ay;
  std::size_t nx = 0, ny = 0;
  // Per cell: open fraction, gas-cell volume (open area times the layer's depth d),
  // centroid of the open part, index in the solve (-1: no gas), and which of the 3 x 3
  // cells around it (bit 3 b + a for offsets (a - 1, b - 1)) a grain in it deposits
  // into: gas cells it sees without crossing the outline.
  std::vector<double> open, vol, cx, cy;
  std::vector<std::int32_t> unknown;
  std::vector<std::uint16_t> visible;
  // Cells whose 3 x 3 block is all gas, all open and all in sight: a grain there
  // deposits by the plain kernel.
  std::vector<std::uint8_t> interior;
  std::vector<std::uint32_t> fluid;  // the gas cells, in solve order

  struct Face {  // between gas cells c (lower coordinate) and n, along `axis`
    std::uint32_t c, n;
    int axis;
    double l, g;  // open length (d), and l / delta (delta: the distance of the centres)
    double inv_delta;
    std::ptrdiff_t cc, nn, cn, nc;  // entries of the matrix
  };
  struct Ambient {  // a cell side on an open edge of the container, at p = 1
    std::uint32_t c;
    int axis;
    double sign;  // +1: the side on the cell's + side along axis
    double l, g;  // open length, and l / (h / 2)
    std::ptrdiff_t cc;
  };
  std::vector<Face> faces;
  std::vector<Ambient> ambient;

  // State: pressure and porosity per cell.
  std::vector<double> p, eps;
  // Scratch of a step: deposited solid volume and solid momentum (volume times velocity)
  // per cell, solid fraction, permeability, cell gradient.
  std::vector<double> S, Jx, Jy, s, kappa, gx, gy, eps_new;
  // Each grain's cell (-1: outside the gas) and its nine normalised weights.
  std::vector<std::int32_t> home;
  std::vector<double> w;

  // The unknowns are numbered in the fill-reducing (AMD) order once, at construction, so
  // that each factorisation runs in natural order on the matrix as assembled (no
  // permuted copy per step).
  Eigen::SparseMatrix<double> A;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>>
      ldlt;
  Eigen::VectorXd rhs, dp;
  std::vector<std::ptrdiff_t> diag;  // matrix entry of each unknown's diagonal

  Impl(const Container& cont, const AirParams& prm_, std::size_t n_grains) : prm(prm_), c(cont) {
    if (!(prm.cell_size > 0.0)) throw std::invalid_argument("air cell size must be > 0");
    if (prm.every < 1) throw std::invalid_argument("air gas step interval must be >= 1");
    if (!(prm.pressure_number > 0.0) || !(prm.diffusion_number > 0.0))
      throw std::invalid_argument("air numbers Pi and Lambda must be > 0");
    build_grid();
    build_faces();
    build_matrix();
    p.assign(nx * ny, NAN);
    for (const std::uint32_t cell : fluid) p[cell] = 1.0;
    const std::size_t m = nx * ny;
    for (auto* v : {&S, &Jx, &Jy, &s, &kappa, &gx, &gy, &eps_new}) v->assign(m, 0.0);
    home.assign(n_grains, -1);
    w.assign(9 * n_grains, 0.0);
  }

  std::size_t cell(std::size_t i, std::size_t j) const { return j * nx + i; }

  void build_grid() {
    std::vector<double> bx, by;
    const std::size_t m = c.outline.size();
    for (std::size_t k = 0; k < m; ++k) {
      const Vec2& a = c.outline[k];
      const Vec2& b = c.outline[(k + 1) % m];
      if (a.x() == b.x()) bx.push_back(a.x());
      if (a.y() == b.y()) by.push_back(a.y());
    }
    ax = make_axis(bx, c.lo.x(), c.hi.x(), prm.cell_size);
    ay = make_axis(by, c.lo.y(), c.hi.y(), prm.cell_size);
    nx = ax.n();
    ny = ay.n();
    const std::size_t cells = nx * ny;
    open.assign(cells, 0.0);
    vol.assign(cells, 0.0);
    cx.assign(cells, 0.0);
    cy.assign(cells, 0.0);
    unknown.assign(cells, -1);
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const std::size_t k = cell(i, j);
        const double area = ax.size[i] * ay.size[j];
        const Clipped q =
            clip(c.outline, ax.edges[i], ax.edges[i + 1], ay.edges[j], ay.edges[j + 1]);
        double f = q.area / area;
        if (f > 1.0 - 1e-12) f = 1.0;
        cx[k] = q.cx;
        cy[k] = q.cy;
        if (f < kMinOpen) continue;
        open[k] = f;
        vol[k] = f * area;
        unknown[k] = std::int32_t(fluid.size());
        fluid.push_back(std::uint32_t(k));
      }
    if (fluid.empty()) throw std::invalid_argument("air: no grid cell lies inside the container");
    // Which neighbours a grain deposits into. Cells whose block of cells is all open see
    // each other (the block is inside the outline); near walls, by the segment between
    // the open parts' centroids.
    visible.assign(cells, 0);
    for (const std::uint32_t k : fluid) {
      const std::size_t i = k % nx, j = k / nx;
      std::uint16_t mask = 0;
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          const std::ptrdiff_t ii = std::ptrdiff_t(i) + a - 1, jj = std::ptrdiff_t(j) + b - 1;
          if (ii < 0 || jj < 0 || ii >= std::ptrdiff_t(nx) || jj >= std::ptrdiff_t(ny)) continue;
          const std::size_t n = cell(std::size_t(ii), std::size_t(jj));
          if (unknown[n] < 0) continue;
          bool all_open = true;
          for (std::ptrdiff_t y = std::min<std::ptrdiff_t>(j, jj);
               y <= std::max<std::ptrdiff_t>(j, jj); ++y)
            for (std::ptrdiff_t x = std::min<std::ptrdiff_t>(i, ii);
                 x <= std::max<std::ptrdiff_t>(i, ii); ++x)
              all_open = all_open && open[cell(std::size_t(x), std::size_t(y))] == 1.0;
          if (n == k || all_open || !meets_outline(c, Vec2(cx[k], cy[k]), Vec2(cx[n], cy[n])))
            mask = std::uint16_t(mask | (1u << (3 * b + a)));
        }
      visible[k] = mask;
    }
    interior.assign(cells, 0);
    for (const std::uint32_t k : fluid) {
      const std::size_t i = k % nx, j = k / nx;
      if (visible[k] != 0x1FF) continue;
      bool all = true;
      for (std::size_t y = j - 1; y <= j + 1; ++y)
        for (std::size_t x = i - 1; x <= i + 1; ++x) all = all && open[cell(x, y)] == 1.0;
      interior[k] = all;
    }
  }

  void build_faces() {
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const std::size_t k = cell(i, j);
        if (unknown[k] < 0) continue;
        for (int axis = 0; axis < 2; ++axis) {
          const std::size_t ii = i + (axis == 0), jj = j + (axis == 1);
          if (ii >= nx || jj >= ny) continue;
          const std::size_t n = cell(ii, jj);
          if (unknown[n] < 0) continue;
          const Vec2 p0 =
              axis == 0 ? Vec2(ax.edges[ii], ay.edges[j]) : Vec2(ax.edges[i], ay.edges[jj]);
          const Vec2 p1 =
              axis == 0 ? Vec2(ax.edges[ii], ay.edges[j + 1]) : Vec2(ax.edges[i + 1], ay.edges[jj]);
          const double full = (p1 - p0).norm();
          const double l = open[k] == 1.0 && open[n] == 1.0 ? full : inside_length(c, p0, p1);
          if (!(l > 1e-9 * full)) continue;
          const double delta =
              axis == 0 ? 0.5 * (ax.size[i] + ax.size[ii]) : 0.5 * (ay.size[j] + ay.size[jj]);
          faces.push_back(
              {std::uint32_t(k), std::uint32_t(n), axis, l, l / delta, 1.0 / delta, 0, 0, 0, 0});
        }
      }
    // Open edges: on the bounding box (every container's are: a U-tube's missing lid).
    const std::size_t m = c.outline.size();
    for (std::size_t e = 0; e < m; ++e) {
      if (c.edge_is_wall[e]) continue;
      const Vec2& a = c.outline[e];
      const Vec2& b = c.outline[(e + 1) % m];
      int axis;  // the axis the open edge is normal to
      double sign;
      if (a.y() == b.y() && (a.y() == c.hi.y() || a.y() == c.lo.y())) {
        axis = 1;
        sign = a.y() == c.hi.y() ? 1.0 : -1.0;
      } else if (a.x() == b.x() && (a.x() == c.hi.x() || a.x() == c.lo.x())) {
        axis = 0;
        sign = a.x() == c.hi.x() ? 1.0 : -1.0;
      } else {
        throw std::invalid_argument(
            "air: an open edge of the container must lie on its bounding box");
      }
      const int along = 1 - axis;
      const double lo = std::min(a[along], b[along]), hi = std::max(a[along], b[along]);
      const Axis& al = along == 0 ? ax : ay;
      const std::size_t row = sign > 0 ? (axis == 0 ? nx : ny) - 1 : 0;
      for (std::size_t q = 0; q < al.n(); ++q) {
        const std::size_t k = axis == 1 ? cell(q, row) : cell(row, q);
        if (unknown[k] < 0) continue;
        const double l = std::min(al.edges[q + 1], hi) - std::max(al.edges[q], lo);
        if (!(l > 0.0)) continue;
        const double h = axis == 0 ? ax.size[row] : ay.size[row];
        ambient.push_back({std::uint32_t(k), axis, sign, l, l / (0.5 * h), 0});
      }
    }
  }

  // The matrix's pattern, and the place of each coefficient in it.
  void build_matrix() {
    const std::size_t nu = fluid.size();
    assemble_pattern();
    // Renumber the unknowns in AMD order (computed on the pattern), then rebuild.
    Eigen::AMDOrdering<int> amd;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> pinv;
    amd(A, pinv);
    std::vector<std::uint32_t> order(nu);
    for (std::size_t k = 0; k < nu; ++k)
      order[k] = fluid[std::size_t(pinv.indices()[Eigen::Index(k)])];
    fluid = order;
    for (std::size_t u = 0; u < nu; ++u) unknown[fluid[u]] = std::int32_t(u);
    assemble_pattern();
    ldlt.analyzePattern(A);
    rhs.resize(int(nu));
    dp.resize(int(nu));
  }

  void assemble_pattern() {
    const std::size_t nu = fluid.size();
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(nu + 2 * faces.size());
    for (std::size_t u = 0; u < nu; ++u) t.emplace_back(int(u), int(u), 1.0);
    for (const Face& f : faces) {
      const int uc = unknown[f.c], un = unknown[f.n];
      t.emplace_back(uc, un, -1.0);
      t.emplace_back(un, uc, -1.0);
    }
    A.resize(int(nu), int(nu));
    A.setFromTriplets(t.begin(), t.end());
    A.makeCompressed();
    const auto at = [&](int r, int col) { return &A.coeffRef(r, col) - A.valuePtr(); };
    diag.resize(nu);
    for (std::size_t u = 0; u < nu; ++u) diag[u] = at(int(u), int(u));
    for (Face& f : faces) {
      const int uc = unknown[f.c], un = unknown[f.n];
      f.cc = diag[std::size_t(uc)];
      f.nn = diag[std::size_t(un)];
      f.cn = at(uc, un);
      f.nc = at(un, uc);
    }
    for (Ambient& a : ambient) a.cc = diag[std::size_t(unknown[a.c])];
  }

  // The grains' solid volume and momentum into the cells (S, Jx, Jy) with the
  // quadratic B-spline (triangular-shaped cloud) in cell-index space, over the 3 x 3
  // cells about each grain's cell: the weight of a cell goes by its open fraction,
  // only to gas cells the grain's cell sees, and the weights are normalised to 1, so
  // every grain's whole volume lands in the gas (sum_c S_c = sum_i V_i).
  void deposit(const GrainView& g) {
    std::fill(S.begin(), S.end(), 0.0);
    std::fill(Jx.begin(), Jx.end(), 0.0);
    std::fill(Jy.begin(), Jy.end(), 0.0);
    for (std::size_t i = 0; i < g.n; ++i) {
      const double xi = ax.index(g.x[i]), eta = ay.index(g.y[i]);
      double* wi = w.data() + 9 * i;
      const double fi = std::floor(xi), fj = std::floor(eta);
      if (!(xi >= 0.0 && eta >= 0.0) || fi >= double(nx) || fj >= double(ny)) {
        home[i] = -1;
        continue;
      }
      const std::size_t i0 = std::size_t(fi), j0 = std::size_t(fj);
      const double fx = xi - fi - 0.5, fy = eta - fj - 0.5;
      const double wx[3] = {0.5 * (0.5 - fx) * (0.5 - fx), 0.75 - fx * fx,
                            0.5 * (0.5 + fx) * (0.5 + fx)};
      const double wy[3] = {0.5 * (0.5 - fy) * (0.5 - fy), 0.75 - fy * fy,
                            0.5 * (0.5 + fy) * (0.5 + fy)};
      const std::size_t h = cell(i0, j0);
      const double r = g.radius[i];
      const double V = (4.0 * M_PI / 3.0) * r * r * r;
      home[i] = std::int32_t(h);
      if (interior[h]) {
        for (int b = 0; b < 3; ++b) {
          const std::size_t row = h + std::size_t(b) * nx - nx - 1;
          for (int a = 0; a < 3; ++a) {
            const double v = wx[a] * wy[b];
            wi[3 * b + a] = v;
            S[row + std::size_t(a)] += v * V;
            Jx[row + std::size_t(a)] += v * V * g.vx[i];
            Jy[row + std::size_t(a)] += v * V * g.vy[i];
          }
        }
        continue;
      }
      // Near walls: the kernel's part on a cell the grain cannot deposit into (no gas,
      // outside the grid, out of sight) is reflected back across the wall, into the
      // cell of the same row in the grain's column, else of the same column in its row,
      // else its own cell; exact for a wall on a cell face (a uniform bed stays uniform
      // up to the wall). Then by open fraction, normalised to 1.
      const std::uint16_t mask = unknown[h] >= 0 ? visible[h] : std::uint16_t(0x1FF);
      bool ok[9];
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          const std::ptrdiff_t ii = std::ptrdiff_t(i0) + a - 1, jj = std::ptrdiff_t(j0) + b - 1;
          ok[3 * b + a] = (mask >> (3 * b + a)) & 1u && ii >= 0 && jj >= 0 &&
                          ii < std::ptrdiff_t(nx) && jj < std::ptrdiff_t(ny) &&
                          unknown[cell(std::size_t(ii), std::size_t(jj))] >= 0;
          wi[3 * b + a] = 0.0;
        }
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          const double v = wx[a] * wy[b];
          const int to = ok[3 * b + a]   ? 3 * b + a
                         : ok[3 * b + 1] ? 3 * b + 1
                         : ok[3 + a]     ? 3 + a
                                         : 4;
          if (ok[to]) wi[to] += v;
        }
      double sum = 0.0;
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          double& v = wi[3 * b + a];
          if (v != 0.0) v *= open[h + std::size_t(b) * nx + std::size_t(a) - nx - 1];
          sum += v;
        }
      if (!(sum > 0.0)) {
        home[i] = -1;
        continue;
      }
      const double inv = 1.0 / sum;
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          double& v = wi[3 * b + a];
          if (v == 0.0) continue;
          v *= inv;
          const std::size_t k = h + std::size_t(b) * nx + std::size_t(a) - nx - 1;
          S[k] += v * V;
          Jx[k] += v * V * g.vx[i];
          Jy[k] += v * V * g.vy[i];
        }
    }
    for (const std::uint32_t k : fluid) {
      s[k] = std::min(S[k] / vol[k], kMaxSolid);
      eps_new[k] = 1.0 - s[k];
      kappa[k] = permeability(s[k]);
    }
  }

  // Mean solid velocity along `axis` at a face between cells k and n (volume-weighted).
  double solid_velocity(std::size_t k, std::size_t n, int axis) const {
    const double vol_s = S[k] + S[n];
    if (!(vol_s > 0.0)) return 0.0;
    return axis == 0 ? (Jx[k] + Jx[n]) / vol_s : (Jy[k] + Jy[n]) / vol_s;
  }

  void advance(double dt_g) {
    const double L = prm.diffusion_number;
    double* a = A.valuePtr();
    std::fill(a, a + A.nonZeros(), 0.0);
    for (std::size_t u = 0; u < fluid.size(); ++u) {
      const std::uint32_t k = fluid[u];
      a[diag[u]] = eps_new[k] * vol[k] / dt_g;
      rhs[Eigen::Index(u)] = -(eps_new[k] - eps[k]) * p[k] * vol[k] / dt_g;
    }
    for (const Face& f : faces) {
      const double kc = kappa[f.c], kn = kappa[f.n];
      const double kf = 2.0 * kc * kn / (kc + kn);
      const double T = L * kf * 0.5 * (p[f.c] + p[f.n]) * f.g;
      a[f.cc] += T;
      a[f.nn] += T;
      a[f.cn] -= T;
      a[f.nc] -= T;
      const double uf = solid_velocity(f.c, f.n, f.axis);
      const double carried = uf * f.l * (uf > 0.0 ? eps[f.c] * p[f.c] : eps[f.n] * p[f.n]);
      const double diff = T * (p[f.c] - p[f.n]);
      rhs[unknown[f.c]] -= diff + carried;
      rhs[unknown[f.n]] += diff + carried;
    }
    for (const Ambient& b : ambient) {
      const double T = L * kappa[b.c] * 0.5 * (p[b.c] + 1.0) * b.g;
      a[b.cc] += T;
      const double J = b.axis == 0 ? Jx[b.c] : Jy[b.c];
      const double u_out = S[b.c] > 0.0 ? b.sign * J / S[b.c] : 0.0;
      rhs[unknown[b.c]] -= T * (p[b.c] - 1.0) + u_out * b.l * eps[b.c] * p[b.c];
    }
    ldlt.factorize(A);
    if (ldlt.info() != Eigen::Success)
      throw GasFailure("air: the pressure matrix could not be factorised");
    dp = ldlt.solve(rhs);
    for (std::size_t u = 0; u < fluid.size(); ++u) {
      const std::uint32_t k = fluid[u];
      const double q = p[k] + dp[Eigen::Index(u)];
      if (!(q > 0.0) || !std::isfinite(q)) {
        std::ostringstream msg;
        msg << "air: the pressure in the cell at (" << cx[k] << ", " << cy[k] << ") became " << q
            << " P0 (the gas carried out of a cell in one gas step exceeds what it holds: "
               "lower air.gas_every or raise air.cell_size)";
        throw GasFailure(msg.str());
      }
      p[k] = q;
    }
  }

  // Cell gradients of p: each cell the mean of its two faces' along each axis, a wall
  // face counting zero (no flux through it), an open edge's from p = 1 at the edge.
  void gradient() {
    std::fill(gx.begin(), gx.end(), 0.0);
    std::fill(gy.begin(), gy.end(), 0.0);
    for (const Face& f : faces) {
      const double g = 0.5 * (p[f.n] - p[f.c]) * f.inv_delta;
      std::vector<double>& v = f.axis == 0 ? gx : gy;
      v[f.c] += g;
      v[f.n] += g;
    }
    for (const Ambient& b : ambient) {
      std::vector<double>& v = b.axis == 0 ? gx : gy;
      const double h = b.axis == 0 ? ax.size[b.c % nx] : ay.size[b.c / nx];
      v[b.c] += 0.5 * b.sign * (1.0 - p[b.c]) / (0.5 * h);
    }
  }

  // F_i = - m_i Pi grad(p) / s at each grain, both interpolated with its weights.
  void forces(const GrainView& g, double* fx, double* fy) const {
    for (std::size_t i = 0; i < g.n; ++i) {
      if (home[i] < 0) {
        fx[i] = fy[i] = 0.0;
        continue;
      }
      const double* wi = w.data() + 9 * i;
      const std::size_t h = std::size_t(home[i]);
      double gxi = 0.0, gyi = 0.0, si = 0.0;
      for (int b = 0; b < 3; ++b)
        for (int a = 0; a < 3; ++a) {
          const double v = wi[3 * b + a];
          if (v == 0.0) continue;
          const std::size_t k = h + std::size_t(b) * nx + std::size_t(a) - nx - 1;
          gxi += v * gx[k];
          gyi += v * gy[k];
          si += v * s[k];
        }
      const double scale = -g.mass[i] * prm.pressure_number / std::max(si, kMinSolid);
      fx[i] = scale * gxi;
      fy[i] = scale * gyi;
    }
  }
};

Gas::Gas(const Container& c, const AirParams& p, std::size_t n_grains)
    : impl_(std::make_unique<Impl>(c, p, n_grains)) {}
Gas::~Gas() = default;

void Gas::anchor(const GrainView& g, double* fx, double* fy) {
  Impl& m = *impl_;
  m.deposit(g);
  m.eps.assign(m.nx * m.ny, NAN);
  for (const std::uint32_t k : m.fluid) m.eps[k] = m.eps_new[k];
  m.gradient();
  m.forces(g, fx, fy);
}

void Gas::advance(const GrainView& g, double dt_g, double* fx, double* fy) {
  Impl& m = *impl_;
  if (m.eps.empty()) throw GasFailure("air: the gas was advanced before its first deposition");
  m.deposit(g);
  m.advance(dt_g);
  for (const std::uint32_t k : m.fluid) m.eps[k] = m.eps_new[k];
  m.gradient();
  m.forces(g, fx, fy);
}

std::size_t Gas::nx() const { return impl_->nx; }
std::size_t Gas::ny() const { return impl_->ny; }
const std::vector<double>& Gas::edges_x() const { return impl_->ax.edges; }
const std::vector<double>& Gas::edges_y() const { return impl_->ay.edges; }
const std::vector<double>& Gas::open_fraction() const { return impl_->open; }
std::size_t Gas::n_fluid() const { return impl_->fluid.size(); }
const double* Gas::pressure() const { return impl_->p.data(); }
const std::vector<double>& Gas::porosity() const { return impl_->eps; }

double Gas::mass() const {
  const Impl& m = *impl_;
  if (m.eps.empty()) return NAN;
  double total = 0.0;
  for (const std::uint32_t k : m.fluid) total += m.eps[k] * m.p[k] * m.vol[k];
  return total;
}

void Gas::set_pressure(const std::vector<double>& p) {
  Impl& m = *impl_;
  if (p.size() != m.nx * m.ny)
    throw std::invalid_argument("air pressure must have one value per grid cell");
  for (const std::uint32_t k : m.fluid)
    if (!(p[k] > 0.0) || !std::isfinite(p[k]))
      throw std::invalid_argument("air pressure must be finite and > 0 in every gas cell");
  for (const std::uint32_t k : m.fluid) m.p[k] = p[k];
}

void Gas::restore(const std::vector<double>& p, const std::vector<double>& eps) {
  Impl& m = *impl_;
  set_pressure(p);
  if (eps.empty()) {
    m.eps.clear();
    return;
  }
  if (eps.size() != m.nx * m.ny)
    throw std::invalid_argument("air porosity must have one value per grid cell");
  m.eps.assign(m.nx * m.ny, NAN);
  for (const std::uint32_t k : m.fluid) m.eps[k] = eps[k];
}

std::size_t Gas::memory_bytes() const {
  const Impl& m = *impl_;
  std::size_t doubles = 0;
  for (const auto* v : {&m.open, &m.vol, &m.cx, &m.cy, &m.p, &m.eps, &m.S, &m.Jx, &m.Jy, &m.s,
                        &m.kappa, &m.gx, &m.gy, &m.eps_new, &m.w})
    doubles += v->capacity();
  return 8 * doubles + 4 * (m.unknown.capacity() + m.home.capacity() + m.fluid.capacity()) +
         sizeof(Impl::Face) * m.faces.capacity() + 12 * std::size_t(m.A.nonZeros());
}

}  // namespace utube
