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
#include <cstdint>
#include <cstring>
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

// A hash of the position bits: a subsample that depends neither on the point order nor on the
// thread count.
unsigned subsampleKey(const Eigen::Vector3f& x) {
  auto mix = [](std::uint64_t v) {  // splitmix64 finaliser
    v += 0x9e3779b97f4a7c15ull;
    v = (v ^ (v >> 30)) * 0xbf58476d1ce4e5b9ull;
    v = (v ^ (v >> 27)) * 0x94d049bb133111ebull;
    return v ^ (v >> 31);
  };
  std::uint32_t b[3];
  std::memcpy(b, x.data(), sizeof b);
  return static_cast<unsigned>(mix(b[0] ^ mix(b[1] ^ mix(b[2]))) >> 32);
}

float medianOf(std::vector<float>& v) {
  if (v.empty()) return std::numeric_limits<float>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

Eigen::MatrixXf crestSignificance(const Eigen::Matrix3Xf& points, const CurvatureField& field, const CrestPoints& cp,
                                  const CrestLineParams& params, double* noise_k, Eigen::VectorXf* fit_radius) {
  const int m = cp.size(), n = static_cast<int>(points.cols()), scales = params.significance_scales;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Eigen::MatrixXf z = Eigen::MatrixXf::Constant(scales, m, nan);
  if (noise_k) *noise_k = 0.0;
  if (fit_radius) fit_radius->setConstant(m, nan);
  if (m == 0) return z;
  std::vector<float> sp;
  for (int i = 0; i < m; ++i)
    if (std::isfinite(cp.spacing[i]) && cp.spacing[i] > 0.0f) sp.push_back(cp.spacing[i]);
  const float h_med = medianOf(sp);
  if (!(h_med > 0.0f)) return z;
  const bool by_curvature = params.significance_curvature_radii > 0.0f &&
                            params.significance_max_radius > params.significance_radius;
  const float r_med = params.significance_radius * h_med;
  // One hash per scale, cells of half its median window: a query of up to twice that window
  // (the clamp below) stays within the hash's 4-cell reach; the grown windows use coarser ones.
  // Scale sc (windows 2^sc x the first) holds a subsample of 1 in 4^sc points, so every window
  // holds about as many points as the first (a 32-spacing window ~200: its medians stay well
  // sampled) and a scale costs about what the first does.
  std::vector<detail::SpatialHash> grid;
  for (int sc = 0; sc < scales; ++sc) grid.emplace_back(0.5f * float(1 << sc) * r_med);
  // The grown windows (up to significance_max_radius / significance_radius = 3 x the first: 9 x
  // its points) first look at a subsample too, 1 in 4 points (1 in 16 from 4 x), and only points
  // whose verdict is close on it are measured again on every point (see below).
  int wide_levels = 1;
  while (wide_levels < 3 && params.significance_max_radius >= float(2 << (wide_levels - 1)) * params.significance_radius)
    ++wide_levels;
  std::vector<detail::SpatialHash> wide(by_curvature ? wide_levels : 0,
                                        detail::SpatialHash(0.5f * params.significance_max_radius * h_med));
  for (int j = 0; j < n; ++j)
    if (field.valid(j) && std::isfinite(field.k_max[j]) && std::isfinite(field.k_min[j])) {
      const unsigned key = subsampleKey(points.col(j));
      for (int s = 0; s < static_cast<int>(wide.size()); ++s) {
        if (key % (1u << (2 * s)) != 0u) break;
        wide[s].insert(points.col(j), j);
      }
      for (int sc = 0; sc < scales; ++sc) {
        if (key % (1u << (2 * sc)) != 0u) break;  // strides 1, 4, 16 nest
        grid[sc].insert(points.col(j), j);
      }
    }
  const int threads = detail::resolveThreads(params.threads);
  const bool has_sk = field.sigma_k_max.size() == n && field.sigma_k_min.size() == n;
  std::vector<float> sigma1(m, nan);
#pragma omp parallel num_threads(threads)
  {
    struct Near {
      float s, l, k, d2, sk, res;
    };
    std::vector<Near> near;
    std::vector<float> res, level[3];
#pragma omp for schedule(dynamic, 64)
    for (int i = 0; i < m; ++i) {
      const bool ridge = cp.type[i] == CrestType::Ridge;
      const Eigen::Vector3f x = cp.position.col(i), d = cp.direction.col(i);
      const Eigen::Vector3f a = cp.normal.col(i).cross(d).normalized();
      const float h = std::isfinite(cp.spacing[i]) ? std::clamp(cp.spacing[i], 0.5f * h_med, 2.0f * h_med) : h_med;
      const float r1 = params.significance_radius * h;
      auto gather = [&](float rmax, const detail::SpatialHash& grid) {
        near.clear();
        grid.forEachNear(x, rmax, [&](int j) {
          const Eigen::Vector3f r = points.col(j) - x;
          const float d2 = r.squaredNorm();
          if (d2 > rmax * rmax) return;
          near.push_back({r.dot(a), r.dot(d), ridge ? field.k_max[j] : -field.k_min[j], d2,
                          has_sk ? (ridge ? field.sigma_k_max[j] : field.sigma_k_min[j]) : nan, field.residual[j]});
        });
      };
      // One window of radius R over `near`: levels, noise, z (NaN when it cannot be measured).
      struct Window {
        float z = std::numeric_limits<float>::quiet_NaN(), sigma = std::numeric_limits<float>::quiet_NaN();
        double k_on = 0.0, drop = 0.0, m_side[2] = {0.0, 0.0}, k_ends = 0.0;
        bool used[2] = {false, false}, centred = true;
        double offset = 0.0;  ///< centroid of the raised k off the point, x R (centring)
      };
      auto evaluate = [&](float R, bool centring, bool ends) {
        Window w;
        const float R2 = R * R;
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
        if (n_on < 3) return w;
        Eigen::Vector3d beta[2];
        for (int side = 0; side < 2; ++side) {
          w.used[side] = cnt[side] >= 3;
          if (w.used[side]) {
            const Eigen::LDLT<Eigen::Matrix3d> ldlt(A[side]);
            beta[side] = ldlt.info() == Eigen::Success ? ldlt.solve(b[side]) : Eigen::Vector3d(sum[side] / cnt[side], 0, 0);
            if (!beta[side].allFinite()) beta[side] = Eigen::Vector3d(sum[side] / cnt[side], 0, 0);
          }
        }
        if (!w.used[0] && !w.used[1]) return w;
        // Levels by medians: robust to another crest crossing the window (box corners).
        for (auto& v : level) v.clear();
        for (const Near& q : near) {
          if (q.d2 > R2) continue;
          const float as = std::abs(q.s);
          if (as <= 0.25f * R) level[2].push_back(q.k);
          else if (as >= 0.5f * R) level[q.s > 0.0f].push_back(q.k);
        }
        w.k_on = medianOf(level[2]);
        w.drop = std::numeric_limits<double>::infinity();
        for (int side = 0; side < 2; ++side)
          if (w.used[side]) {
            w.m_side[side] = medianOf(level[side]);
            w.drop = std::min(w.drop, w.k_on - w.m_side[side]);
          }
        if (centring || ends) {
          // Ends of the line band (|l| >= R / 2, each way): a crest continues along the line,
          // a dome (a bump's cap) falls off along it too.
          for (int e = 0; e < 2; ++e) level[e].clear();
          for (const Near& q : near)
            if (q.d2 <= R2 && std::abs(q.s) <= 0.25f * R && std::abs(q.l) >= 0.5f * R) level[q.l > 0.0f].push_back(q.k);
          w.k_ends = std::numeric_limits<double>::infinity();
          for (int e = 0; e < 2; ++e)
            w.k_ends = std::min(w.k_ends, level[e].size() >= 3 ? double(medianOf(level[e])) : w.k_on);
        }
        // Centring: the crest point must sit at the centre of the raised band between the
        // flanks (the centroid of k above the line through the two flank levels, placed at
        // s = -+3R/4). On a plateau of k (a fillet, whose estimated k ripples into parallel crest
        // lines and overshoots at its borders) every line sees about the same drop in a wide
        // window; only the middle one is centred.
        if (centring && params.significance_centring > 0.0f && w.used[0] && w.used[1]) {
          double sw = 0.0, sws = 0.0;
          const double mid = 0.5 * (w.m_side[0] + w.m_side[1]), slope = (w.m_side[1] - w.m_side[0]) / (1.5 * R);
          for (const Near& q : near) {
            if (q.d2 > R2 || std::abs(q.s) >= 0.5f * R) continue;
            const double e = double(q.k) - (mid + slope * q.s);
            if (e > 0.0) {
              sw += e;
              sws += e * q.s;
            }
          }
          w.offset = sw > 0.0 ? std::abs(sws / sw) / R : 0.0;
          w.centred = !(sw > 0.0) || std::abs(sws / sw) <= params.significance_centring * R;
        }
        res.clear();
        for (const Near& q : near) {
          const float as = std::abs(q.s);
          if (q.d2 > R2 || as < 0.5f * R) continue;
          const int side = q.s > 0.0f;
          if (!w.used[side]) continue;
          const Eigen::Vector3d& c = beta[side];
          res.push_back(static_cast<float>(std::abs(q.k - (c(0) + c(1) * q.s / R + c(2) * q.l / R))));
        }
        w.sigma = 1.4826f * medianOf(res);
        // The estimator's predicted std of k (jets: the fit covariance), where it has one. Fits
        // of neighbouring points share most samples, so their errors are correlated: where they
        // vary smoothly over the window (JetParams::curvature_scale: ~400 samples per fit), the
        // flank residuals understate how far a whole flank's median can move, and noise ridges
        // look like crests. The unit is the larger of the two: the local spread still covers what
        // the covariance does not (bias varying along the surface, model error).
        if (params.significance_predicted_noise > 0.0f && has_sk) {
          res.clear();
          for (const Near& q : near)
            if (q.d2 <= R2 && std::abs(q.s) >= 0.5f * R && w.used[q.s > 0.0f] && std::isfinite(q.sk)) res.push_back(q.sk);
          if (res.size() >= 3) w.sigma = std::max(w.sigma, params.significance_predicted_noise * medianOf(res));
        }
        // Exact fields: sigma 0, a genuine crest is infinitely significant (capped: finite sums).
        w.z = w.sigma > 0.0f ? static_cast<float>(std::clamp(w.drop / w.sigma, -1e6, 1e6)) : (w.drop > 0.0 ? 1e6f : 0.0f);
        if (!w.centred) w.z = std::min(w.z, 0.0f);
        // A crest continues along the line: where the band's ends fall below the higher flank,
        // the window sees a dome (the radial pseudo-ridges around a bump's near-umbilic cap, whose
        // across-window rise is only the curvature of the level circles of k), not a crest.
        // At the wider scales the rise must also be a visible fraction of k (not the rounding-level
        // drops that tiny noise units make significant).
        if (ends && ((params.significance_wide_ends &&
                      w.k_ends < std::max(w.used[0] ? w.m_side[0] : -1e30, w.used[1] ? w.m_side[1] : -1e30)) ||
                     w.drop < params.significance_wide_rise * std::abs(w.k_on)))
          w.z = std::min(w.z, 0.0f);
        return w;
      };
      gather(r1, grid[0]);
      const Window first = evaluate(r1, false, false);
      sigma1[i] = first.sigma;
      z(0, i) = first.z;
      if (fit_radius && has_sk) {
        // The fits' radius, from their own numbers: a quadratic fit of K samples (uniform disk of
        // radius rho = sqrt(K / (pi density)), density = 1 / (4 h^2) for mean nearest-neighbour
        // distance h) with residual scale s has sd(k) = sqrt(72 / K) s / rho^2, so
        // K = (6.67 s / (h^2 sd(k)))^(2/3). Median over the window.
        res.clear();
        for (const Near& q : near)
          if (q.d2 <= r1 * r1 && std::isfinite(q.sk) && q.sk > 0.0f && std::isfinite(q.res) && q.res > 0.0f)
            res.push_back(std::pow(6.67f * q.res / (h * h * q.sk), 2.0f / 3.0f));
        if (res.size() >= 3) (*fit_radius)[i] = 1.13f * std::sqrt(medianOf(res)) * h;
      }
      // A rounded crest wider than the window: both flanks level with the line (a plateau of
      // k; a one-sided drop is a crest's slope, not a plateau). The window grows to
      // significance_curvature_radii radii of curvature, so that its flanks leave a fillet of
      // that radius (it spans |s| <= pi/4 r, the flanks start at R / 2). The wide window
      // replaces the small one only where the crest rises there by significance_rise x its k
      // above both flanks (a rounded edge between flatter parts); elsewhere (a Dupin surface,
      // broad weak crests on a smooth patch) it would reach the neighbouring features.
      if (by_curvature && std::isfinite(first.z) && first.used[0] && first.used[1]) {
        const double k_line = std::abs(first.k_on);
        const double step = std::max(std::abs(first.k_on - first.m_side[0]), std::abs(first.k_on - first.m_side[1]));
        const float r_cap = params.significance_max_radius * h;
        const float r_want = k_line > 0.0 ? static_cast<float>(std::min<double>(params.significance_curvature_radii / k_line, r_cap)) : r_cap;
        if (step < params.significance_plateau * k_line && r_want > 1.25f * r1) {
          int ws = 0;
          while (ws + 1 < int(wide.size()) && r_want >= float(2 << ws) * r1) ++ws;
          gather(r_want, wide[ws]);
          Window w = evaluate(r_want, true, false);
          auto flank = [](const Window& v) { return std::max(v.used[0] ? v.m_side[0] : -1e30, v.used[1] ? v.m_side[1] : -1e30); };
          // On the subsample: kept where the verdict is clear (both rises beyond 0.2 |k| from the
          // bar, or one below it by that much; the centroid within half the centring tolerance or
          // beyond twice it), else measured again on every point. Clean 300k ellipsoid, 50k rounded
          // box, 20k noisy Monge: the same lines, bit for bit (50k rounded box r 0.2: P / R 0.901 /
          // 0.636 -> 0.901 / 0.634); 300k ellipsoid significance 1.77 -> 1.06 s (2 threads).
          if (ws > 0) {
            const double k = std::abs(w.k_on), rise = params.significance_rise * k, margin = 0.2 * k;
            const double c1 = w.drop - rise, c2 = w.k_ends - flank(w) - rise;
            const bool no = c1 < -margin || c2 < -margin, yes = c1 > margin && c2 > margin;
            const double cen = params.significance_centring;
            const bool clear = std::isfinite(w.z) && (no || (yes && (w.offset <= 0.5 * cen || w.offset >= 2.0 * cen)));
            if (!clear) {
              gather(r_want, wide[0]);
              w = evaluate(r_want, true, false);
            }
          }
          const double top_flank = flank(w);
          if (std::isfinite(w.z) && w.drop >= params.significance_rise * std::abs(w.k_on) &&
              w.k_ends - top_flank >= params.significance_rise * std::abs(w.k_on)) {
            // Beside the middle of a confirmed rounded crest: -inf marks the point for removal
            // from kept lines (unless the small window found it significant by itself).
            z(0, i) = !w.centred && !(z(0, i) >= params.significance_min) ? -std::numeric_limits<float>::infinity()
                                                                         : std::max(z(0, i), w.z);
          }
        }
      }
      // The wider windows add sensitivity, not resolution: they are consulted only where a crest
      // rising by significance_wide_rise x |k| could hide in the noise at R (significance_min x
      // the first window's noise unit exceeds that rise: noisy clouds). Elsewhere a crest that fails
      // at R barely rises at all, and the wider scales repeat the first's z (on a clean fillet
      // plateau they would pass the lines near its borders: 50k rounded box r 0.2 precision
      // 0.90 -> 0.74). A point marked beside a rounded crest's middle (-inf) keeps the mark
      // unless a wider window finds it significant by itself.
      const bool widen = params.significance_min * first.sigma > params.significance_wide_rise * std::abs(first.k_on);
      for (int sc = 1; sc < scales; ++sc) {
        if (!widen) {
          z(sc, i) = z(0, i);
          continue;
        }
        gather(r1 * float(1 << sc), grid[sc]);
        z(sc, i) = evaluate(r1 * float(1 << sc), false, true).z;
        if (z(0, i) == -std::numeric_limits<float>::infinity() && !(z(sc, i) >= params.significance_min)) z(sc, i) = z(0, i);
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
