// Error metrics of a CurvatureField against exact analytic samples (tests and
// apps/bench_estimators share them, so the table and the assertions measure the same thing).
#pragma once

#include <crest/analytic_surface.h>
#include <crest/curvature_field.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace crest {
namespace detail {

struct FieldErrors {
  // Relative L2: sqrt(sum (est - exact)^2 / sum exact^2); max: max |est - exact| / max |exact|.
  double k_l2 = 0;  ///< k_max and k_min together
  double k_max_l2 = 0, k_min_l2 = 0, e_max_l2 = 0, e_min_l2 = 0;  ///< e as |e| (sign-free)
  double k_max_inf = 0, k_min_inf = 0, e_max_inf = 0, e_min_inf = 0;
  /// e with its sign, after aligning the estimated t with the exact one (non-umbilic points).
  double e_max_signed_l2 = 0, e_min_signed_l2 = 0;
  /// Mean |sin| of the angle between estimated and exact t_max (non-umbilic points).
  double t_max_sin = 0;
  int compared = 0;  ///< points compared (valid, away from the boundary, not outliers)
  int invalid = 0;   ///< points eligible but without an estimate
};

/// Points closer than `boundary_margin` to an open patch's boundary, outliers, and (for e and
/// t) exact umbilics or near-umbilics (|k_max - k_min| < umbilic_gap) are left out.
inline FieldErrors compareWithExact(const CurvatureField& f, const SurfaceSamples& s, double boundary_margin = 0,
                                    double umbilic_gap = 1e-3) {
  FieldErrors r;
  struct Acc {
    double d2 = 0, x2 = 0, dmax = 0, xmax = 0;
    void add(double est, double exact) {
      d2 += (est - exact) * (est - exact);
      x2 += exact * exact;
      dmax = std::max(dmax, std::abs(est - exact));
      xmax = std::max(xmax, std::abs(exact));
    }
    double l2() const { return x2 > 0 ? std::sqrt(d2 / x2) : std::sqrt(d2); }
    double inf() const { return xmax > 0 ? dmax / xmax : dmax; }
  } kmax, kmin, emax, emin, semax, semin, kall;
  double sin_sum = 0;
  int sin_count = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (s.outlier[i] || s.boundary_distance[i] < boundary_margin) continue;
    if (!f.valid(i)) {
      ++r.invalid;
      continue;
    }
    ++r.compared;
    kmax.add(f.k_max[i], s.k_max[i]);
    kmin.add(f.k_min[i], s.k_min[i]);
    kall.add(f.k_max[i], s.k_max[i]);
    kall.add(f.k_min[i], s.k_min[i]);
    emax.add(std::abs(f.e_max[i]), std::abs(s.e_max[i]));
    emin.add(std::abs(f.e_min[i]), std::abs(s.e_min[i]));
    if (s.umbilic[i] || s.k_max[i] - s.k_min[i] < umbilic_gap) continue;
    const double align = f.t_max.col(i).dot(s.t_max.col(i)) >= 0 ? 1.0 : -1.0;
    // t_min follows t_max (t_max x t_min = n on both sides), so it flips with it.
    const double align_min = f.t_min.col(i).dot(s.t_min.col(i)) >= 0 ? 1.0 : -1.0;
    semax.add(align * f.e_max[i], s.e_max[i]);
    semin.add(align_min * f.e_min[i], s.e_min[i]);
    sin_sum += f.t_max.col(i).cross(s.t_max.col(i)).norm();
    ++sin_count;
  }
  r.k_l2 = kall.l2();
  r.k_max_l2 = kmax.l2();
  r.k_min_l2 = kmin.l2();
  r.e_max_l2 = emax.l2();
  r.e_min_l2 = emin.l2();
  r.k_max_inf = kmax.inf();
  r.k_min_inf = kmin.inf();
  r.e_max_inf = emax.inf();
  r.e_min_inf = emin.inf();
  r.e_max_signed_l2 = semax.l2();
  r.e_min_signed_l2 = semin.l2();
  r.t_max_sin = sin_count ? sin_sum / sin_count : 0.0;
  return r;
}

}  // namespace detail
}  // namespace crest
