// The per-edge crest test (Ohtake, Belyaev, Seidel 2004, as in research/algorithms.md 6.2):
// pure function, no state, so tests can drive it with exact fields.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace crest {
namespace detail {

/// One end of a graph edge, seen by the test of one crest type: `t` is the extremal direction
/// (t_max for ridges, t_min for valleys), `e` its extremality, `k` its curvature, `k_other` the
/// other principal curvature.
struct CrestEnd {
  Eigen::Vector3f x;
  Eigen::Vector3f t;
  float k = 0.0f;
  float k_other = 0.0f;
  float e = 0.0f;
};

/// Returns the weight w in [0, 1] of q in the crossing x = (1 - w) p + w q, or a negative value
/// when the edge holds no crest point of this type. `ridge` selects the maximum (ridge) or
/// minimum (valley) test. `dominance` >= 1 sharpens the curvature condition, `min_edge_cos`
/// rejects edges nearly orthogonal to t_p, `umbilic_ratio` ends with
/// |k_max - k_min| < umbilic_ratio (|k_max| + |k_min|).
inline float crestCrossing(const CrestEnd& p, const CrestEnd& q, bool ridge, float dominance,
                           float min_edge_cos, float umbilic_ratio = 0.0f) {
  // Near umbilics the principal directions (and so e) are undefined.
  auto umbilic = [umbilic_ratio](const CrestEnd& c) {
    return !(std::abs(c.k - c.k_other) >= umbilic_ratio * (std::abs(c.k) + std::abs(c.k_other)));
  };
  if (umbilic(p) || umbilic(q)) return -1.0f;
  // Curvature condition at both ends: the crest curvature dominates the other one.
  if (ridge) {
    if (!(p.k > dominance * std::abs(p.k_other)) || !(q.k > dominance * std::abs(q.k_other))) return -1.0f;
  } else {
    if (!(p.k < -dominance * std::abs(p.k_other)) || !(q.k < -dominance * std::abs(q.k_other))) return -1.0f;
  }
  // Align q's direction with p's; e flips with its direction.
  const float eq = p.t.dot(q.t) < 0.0f ? -q.e : q.e;
  const float ep = p.e;
  if (!std::isfinite(ep) || !std::isfinite(eq)) return -1.0f;
  // Sign change; an exact zero counts as positive (as CGAL does), so a crest through a sample
  // is found once, on the edge towards the negative side.
  if ((ep >= 0.0f) == (eq >= 0.0f)) return -1.0f;
  const Eigen::Vector3f d = q.x - p.x;
  const float along = d.dot(p.t);
  if (!(std::abs(along) >= min_edge_cos * d.norm())) return -1.0f;
  // Maximum: e decreases along t (k rises then falls); minimum: e increases.
  const float test = (ep - eq) * along;
  if (ridge ? !(test > 0.0f) : !(test < 0.0f)) return -1.0f;
  return std::abs(ep) / (std::abs(ep) + std::abs(eq));
}

}  // namespace detail
}  // namespace crest
