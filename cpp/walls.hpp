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

// A (grain, wall) pair that may touch before the next neighbour-list rebuild.
struct WallCandidate {
  std::uint32_t grain;
  std::uint32_t wall;
};

// Pairs (i, wall) within reach (d_i/2 + skin) at build time. Grains move at most
// skin/2 between rebuilds, so no other pair can touch before the next one.
inline void build_wall_candidates(const Container& c, const double* x, const double* y,
                                  const double* radius, std::size_t n, double skin,
                                  std::vector<WallCandidate>& out) {
  out.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 p(x[i], y[i]);
    const double reach = radius[i] + skin;
    for (std::size_t w = 0; w < c.segments.size(); ++w) {
      const Segment& s = c.segments[w];
      const double along = (p - s.a).dot(s.t);
      const double dist = (p - s.a).dot(s.n);
      if (along > -skin && along < s.length + skin && dist > -skin && dist < reach)
        out.push_back({std::uint32_t(i), std::uint32_t(w)});
    }
    for (std::size_t k = 0; k < c.corners.size(); ++k) {
      if ((p - c.corners[k]).squaredNorm() < reach * reach)
        out.push_back({std::uint32_t(i), std::uint32_t(c.segments.size() + k)});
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

// Apply the collision rule to one (grain, wall) pair. Returns true if the grain moved.
inline bool collide_wall(const Container& c, const WallParams& wp, std::uint64_t seed,
                         std::uint64_t step, std::uint32_t i, std::uint32_t w, double& x,
                         double& y, double& vx, double& vy, double radius, WallStats& stats) {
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
    if (wp.model == WallModel::Rough) {
      const double speed = wp.e_w * std::sqrt(vx * vx + vy * vy);
      const double theta = M_PI * Philox4x32::uniform(seed, step, i, w);
      const double ct = std::cos(theta), st = std::sin(theta);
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
