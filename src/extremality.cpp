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
#include "detail/jet_kernel.h"  // selectOrderStatistics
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
  req(fine_radius_factor >= 0.0 && fine_radius_factor < radius_factor, "fine_radius_factor", "in [0, radius_factor)");
  req(fine_sigmas >= 0.0 && std::isfinite(fine_sigmas), "fine_sigmas", ">= 0");
  req(shape_neighbors >= 0, "shape_neighbors", ">= 0");
  req(shape_sigmas >= 0.0 && std::isfinite(shape_sigmas), "shape_sigmas", ">= 0");
  req(shape_level >= 0.0 && std::isfinite(shape_level), "shape_level", ">= 0");
  req(shape_bias_sigmas >= 0.0 && std::isfinite(shape_bias_sigmas), "shape_bias_sigmas", ">= 0");
  req(shape_bias_gap >= 0.0 && std::isfinite(shape_bias_gap), "shape_bias_gap", ">= 0");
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

// The ring in structure-of-arrays form, nearest first: tangent coordinates in units of the
// radius, spatial weight, k and sigma_k per axis (0: max, 1: min). Kept per thread: no per-point
// allocation once the buffers have grown to the largest ring.
struct Ring {
  std::vector<double> u, v, w, k[2], s[2];
  int size() const { return static_cast<int>(u.size()); }
  void resize(int n) {
    for (std::vector<double>* a : {&u, &v, &w, &k[0], &k[1], &s[0], &s[1]}) a->resize(n);
  }
};

// What the walk reads of a point, in one 56-byte record (see estimateExtremalities); t (t_max)
// for ExtremalityParams::shape_neighbors.
struct WalkPoint {
  float x[3], n[3], t[3], k[2], s[2];
  bool valid, usable;  // estimated; and with finite k (can be a ring sample)
};

// A sample as the walk finds it, and its sort key (distance, then the tangent coordinates, then
// the walk's order: the sums, and the max_samples cut, do not depend on the point labels or the
// graph's row order; the last key only orders exact duplicates).
struct Found {
  double d2, u, v;
  float k[2], s[2];
  int j;  // the point
};
struct Key {
  double d2;
  int idx;
};

// The median as the old nth_element pick (the (size / 2)-th smallest), found from a band around
// `hint` (the same median of the thread's previous ring: Morton neighbours have similar rings);
// the value does not depend on the hint (detail::selectOrderStatistics). hint is updated.
double median(std::vector<double>& x, double& hint, std::vector<double>& band) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  double m = 0.0, unused = 0.0;
  detail::selectOrderStatistics(x.data(), static_cast<int>(x.size()), static_cast<int>(x.size() / 2), false, hint,
                                band, m, unused);
  hint = m;
  return m;
}

// Sorts keys by `before` (distance first) for keys whose distances lie in [0, max]: a counting
// sort into size() buckets of equal distance span (the ring is 2-D, so the squared distances are
// ~uniform and the buckets hold ~1 key each), then an insertion sort that only moves keys within
// their bucket. The bucket index is monotone in the distance, so the order is the comparator's
// total order, exactly what std::sort gives; a crowded bucket falls back to std::sort.
template <class Before>
void sortNearestFirst(std::vector<Key>& keys, std::vector<Key>& tmp, std::vector<int>& count, const Before& before) {
  const int n = static_cast<int>(keys.size());
  double top = 0.0;
  for (const Key& k : keys) top = std::max(top, k.d2);
  if (n < 32 || !(top > 0.0)) {
    std::sort(keys.begin(), keys.end(), before);
    return;
  }
  const double scale = n / top;
  auto bucket = [&](double d2) { return std::min(n - 1, static_cast<int>(d2 * scale)); };
  count.assign(n + 1, 0);
  int crowded = 0;
  for (const Key& k : keys) crowded = std::max(crowded, ++count[bucket(k.d2) + 1]);
  if (crowded > 16) {
    std::sort(keys.begin(), keys.end(), before);
    return;
  }
  for (int b = 0; b < n; ++b) count[b + 1] += count[b];
  tmp.resize(n);
  for (const Key& k : keys) tmp[count[bucket(k.d2)]++] = k;
  for (int j = 1; j < n; ++j) {
    const Key x = tmp[j];
    int q = j;
    for (; q > 0 && before(x, tmp[q - 1]); --q) tmp[q] = tmp[q - 1];
    tmp[q] = x;
  }
  keys.swap(tmp);
}

// Monomials 1, u, v (, u^2, u v, v^2) of the degree-1 (M = 3) or degree-2 (M = 6) model.
template <int M>
inline void monomials(double u, double v, double* r) {
  r[0] = 1.0, r[1] = u, r[2] = v;
  if (M == 6) r[3] = u * u, r[4] = u * v, r[5] = v * v;
}

// r . c summed in the order Eigen 3.4's SSE2 reduction of a dynamic-size dot product takes
// (two-double packets, then the tail), which the fit used before it was written out: same bits
// as before on the default x86-64 build (any fixed order keeps the result thread-independent).
template <int M>
inline double dotInEigenOrder(const double* r, const double* c) {
  if (M == 3) return (r[0] * c[0] + r[1] * c[1]) + r[2] * c[2];
  return ((r[0] * c[0] + r[2] * c[2]) + r[4] * c[4]) + ((r[1] * c[1] + r[3] * c[3]) + r[5] * c[5]);
}

// Weighted least squares of k[a](u, v) over the ring (degree 1: 3 unknowns, 2: 6) with IRLS;
// returns d k / du (a = 0) or d k / dv (a = 1) at the centre, in units of 1 / radius, or NaN
// if the system is singular.
class GradientFit {
 public:
  // sigma (optional): the ring's median sigma_k (NaN if the fit did not use sigma weights).
  double fit(const Ring& ring, int a, const ExtremalityParams& prm, double* sigma = nullptr) {
    sigma_ = sigma;
    return prm.degree == 1 ? fitDegree<3>(ring, a, prm) : fitDegree<6>(ring, a, prm);
  }

 private:
  template <int M>
  double fitDegree(const Ring& ring, int a, const ExtremalityParams& prm) {
    const int n = ring.size();
    const double* U = ring.u.data();
    const double* V = ring.v.data();
    const double* K = ring.k[a].data();
    const double* S = ring.s[a].data();
    base_.resize(n);
    w_.resize(n);
    // Sigma weights: floored at a fraction of the ring's median sigma so the few best-fitted
    // neighbours cannot take over (and clean data, where sigma_k is a tiny model-error proxy,
    // stays close to uniform).
    sig_.resize(n);
    int ns = 0;
    if (prm.sigma_weights)
      for (int j = 0; j < n; ++j) {
        sig_[ns] = S[j];
        ns += std::isfinite(S[j]) && S[j] > 0.0;
      }
    sig_.resize(ns);
    const bool use_sigma = prm.sigma_weights && ns * 2 >= n;
    const double sig_median = use_sigma ? median(sig_, sig_hint_[a], band_) : std::numeric_limits<double>::quiet_NaN();
    if (sigma_) *sigma_ = sig_median;
    const double floor = use_sigma ? prm.sigma_floor * sig_median : 0.0;
    for (int j = 0; j < n; ++j) {
      double w = ring.w[j];
      if (use_sigma) {
        const double s = std::isfinite(S[j]) ? std::max(S[j], floor) : std::numeric_limits<double>::infinity();
        w = s > 0.0 ? w / (s * s) : w;
        if (!std::isfinite(s)) w = 0.0;
      }
      base_[j] = w;
      w_[j] = w;
    }
    Eigen::Matrix<double, 6, 1> c;
    double r[M];
    for (int it = 0; it <= prm.robust_iterations; ++it) {
      // The normal equations, each entry summed nearest sample first: A(p, q) += (w r_p) r_q,
      // b(p) += (w k) r_p, as the Eigen expressions this replaced evaluated them.
      double A[M][M] = {}, b[M] = {};
      for (int j = 0; j < n; ++j) {
        const double wj = w_[j];
        if (!(wj > 0.0)) continue;
        monomials<M>(U[j], V[j], r);
        double wr[M];
        for (int p = 0; p < M; ++p) wr[p] = wj * r[p];
        for (int q = 0; q < M; ++q)
          for (int p = 0; p < M; ++p) A[q][p] += wr[p] * r[q];
        const double wk = wj * K[j];
        for (int p = 0; p < M; ++p) b[p] += wk * r[p];
      }
      Eigen::Matrix<double, 6, 6> Am = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> bm = Eigen::Matrix<double, 6, 1>::Zero();
      for (int q = 0; q < M; ++q) {
        bm(q) = b[q];
        for (int p = 0; p < M; ++p) Am(p, q) = A[q][p];
      }
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(Am.topLeftCorner(M, M));
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-9)) return std::numeric_limits<double>::quiet_NaN();
      c.head(M) = ldlt.solve(bm.head(M));
      if (!c.head(M).allFinite()) return std::numeric_limits<double>::quiet_NaN();
      if (it == prm.robust_iterations) break;
      // Tukey weights from the MAD of the residuals of the samples in use.
      res_.resize(n);
      abs_.resize(n);
      int na = 0;
      for (int j = 0; j < n; ++j) {
        monomials<M>(U[j], V[j], r);
        res_[j] = K[j] - dotInEigenOrder<M>(r, c.data());
        abs_[na] = std::abs(res_[j]);
        na += base_[j] > 0.0;
      }
      abs_.resize(na);
      const double scale = 1.4826 * median(abs_, mad_hint_[a], band_);
      if (!(scale > 0.0)) break;  // exact fit: nothing to reweight
      for (int j = 0; j < n; ++j) {
        const double t = res_[j] / (kTukey * scale);
        w_[j] = std::abs(t) < 1.0 ? base_[j] * (1.0 - t * t) * (1.0 - t * t) : 0.0;
      }
    }
    return c(a == 0 ? 1 : 2);
  }

  std::vector<double> base_, w_, res_, abs_, sig_, band_;
  double* sigma_ = nullptr;
  double sig_hint_[2] = {0.0, 0.0}, mad_hint_[2] = {0.0, 0.0};
};

// ExtremalityParams::shape_neighbors: the slopes d s_uu / du and d s_vv / dv at p (frame tu, tv of
// p) of a cubic regression of the shape-operator field over the nearest `m` samples of the ring
// (keys nearest first; weights exp(-2 d^2 / h^2), h the m-th distance, over max(sigma, 0.5 x the
// median sigma)^2 with sigma = hypot(sigma_k_max, sigma_k_min), the smoothing's weights), and
// their variances from the normal equations; false if singular. Each neighbour's tensor
// k1 a a^T + k2 b b^T is carried into p's tangent plane by the minimal rotation of its normal onto
// p's (as the smoothing does); with a the rotated t_max, (alpha, beta) = (a.tu, a.tv) and b = n x a,
// s_uu = k1 alpha^2 + k2 beta^2 and s_vv = k1 beta^2 + k2 alpha^2. Neighbours whose normal turns by
// more than 60 degrees, or whose k lies more than 12 x 1.4826 MAD from the median, are left out
// (the smoothing's filters).
class ShapeSlope {
 public:
  /// out: e_max, e_min (slopes per unit length), their variances. inv_R: 1 / the ring radius (the
  /// ring's tangent coordinates are in units of it).
  bool fit(const std::vector<WalkPoint>& wp, int i, const std::vector<Found>& found, const std::vector<Key>& keys,
           int m, const Eigen::Vector3d& tu, const Eigen::Vector3d& tv, double inv_R, double out[4]) {
    const Eigen::Vector3d np = Eigen::Map<const Eigen::Vector3f>(wp[i].n).cast<double>();
    const double h2 = found[keys[m - 1].idx].d2;
    if (!(h2 > 0.0)) return false;
    const double h = std::sqrt(h2);
    rows_.clear();
    sg_.clear();
    for (int q = 0; q < m; ++q) {
      const Found& f = found[keys[q].idx];
      const WalkPoint& w = wp[f.j];  // in cache: the walk has just read it
      const Eigen::Vector3d nq = Eigen::Map<const Eigen::Vector3f>(w.n).cast<double>();
      const double c = nq.dot(np);
      if (!(c >= 0.5)) continue;
      // a = R t, R = I + [v]x + [v]x^2 / (1 + c), v = nq x np: the minimal rotation of nq onto np.
      const Eigen::Vector3d t = Eigen::Map<const Eigen::Vector3f>(w.t).cast<double>();
      const Eigen::Vector3d vx = nq.cross(np), vt = vx.cross(t);
      const Eigen::Vector3d a = t + vt + vx.cross(vt) / (1.0 + c);
      const double al = a.dot(tu), be = a.dot(tv);
      const double k1 = f.k[0], k2 = f.k[1];
      Row r;
      r.u = f.u, r.v = f.v, r.d2 = f.d2, r.k1 = k1, r.k2 = k2;
      r.suu = k1 * al * al + k2 * be * be;
      r.svv = k1 * be * be + k2 * al * al;
      const double s2 = double(f.s[0]) * f.s[0] + double(f.s[1]) * f.s[1];
      r.s = s2 > 0.0 && std::isfinite(s2) ? std::sqrt(s2) : 0.0;
      if (r.s > 0.0) sg_.push_back(r.s);
      rows_.push_back(r);
    }
    const int n = static_cast<int>(rows_.size());
    constexpr int M = 10;
    // Without sigma_k (the tensor and focal estimators, exact fields) the variances have no scale.
    if (n < 2 * M || static_cast<int>(sg_.size()) * 2 < n) return false;
    double med[2], lim[2];
    for (int a = 0; a < 2; ++a) {
      dev_.resize(n);
      for (int q = 0; q < n; ++q) dev_[q] = a ? rows_[q].k2 : rows_[q].k1;
      std::nth_element(dev_.begin(), dev_.begin() + n / 2, dev_.end());
      med[a] = dev_[n / 2];
      for (double& z : dev_) z = std::abs(z - med[a]);
      const double mad = median(dev_, mad_hint_[a], band_);
      lim[a] = mad > 0.0 ? 12.0 * 1.4826 * mad : std::numeric_limits<double>::infinity();
    }
    const double floor = sg_.empty() ? 0.0 : 0.5 * median(sg_, sg_hint_, band_);
    const double scale = 1.0 / (h * inv_R);  // ring units (1 / R) to units of h
    double N[M][M] = {}, B[M][2] = {};
    double r[M];
    for (const Row& row : rows_) {
      if (std::abs(row.k1 - med[0]) > lim[0] || std::abs(row.k2 - med[1]) > lim[1]) continue;
      double w = std::exp(-2.0 * row.d2 / h2);
      if (row.s > 0.0) {
        const double s = std::max(row.s, floor);
        w /= s * s;
      }
      const double u = row.u * scale, v = row.v * scale;
      r[0] = 1.0, r[1] = u, r[2] = v, r[3] = u * u, r[4] = u * v, r[5] = v * v;
      r[6] = u * u * u, r[7] = u * u * v, r[8] = u * v * v, r[9] = v * v * v;
      for (int p = 0; p < M; ++p) {
        const double wr = w * r[p];
        for (int q = p; q < M; ++q) N[p][q] += wr * r[q];
        B[p][0] += wr * row.suu;
        B[p][1] += wr * row.svv;
      }
    }
    Eigen::Matrix<double, M, M> Nm;
    Eigen::Matrix<double, M, 4> Bm = Eigen::Matrix<double, M, 4>::Zero();
    for (int p = 0; p < M; ++p) {
      for (int q = p; q < M; ++q) Nm(p, q) = Nm(q, p) = N[p][q];
      Bm(p, 0) = B[p][0], Bm(p, 1) = B[p][1];
    }
    Bm(1, 2) = 1.0, Bm(2, 3) = 1.0;  // unit vectors: the slopes' rows of N^-1
    const Eigen::LDLT<Eigen::Matrix<double, M, M>> ldlt(Nm);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-10)) return false;
    const Eigen::Matrix<double, M, 4> C = ldlt.solve(Bm);
    out[0] = C(1, 0) / h;
    out[1] = C(2, 1) / h;
    out[2] = C(1, 2) / h2;
    out[3] = C(2, 3) / h2;
    return std::isfinite(out[0]) && std::isfinite(out[1]) && out[2] >= 0.0 && out[3] >= 0.0;
  }

 private:
  struct Row {
    double u, v, d2, k1, k2, suu, svv, s;
  };
  std::vector<Row> rows_;
  std::vector<double> sg_, dev_, band_;
  // The medians of the positive |deviations| and sigmas from a band around the thread's previous
  // ring's (the same values as nth_element's pick, whatever the hint: same bits, ~1.1x the pass).
  double mad_hint_[2] = {0.0, 0.0}, sg_hint_ = 0.0;
};

}  // namespace

ExtremalityResult estimateExtremalities(const Eigen::Matrix3Xf& points, const CurvatureField& field,
                                        const NeighborGraph& graph, const ExtremalityParams& params, int threads) {
  params.validate();
  const bool shape = params.shape_neighbors > 0 && params.sigma_weights;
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
  // What the walk reads of a point, packed into one record (56 bytes per point for the pass): the
  // walk visits ~20 graph edges per ring sample (30k noisy: ~5000 per point, ~250 samples), and
  // from the field's eight arrays each visit touched up to eight cache lines.
  std::vector<WalkPoint> wp(n);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (int j = 0; j < n; ++j) {
    WalkPoint& q = wp[j];
    for (int c = 0; c < 3; ++c) q.x[c] = points(c, j), q.n[c] = field.normal(c, j), q.t[c] = field.t_max(c, j);
    q.k[0] = field.k_max[j], q.k[1] = field.k_min[j];
    q.s[0] = field.sigma_k_max[j], q.s[1] = field.sigma_k_min[j];
    q.valid = field.valid(j);
    q.usable = q.valid && std::isfinite(q.k[0]) && std::isfinite(q.k[1]);
  }
  const std::int64_t* offsets = graph.offsets.data();
  const int* adj = graph.indices.data();
#pragma omp parallel num_threads(nt)
  {
    std::vector<unsigned> stamp(n, 0);
    unsigned gen = 0;
    std::vector<int> frontier, next;
    std::vector<Found> found;
    std::vector<Key> keys, sorted;
    std::vector<int> count;
    Ring ring, fine;
    std::vector<double> cut_d2;  // squared distances of the samples normal_limit dropped
    GradientFit fitter;
    ShapeSlope shape_fit;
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
      found.clear();
      int walked = 0;  // points walked through
      int cut = 0;  // samples inside the radius and the bending ellipse dropped by normal_limit
      cut_d2.clear();
      found.push_back({0.0, 0.0, 0.0, {field.k_max[i], field.k_min[i]}, {field.sigma_k_max[i], field.sigma_k_min[i]}, i});
      stamp[i] = gen;
      frontier.assign(1, i);
      while (!frontier.empty()) {
        next.clear();
        for (const int v : frontier) {
          for (const int* jp = adj + offsets[v], *je = adj + offsets[v + 1]; jp != je; ++jp) {
            const int j = *jp;
            if (stamp[j] == gen) continue;
            stamp[j] = gen;
            const WalkPoint& q = wp[j];
            const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3f>(q.x).cast<double>() - p;
            const double d2 = d.squaredNorm();
            if (!(d2 <= R2)) continue;
            const double u = d.dot(tu) / R, v = d.dot(tv) / R;
            const bool inside = (bu * u) * (bu * u) + (bv * v) * (bv * v) <= 1.0;  // the bending ellipse
            // A fold or a sharp edge: a sample whose normal has turned by more than normal_limit
            // although the bending ellipse (from p's own k) holds it is not reached through.
            const bool valid = q.valid;
            const float nd = valid ? Eigen::Map<const Eigen::Vector3f>(q.n).dot(np) : 0.0f;
            if (normal_cos > 0.0f && valid && !(nd >= normal_cos)) {
              if (inside) ++cut, cut_d2.push_back(d2);
              continue;
            }
            next.push_back(j);
            if (!q.usable) continue;
            if (nd <= 0.0f) continue;  // the other side of a sheet, or an outlier
            if (!inside) continue;
            found.push_back({d2, u, v, {q.k[0], q.k[1]}, {q.s[0], q.s[1]}, j});
          }
        }
        walked += static_cast<int>(next.size());
        frontier.swap(next);
        // A sparse point, e.g. an outlier, has a spacing, and so a radius, far larger than the
        // surface's: it must not walk the cloud (at 300k noisy samples the 2 % outliers made the
        // pass cost 0.9x the whole run). A surface point walks ~ its ring, far below this.
        if (walked >= 4 * params.max_samples) break;
      }
      // The fine ring (fine_radius_factor): the samples within Rf of p, a prefix of the ring.
      const double Rf = params.fine_radius_factor > 0.0 ? R * params.fine_radius_factor / params.radius_factor : 0.0;
      const double Rf2 = Rf * Rf;
      bool fine_only = false;  // the ring is cut by a feature, its fine part is not: the fine slope alone
      if (params.feature_fraction > 0.0 && cut > params.feature_fraction * static_cast<double>(found.size())) {
        int cut_f = 0, found_f = 0;
        if (Rf > 0.0) {
          for (const double d2 : cut_d2) cut_f += d2 <= Rf2;
          for (const Found& f : found) found_f += f.d2 <= Rf2;
        }
        if (!(Rf > 0.0) || cut_f > params.feature_fraction * static_cast<double>(found_f) ||
            std::min(found_f, params.max_samples) < params.min_samples) {
          keep(ExtremalitySource::NearFeature);
          continue;
        }
        fine_only = true;
      }
      const int m = std::min(static_cast<int>(found.size()), params.max_samples);
      if (m < params.min_samples) {
        keep(ExtremalitySource::TooFewSamples);
        continue;
      }
      // Nearest first (the centre has distance 0), so the sums, and the max_samples cut, do not
      // depend on the point labels or the graph's row order. Sorting 16-byte keys, not samples.
      keys.resize(found.size());
      for (std::size_t j = 0; j < found.size(); ++j) keys[j] = {found[j].d2, static_cast<int>(j)};
      auto before = [&](const Key& a, const Key& b) {
        if (a.d2 != b.d2) return a.d2 < b.d2;
        const Found &fa = found[a.idx], &fb = found[b.idx];
        if (fa.u != fb.u) return fa.u < fb.u;
        if (fa.v != fb.v) return fa.v < fb.v;
        return a.idx < b.idx;
      };
      sortNearestFirst(keys, sorted, count, before);
      ring.resize(m);
      for (int j = 0; j < m; ++j) {
        const Found& f = found[keys[j].idx];
        ring.u[j] = f.u;
        ring.v[j] = f.v;
        ring.w[j] = keys[j].idx == 0 ? 1.0 : (ks > 0.0 ? std::exp(-0.5 * f.d2 / (ks * ks * R2)) : 1.0);
        ring.k[0][j] = f.k[0];
        ring.k[1][j] = f.k[1];
        ring.s[0][j] = f.s[0];
        ring.s[1][j] = f.s[1];
      }
      double gmax = 0.0, gmin = 0.0;  // slopes in units of 1 / R
      // ExtremalityParams::shape_bias_sigmas: the ring's e_max slope, its difference from the fine
      // ring's and the fine slope's noise scale, in units of 1 / R (NaN: no fine slope).
      double ring_max = std::numeric_limits<double>::quiet_NaN(), ring_fine_max = ring_max, sigma_fine_max = ring_max;
      if (!fine_only) {
        gmax = fitter.fit(ring, 0, params);
        gmin = fitter.fit(ring, 1, params);
      }
      if (Rf > 0.0) {
        // The fine slope, mixed in by its significance against the k noise of the fine ring:
        // w = g_f^2 / (g_f^2 + (fine_sigmas x median sigma_k)^2), in units of the fine radius.
        const double f = Rf / R;
        int mf = 0;
        while (mf < m && found[keys[mf].idx].d2 <= Rf2) ++mf;
        double fmax = std::numeric_limits<double>::quiet_NaN(), fmin = fmax, smax = fmax, smin = fmax;
        if (mf >= params.min_samples) {
          fine.resize(mf);
          for (int j = 0; j < mf; ++j) {
            const Found& q = found[keys[j].idx];
            fine.u[j] = q.u / f;
            fine.v[j] = q.v / f;
            fine.w[j] = keys[j].idx == 0 ? 1.0 : (ks > 0.0 ? std::exp(-0.5 * q.d2 / (ks * ks * Rf2)) : 1.0);
            fine.k[0][j] = q.k[0];
            fine.k[1][j] = q.k[1];
            fine.s[0][j] = q.s[0];
            fine.s[1][j] = q.s[1];
          }
          fmax = fitter.fit(fine, 0, params, &smax) / f;
          fmin = fitter.fit(fine, 1, params, &smin) / f;
        }
        auto mix = [&](double g, double gf, double sigma) {
          if (fine_only) return gf;
          if (!std::isfinite(gf) || !std::isfinite(sigma)) return g;  // no sigma_k: the ring's slope
          const double c = params.fine_sigmas * sigma / f;
          const double w = gf * gf / (gf * gf + c * c);
          return std::isfinite(w) ? (1.0 - w) * g + w * gf : g;
        };
        if (!fine_only && std::isfinite(fmax) && std::isfinite(smax)) ring_max = gmax, ring_fine_max = gmax - fmax, sigma_fine_max = smax / f;
        gmax = mix(gmax, fmax, smax);
        gmin = mix(gmin, fmin, smin);
      }
      if (!std::isfinite(gmax) || !std::isfinite(gmin)) {
        keep(fine_only ? ExtremalitySource::NearFeature : ExtremalitySource::FitFailed);
        continue;
      }
      if (shape && !fine_only) {
        // ExtremalityParams::shape_neighbors: the ring's e moved towards the shape-operator slope
        // e_s where their difference d and the ring's e itself both stand out of e_s's noise.
        double sl[4];
        if (shape_fit.fit(wp, i, found, keys, std::min(m, params.shape_neighbors), tu, tv, 1.0 / R, sl)) {
          // bias: the second gate's alternative to the level (0 for e_min: the level alone).
          auto toward = [&](double g, double es, double var, double bias) {  // g: the ring's slope in units of 1 / R
            const double er = g / R, d = es - er;
            const double t2 = params.shape_sigmas * params.shape_sigmas * var;
            const double l2 = params.shape_level * params.shape_level * var, e2 = er * er;
            const double level = params.shape_level > 0.0 ? e2 * e2 / (e2 * e2 + l2 * l2) : 1.0;
            const double w = (d * d / (d * d + t2)) * std::max(level, bias);
            return std::isfinite(w) ? (er + w * d) * R : g;
          };
          // The ring's plane is biased where k bends over it (the bumps' feet: the ring of 24 reads
          // ~0.15-0.2 x the exact |e| there, the fine ring ~0.6, e_s ~0.85): where the ring's and the
          // fine ring's slopes differ beyond the fine slope's noise, away from umbilics, and e_s sides
          // with the fine slope, e_s is taken by the difference weight alone.
          double bias = 0.0;
          if (params.shape_bias_sigmas > 0.0 && std::isfinite(ring_fine_max) && ring_fine_max != 0.0 && bu <= 1.0) {
            const double c = params.shape_bias_sigmas * sigma_fine_max;
            const double split = ring_fine_max * ring_fine_max / (ring_fine_max * ring_fine_max + c * c);
            const double u = params.shape_bias_gap * noise;
            const double off_umbilic = u > 0.0 ? gap * gap / (gap * gap + u * u) : 1.0;
            // e_s's share of the way from the ring's slope to the fine one, clamped to [0, 1], cubed.
            const double q = std::clamp((sl[0] * R - ring_max) / (-ring_fine_max), 0.0, 1.0);
            bias = split * off_umbilic * q * q * q;
          }
          gmax = toward(gmax, sl[0], sl[2], std::isfinite(bias) ? bias : 0.0);
          if (params.shape_min) gmin = toward(gmin, sl[1], sl[3], 0.0);
        }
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
