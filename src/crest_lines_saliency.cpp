// Point saliency and the sorted-curve knee threshold of the automatic feature-line papers
// (research/algorithms.md section 7): S = w_c Curv + w_v Var, Curv = max |k|, Var the sum of
// centre-surround differences of Gaussian averages of max |k| over a few scales. Both terms are
// divided by the median max |k| of the cloud, which makes S dimensionless (scale independent)
// and lets the knee search use absolute slope limits: on a sphere or a cylinder S is flat.
// The knee is relative (on noise-only data it keeps the top of the noise); crestSignificance is
// the absolute test against the estimation noise that Auto applies first.
#include <crest/crest_lines.h>

#include "detail/crest_spatial_hash.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

Eigen::VectorXf crestSaliency(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                              const CurvatureField& field, const CrestLineParams& params,
                              double* curvature_scale) {
  const int n = static_cast<int>(points.cols());
  const int threads = detail::resolveThreads(params.threads);
  Eigen::VectorXf c = Eigen::VectorXf::Zero(n);
  std::vector<float> valid_c;
  for (int i = 0; i < n; ++i)
    if (field.valid(i)) {
      c[i] = std::max(std::abs(field.k_max[i]), std::abs(field.k_min[i]));
      valid_c.push_back(c[i]);
    }
  Eigen::VectorXf s = Eigen::VectorXf::Zero(n);
  if (valid_c.empty()) return s;
  // The curvature scale: mean of max |k| without the top 1 % (bad fits). Not the median: on
  // shapes made mostly of flat faces (a box) the median is ~0.
  const std::size_t k99 = std::min(valid_c.size() - 1, static_cast<std::size_t>(0.99 * valid_c.size()));
  std::nth_element(valid_c.begin(), valid_c.begin() + k99, valid_c.end());
  double trimmed = 0.0;
  for (std::size_t i = 0; i <= k99; ++i) trimmed += valid_c[i];
  const double med = std::max(1e-30, trimmed / (k99 + 1));
  if (curvature_scale) *curvature_scale = med;

  // Gaussian averages by diffusion: each pass averages a point with its valid graph neighbours
  // (uniform weights), adding a per-pass variance v measured on the graph; K lambda h sigma
  // needs (K lambda h)^2 / v passes (central limit).
  double sum_v = 0.0, spacing_sum = 0.0;
  int cnt = 0;
  for (int i = 0; i < n; ++i) {
    if (!field.valid(i) || graph.degree(i) == 0) continue;
    double d2 = 0.0;
    for (int k = 0; k < graph.degree(i); ++k) d2 += graph.sqDistBegin(i)[k];
    sum_v += d2 / (2.0 * (graph.degree(i) + 1));  // per tangent coordinate, self included
    spacing_sum += std::sqrt(graph.sqDistBegin(i)[0]);
    ++cnt;
  }
  if (cnt == 0) return s;
  const double v = std::max(1e-30, sum_v / cnt), h = spacing_sum / cnt;
  const int scales = params.saliency_scales;
  std::vector<int> passes(scales + 1);
  for (int K = 1; K <= scales + 1; ++K) {
    const double sigma = K * params.saliency_lambda * h;
    passes[K - 1] = std::max(K, static_cast<int>(std::lround(sigma * sigma / v)));
    if (K > 1) passes[K - 1] = std::max(passes[K - 1], passes[K - 2] + 1);
  }
  Eigen::VectorXf g = c, next(n), prev_level;
  Eigen::VectorXf var = Eigen::VectorXf::Zero(n);
  int done = 0;
  for (int K = 0; K <= scales; ++K) {
    for (; done < passes[K]; ++done) {
#pragma omp parallel for schedule(static) num_threads(threads)
      for (int i = 0; i < n; ++i) {
        if (!field.valid(i)) {
          next[i] = 0.0f;
          continue;
        }
        double acc = g[i];
        int m = 1;
        for (const int* j = graph.begin(i); j != graph.end(i); ++j)
          if (field.valid(*j)) {
            acc += g[*j];
            ++m;
          }
        next[i] = static_cast<float>(acc / m);
      }
      g.swap(next);
    }
    if (K > 0) var += (g - prev_level).cwiseAbs();
    if (K == 0 && params.saliency_smoothed_curv) c = g;
    prev_level = g;
  }
  for (int i = 0; i < n; ++i)
    if (field.valid(i))
      s[i] = static_cast<float>((params.saliency_curv_weight * c[i] + params.saliency_var_weight * var[i]) / med);
  return s;
}

namespace {

float medianOf(std::vector<float>& v) {
  if (v.empty()) return std::numeric_limits<float>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

Eigen::MatrixXf crestSignificance(const Eigen::Matrix3Xf& points, const CurvatureField& field, const CrestPoints& cp,
                                  const CrestLineParams& params, double* noise_k) {
  const int m = cp.size(), n = static_cast<int>(points.cols()), scales = params.significance_scales;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Eigen::MatrixXf z = Eigen::MatrixXf::Constant(scales, m, nan);
  if (noise_k) *noise_k = 0.0;
  if (m == 0) return z;
  std::vector<float> sp;
  for (int i = 0; i < m; ++i)
    if (std::isfinite(cp.spacing[i]) && cp.spacing[i] > 0.0f) sp.push_back(cp.spacing[i]);
  const float h_med = medianOf(sp);
  if (!(h_med > 0.0f)) return z;
  const float top = float(1 << (scales - 1));  // the largest window, in units of the first
  const float r_med = params.significance_radius * h_med;
  // Cells of half the largest median window: a query of up to twice that window (the clamp
  // below) stays within the hash's 4-cell reach.
  detail::SpatialHash hash(0.5f * top * r_med);
  for (int j = 0; j < n; ++j)
    if (field.valid(j) && std::isfinite(field.k_max[j]) && std::isfinite(field.k_min[j]))
      hash.insert(points.col(j), j);
  const int threads = detail::resolveThreads(params.threads);
  std::vector<float> sigma1(m, nan);
#pragma omp parallel num_threads(threads)
  {
    struct Near {
      float s, l, k, d2;
    };
    std::vector<Near> near;
    std::vector<float> res, level[3];
#pragma omp for schedule(dynamic, 64)
    for (int i = 0; i < m; ++i) {
      const bool ridge = cp.type[i] == CrestType::Ridge;
      const Eigen::Vector3f x = cp.position.col(i), d = cp.direction.col(i);
      const Eigen::Vector3f a = cp.normal.col(i).cross(d).normalized();
      const float h = std::isfinite(cp.spacing[i]) ? std::clamp(cp.spacing[i], 0.5f * h_med, 2.0f * h_med) : h_med;
      const float r1 = params.significance_radius * h, rmax = top * r1;
      near.clear();
      hash.forEachNear(x, rmax, [&](int j) {
        const Eigen::Vector3f r = points.col(j) - x;
        const float d2 = r.squaredNorm();
        if (d2 > rmax * rmax) return;
        near.push_back({r.dot(a), r.dot(d), ridge ? field.k_max[j] : -field.k_min[j], d2});
      });
      for (int sc = 0; sc < scales; ++sc) {
        const float R = r1 * float(1 << sc), R2 = R * R;
        int n_on = 0;
        Eigen::Matrix3d A[2] = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};
        Eigen::Vector3d b[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
        double sum[2] = {0.0, 0.0};
        int cnt[2] = {0, 0};
        for (const Near& q : near) {
          if (q.d2 > R2) continue;
          const float as = std::abs(q.s);
          if (as <= 0.25f * R) {
            ++n_on;
          } else if (as >= 0.5f * R) {
            const int side = q.s > 0.0f;
            const Eigen::Vector3d row(1.0, q.s / R, q.l / R);  // scaled: conditioning
            A[side] += row * row.transpose();
            b[side] += row * double(q.k);
            sum[side] += q.k;
            ++cnt[side];
          }
        }
        if (n_on < 3) continue;
        Eigen::Vector3d beta[2];
        bool used[2];
        for (int side = 0; side < 2; ++side) {
          used[side] = cnt[side] >= 3;
          if (used[side]) {
            const Eigen::LDLT<Eigen::Matrix3d> ldlt(A[side]);
            beta[side] = ldlt.info() == Eigen::Success ? ldlt.solve(b[side]) : Eigen::Vector3d(sum[side] / cnt[side], 0, 0);
            if (!beta[side].allFinite()) beta[side] = Eigen::Vector3d(sum[side] / cnt[side], 0, 0);
          }
        }
        if (!used[0] && !used[1]) continue;
        // Levels by medians: robust to another crest crossing the window (box corners).
        for (auto& v : level) v.clear();
        for (const Near& q : near) {
          if (q.d2 > R2) continue;
          const float as = std::abs(q.s);
          if (as <= 0.25f * R) level[2].push_back(q.k);
          else if (as >= 0.5f * R) level[q.s > 0.0f].push_back(q.k);
        }
        const double k_on = medianOf(level[2]);
        double drop = std::numeric_limits<double>::infinity();
        for (int side = 0; side < 2; ++side)
          if (used[side]) drop = std::min(drop, k_on - double(medianOf(level[side])));
        res.clear();
        for (const Near& q : near) {
          const float as = std::abs(q.s);
          if (q.d2 > R2 || as < 0.5f * R) continue;
          const int side = q.s > 0.0f;
          if (!used[side]) continue;
          const Eigen::Vector3d& c = beta[side];
          res.push_back(static_cast<float>(std::abs(q.k - (c(0) + c(1) * q.s / R + c(2) * q.l / R))));
        }
        const float sigma = 1.4826f * medianOf(res);
        if (sc == 0) sigma1[i] = sigma;
        // Exact fields: sigma 0, a genuine crest is infinitely significant (capped: finite sums).
        z(sc, i) = sigma > 0.0f ? static_cast<float>(std::clamp(drop / sigma, -1e6, 1e6)) : (drop > 0.0 ? 1e6f : 0.0f);
      }
    }
  }
  if (noise_k) {
    std::vector<float> v;
    for (const float s : sigma1)
      if (std::isfinite(s)) v.push_back(s);
    *noise_k = v.empty() ? 0.0 : medianOf(v);
  }
  return z;
}

double kneeThreshold(std::vector<float> values, float slope_ratio, float min_slope) {
  const double inf = std::numeric_limits<double>::infinity();
  values.erase(std::remove_if(values.begin(), values.end(), [](float x) { return !std::isfinite(x); }),
               values.end());
  const int n = static_cast<int>(values.size());
  if (n < 16) return inf;
  std::sort(values.begin(), values.end());
  auto y = [&](double x) { return static_cast<double>(values[static_cast<int>(std::lround(x * (n - 1)))]); };
  auto slope = [&](double a, double b) { return (y(b) - y(a)) / (b - a); };
  constexpr int kSegments = 8;
  // Coarse to fine: the first steep-enough segment, refined inside [previous, this] segment.
  double lo = 0.5, hi = 1.0, prev_slope = slope(0.0, 0.5);
  double knee = inf;
  for (int level = 0; level < 4; ++level) {
    const double step = (hi - lo) / kSegments;
    if (step * (n - 1) < 1.0) break;
    int found = -1;
    double s_prev = prev_slope;
    for (int j = 0; j < kSegments; ++j) {
      const double s = slope(lo + j * step, lo + (j + 1) * step);
      if (s >= min_slope && s > slope_ratio * s_prev) {
        found = j;
        break;
      }
      s_prev = s;
    }
    if (found < 0) break;
    knee = y(lo + found * step);
    const double a = lo + std::max(0, found - 1) * step;
    prev_slope = found > 0 ? slope(a - step < 0.0 ? 0.0 : std::max(0.0, a - step), a) : prev_slope;
    hi = lo + (found + 1) * step;
    lo = a;
  }
  return knee;
}

}  // namespace crest
