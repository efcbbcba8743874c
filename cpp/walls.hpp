// Containers and the rough walls of the paper.
//
// A container is a closed outline polygon, listed counter-clockwise, whose edges may
// or may not be walls (a U-tube without lid leaves its two top edges open). Each wall
// is a zero-thickness segment with the inward normal n (pointing into the grains) and
// tangent t. Reflex vertices of the outline between two walls (the partition's lower
// corners in the U-tube) are real corners: a disc touches the corner point itself.
//
// Collision rule (paper, SPEC 2): a disc i touches a wall when its centre is closer
// than d_i/2; if it moves into the wall its velocity becomes
//     v' = e_w |v| (cos(theta) t + sin(theta) n),  theta uniform in [0, pi]
// ("rough"), or v'_n = -e_w v_n with v_t kept ("specular"); in both cases it is put
// back to contact distance along n. A disc that overlaps a wall while already moving
// away is only put back, so no disc ends a step inside a wall.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "random.hpp"

namespace utube {

using Vec2 = Eigen::Vector2d;

struct Segment {
  Vec2 a, t, n;   // start point, unit tangent, unit inward normal
  double length;
};

struct Container {
  std::vector<Vec2> outline;       // counter-clockwise
  std::vector<bool> edge_is_wall;  // edge k joins outline[k] and outline[k+1]
  std::vector<Segment> segments;   // the walls
  std::vector<Vec2> corners;       // reflex vertices where two walls meet
  Vec2 lo, hi;                     // bounding box

  // Wall ids: 0..segments-1 are segments, then corners.
  std::size_t n_walls() const { return segments.size() + corners.size(); }

  static Container from_outline(std::vector<Vec2> outline, std::vector<bool> edge_is_wall) {
    const std::size_t m = outline.size();
    if (m < 3 || edge_is_wall.size() != m)
      throw std::invalid_argument("container outline needs >= 3 vertices and one flag per edge");
    double area2 = 0.0;
    for (std::size_t k = 0; k < m; ++k) {
      const Vec2& p = outline[k];
      const Vec2& q = outline[(k + 1) % m];
      area2 += p.x() * q.y() - q.x() * p.y();
    }
    if (!(area2 > 0.0)) throw std::invalid_argument("container outline must be counter-clockwise");
    Container c;
    c.outline = std::move(outline);
    c.edge_is_wall = std::move(edge_is_wall);
    c.lo = c.hi = c.outline[0];
    for (const Vec2& p : c.outline) {
      c.lo = c.lo.cwiseMin(p);
      c.hi = c.hi.cwiseMax(p);
    }
    for (std::size_t k = 0; k < m; ++k) {
      if (!c.edge_is_wall[k]) continue;
      const Vec2 a = c.outline[k], b = c.outline[(k + 1) % m];
      const double len = (b - a).norm();
      if (!(len > 0.0)) throw std::invalid_argument("container outline has a zero-length edge");
      const Vec2 t = (b - a) / len;
      c.segments.push_back({a, t, Vec2(-t.y(), t.x()), len});
    }
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t prev = (k + m - 1) % m;
      if (!c.edge_is_wall[prev] || !c.edge_is_wall[k]) continue;
      const Vec2 e0 = c.outline[k] - c.outline[prev];
      const Vec2 e1 = c.outline[(k + 1) % m] - c.outline[k];
      const double cross = e0.x() * e1.y() - e0.y() * e1.x();
      if (cross < 0.0) c.corners.push_back(c.outline[k]);  // right turn in a CCW loop: reflex
    }
    return c;
  }

  // Closed rectangle [0, L_x] x [0, L_y].
  static Container box(double L_x, double L_y) {
    return from_outline({{0, 0}, {L_x, 0}, {L_x, L_y}, {0, L_y}}, {true, true, true, true});
  }

  // U-tube (SPEC 2): arms [0, d_t] and [L_x - d_t, L_x], bottom channel y in [0, h_b],
  // partition block [d_t, L_x - d_t] x [h_b, L_y]; lid at L_y over both arms if `lid`.
  static Container utube(double L_x, double L_y, double d_t, double h_b, bool lid) {
    std::vector<Vec2> o = {{0, 0},          {L_x, 0},       {L_x, L_y},
                           {L_x - d_t, L_y}, {L_x - d_t, h_b}, {d_t, h_b},
                           {d_t, L_y},       {0, L_y}};
    return from_outline(o, {true, true, lid, true, true, true, lid, true});
  }
};

enum class WallModel : int { Rough = 0, Specular = 1 };

// The (grain, wall) pairs that may touch before the next neighbour-list rebuild, in
// grain order, with what the per-step test needs: the wall's origin (a segment's
// start point, or the corner) and inward normal (zero for a corner).
struct WallCandidates {
  std::vector<std::uint32_t> grain, wall;
  std::vector<double> ox, oy, nx, ny;
  std::vector<std::uint8_t> corner, shared;  // shared: the grain has other candidates
  std::size_t size() const { return grain.size(); }
  void clear() {
    for (auto* v : {&grain, &wall}) v->clear();
    for (auto* v : {&ox, &oy, &nx, &ny}) v->clear();
    corner.clear();
    shared.clear();
  }
  void add(std::uint32_t i, std::uint32_t w, const Vec2& o, const Vec2& n, bool is_corner) {
    const bool same = !grain.empty() && grain.back() == i;
    if (same) shared.back() = 1;
    grain.push_back(i);
    wall.push_back(w);
    ox.push_back(o.x());
    oy.push_back(o.y());
    nx.push_back(n.x());
    ny.push_back(n.y());
    corner.push_back(is_corner);
    shared.push_back(same);
  }
  std::size_t memory_bytes() const {
    return 4 * (grain.capacity() + wall.capacity()) +
           8 * (ox.capacity() + oy.capacity() + nx.capacity() + ny.capacity()) +
           corner.capacity() + shared.capacity();
  }
};

// Pairs (i, wall) within reach (d_i/2 + skin) at build time. Grains move at most
// skin/2 between rebuilds, so no other pair can touch before the next one.
inline void build_wall_candidates(const Container& c, const double* x, const double* y,
                                  const double* radius, std::size_t n, double skin,
                                  WallCandidates& out) {
  out.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 p(x[i], y[i]);
    const double reach = radius[i] + skin;
    for (std::size_t w = 0; w < c.segments.size(); ++w) {
      const Segment& s = c.segments[w];
      const double along = (p - s.a).dot(s.t);
      const double dist = (p - s.a).dot(s.n);
      if (along > -skin && along < s.length + skin && dist > -skin && dist < reach)
        out.add(std::uint32_t(i), std::uint32_t(w), s.a, s.n, false);
    }
    for (std::size_t k = 0; k < c.corners.size(); ++k) {
      if ((p - c.corners[k]).squaredNorm() < reach * reach)
        out.add(std::uint32_t(i), std::uint32_t(c.segments.size() + k), c.corners[k], Vec2(0, 0),
                true);
    }
  }
}

struct WallParams {
  WallModel model = WallModel::Rough;
  double e_w = 0.9;
};

struct WallStats {
  std::uint64_t collisions = 0;  // velocity changes
  std::uint64_t put_backs = 0;   // position corrections (collisions included)
};

// (cos(pi u), sin(pi u)) for u in [0, 1): the rough wall's outgoing direction.
// A grain pressed against a wall collides nearly every step (gravity pushes it back
// in), so this runs for a tenth of the grains per step, and libm's sincos cost more
// than the whole pair loop of those grains. Here: t = u - 1/2 split exactly as
// t = q/4 + r, |r| <= 1/8; Taylor polynomials of sin and cos on |pi r| <= pi/8
// (truncation below 1e-18); then rotation by q pi/4. Error within a few ulp.
// Written once over R = double or simd::VD (the same bits either way).
template <class R>
inline void cos_sin_pi(R u, R& c, R& s) {
  using simd::Real;
  constexpr double h = 0.70710678118654752440;  // sqrt(1/2)
  static constexpr double cq[8] = {0.0, h, 1.0, h, 0.0, 0.0, 0.0, 0.0};
  static constexpr double sq[8] = {-1.0, -h, 0.0, h, 1.0, 0.0, 0.0, 0.0};
  const auto k = [](double a) { return Real<R>::splat(a); };
  const R t = u - k(0.5);                                // exact
  const R q = simd::round_nearest(k(4.0) * t);           // -2 .. 2
  const R x = k(M_PI) * (t - k(0.25) * q);               // the subtraction is exact
  const R z = x * x;
  const R sp = x + x * z * (k(-1.0 / 6) + z * (k(1.0 / 120) + z * (k(-1.0 / 5040) +
               z * (k(1.0 / 362880) + z * (k(-1.0 / 39916800) + z * k(1.0 / 6227020800.0))))));
  const R cp = k(1.0) + z * (k(-0.5) + z * (k(1.0 / 24) + z * (k(-1.0 / 720) +
               z * (k(1.0 / 40320) + z * (k(-1.0 / 3628800) + z * (k(1.0 / 479001600.0) +
               z * k(-1.0 / 87178291200.0)))))));
  const R cqk = simd::lookup8(cq, q + k(2.0)), sqk = simd::lookup8(sq, q + k(2.0));
  // cos(pi u) = -sin(pi t), sin(pi u) = cos(pi t), pi t = x + q pi/4.
  c = simd::neg(sp * cqk + cp * sqk);
  s = cp * cqk - sp * sqk;
}

// The rough walls' directions for m (grain, wall) pairs this step, P at a time.
inline void rough_directions(std::uint64_t seed, std::uint64_t step, const std::uint32_t* grain,
                             const std::uint32_t* wall, std::size_t m, double* ct, double* st) {
  using namespace simd;
  for (std::size_t h = 0; h < m; h += P) {
    const Mask in = lanes_below(m - h);
    VU c0 = broadcast_u(std::uint32_t(step)), c1 = broadcast_u(std::uint32_t(step >> 32));
    VU c2 = load_u32(grain + h, in), c3 = load_u32(wall + h, in);
    Philox4x32::generate(c0, c1, c2, c3, seed);
    VD c, s;
    cos_sin_pi(Philox4x32::to_unit(c0, c1), c, s);
    store(ct + h, c, in);
    store(st + h, s, in);
  }
}

// Apply the collision rule to one (grain, wall) pair. Returns true if the grain moved.
// (ct, st) = (cos theta, sin theta) of the rough wall's random angle for this pair
// and step (unused by the specular model, a template switch: one model per scene).
template <WallModel Model>
inline bool collide_wall(const Container& c, const WallParams& wp, std::uint32_t w, double& x,
                         double& y, double& vx, double& vy, double radius, double ct, double st,
                         WallStats& stats) {
  Vec2 n, t;
  double gap;
  if (w < c.segments.size()) {
    const Segment& s = c.segments[w];
    const double px = x - s.a.x(), py = y - s.a.y();
    const double along = px * s.t.x() + py * s.t.y();
    if (along < 0.0 || along > s.length) return false;  // beyond the ends: corner's job
    gap = px * s.n.x() + py * s.n.y() - radius;
    if (gap >= 0.0) return false;
    n = s.n;
    t = s.t;
  } else {
    const Vec2& q = c.corners[w - c.segments.size()];
    const double dx = x - q.x(), dy = y - q.y();
    const double r2 = dx * dx + dy * dy;
    if (r2 >= radius * radius) return false;
    const double r = std::sqrt(r2);
    gap = r - radius;
    n = Vec2(dx / r, dy / r);
    t = Vec2(n.y(), -n.x());
  }
  x -= gap * n.x();
  y -= gap * n.y();
  ++stats.put_backs;
  const double v_n = vx * n.x() + vy * n.y();
  if (v_n < 0.0) {
    ++stats.collisions;
    if constexpr (Model == WallModel::Rough) {
      const double speed = wp.e_w * std::sqrt(vx * vx + vy * vy);
      vx = speed * (ct * t.x() + st * n.x());
      vy = speed * (ct * t.y() + st * n.y());
    } else {
      const double dv = (1.0 + wp.e_w) * v_n;
      vx -= dv * n.x();
      vy -= dv * n.y();
    }
  }
  return true;
}

// One step's wall collisions of the candidates e0 .. e1-1, in candidate order;
// on_moved(i) for each grain put back. Ranges that split no grain's candidates may
// run in any order or at once: each touches its own grains only. Three passes, so that the expensive parts run without unpredictable branches:
//  1. the candidates that may touch now: gap < 0 at the current positions, plus every
//     candidate of a grain that has several (an earlier one's put-back can push the
//     grain into the next);
//  2. their random directions (rough walls): theta = pi u, u from the counter-based
//     stream, a pure function of (seed, step, grain, wall);
//  3. the collision rule for each.
// `scratch` holds the list and directions between passes.
struct WallScratch {
  std::vector<std::uint32_t> hits, grain, wall;
  std::vector<double> ct, st;
};

template <WallModel Model, class OnMoved>
inline void wall_pass(const Container& c, const WallParams& wp, const WallCandidates& cand,
                      std::size_t e0, std::size_t e1, std::uint64_t seed, std::uint64_t step,
                      double* x, double* y, double* vx, double* vy, const double* radius,
                      WallStats& stats, WallScratch& scratch, OnMoved&& on_moved) {
  scratch.hits.resize(e1 - e0);
  std::uint32_t* hits = scratch.hits.data();
  std::size_t k = 0;
  for (std::size_t e = e0; e < e1; ++e) {
    const std::uint32_t i = cand.grain[e];
    const double dx = x[i] - cand.ox[e], dy = y[i] - cand.oy[e], r = radius[i];
    const bool touch = cand.corner[e] ? dx * dx + dy * dy < r * r
                                      : dx * cand.nx[e] + dy * cand.ny[e] < r;
    hits[k] = std::uint32_t(e);
    k += std::size_t(touch | (cand.shared[e] != 0));
  }
  if constexpr (Model == WallModel::Rough) {
    for (auto* v : {&scratch.grain, &scratch.wall}) v->resize(k);
    for (auto* v : {&scratch.ct, &scratch.st}) v->resize(k);
    for (std::size_t h = 0; h < k; ++h) {
      scratch.grain[h] = cand.grain[hits[h]];
      scratch.wall[h] = cand.wall[hits[h]];
    }
    rough_directions(seed, step, scratch.grain.data(), scratch.wall.data(), k, scratch.ct.data(),
                     scratch.st.data());
  }
  for (std::size_t h = 0; h < k; ++h) {
    const std::uint32_t e = hits[h], i = cand.grain[e];
    if (collide_wall<Model>(c, wp, cand.wall[e], x[i], y[i], vx[i], vy[i], radius[i],
                            Model == WallModel::Rough ? scratch.ct[h] : 0.0,
                            Model == WallModel::Rough ? scratch.st[h] : 0.0, stats))
      on_moved(i);
  }
}

// Point-in-outline test (for fills): even-odd rule on the outline polygon.
inline bool inside_outline(const Container& c, double px, double py) {
  bool in = false;
  const std::size_t m = c.outline.size();
  for (std::size_t k = 0, l = m - 1; k < m; l = k++) {
    const Vec2& a = c.outline[k];
    const Vec2& b = c.outline[l];
    if ((a.y() > py) != (b.y() > py) &&
        px < (b.x() - a.x()) * (py - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Distance from a point to the nearest wall segment or corner (for fills and checks).
inline double wall_clearance(const Container& c, double px, double py) {
  double best = INFINITY;
  const Vec2 p(px, py);
  for (const Segment& s : c.segments) {
    const double along = std::clamp((p - s.a).dot(s.t), 0.0, s.length);
    best = std::fmin(best, (p - (s.a + along * s.t)).norm());
  }
  return best;
}

}  // namespace utube
