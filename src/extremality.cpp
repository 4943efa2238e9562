#include <crest/extremality.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>
#include "detail/focal_kernels.h"  // medianNoiseRatio
#include "detail/ring_radius.h"
#include "detail/threads.h"

namespace crest {

void ExtremalityParams::validate() const {
  auto req = [](bool ok, const char* field, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("ExtremalityParams.") + field + " must be " + what);
  };
  req(radius_factor > 0.0 && std::isfinite(radius_factor), "radius_factor", "> 0");
  req(degree == 1 || degree == 2, "degree", "1 or 2");
  req(kernel_sigma >= 0.0 && std::isfinite(kernel_sigma), "kernel_sigma", ">= 0");
  req(sigma_floor >= 0.0 && std::isfinite(sigma_floor), "sigma_floor", ">= 0");
  req(robust_iterations >= 0 && robust_iterations <= 50, "robust_iterations", "in [0, 50]");
  req(umbilic_ratio >= 0.0 && umbilic_ratio < 1.0, "umbilic_ratio", "in [0, 1)");
  req(umbilic_sigmas >= 0.0 && std::isfinite(umbilic_sigmas), "umbilic_sigmas", ">= 0");
  req(min_samples >= 3, "min_samples", ">= 3");
  req(auto_noise_threshold >= 0.0, "auto_noise_threshold", ">= 0");
  req(input_weight_max >= 0.0 && input_weight_max <= 1.0, "input_weight_max", "in [0, 1]");
  req(input_weight_min >= 0.0 && input_weight_min <= 1.0, "input_weight_min", "in [0, 1]");
  req(max_samples >= min_samples, "max_samples", ">= min_samples");
  req(normal_limit >= 0.0 && normal_limit < 3.15, "normal_limit", "in [0, pi]");
  req(feature_fraction >= 0.0 && feature_fraction <= 1.0, "feature_fraction", "in [0, 1]");
}

const char* toString(ExtremalityMode m) {
  switch (m) {
    case ExtremalityMode::Off: return "off";
    case ExtremalityMode::On: return "on";
    case ExtremalityMode::Auto: return "auto";
  }
  return "unknown";
}

ExtremalityMode extremalityModeFromString(const char* name) {
  const std::string s = name ? name : "";
  if (s == "off") return ExtremalityMode::Off;
  if (s == "on") return ExtremalityMode::On;
  if (s == "auto") return ExtremalityMode::Auto;
  throw std::invalid_argument("unknown extremality mode '" + s + "' (expected off, on or auto)");
}

bool isNoisyCloud(const CurvatureField& field, const NeighborGraph& graph, double noise_threshold) {
  return detail::medianNoiseRatio(field.residual, graph.meanSpacing()) > noise_threshold;
}

const char* toString(ExtremalitySource s) {
  switch (s) {
    case ExtremalitySource::Gradient: return "gradient";
    case ExtremalitySource::Invalid: return "invalid";
    case ExtremalitySource::NearUmbilic: return "near_umbilic";
    case ExtremalitySource::TooFewSamples: return "too_few_samples";
    case ExtremalitySource::FitFailed: return "fit_failed";
    case ExtremalitySource::NearFeature: return "near_feature";
  }
  return "unknown";
}

int ExtremalityResult::countFrom(ExtremalitySource s) const {
  return static_cast<int>(std::count(source.begin(), source.end(), static_cast<std::uint8_t>(s)));
}

namespace {

constexpr double kTukey = 4.685;

// One ring sample: tangent coordinates in units of the radius, spatial weight, k and sigma_k.
struct Sample {
  double u, v, w, k[2], s[2], d2;
};

double median(std::vector<double>& x) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t m = x.size() / 2;
  std::nth_element(x.begin(), x.begin() + m, x.end());
  return x[m];
}

// Weighted least squares of k[a](u, v) over the ring (degree 1: 3 unknowns, 2: 6) with IRLS;
// returns d k / du (a = 0) or d k / dv (a = 1) at the centre, in units of 1 / radius, or NaN
// if the system is singular.
class GradientFit {
 public:
  double fit(const std::vector<Sample>& ring, int a, const ExtremalityParams& prm) {
    const int m = prm.degree == 1 ? 3 : 6;
    const int n = static_cast<int>(ring.size());
    base_.resize(n);
    w_.resize(n);
    // Sigma weights: floored at a fraction of the ring's median sigma so the few best-fitted
    // neighbours cannot take over (and clean data, where sigma_k is a tiny model-error proxy,
    // stays close to uniform).
    sig_.clear();
    if (prm.sigma_weights)
      for (const Sample& s : ring)
        if (std::isfinite(s.s[a]) && s.s[a] > 0.0) sig_.push_back(s.s[a]);
    const bool use_sigma = prm.sigma_weights && sig_.size() * 2 >= ring.size();
    const double floor = use_sigma ? prm.sigma_floor * median(sig_) : 0.0;
    for (int j = 0; j < n; ++j) {
      double w = ring[j].w;
      if (use_sigma) {
        const double s = std::isfinite(ring[j].s[a]) ? std::max(ring[j].s[a], floor) : std::numeric_limits<double>::infinity();
        w = s > 0.0 ? w / (s * s) : w;
        if (!std::isfinite(s)) w = 0.0;
      }
      base_[j] = w;
      w_[j] = w;
    }
    Eigen::Matrix<double, 6, 1> c;
    for (int it = 0; it <= prm.robust_iterations; ++it) {
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      for (int j = 0; j < n; ++j) {
        if (!(w_[j] > 0.0)) continue;
        const auto r = row(ring[j]);
        A.topLeftCorner(m, m).noalias() += w_[j] * r.head(m) * r.head(m).transpose();
        b.head(m).noalias() += w_[j] * ring[j].k[a] * r.head(m);
      }
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(A.topLeftCorner(m, m));
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-9)) return std::numeric_limits<double>::quiet_NaN();
      c.head(m) = ldlt.solve(b.head(m));
      if (!c.head(m).allFinite()) return std::numeric_limits<double>::quiet_NaN();
      if (it == prm.robust_iterations) break;
      // Tukey weights from the MAD of the residuals of the samples in use.
      res_.resize(n);
      abs_.clear();
      for (int j = 0; j < n; ++j) {
        res_[j] = ring[j].k[a] - row(ring[j]).head(m).dot(c.head(m));
        if (base_[j] > 0.0) abs_.push_back(std::abs(res_[j]));
      }
      const double scale = 1.4826 * median(abs_);
      if (!(scale > 0.0)) break;  // exact fit: nothing to reweight
      for (int j = 0; j < n; ++j) {
        const double t = res_[j] / (kTukey * scale);
        w_[j] = std::abs(t) < 1.0 ? base_[j] * (1.0 - t * t) * (1.0 - t * t) : 0.0;
      }
    }
    return c(a == 0 ? 1 : 2);
  }

 private:
  static Eigen::Matrix<double, 6, 1> row(const Sample& s) {
    Eigen::Matrix<double, 6, 1> r;
    r << 1.0, s.u, s.v, s.u * s.u, s.u * s.v, s.v * s.v;
    return r;
  }
  std::vector<double> base_, w_, res_, abs_, sig_;
};

}  // namespace

ExtremalityResult estimateExtremalities(const Eigen::Matrix3Xf& points, const CurvatureField& field,
                                        const NeighborGraph& graph, const ExtremalityParams& params, int threads) {
  params.validate();
  const int n = static_cast<int>(points.cols());
  if (field.size() != n) throw std::invalid_argument("estimateExtremalities: field size does not match the points");
  if (graph.size() != n) throw std::invalid_argument("estimateExtremalities: graph size does not match the points");
  ExtremalityResult out;
  out.e_max = field.e_max;
  out.e_min = field.e_min;
  out.source.assign(n, static_cast<std::uint8_t>(ExtremalitySource::Invalid));
  // Nearest-neighbour distance per point: its mean over a point and its graph neighbours is the
  // local spacing the radius is measured in (density varies across scans).
  const std::vector<float> nn = detail::nearestDistances(graph);
  const float normal_cos = params.normal_limit > 0.0 ? static_cast<float>(std::cos(params.normal_limit)) : 0.0f;
  const int nt = detail::resolveThreads(threads);
#pragma omp parallel num_threads(nt)
  {
    std::vector<unsigned> stamp(n, 0);
    unsigned gen = 0;
    std::vector<int> frontier, next;
    std::vector<Sample> ring;
    GradientFit fitter;
#pragma omp for schedule(dynamic, 256)
    for (int i = 0; i < n; ++i) {
      if (!field.valid(i)) continue;
      auto keep = [&](ExtremalitySource s) { out.source[i] = static_cast<std::uint8_t>(s); };
      const double k1 = field.k_max[i], k2 = field.k_min[i];
      const double s1 = field.sigma_k_max[i], s2 = field.sigma_k_min[i];
      const double gap = k1 - k2;
      const double noise = std::isfinite(s1) && std::isfinite(s2) ? std::hypot(s1, s2) : 0.0;
      if (!(gap > params.umbilic_ratio * (std::abs(k1) + std::abs(k2))) || !(gap > params.umbilic_sigmas * noise)) {
        keep(ExtremalitySource::NearUmbilic);
        continue;
      }
      const double R = detail::ringRadius(graph, nn, i, params.radius_factor);
      if (!std::isfinite(R)) {
        keep(ExtremalitySource::TooFewSamples);
        continue;
      }
      const double R2 = R * R;
      const Eigen::Vector3d p = points.col(i).cast<double>();
      const Eigen::Vector3d tu = field.t_max.col(i).cast<double>(), tv = field.t_min.col(i).cast<double>();
      const Eigen::Vector3f np = field.normal.col(i);
      const double ks = params.kernel_sigma;
      // Bending ellipse in units of the radius (0: no limit along that direction).
      const double bu = params.bend_limit > 0.0 ? std::abs(k1) * R / params.bend_limit : 0.0;
      const double bv = params.bend_limit > 0.0 ? std::abs(k2) * R / params.bend_limit : 0.0;
      // Breadth-first through the graph, expanding only from points inside the radius.
      if (++gen == 0) {
        std::fill(stamp.begin(), stamp.end(), 0u);
        gen = 1;
      }
      ring.clear();
      int walked = 0;  // points walked through
      int cut = 0;  // samples inside the radius and the bending ellipse dropped by normal_limit
      ring.push_back({0.0, 0.0, 1.0, {k1, k2}, {s1, s2}, 0.0});
      stamp[i] = gen;
      frontier.assign(1, i);
      while (!frontier.empty()) {
        next.clear();
        for (const int v : frontier) {
          for (const int* jp = graph.begin(v); jp != graph.end(v); ++jp) {
            const int j = *jp;
            if (stamp[j] == gen) continue;
            stamp[j] = gen;
            const Eigen::Vector3d d = points.col(j).cast<double>() - p;
            const double d2 = d.squaredNorm();
            if (!(d2 <= R2)) continue;
            const double u = d.dot(tu) / R, v = d.dot(tv) / R;
            const bool inside = (bu * u) * (bu * u) + (bv * v) * (bv * v) <= 1.0;  // the bending ellipse
            // A fold or a sharp edge: a sample whose normal has turned by more than normal_limit
            // although the bending ellipse (from p's own k) holds it is not reached through.
            if (normal_cos > 0.0f && field.valid(j) && !(field.normal.col(j).dot(np) >= normal_cos)) {
              if (inside) ++cut;
              continue;
            }
            next.push_back(j);
            if (!field.valid(j) || !std::isfinite(field.k_max[j]) || !std::isfinite(field.k_min[j])) continue;
            if (field.normal.col(j).dot(np) <= 0.0f) continue;  // the other side of a sheet, or an outlier
            if (!inside) continue;
            const double w = ks > 0.0 ? std::exp(-0.5 * d2 / (ks * ks * R2)) : 1.0;
            ring.push_back({u, v, w, {field.k_max[j], field.k_min[j]},
                            {field.sigma_k_max[j], field.sigma_k_min[j]}, d2});
          }
        }
        walked += static_cast<int>(next.size());
        frontier.swap(next);
        // A sparse point, e.g. an outlier, has a spacing, and so a radius, far larger than the
        // surface's: it must not walk the cloud (at 300k noisy samples the 2 % outliers made the
        // pass cost 0.9x the whole run). A surface point walks ~ its ring, far below this.
        if (walked >= 4 * params.max_samples) break;
      }
      // Nearest first (the centre has distance 0), so the sums, and the max_samples cut, do not
      // depend on the point labels or the graph's row order.
      std::sort(ring.begin(), ring.end(), [](const Sample& a, const Sample& b) {
        return a.d2 != b.d2 ? a.d2 < b.d2 : (a.u != b.u ? a.u < b.u : a.v < b.v);
      });
      if (params.feature_fraction > 0.0 && cut > params.feature_fraction * static_cast<double>(ring.size())) {
        keep(ExtremalitySource::NearFeature);
        continue;
      }
      if (static_cast<int>(ring.size()) > params.max_samples) ring.resize(params.max_samples);
      if (static_cast<int>(ring.size()) < params.min_samples) {
        keep(ExtremalitySource::TooFewSamples);
        continue;
      }
      const double gmax = fitter.fit(ring, 0, params), gmin = fitter.fit(ring, 1, params);
      if (!std::isfinite(gmax) || !std::isfinite(gmin)) {
        keep(ExtremalitySource::FitFailed);
        continue;
      }
      // The mix with the input e (input_weight): both are noisy estimates of the same
      // derivative with largely independent errors (a cubic coefficient of one wide jet against
      // a first derivative of many narrower fits' k).
      const double bx = params.input_weight_max, bn = params.input_weight_min;
      const double emax_in = field.e_max[i], emin_in = field.e_min[i];
      out.e_max[i] = static_cast<float>(bx > 0.0 && std::isfinite(emax_in) ? (1.0 - bx) * gmax / R + bx * emax_in : gmax / R);
      out.e_min[i] = static_cast<float>(bn > 0.0 && std::isfinite(emin_in) ? (1.0 - bn) * gmin / R + bn * emin_in : gmin / R);
      keep(ExtremalitySource::Gradient);
    }
  }
  return out;
}

bool applyExtremalityPostPass(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, CurvatureField& field,
                              ExtremalityMode mode, bool jets, const ExtremalityParams& params, int threads) {
  const bool run = mode == ExtremalityMode::On ||
                   (mode == ExtremalityMode::Auto && jets && isNoisyCloud(field, graph, params.auto_noise_threshold));
  if (run) applyExtremalities(field, estimateExtremalities(points, field, graph, params, threads));
  return run;
}

void applyExtremalities(CurvatureField& field, const ExtremalityResult& r) {
  if (r.e_max.size() != field.size() || r.e_min.size() != field.size())
    throw std::invalid_argument("applyExtremalities: result size does not match the field");
  field.e_max = r.e_max;
  field.e_min = r.e_min;
}

}  // namespace crest
