// Containers and the rough walls of the paper.
//
// A container is a closed outline polygon, listed counter-clockwise, whose edges may
// or may not be walls (a U-tube without lid leaves its two top edges open). Each wall
// is a zero-thickness segment with the inward normal n (pointing into the grains) and
// tangent t. Reflex vertices of the outline between two walls (the partition's lower
// corners in the U-tube) are real corners: a disc touches the corner point itself.
//
// Collision rule (paper; docs/model.md): a disc i touches a wall when its centre is closer
// than d_i/2; if it moves into the wall its velocity becomes
//     v' = e_w |v| (cos(theta) t + sin(theta) n),  theta uniform in [0, pi]
// ("rough"), or v'_n = -e_w v_n with v_t kept ("specular"); in both cases it is put
// back to contact distance along n. A disc that overlaps a wall while already moving
// away is only put back, so no disc ends a step inside a wall. Readings of the rule
// (docs/model.md): the velocity it sees is relative to the tube or in the lab
// (WallFrame), and it fires only on approach or at every step of contact (WallTrigger).
//
// Soft walls (WallModel::Soft) are contacts instead: eq. 1 with the wall as an
// infinitely heavy partner (m_r = m_i), acting in the force pass (soft_wall_force).
//
// Curved walls (the round bottom of a U-tube) are polylines whose vertices are marked
// smooth. A soft wall counts one contact per grain on each smooth chain (the deepest),
// so a disc in the wedge of a concave vertex does not feel both facets; see
// soft_wall_contact.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "random.hpp"

namespace utube {

using Vec2 = Eigen::Vector2d;

struct Segment {
  Vec2 a, t, n;  // start point, unit tangent, unit inward normal
  double length;
  // Wall ids of the neighbouring segments when the shared vertex is smooth (part of
  // a discretised curve), else -1.
  int smooth_prev = -1, smooth_next = -1;
};

struct Container {
  std::vector<Vec2> outline;       // counter-clockwise
  std::vector<bool> edge_is_wall;  // edge k joins outline[k] and outline[k+1]
  std::vector<Segment> segments;   // the walls
  std::vector<Vec2> corners;       // reflex vertices where two walls meet
  // Unit tangents of the wall arriving at and leaving each corner: a corner is the
  // nearest point of the outline only past the end of the one and before the start
  // of the other (soft walls use this; hard walls put back along the nearest first).
  std::vector<Vec2> corner_t_in, corner_t_out;
  Vec2 lo, hi;  // bounding box

  // Wall ids: 0..segments-1 are segments, then corners.
  std::size_t n_walls() const { return segments.size() + corners.size(); }

  // smooth[k]: vertex k lies on a curve (between two facets of one polyline); empty:
  // none does.
  static Container from_outline(std::vector<Vec2> outline, std::vector<bool> edge_is_wall,
                                std::vector<bool> smooth = {}) {
    const std::size_t m = outline.size();
    if (m < 3 || edge_is_wall.size() != m)
      throw std::invalid_argument("container outline needs >= 3 vertices and one flag per edge");
    if (smooth.empty()) smooth.assign(m, false);
    if (smooth.size() != m)
      throw std::invalid_argument("container outline needs one smooth flag per vertex");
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
    std::vector<int> wall_of_edge(m, -1);
    for (std::size_t k = 0; k < m; ++k) {
      if (!c.edge_is_wall[k]) continue;
      const Vec2 a = c.outline[k], b = c.outline[(k + 1) % m];
      const double len = (b - a).norm();
      if (!(len > 0.0)) throw std::invalid_argument("container outline has a zero-length edge");
      const Vec2 t = (b - a) / len;
      wall_of_edge[k] = int(c.segments.size());
      c.segments.push_back({a, t, Vec2(-t.y(), t.x()), len});
    }
    for (std::size_t k = 0; k < m; ++k) {  // vertex k joins edges k-1 and k
      const std::size_t prev = (k + m - 1) % m;
      if (!smooth[k] || wall_of_edge[prev] < 0 || wall_of_edge[k] < 0) continue;
      c.segments[std::size_t(wall_of_edge[prev])].smooth_next = wall_of_edge[k];
      c.segments[std::size_t(wall_of_edge[k])].smooth_prev = wall_of_edge[prev];
    }
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t prev = (k + m - 1) % m;
      if (!c.edge_is_wall[prev] || !c.edge_is_wall[k]) continue;
      const Vec2 e0 = c.outline[k] - c.outline[prev];
      const Vec2 e1 = c.outline[(k + 1) % m] - c.outline[k];
      const double cross = e0.x() * e1.y() - e0.y() * e1.x();
      if (cross < 0.0) {  // right turn in a CCW loop: reflex
        c.corners.push_back(c.outline[k]);
        c.corner_t_in.push_back(e0.normalized());
        c.corner_t_out.push_back(e1.normalized());
      }
    }
    return c;
  }

  // Rectangle [0, L_x] x [0, L_y], closed at the top by a lid at L_y if `lid`.
  static Container box(double L_x, double L_y, bool lid = true) {
    return from_outline({{0, 0}, {L_x, 0}, {L_x, L_y}, {0, L_y}}, {true, true, lid, true});
  }

  // U-tube (docs/model.md): arms [0, d_t] and [L_x - d_t, L_x], bottom channel y in [0, h_b],
  // partition block [d_t, L_x - d_t] x [h_b, L_y]; lid at L_y over both arms if `lid`.
  static Container utube(double L_x, double L_y, double d_t, double h_b, bool lid) {
    return partitioned(L_x, L_y, d_t, d_t, h_b, lid);
  }

  // Two chambers of widths d_left and d_right joined below a partition that ends h_b
  // above the floor: a U-tube with unequal arms, or a partitioned box (a thin
  // partition, L_x - d_left - d_right thick, with a gap h_b under it). The lid closes
  // both chambers at L_y if `lid`.
  static Container partitioned(double L_x, double L_y, double d_left, double d_right, double h_b,
                               bool lid) {
    if (!(d_left > 0 && d_right > 0 && d_left + d_right < L_x && h_b > 0 && h_b < L_y))
      throw std::invalid_argument(
          "partitioned container needs 0 < d_left, d_right, "
          "d_left + d_right < L_x and 0 < h_b < L_y");
    std::vector<Vec2> o = {
        {0, 0},        {L_x, 0},      {L_x, L_y}, {L_x - d_right, L_y}, {L_x - d_right, h_b},
        {d_left, h_b}, {d_left, L_y}, {0, L_y}};
    return from_outline(o, {true, true, lid, true, true, true, lid, true});
  }

  // Facets of a polyline arc of radius R spanning `angle` whose chords stay within
  // `sagitta` of the circle: R (1 - cos(angle / 2n)) <= sagitta.
  static std::size_t arc_facets(double R, double angle, double sagitta) {
    if (!(R > 0.0)) return 1;
    const double half = std::acos(std::max(-1.0, 1.0 - sagitta / R));
    return std::max<std::size_t>(1, std::size_t(std::ceil(angle / (2.0 * half) - 1e-9)));
  }

  // U-tube with a round bend (container.bottom = "round"): the arms x in [0, d_t] and
  // [L_x - d_t, L_x] run down to y_c = L_x/2, where the outer wall becomes a half
  // circle of radius L_x/2 about (L_x/2, y_c) (lowest point y = 0) and the partition's
  // bottom a half circle of radius L_x/2 - d_t about the same centre (lowest point
  // y = d_t), both polylines within `sagitta` of the circle, every vertex smooth.
  static Container utube_round(double L_x, double L_y, double d_t, bool lid, double sagitta) {
    const double xc = 0.5 * L_x, yc = 0.5 * L_x, R1 = 0.5 * L_x, R2 = 0.5 * L_x - d_t;
    if (!(R2 > 0.0)) throw std::invalid_argument("round bottom needs d_t < L_x / 2");
    if (!(L_y > yc)) throw std::invalid_argument("round bottom needs L_y > L_x / 2");
    std::vector<Vec2> o;
    std::vector<bool> wall, smooth;
    const auto add = [&](Vec2 p, bool edge_is_wall, bool is_smooth) {
      o.push_back(p);
      wall.push_back(edge_is_wall);
      smooth.push_back(is_smooth);
    };
    const std::size_t n1 = arc_facets(R1, M_PI, sagitta), n2 = arc_facets(R2, M_PI, sagitta);
    // Outer arc, counter-clockwise from (0, y_c) through the bottom to (L_x, y_c).
    for (std::size_t k = 0; k < n1; ++k) {
      const double a = M_PI + M_PI * double(k) / double(n1);
      add(k == 0 ? Vec2(0.0, yc) : Vec2(xc + R1 * std::cos(a), yc + R1 * std::sin(a)), true, true);
    }
    add({L_x, yc}, true, true);  // then up the right outer wall
    add({L_x, L_y}, lid, false);
    add({L_x - d_t, L_y}, true, false);
    // Partition bottom, clockwise from (L_x - d_t, y_c) through its lowest point.
    for (std::size_t k = 0; k < n2; ++k) {
      const double a = -M_PI * double(k) / double(n2);
      add(k == 0 ? Vec2(L_x - d_t, yc) : Vec2(xc + R2 * std::cos(a), yc + R2 * std::sin(a)), true,
          true);
    }
    add({d_t, yc}, true, true);  // then up the partition's left side
    add({d_t, L_y}, lid, false);
    add({0.0, L_y}, true, false);
    return from_outline(o, wall, smooth);
  }
};

enum class WallModel : int { Rough = 0, Specular = 1, Soft = 2 };
// The velocity the rough and specular rules see: relative to the tube, or the lab's
// (the tube's velocity added, the rule applied, the tube's velocity taken off again).
enum class WallFrame : int { Tube = 0, Lab = 1 };
// When the rule fires: only when the disc moves into the wall, or at every step of
// contact.
enum class WallTrigger : int { Approach = 0, Contact = 1 };

UTUBE_ARCH_BEGIN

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
           8 * (ox.capacity() + oy.capacity() + nx.capacity() + ny.capacity()) + corner.capacity() +
           shared.capacity();
  }
};

// Pairs (i, wall) within reach (d_i/2 + skin) at build time. Grains move at most
// skin/2 between rebuilds, so no other pair can touch before the next one. Walls are
// looked up by horizontal bands (a round bottom has hundreds of facets); a grain's
// candidates are listed in wall order, whatever the bands.
inline void build_wall_candidates(const Container& c, const double* x, const double* y,
                                  const double* radius, std::size_t n, double skin,
                                  WallCandidates& out) {
  out.clear();
  double r_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, radius[i]);
  // A listed pair's grain lies within skin |t_y| + reach |n_y| <= reach + skin of the
  // wall's y extent.
  const double pad = r_max + 2.0 * skin;
  const double y0 = c.lo.y() - pad, height = c.hi.y() + pad - y0;
  const double band = std::max(2.0 * pad, height / 65536.0);
  const std::size_t n_bands = std::size_t(height / band) + 1;
  const std::size_t n_seg = c.segments.size(), n_walls = c.n_walls();
  // Walls whose y extent, padded by the largest reach, meets each band (in wall order).
  std::vector<std::uint32_t> start(n_bands + 1, 0), ids;
  const auto span = [&](std::size_t w, std::size_t& b0, std::size_t& b1) {
    double lo, hi;
    if (w < n_seg) {
      const Segment& sg = c.segments[w];
      const double ya = sg.a.y(), yb = sg.a.y() + sg.length * sg.t.y();
      lo = std::min(ya, yb) - pad;
      hi = std::max(ya, yb) + pad;
    } else {
      lo = c.corners[w - n_seg].y() - pad;
      hi = c.corners[w - n_seg].y() + pad;
    }
    b0 = std::size_t(std::max(0.0, std::floor((lo - y0) / band)));
    b1 = std::min(n_bands - 1, std::size_t(std::max(0.0, std::floor((hi - y0) / band))));
  };
  for (std::size_t w = 0; w < n_walls; ++w) {
    std::size_t b0, b1;
    span(w, b0, b1);
    for (std::size_t b = b0; b <= b1; ++b) ++start[b + 1];
  }
  for (std::size_t b = 0; b < n_bands; ++b) start[b + 1] += start[b];
  ids.resize(start[n_bands]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t w = 0; w < n_walls; ++w) {
    std::size_t b0, b1;
    span(w, b0, b1);
    for (std::size_t b = b0; b <= b1; ++b) ids[fill[b]++] = std::uint32_t(w);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 p(x[i], y[i]);
    const double reach = radius[i] + skin;
    const double fb = std::floor((p.y() - y0) / band);
    // A grain outside the padded box has no wall within reach (it is about to be
    // reported as having left the container).
    if (!(fb >= 0.0 && fb < double(n_bands))) continue;
    const std::size_t b = std::size_t(fb);
    for (std::uint32_t k = start[b]; k < start[b + 1]; ++k) {
      const std::size_t w = ids[k];
      if (w < n_seg) {
        const Segment& sg = c.segments[w];
        const double along = (p - sg.a).dot(sg.t);
        const double dist = (p - sg.a).dot(sg.n);
        if (along > -skin && along < sg.length + skin && dist > -skin && dist < reach)
          out.add(std::uint32_t(i), std::uint32_t(w), sg.a, sg.n, false);
      } else {
        const Vec2& q = c.corners[w - n_seg];
        if ((p - q).squaredNorm() < reach * reach)
          out.add(std::uint32_t(i), std::uint32_t(w), q, Vec2(0, 0), true);
      }
    }
  }
}

UTUBE_ARCH_END

struct WallParams {
  WallModel model;
  double e_w;           // restitution on the wall (rough, specular; soft: sets the dashpot)
  WallFrame frame;      // rough, specular
  WallTrigger trigger;  // rough, specular
  // Soft walls: spring (m0 g/d), tangential dashpot (1/t0, times the grain mass) and
  // Coulomb coefficient; the normal dashpot follows from e_w (soft_wall_gamma_n).
  double k_n, gamma_s, mu;
};

// Normal dashpot rate of a soft wall (1/t0, multiplies the grain mass) that gives a
// disc of mass m the normal restitution e_w: the contact is m x'' = -k_n x - gamma m x',
// with restitution exp(-gamma t_c/2), t_c = pi / sqrt(k_n/m - gamma^2/4); solved for
// gamma with L = -ln e_w: gamma = 2 L sqrt(k_n/m) / sqrt(pi^2 + L^2).
inline double soft_wall_gamma_n(double k_n, double e_w, double m) {
  const double L = -std::log(e_w);
  return 2.0 * L * std::sqrt(k_n / m) / std::sqrt(M_PI * M_PI + L * L);
}

UTUBE_ARCH_BEGIN

// The hard-wall rule as compile-time switches: one instantiation per scene's reading.
template <WallModel Model_, bool Lab_, bool EveryStep_>
struct WallRule {
  static constexpr WallModel Model = Model_;
  static constexpr bool Lab = Lab_;              // walls.frame = "lab"
  static constexpr bool EveryStep = EveryStep_;  // walls.trigger = "contact"
};

// Calls f(WallRule<...>{}) for the hard-wall reading of `wp` (rough or specular).
template <class F>
inline void with_wall_rule(const WallParams& wp, F&& f) {
  const bool lab = wp.frame == WallFrame::Lab, every = wp.trigger == WallTrigger::Contact;
  const auto pick = [&](auto model) {
    constexpr WallModel M = decltype(model)::value;
    if (lab)
      every ? f(WallRule<M, true, true>{}) : f(WallRule<M, true, false>{});
    else
      every ? f(WallRule<M, false, true>{}) : f(WallRule<M, false, false>{});
  };
  if (wp.model == WallModel::Specular)
    pick(std::integral_constant<WallModel, WallModel::Specular>{});
  else
    pick(std::integral_constant<WallModel, WallModel::Rough>{});
}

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
  const R t = u - k(0.5);                       // exact
  const R q = simd::round_nearest(k(4.0) * t);  // -2 .. 2
  const R x = k(M_PI) * (t - k(0.25) * q);      // the subtraction is exact
  const R z = x * x;
  const R sp =
      x + x * z *
              (k(-1.0 / 6) +
               z * (k(1.0 / 120) + z * (k(-1.0 / 5040) +
                                        z * (k(1.0 / 362880) + z * (k(-1.0 / 39916800) +
                                                                    z * k(1.0 / 6227020800.0))))));
  const R cp =
      k(1.0) +
      z * (k(-0.5) + z * (k(1.0 / 24) +
                          z * (k(-1.0 / 720) +
                               z * (k(1.0 / 40320) +
                                    z * (k(-1.0 / 3628800) + z * (k(1.0 / 479001600.0) +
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

// The tube's velocity in the lab (d/t0), for Rule::Lab: (x, y) components; x is
// used only when the drive is tilted (`tilted`), so an untilted drive adds nothing
// to v_x, not even a zero.
struct TubeVelocity {
  bool tilted;
  double x, y;
};

// Apply the collision rule to one (grain, wall) pair. Returns true if the grain moved.
// (ct, st) = (cos theta, sin theta) of the rough wall's random angle for this pair
// and step (unused by the specular model). v_tube: the tube's velocity in the lab
// (used by Rule::Lab only).
template <class Rule>
inline bool collide_wall(const Container& c, const WallParams& wp, std::uint32_t w, double& x,
                         double& y, double& vx, double& vy, double radius, double ct, double st,
                         const TubeVelocity& v_tube, WallStats& stats) {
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
  if constexpr (Rule::Lab) {  // the rule sees, and returns, lab velocities
    if (v_tube.tilted) vx += v_tube.x;
    vy += v_tube.y;
  }
  const double v_n = vx * n.x() + vy * n.y();
  if (Rule::EveryStep || v_n < 0.0) {
    ++stats.collisions;
    if constexpr (Rule::Model == WallModel::Rough) {
      const double speed = wp.e_w * std::sqrt(vx * vx + vy * vy);
      vx = speed * (ct * t.x() + st * n.x());
      vy = speed * (ct * t.y() + st * n.y());
    } else {
      const double dv = (1.0 + wp.e_w) * v_n;
      vx -= dv * n.x();
      vy -= dv * n.y();
    }
  }
  if constexpr (Rule::Lab) {
    if (v_tube.tilted) vx -= v_tube.x;
    vy -= v_tube.y;
  }
  return true;
}

// A soft wall's contact with the disc at (x, y) of radius r, for candidate wall w:
// true with the unit normal (nx, ny) and the overlap when the wall is the disc's
// nearest feature there and they overlap. A segment counts while the disc's centre
// projects onto it, unless a smooth neighbour (the next facet of the same curve)
// overlaps the disc more deeply (ties go to the lower id): one contact per curve, whose
// potential k/2 overlap^2 is continuous across facets. A corner counts only past the
// end of the wall arriving at it and before the start of the one leaving it, where it
// is the nearest point of the outline.
inline bool soft_wall_contact(const Container& c, std::uint32_t w, double x, double y, double r,
                              double& nx, double& ny, double& overlap) {
  const std::size_t n_seg = c.segments.size();
  if (w < n_seg) {
    const auto depth = [&](int k, double& along) {
      const Segment& s = c.segments[std::size_t(k)];
      const double px = x - s.a.x(), py = y - s.a.y();
      along = px * s.t.x() + py * s.t.y();
      return r - (px * s.n.x() + py * s.n.y());
    };
    const Segment& s = c.segments[w];
    double along;
    overlap = depth(int(w), along);
    if (!(overlap > 0.0) || along < 0.0 || along > s.length) return false;
    for (const int k : {s.smooth_prev, s.smooth_next}) {
      if (k < 0) continue;
      double along_k;
      const double o = depth(k, along_k);
      if (along_k >= 0.0 && along_k <= c.segments[std::size_t(k)].length &&
          (o > overlap || (o == overlap && k < int(w))))
        return false;
    }
    nx = s.n.x();
    ny = s.n.y();
    return true;
  }
  const std::size_t k = w - n_seg;
  const Vec2& q = c.corners[k];
  const double dx = x - q.x(), dy = y - q.y();
  const double r2 = dx * dx + dy * dy;
  if (!(r2 < r * r)) return false;
  if (dx * c.corner_t_in[k].x() + dy * c.corner_t_in[k].y() < 0.0 ||
      dx * c.corner_t_out[k].x() + dy * c.corner_t_out[k].y() > 0.0)
    return false;
  const double d = std::sqrt(r2);
  overlap = r - d;
  nx = dx / d;
  ny = dy / d;
  return true;
}

// One step's wall collisions of the candidates e0 .. e1-1, in candidate order;
// on_moved(i) for each grain put back. Ranges that split no grain's candidates may
// run in any order or at once: each touches its own grains only. Three passes, so that the
// expensive parts run without unpredictable branches:
//  1. the candidates that may touch now: gap < 0 at the current positions, plus every
//     candidate of a grain that has several (an earlier one's put-back can push the
//     grain into the next);
//  2. their random directions (rough walls): theta = pi u, u from the counter-based
//     stream, a pure function of (seed, step, grain, wall);
//  3. the collision rule for each.
// `scratch` holds the list and directions between passes; `ids` gives the grain id of
// each slot when the engine sorts its grains (nullptr: slots are ids).
struct WallScratch {
  std::vector<std::uint32_t> hits, grain, wall;
  std::vector<double> ct, st;
};

template <class Rule, class OnMoved>
inline void wall_pass(const Container& c, const WallParams& wp, const WallCandidates& cand,
                      std::size_t e0, std::size_t e1, std::uint64_t seed, std::uint64_t step,
                      double* x, double* y, double* vx, double* vy, const double* radius,
                      const TubeVelocity& v_tube, const std::uint32_t* ids, WallStats& stats,
                      WallScratch& scratch, OnMoved&& on_moved) {
  constexpr WallModel Model = Rule::Model;
  scratch.hits.resize(e1 - e0);
  std::uint32_t* hits = scratch.hits.data();
  std::size_t k = 0;
  for (std::size_t e = e0; e < e1; ++e) {
    const std::uint32_t i = cand.grain[e];
    const double dx = x[i] - cand.ox[e], dy = y[i] - cand.oy[e], r = radius[i];
    const bool touch =
        cand.corner[e] ? dx * dx + dy * dy < r * r : dx * cand.nx[e] + dy * cand.ny[e] < r;
    hits[k] = std::uint32_t(e);
    k += std::size_t(touch | (cand.shared[e] != 0));
  }
  if constexpr (Model == WallModel::Rough) {
    for (auto* v : {&scratch.grain, &scratch.wall}) v->resize(k);
    for (auto* v : {&scratch.ct, &scratch.st}) v->resize(k);
    for (std::size_t h = 0; h < k; ++h) {
      const std::uint32_t g = cand.grain[hits[h]];
      scratch.grain[h] = ids ? ids[g] : g;  // the stream is keyed by grain id, not slot
      scratch.wall[h] = cand.wall[hits[h]];
    }
    rough_directions(seed, step, scratch.grain.data(), scratch.wall.data(), k, scratch.ct.data(),
                     scratch.st.data());
  }
  for (std::size_t h = 0; h < k; ++h) {
    const std::uint32_t e = hits[h], i = cand.grain[e];
    if (collide_wall<Rule>(c, wp, cand.wall[e], x[i], y[i], vx[i], vy[i], radius[i],
                           Model == WallModel::Rough ? scratch.ct[h] : 0.0,
                           Model == WallModel::Rough ? scratch.st[h] : 0.0, v_tube, stats))
      on_moved(i);
  }
}

UTUBE_ARCH_END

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
