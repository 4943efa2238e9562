// Point saliency and the sorted-curve knee threshold of the automatic feature-line papers
// (research/algorithms.md section 7): S = w_c Curv + w_v Var, Curv = max |k|, Var the sum of
// centre-surround differences of Gaussian averages of max |k| over a few scales. Both terms are
// divided by the median max |k| of the cloud, which makes S dimensionless (scale independent)
// and lets the knee search use absolute slope limits: on a sphere or a cylinder S is flat.
#include <crest/crest_lines.h>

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
