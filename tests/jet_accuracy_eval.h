// Accuracy of a curvature field against the exact values of analytic samples (shared by
// test_jet_accuracy and the probe tools). Metrics as issue 3 defines them:
//   relative L2 = sqrt(mean((est - exact)^2)) / sqrt(mean(exact^2)),
//   e compared in magnitude (its sign follows t), t_max angle modulo sign in degrees over
//   points that are not near-umbilic; points near the boundary of open patches and outliers
//   are left out.
#pragma once

#include <crest/analytic_surface.h>
#include <crest/curvature.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace crest_test {

struct JetMetrics {
  int evaluated = 0, invalid = 0;
  double k_max = 0, k_min = 0, k_pair = 0;   // relative L2 (k_pair over both together)
  double e_max = 0, e_min = 0;               // relative L2 of |e|
  double e_rms = 0;                          // rms of |e_est| over both (for e == 0 surfaces)
  double t_angle = 0;                        // mean t_max angle, degrees, non-umbilic points
  double outward = 0;                        // closed: fraction n . n_exact > 0; open: best side
  double seconds = 0;
};

/// Near-umbilic: k_max - k_min below 10 % of the rms curvature of the surface.
inline JetMetrics evaluateField(const crest::SurfaceSamples& s, const crest::CurvatureField& f, bool closed,
                                double boundary_margin) {
  JetMetrics m;
  double sk = 0;
  int cnt = 0;
  for (int i = 0; i < s.size(); ++i) {
    sk += double(s.k_max[i]) * s.k_max[i] + double(s.k_min[i]) * s.k_min[i];
    ++cnt;
  }
  const double krms = std::sqrt(sk / (2.0 * std::max(cnt, 1)));
  double dk1 = 0, dk2 = 0, k1 = 0, k2 = 0, de1 = 0, de2 = 0, e1 = 0, e2 = 0, erms = 0, ang = 0;
  int nang = 0, pos = 0, neg = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (s.outlier[i] || !(s.boundary_distance[i] > boundary_margin)) continue;
    if (!f.valid(i)) {
      ++m.invalid;
      continue;
    }
    ++m.evaluated;
    dk1 += std::pow(double(f.k_max[i]) - s.k_max[i], 2);
    dk2 += std::pow(double(f.k_min[i]) - s.k_min[i], 2);
    k1 += double(s.k_max[i]) * s.k_max[i];
    k2 += double(s.k_min[i]) * s.k_min[i];
    de1 += std::pow(std::abs(double(f.e_max[i])) - std::abs(double(s.e_max[i])), 2);
    de2 += std::pow(std::abs(double(f.e_min[i])) - std::abs(double(s.e_min[i])), 2);
    e1 += double(s.e_max[i]) * s.e_max[i];
    e2 += double(s.e_min[i]) * s.e_min[i];
    erms += double(f.e_max[i]) * f.e_max[i] + double(f.e_min[i]) * f.e_min[i];
    if (s.k_max[i] - s.k_min[i] > 0.1 * krms) {
      const double c = std::min(1.0, std::abs(double(f.t_max.col(i).dot(s.t_max.col(i)))));
      ang += std::acos(c) * 180.0 / M_PI;
      ++nang;
    }
    (f.normal.col(i).dot(s.normals.col(i)) > 0 ? pos : neg) += 1;
  }
  const int n = std::max(m.evaluated, 1);
  auto rel = [](double d, double e) { return e > 0 ? std::sqrt(d / e) : std::sqrt(d); };
  m.k_max = rel(dk1, k1);
  m.k_min = rel(dk2, k2);
  m.k_pair = rel(dk1 + dk2, k1 + k2);
  m.e_max = rel(de1, e1);
  m.e_min = rel(de2, e2);
  m.e_rms = std::sqrt(erms / (2.0 * n));
  m.t_angle = nang ? ang / nang : 0.0;
  m.outward = closed ? double(pos) / n : double(std::max(pos, neg)) / n;
  return m;
}

inline void printMetricsHeader() {
  std::printf("%-26s %6s %5s %8s %8s %8s %8s %8s %8s %7s %7s %6s\n", "case", "eval", "inval", "k_max", "k_min", "k_pair",
              "|e_max|", "|e_min|", "rms|e|", "t_deg", "normal", "sec");
}
inline void printMetrics(const std::string& name, const JetMetrics& m) {
  std::printf("%-26s %6d %5d %8.5f %8.5f %8.5f %8.4f %8.4f %8.4f %7.3f %7.4f %6.2f\n", name.c_str(), m.evaluated,
              m.invalid, m.k_max, m.k_min, m.k_pair, m.e_max, m.e_min, m.e_rms, m.t_angle, m.outward, m.seconds);
  std::fflush(stdout);
}

}  // namespace crest_test
