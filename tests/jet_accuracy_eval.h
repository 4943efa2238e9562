// Accuracy of a curvature field against the exact values of analytic samples (shared by
// test_jet_accuracy and the probe tools). Metrics as issue 3 defines them:
//   relative L2 = sqrt(mean((est - exact)^2)) / sqrt(mean(exact^2)),
//   e compared in magnitude (its sign follows t), t_max angle modulo sign in degrees over
//   points that are not near-umbilic; points near the boundary of open patches and outliers
//   are left out.
// Where the exact field vanishes (k_min of the cylinder; e of the sphere, cylinder and torus,
// whose analytic e is 0 up to rounding, ~1e-12) a relative error is undefined: the column is
// the absolute rms error instead (1/length for k, 1/length^2 for e; JetMetrics::e_vanishes
// says so for e). Dividing by the rounding residue of the exact e printed 1e11-1e12 for the
// torus, which read as a blow-up of a few points; there is none (JetMetrics::e_abs_max).
#pragma once

#include <crest/analytic_surface.h>
#include <crest/curvature.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace crest_test {

struct JetMetrics {
  int evaluated = 0, invalid = 0;
  double k_max = 0, k_min = 0, k_pair = 0;   // relative L2 (k_pair over both together)
  double e_max = 0, e_min = 0;               // relative L2 of |e|
  double e_rms = 0;                          // rms of |e_est| over both (for e == 0 surfaces)
  double e_abs_max = 0;                      // max of |e_max|, |e_min| (inf if one is not finite)
  bool e_vanishes = false;                   // exact e ~ 0: e_max / e_min are absolute rms errors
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
    const double emax_i = std::max(std::abs(double(f.e_max[i])), std::abs(double(f.e_min[i])));
    m.e_abs_max = std::isfinite(f.e_max[i]) && std::isfinite(f.e_min[i]) ? std::max(m.e_abs_max, emax_i) : INFINITY;
    if (s.k_max[i] - s.k_min[i] > 0.1 * krms) {
      const double c = std::min(1.0, std::abs(double(f.t_max.col(i).dot(s.t_max.col(i)))));
      ang += std::acos(c) * 180.0 / M_PI;
      ++nang;
    }
    (f.normal.col(i).dot(s.normals.col(i)) > 0 ? pos : neg) += 1;
  }
  const int n = std::max(m.evaluated, 1);
  // Relative L2, or the absolute rms error where the exact values vanish (sum of squares below
  // tiny x count: zero up to rounding).
  auto rel = [n](double d, double e, double tiny) { return e > tiny * n ? std::sqrt(d / e) : std::sqrt(d / n); };
  const double k_tiny = 1e-18 * krms * krms, e_tiny = 1e-18 * std::pow(krms, 4);  // |k| < 1e-9 krms, |e| < 1e-9 krms^2
  m.k_max = rel(dk1, k1, k_tiny);
  m.k_min = rel(dk2, k2, k_tiny);
  m.k_pair = rel(dk1 + dk2, k1 + k2, 2 * k_tiny);
  m.e_vanishes = !(e1 + e2 > 2 * e_tiny * n);
  m.e_max = m.e_vanishes ? std::sqrt(de1 / n) : rel(de1, e1, e_tiny);
  m.e_min = m.e_vanishes ? std::sqrt(de2 / n) : rel(de2, e2, e_tiny);
  m.e_rms = std::sqrt(erms / (2.0 * n));
  m.t_angle = nang ? ang / nang : 0.0;
  m.outward = closed ? double(pos) / n : double(std::max(pos, neg)) / n;
  return m;
}

/// `count` seeded samples of a named analytic surface (noise along the normal in units of the
/// spacing, a fraction of outliers of the given model, spikes in bursts of `burst`), as the
/// accuracy tests draw them.
inline crest::SurfaceSamples seededSamples(const std::string& surface, double noise, double outliers,
                                           int count = 5000, std::uint64_t seed = 7,
                                           crest::SampleParams::OutlierModel model = crest::SampleParams::OutlierModel::Box,
                                           int burst = 1) {
  crest::SampleParams sp;
  sp.count = count;
  sp.seed = seed;
  sp.noise = noise;
  sp.outlier_fraction = outliers;
  sp.outlier_model = model;
  sp.spike_burst = burst;
  return crest::sampleSurface(*crest::makeSurface(surface), sp);
}

inline void printMetricsHeader() {
  std::printf("%-26s %6s %5s %8s %8s %8s %8s %8s %8s %8s %7s %7s %6s\n", "case", "eval", "inval", "k_max", "k_min",
              "k_pair", "|e_max|", "|e_min|", "rms|e|", "max|e|", "t_deg", "normal", "sec");
  std::printf("(k, |e|: relative L2; where the exact e vanishes, marked *, the |e| columns are absolute rms)\n");
}
inline void printMetrics(const std::string& name, const JetMetrics& m) {
  std::printf("%-26s %6d %5d %8.5f %8.5f %8.5f %8.4f %8.4f %8.4f %8.3f %7.3f %7.4f %6.2f%s\n", name.c_str(),
              m.evaluated, m.invalid, m.k_max, m.k_min, m.k_pair, m.e_max, m.e_min, m.e_rms, m.e_abs_max, m.t_angle,
              m.outward, m.seconds, m.e_vanishes ? " *" : "");
  std::fflush(stdout);
}

}  // namespace crest_test
