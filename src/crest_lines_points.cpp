// Crest points: zero crossings of the extremalities on the edges of the neighbour graph
// (Ohtake et al. 2004, section 6.2 of research/algorithms.md), then merging of crossings that
// fall closer than a fraction of the spacing (many kNN edges cross a crest near one place).
#include <crest/crest_lines.h>

#include "detail/crest_points.h"
#include "detail/crest_spatial_hash.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

namespace {

struct Crossing {
  int p, q;
  float w;
  CrestType type;
};

// Everything the neighbour loops read of one point, in one cache line: a neighbour costs one
// line instead of one per field array (the loops visit points in Morton order, but the
// labels of a sampled cloud are random, so each field array would miss on its own).
struct alignas(64) PointRecord {
  float x[3], t_max[3], t_min[3];
  float k_max, k_min, e_max, e_min;
  int valid;   ///< the estimate is valid
  int usable;  ///< valid with finite e_max and e_min
  Eigen::Map<const Eigen::Vector3f> pos() const { return Eigen::Map<const Eigen::Vector3f>(x); }
  Eigen::Map<const Eigen::Vector3f> tMax() const { return Eigen::Map<const Eigen::Vector3f>(t_max); }
  Eigen::Map<const Eigen::Vector3f> tMin() const { return Eigen::Map<const Eigen::Vector3f>(t_min); }
};

std::vector<PointRecord> packPoints(const Eigen::Matrix3Xf& points, const CurvatureField& f, int threads) {
  const int n = f.size();
  std::vector<PointRecord> r(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int i = 0; i < n; ++i) {
    PointRecord& p = r[i];
    for (int d = 0; d < 3; ++d) {
      p.x[d] = points(d, i);
      p.t_max[d] = f.t_max(d, i);
      p.t_min[d] = f.t_min(d, i);
    }
    p.k_max = f.k_max[i];
    p.k_min = f.k_min[i];
    p.e_max = f.e_max[i];
    p.e_min = f.e_min[i];
    p.valid = f.valid(i);
    p.usable = p.valid && std::isfinite(p.e_max) && std::isfinite(p.e_min);
  }
  return r;
}

// Fixed-size chunks, so the concatenation order does not depend on the thread count.
constexpr int kChunk = 2048;

detail::CrestEnd endOf(const Eigen::Matrix3Xf& points, const CurvatureField& f, int i, bool ridge) {
  detail::CrestEnd c;
  c.x = points.col(i);
  if (ridge) {
    c.t = f.t_max.col(i);
    c.k = f.k_max[i];
    c.k_other = f.k_min[i];
    c.e = f.e_max[i];
  } else {
    c.t = f.t_min.col(i);
    c.k = f.k_min[i];
    c.k_other = f.k_max[i];
    c.e = f.e_min[i];
  }
  return c;
}

// b aligned with a (sign flip), for interpolating unoriented directions.
Eigen::Vector3f aligned(const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a.dot(b) < 0.0f ? -b : b; }

// e re-estimated from k: per point, the least-squares plane k(q) ~ k0 + g . (q - p) over the
// n-ring graph neighbourhood in the tangent frame (t_max, t_min), then e_max = g . t_max for
// k_max and e_min = g . t_min for k_min: a first derivative of k instead of an estimator's own
// third-order e. Off by default: it helped the earlier jets (20k clean Monge bumps precision
// 0.84 -> 0.94, sharp box recall 0.48 -> 0.88), but with the current jet defaults the jets' own
// e is better (sharp box recall 0.82 with it, 0.91 without).
void extremalitiesFromCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, CurvatureField& f,
                                int rings, int threads) {
  const int n = f.size();
  Eigen::VectorXf emax = f.e_max, emin = f.e_min;
#pragma omp parallel num_threads(threads)
  {
    std::vector<int> nb, next;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      if (!f.valid(i)) continue;
      nb.assign(graph.begin(i), graph.end(i));
      for (int r = 1; r < rings; ++r) {
        next = nb;
        for (const int j : nb) next.insert(next.end(), graph.begin(j), graph.end(j));
        std::sort(next.begin(), next.end());
        next.erase(std::unique(next.begin(), next.end()), next.end());
        nb.swap(next);
      }
      const Eigen::Vector3f u = f.t_max.col(i), v = f.t_min.col(i);
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d bmax = Eigen::Vector3d::Zero(), bmin = Eigen::Vector3d::Zero();
      A(0, 0) = 1.0;  // p itself
      bmax(0) = f.k_max[i];
      bmin(0) = f.k_min[i];
      int used = 0;
      for (const int j : nb) {
        if (j == i || !f.valid(j) || !std::isfinite(f.k_max[j]) || !std::isfinite(f.k_min[j])) continue;
        const Eigen::Vector3f d = points.col(j) - points.col(i);
        const Eigen::Vector3d row(1.0, d.dot(u), d.dot(v));
        A += row * row.transpose();
        bmax += row * double(f.k_max[j]);
        bmin += row * double(f.k_min[j]);
        ++used;
      }
      if (used < 3) continue;  // keep the estimator's e
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
      if (ldlt.info() != Eigen::Success) continue;
      const Eigen::Vector3d gmax = ldlt.solve(bmax), gmin = ldlt.solve(bmin);
      if (!gmax.allFinite() || !gmin.allFinite()) continue;
      emax[i] = static_cast<float>(gmax(1));
      emin[i] = static_cast<float>(gmin(2));
    }
  }
  f.e_max.swap(emax);
  f.e_min.swap(emin);
}

// Jacobi passes of neighbour averaging of e_max and e_min; a neighbour's e enters with the
// weight t_i . t_j, which aligns its sign and discounts neighbours whose direction disagrees.
void smoothExtremalities(const NeighborGraph& graph, CurvatureField& f, int passes, int threads) {
  const int n = f.size();
  for (int pass = 0; pass < passes; ++pass) {
    Eigen::VectorXf emax = f.e_max, emin = f.e_min;
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int i = 0; i < n; ++i) {
      if (!f.valid(i)) continue;
      double smax = f.e_max[i], smin = f.e_min[i], wmax = 1.0, wmin = 1.0;
      for (const int* j = graph.begin(i); j != graph.end(i); ++j) {
        if (!f.valid(*j) || !std::isfinite(f.e_max[*j]) || !std::isfinite(f.e_min[*j])) continue;
        const float cmax = f.t_max.col(i).dot(f.t_max.col(*j)), cmin = f.t_min.col(i).dot(f.t_min.col(*j));
        smax += cmax * f.e_max[*j];
        wmax += std::abs(cmax);
        smin += cmin * f.e_min[*j];
        wmin += std::abs(cmin);
      }
      emax[i] = static_cast<float>(smax / wmax);
      emin[i] = static_cast<float>(smin / wmin);
    }
    f.e_max.swap(emax);
    f.e_min.swap(emin);
  }
}

// Gain of the rounding-noise prediction in denoiseExtremalities. 1M ellipsoid near the origin:
// e error std ~0.3 at rounding / h^3 ~ 5.8, i.e. ~0.05; the gate compares it with a quarter of
// the measured scatter, and 0.05 left the rim in 17 pieces there, 0.1 and 0.2 in 2 (of 7.941);
// with 0.1 the 20k accuracy figures near the origin are unchanged.
constexpr double kRoundingGain = 0.1;

// e where it is noisy: per point and per extremality, a least-squares plane e ~ a + b u + c v
// over the graph neighbourhood in the tangent frame (u along the extremal direction t, the
// neighbours' e sign-aligned with their t). The residual s is the local noise of e and b its
// gradient across the crest, so s / |b| is how far noise moves a zero crossing. Where that
// exceeds `tol` x spacing, e is replaced by the plane's value a over the smallest ring count
// (1..max_rings) whose standard error s / (|b| sqrt(n)) is within the tolerance (or max_rings).
// Only where the scatter is what float32 rounding of the coordinates predicts: the case this
// is for is dense (or far off-origin) float input, whose coordinates rounded to the ulp act as
// noise that a 26-sample quartic jet amplifies like 1 / r^3 into e (1M-point ellipsoid: median
// e error 0.20 against 0.019 at 200k, crossings scattered up to 12 spacings across the rim).
// Sampling noise is left to the jets' adaptive scale, and sharp edges (nonlinear e across a
// spacing, large residual) keep their raw e: re-fitting everywhere cut the 20k sharp box edge
// recall 0.90 -> 0.18 and lengthened the spurious lines kept on the noisy cyclides.
// Jacobi (reads the input field only), so the result does not depend on the thread count.
void denoiseExtremalities(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, const Eigen::VectorXf& spacing,
                          CurvatureField& f, float tol, int max_rings, float dominance, float umbilic_ratio,
                          int threads) {
  const int n = f.size();
  Eigen::VectorXf emax = f.e_max, emin = f.e_min;
  const std::vector<PointRecord> rec = packPoints(points, f, threads);
  auto usable = [&](int j) { return rec[j].usable != 0; };
  std::vector<float> scatter1(2 * static_cast<std::size_t>(n), std::numeric_limits<float>::quiet_NaN());
  std::vector<float> predicted1(n, std::numeric_limits<float>::quiet_NaN());
  // Per point, bit k: the 1-ring test of pass 1 leaves extremality k in doubt (only those points
  // are re-fitted in pass 2: on the ellipsoid 8 % of them at 300k, 31 % at 1M).
  std::vector<unsigned char> doubt(n, 0);
  double typical = 0.0, typical_rounding = 0.0;  // medians over the candidates: scatter, prediction
  bool rounding_limited = false;
#pragma omp parallel num_threads(threads)
  {
    std::vector<int> stamp(n, -1), ring, next;
    // Plane fits of e_max (k = 0) and e_min (k = 1) in the frame (t_max, t_min) of i: one normal
    // matrix for both, accumulated neighbour by neighbour (a wider ring continues the sums of
    // the narrower one in the same order, so each fit is the one a fresh sum would give).
    // value = a, across = the gradient along the own direction, s = residual standard
    // deviation; false when the fit is degenerate.
    struct Fit {
      double a[2], across[2], s[2];
      int n = 0;
    };
    struct Sums {
      Eigen::Matrix3d A;
      Eigen::Vector3d rhs[2];
      double yy[2];
      int n;
      Eigen::Vector3f x, u, v;
    } sums;
    auto start = [&](int i) {
      sums.A.setZero();
      sums.rhs[0].setZero();
      sums.rhs[1].setZero();
      sums.yy[0] = sums.yy[1] = 0.0;
      sums.n = 0;
      sums.x = rec[i].pos();
      sums.u = rec[i].tMax();
      sums.v = rec[i].tMin();
    };
    auto add = [&](int j) {
      const PointRecord& pj = rec[j];
      const Eigen::Vector3f d = pj.pos() - sums.x;
      const double y0 = sums.u.dot(pj.tMax()) < 0.0f ? -pj.e_max : pj.e_max;
      const double y1 = sums.v.dot(pj.tMin()) < 0.0f ? -pj.e_min : pj.e_min;
      const Eigen::Vector3d row(1.0, d.dot(sums.u), d.dot(sums.v));
      sums.A += row * row.transpose();
      sums.rhs[0] += row * y0;
      sums.rhs[1] += row * y1;
      sums.yy[0] += y0 * y0;
      sums.yy[1] += y1 * y1;
      ++sums.n;
    };
    auto solve = [&](Fit& r) {
      r.n = sums.n;
      if (r.n < 6) return false;
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(sums.A);
      if (ldlt.info() != Eigen::Success) return false;
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector3d c = ldlt.solve(sums.rhs[k]);
        if (!c.allFinite()) return false;
        r.a[k] = c(0);
        r.across[k] = std::abs(c(1 + k));
        r.s[k] = std::sqrt(std::max(0.0, sums.yy[k] - c.dot(sums.rhs[k])) / (r.n - 3));  // SSR of the LS fit
      }
      return true;
    };
    // Candidates: ends that can hold a crest point of that type (the edge test's curvature
    // conditions at p); elsewhere e crosses zero without making crest points.
    auto skip = [&](int i, bool* done) {
      const float kx = f.k_max[i], kn = f.k_min[i];
      const bool umb = !(std::abs(kx - kn) >= umbilic_ratio * (std::abs(kx) + std::abs(kn)));
      done[0] = umb || !(kx > dominance * std::abs(kn));
      done[1] = umb || !(kn < -dominance * std::abs(kx));
      return !usable(i) || !std::isfinite(spacing[i]) || (done[0] && done[1]);
    };
    // e noise that float32 rounding of the coordinates predicts: rounding std ulp / sqrt(12)
    // (ulp ~ 2^-23 |x|), amplified like 1 / h^3 into a third derivative (the 26-sample quartic
    // jet; other estimators amplify differently, the gate is only a regime test).
    auto roundingNoise = [&](int i) {
      const double h = spacing[i];
      return kRoundingGain * (points.col(i).cwiseAbs().maxCoeff() * 0x1p-23 / std::sqrt(12.0)) / (h * h * h);
    };
    // Raw e kept where the scatter, here or typically over the cloud, is not float rounding
    // (sampling noise is the jets' business, a sharp edge's nonlinear e profile is signal),
    // where noise cannot move a crossing by the tolerance, or where e is too far from zero (3
    // deviations) for its sign to be in doubt. (The cloud-wide part, rounding_limited, is
    // applied after pass 1.)
    auto settled = [&](const Fit& ft, int k, double rounding_e, double lim) {
      return rounding_e < 0.25 * ft.s[k] || ft.s[k] <= lim * ft.across[k] || std::abs(ft.a[k]) > 3.0 * ft.s[k];
    };
    // Pass 1: the 1-ring scatter of every candidate, for the cloud's typical scatter (median),
    // and which extremalities the 1-ring test leaves in doubt. Visited in the graph's (Morton)
    // order, so consecutive points share their neighbours' cache lines; results per point.
#pragma omp for schedule(dynamic, 512)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      bool done[2];
      if (skip(i, done)) continue;
      next.clear();
      for (const int* q = graph.begin(i); q != graph.end(i); ++q)
        if (*q != i && usable(*q)) next.push_back(*q);
      std::sort(next.begin(), next.end());  // fixed summation order
      start(i);
      add(i);
      for (const int j : next) add(j);
      Fit ft;
      if (!solve(ft)) continue;
      const double lim = tol * spacing[i], rounding_e = roundingNoise(i);
      for (int k = 0; k < 2; ++k)
        if (!done[k]) {
          scatter1[2 * i + k] = static_cast<float>(ft.s[k]);
          if (!settled(ft, k, rounding_e, lim)) doubt[i] |= static_cast<unsigned char>(1u << k);
        }
      predicted1[i] = static_cast<float>(rounding_e);
    }
#pragma omp single
    {
      std::vector<float> v;
      for (const float x : scatter1)
        if (std::isfinite(x)) v.push_back(x);
      if (!v.empty()) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        typical = v[v.size() / 2];
      }
      v.clear();
      for (const float x : predicted1)
        if (std::isfinite(x)) v.push_back(x);
      if (!v.empty()) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        typical_rounding = v[v.size() / 2];
      }
      // Cloud-wide regime: the typical scatter is about what rounding predicts (between 0.1 and
      // 2 times it; the prediction is coarse: offset ellipsoid of the tests 0.52 against 3.2,
      // rounding there hits x only; 1M ellipsoid 0.37 against 0.51). More scatter: sampling
      // noise dominates (20k Monge clean: 0.026 against 0.008 predicted; re-fitting there cut
      // R 0.971 -> 0.948). Much less: e is not a jet's (exact fields on grids: 0.0012 against 0.027).
      rounding_limited = typical <= 2.0 * typical_rounding && typical >= 0.1 * typical_rounding;
    }  // implicit barrier
    // Pass 2, only where the 1-ring test left e in doubt: widen ring by ring (continuing the
    // sums) until the plane's standard error s / (|b| sqrt(n)) is within the tolerance.
    if (rounding_limited) {
#pragma omp for schedule(dynamic, 64)
      for (int pos = 0; pos < n; ++pos) {
        const int i = graph.visit(pos);
        if (!doubt[i]) continue;
        bool done[2] = {!(doubt[i] & 1u), !(doubt[i] & 2u)};
        const double lim = tol * spacing[i];
        ring.assign(1, i);
        stamp[i] = i;
        start(i);
        add(i);
        Fit ft;
        for (int r = 1; r <= max_rings && !(done[0] && done[1]); ++r) {
          next.clear();
          for (const int p : ring)
            for (const int* q = graph.begin(p); q != graph.end(p); ++q)
              if (stamp[*q] != i) {
                stamp[*q] = i;
                if (usable(*q)) next.push_back(*q);
              }
          std::sort(next.begin(), next.end());  // fixed summation order
          for (const int j : next) add(j);
          ring.swap(next);
          if (!solve(ft)) break;
          for (int k = 0; k < 2; ++k) {
            if (done[k]) continue;
            if (ft.s[k] <= lim * ft.across[k] * std::sqrt(double(ft.n)) || r == max_rings) {
              (k == 0 ? emax : emin)[i] = static_cast<float>(ft.a[k]);
              done[k] = true;
            }
          }
        }
      }
    }
  }
  f.e_max.swap(emax);
  f.e_min.swap(emin);
}

// Crest points of one type lying side by side across the crest (parallel directions, offset
// mostly along the extremal direction) within suppress_radius x spacing are rival maxima of
// one feature: noise in e, or the two flanks of a sharp edge, where a fitted k has a flat or
// doubled top. Only the one with the largest |k| survives. The rule compares (|k|, index), so
// the survivors do not depend on the visiting order or the thread count.
CrestPoints suppressNonMaxima(const CrestPoints& cp, const CrestLineParams& params, int threads) {
  const int m = cp.size();
  if (!(params.suppress_radius > 0.0f) || m == 0) return cp;
  std::vector<float> sp(cp.spacing.data(), cp.spacing.data() + m);
  std::nth_element(sp.begin(), sp.begin() + m / 2, sp.end());
  const float cell = std::max(1e-30f, params.suppress_radius * sp[m / 2]);
  detail::SpatialHash hash(cell);
  for (int i = 0; i < m; ++i) hash.insert(cp.position.col(i), i);
  std::vector<char> keep(m, 1);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (int i = 0; i < m; ++i) {
    const float r = params.suppress_radius * cp.spacing[i];
    const float ki = std::abs(cp.k[i]);
    const Eigen::Vector3f di = cp.direction.col(i);
    bool beaten = false;
    hash.forEachNear(cp.position.col(i), r, [&](int j) {
      if (beaten || j == i || cp.type[j] != cp.type[i]) return;
      const float kj = std::abs(cp.k[j]);
      if (kj < ki || (kj == ki && j > i)) return;
      const Eigen::Vector3f d = cp.position.col(j) - cp.position.col(i);
      const float l2 = d.squaredNorm();
      if (l2 > r * r) return;
      if (std::abs(di.dot(cp.direction.col(j))) < 0.8f) return;  // crossing crests: not rivals
      const float along = di.dot(d);
      if (along * along > 0.5f * l2) return;  // mostly along the crest: a neighbour on the line
      beaten = true;
    });
    keep[i] = !beaten;
  }
  std::vector<int> ids;
  for (int i = 0; i < m; ++i)
    if (keep[i]) ids.push_back(i);
  const int nk = static_cast<int>(ids.size());
  CrestPoints out;
  out.crossings = cp.crossings;
  out.position.resize(3, nk);
  out.direction.resize(3, nk);
  out.normal.resize(3, nk);
  out.type.resize(nk);
  out.k.resize(nk);
  out.k_other.resize(nk);
  out.e.resize(nk);
  out.e_other.resize(nk);
  out.sharpness.resize(nk);
  out.spacing.resize(nk);
  out.saliency.resize(nk);
  out.edge.resize(nk);
  for (int a = 0; a < nk; ++a) {
    const int i = ids[a];
    out.position.col(a) = cp.position.col(i);
    out.direction.col(a) = cp.direction.col(i);
    out.normal.col(a) = cp.normal.col(i);
    out.type[a] = cp.type[i];
    out.k[a] = cp.k[i];
    out.k_other[a] = cp.k_other[i];
    out.e[a] = cp.e[i];
    out.e_other[a] = cp.e_other[i];
    out.sharpness[a] = cp.sharpness[i];
    out.spacing[a] = cp.spacing[i];
    out.saliency[a] = cp.saliency[i];
    out.edge[a] = cp.edge[i];
  }
  return out;
}

}  // namespace

Eigen::VectorXf localSpacing(const NeighborGraph& graph) {
  const int n = graph.size();
  Eigen::VectorXf nn(n);
  for (int i = 0; i < n; ++i) nn[i] = graph.degree(i) > 0 ? std::sqrt(*graph.sqDistBegin(i)) : NAN;
  Eigen::VectorXf s(n);
  for (int i = 0; i < n; ++i) {
    double sum = std::isfinite(nn[i]) ? nn[i] : 0.0;
    int cnt = std::isfinite(nn[i]) ? 1 : 0;
    for (const int* j = graph.begin(i); j != graph.end(i); ++j)
      if (std::isfinite(nn[*j])) {
        sum += nn[*j];
        ++cnt;
      }
    s[i] = cnt > 0 ? static_cast<float>(sum / cnt) : NAN;
  }
  return s;
}

CrestPoints findCrestPoints(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                            const CurvatureField& field, const CrestLineParams& params,
                            const Eigen::VectorXf* saliency) {
  const int n = static_cast<int>(points.cols());
  if (graph.size() != n || field.size() != n)
    throw std::invalid_argument("findCrestPoints: points, graph and field sizes differ");
  params.validate();
  const Eigen::VectorXf spacing = localSpacing(graph);
  const int threads = detail::resolveThreads(params.threads);
  const bool denoise = params.e_noise_tolerance > 0.0f && params.e_noise_max_rings > 0;
  const bool rework = params.smooth_e_passes > 0 || params.e_from_k_rings > 0 || denoise;
  CurvatureField reworked;
  if (rework) {
    reworked = field;
    if (denoise)
      denoiseExtremalities(points, graph, spacing, reworked, params.e_noise_tolerance, params.e_noise_max_rings,
                           params.dominance, params.umbilic_ratio, threads);
    if (params.e_from_k_rings > 0) extremalitiesFromCurvature(points, graph, reworked, params.e_from_k_rings, threads);
    if (params.smooth_e_passes > 0) smoothExtremalities(graph, reworked, params.smooth_e_passes, threads);
  }
  const CurvatureField& f = rework ? reworked : field;

  // ---- crossings, chunk by chunk
  const int chunks = (n + kChunk - 1) / kChunk;
  std::vector<std::vector<Crossing>> found(chunks);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int c = 0; c < chunks; ++c) {
    const int lo = c * kChunk, hi = std::min(n, lo + kChunk);
    for (int p = lo; p < hi; ++p) {
      if (!f.valid(p)) continue;
      for (int t = 0; t < 2; ++t) {
        const bool ridge = t == 0;
        const detail::CrestEnd ep = endOf(points, f, p, ridge);
        for (const int* it = graph.begin(p); it != graph.end(p); ++it) {
          const int q = *it;
          if (q <= p || !f.valid(q)) continue;
          const float w = detail::crestCrossing(ep, endOf(points, f, q, ridge), ridge, params.dominance,
                                                params.min_edge_cos, params.umbilic_ratio);
          if (w >= 0.0f) found[c].push_back({p, q, w, ridge ? CrestType::Ridge : CrestType::Valley});
        }
      }
    }
  }
  std::vector<Crossing> all;
  for (auto& v : found) all.insert(all.end(), v.begin(), v.end());
  found.clear();

  // ---- interpolated fields of every crossing
  const int m = static_cast<int>(all.size());
  CrestPoints raw;
  raw.position.resize(3, m);
  raw.direction.resize(3, m);
  raw.normal.resize(3, m);
  raw.type.resize(m);
  raw.k.resize(m);
  raw.k_other.resize(m);
  raw.e.resize(m);
  raw.e_other.resize(m);
  raw.sharpness.resize(m);
  raw.spacing.resize(m);
  raw.saliency.setZero(m);
  raw.edge.resize(m);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int i = 0; i < m; ++i) {
    const Crossing& c = all[i];
    const int p = c.p, q = c.q;
    const float w = c.w, u = 1.0f - w;
    const bool ridge = c.type == CrestType::Ridge;
    const Eigen::Matrix3Xf& dir = ridge ? f.t_min : f.t_max;
    const Eigen::VectorXf& k = ridge ? f.k_max : f.k_min;
    const Eigen::VectorXf& ko = ridge ? f.k_min : f.k_max;
    const Eigen::VectorXf& e = ridge ? f.e_max : f.e_min;
    const Eigen::VectorXf& eo = ridge ? f.e_min : f.e_max;
    raw.position.col(i) = u * points.col(p) + w * points.col(q);
    raw.direction.col(i) = (u * dir.col(p) + w * aligned(dir.col(p), dir.col(q))).normalized();
    raw.normal.col(i) = (u * f.normal.col(p) + w * aligned(f.normal.col(p), f.normal.col(q))).normalized();
    raw.type[i] = c.type;
    raw.k[i] = u * k[p] + w * k[q];
    raw.k_other[i] = u * ko[p] + w * ko[q];
    // Signed, aligned interpolation: the own e vanishes at the crossing by construction; the
    // other one is taken along the crest direction (the other principal direction).
    const Eigen::Vector3f& tp = (ridge ? f.t_max : f.t_min).col(p);
    const Eigen::Vector3f& tq = (ridge ? f.t_max : f.t_min).col(q);
    const float eq = tp.dot(tq) < 0.0f ? -e[q] : e[q];
    const float eoq = dir.col(p).dot(dir.col(q)) < 0.0f ? -eo[q] : eo[q];
    raw.e[i] = u * e[p] + w * eq;
    raw.e_other[i] = u * eo[p] + w * eoq;
    const float across = std::abs((points.col(q) - points.col(p)).dot(tp));
    raw.sharpness[i] = across > 0.0f ? std::abs(e[p] - eq) / across : 0.0f;
    raw.spacing[i] = u * spacing[p] + w * spacing[q];
    if (saliency) raw.saliency[i] = u * (*saliency)[p] + w * (*saliency)[q];
    raw.edge[i] = {p, q};
  }
  raw.crossings = m;
  if (!(params.merge_fraction > 0.0f) || m == 0) return suppressNonMaxima(raw, params, threads);

  // ---- greedy merging in crossing order: a crossing joins the nearest earlier seed of its
  // type within merge_fraction x spacing whose crest direction agrees; fields are averaged.
  std::vector<float> sp(raw.spacing.data(), raw.spacing.data() + m);
  std::nth_element(sp.begin(), sp.begin() + m / 2, sp.end());
  const float cell = std::max(1e-30f, params.merge_fraction * sp[m / 2]);
  detail::SpatialHash hash(cell);
  std::vector<int> seed_of;  // cluster -> crossing index of its seed
  std::vector<int> cluster(m);
  for (int i = 0; i < m; ++i) {
    const float r = params.merge_fraction * raw.spacing[i];
    int best = -1;
    float best_d2 = r * r;
    hash.forEachNear(raw.position.col(i), r, [&](int cl) {
      const int s = seed_of[cl];
      if (raw.type[s] != raw.type[i]) return;
      if (std::abs(raw.direction.col(s).dot(raw.direction.col(i))) < 0.7f) return;
      const float d2 = (raw.position.col(s) - raw.position.col(i)).squaredNorm();
      if (d2 <= best_d2 && (best < 0 || d2 < best_d2 || cl < best)) {
        best = cl;
        best_d2 = d2;
      }
    });
    if (best < 0) {
      best = static_cast<int>(seed_of.size());
      seed_of.push_back(i);
      hash.insert(raw.position.col(i), best);
    }
    cluster[i] = best;
  }
  const int nc = static_cast<int>(seed_of.size());
  CrestPoints out;
  out.crossings = m;
  out.position.setZero(3, nc);
  out.direction.setZero(3, nc);
  out.normal.setZero(3, nc);
  out.type.resize(nc);
  out.k.setZero(nc);
  out.k_other.setZero(nc);
  out.e.setZero(nc);
  out.e_other.setZero(nc);
  out.sharpness.setZero(nc);
  out.spacing.setZero(nc);
  out.saliency.setZero(nc);
  out.edge.resize(nc);
  Eigen::VectorXf count = Eigen::VectorXf::Zero(nc);
  for (int i = 0; i < m; ++i) {
    const int c = cluster[i], s = seed_of[c];
    out.position.col(c) += raw.position.col(i);
    const bool flip = raw.direction.col(s).dot(raw.direction.col(i)) < 0.0f;
    out.direction.col(c) += (flip ? -1.0f : 1.0f) * raw.direction.col(i);
    out.normal.col(c) += aligned(raw.normal.col(s), raw.normal.col(i));
    out.k[c] += raw.k[i];
    out.k_other[c] += raw.k_other[i];
    out.e[c] += raw.e[i];
    out.e_other[c] += flip ? -raw.e_other[i] : raw.e_other[i];
    out.sharpness[c] += raw.sharpness[i];
    out.spacing[c] += raw.spacing[i];
    out.saliency[c] += raw.saliency[i];
    count[c] += 1.0f;
  }
  for (int c = 0; c < nc; ++c) {
    const float inv = 1.0f / count[c];
    out.position.col(c) *= inv;
    out.direction.col(c).normalize();
    out.normal.col(c).normalize();
    out.k[c] *= inv;
    out.k_other[c] *= inv;
    out.e[c] *= inv;
    out.e_other[c] *= inv;
    out.sharpness[c] *= inv;
    out.spacing[c] *= inv;
    out.saliency[c] *= inv;
    out.type[c] = raw.type[seed_of[c]];
    out.edge[c] = raw.edge[seed_of[c]];
  }
  return suppressNonMaxima(out, params, threads);
}

}  // namespace crest
