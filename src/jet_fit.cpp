#include <crest/jet_fit.h>

#include "detail/field_storage.h"
#include "detail/focal_kernels.h"  // medianNoiseRatio
#include "detail/jet_kernel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

const char* toString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::None: return "none";
    case RobustLoss::Huber: return "huber";
    case RobustLoss::Tukey: return "tukey";
    case RobustLoss::Welsch: return "welsch";
  }
  return "unknown";
}

RobustLoss robustLossFromString(const char* name) {
  const std::string s = name ? name : "";
  if (s == "none") return RobustLoss::None;
  if (s == "huber") return RobustLoss::Huber;
  if (s == "tukey") return RobustLoss::Tukey;
  if (s == "welsch") return RobustLoss::Welsch;
  throw std::invalid_argument("unknown robust loss '" + s + "' (expected none, huber, tukey or welsch)");
}

const char* toString(JetParams::NoisyScale s) {
  switch (s) {
    case JetParams::NoisyScale::Noise: return "noise";
    case JetParams::NoisyScale::Curvature: return "curvature";
    case JetParams::NoisyScale::Auto: return "auto";
  }
  return "unknown";
}

JetParams::NoisyScale noisyScaleFromString(const char* name) {
  const std::string s = name ? name : "";
  if (s == "noise") return JetParams::NoisyScale::Noise;
  if (s == "curvature") return JetParams::NoisyScale::Curvature;
  if (s == "auto") return JetParams::NoisyScale::Auto;
  throw std::invalid_argument("unknown noisy scale '" + s + "' (expected noise, curvature or auto)");
}

void JetParams::validate() const {
  if (degree < 2 || degree > 4) throw std::invalid_argument("JetParams.degree must be 2, 3 or 4");
  if (max_iterations < 0) throw std::invalid_argument("JetParams.max_iterations must be >= 0");
  if (!(refit_tilt >= 0.0)) throw std::invalid_argument("JetParams.refit_tilt must be >= 0");
  if (!(tolerance > 0.0)) throw std::invalid_argument("JetParams.tolerance must be > 0");
  if (!(scale_floor >= 0.0)) throw std::invalid_argument("JetParams.scale_floor must be >= 0");
  if (jet_neighbors < 0) throw std::invalid_argument("JetParams.jet_neighbors must be >= 0");
  if (max_neighbors < 1) throw std::invalid_argument("JetParams.max_neighbors must be >= 1");
  if (!(noise_threshold > 0.0)) throw std::invalid_argument("JetParams.noise_threshold must be > 0");
  if (noisy_scale != NoisyScale::Noise && noisy_scale != NoisyScale::Curvature && noisy_scale != NoisyScale::Auto)
    throw std::invalid_argument("JetParams.noisy_scale must be Noise, Curvature or Auto");
  if (!(auto_noise_threshold >= 0.0)) throw std::invalid_argument("JetParams.auto_noise_threshold must be >= 0");
  if (!(curvature_noise_threshold > 0.0))
    throw std::invalid_argument("JetParams.curvature_noise_threshold must be > 0");
  if (noisy_degree < 2 || noisy_degree > 4) throw std::invalid_argument("JetParams.noisy_degree must be 2, 3 or 4");
  if (noisy_neighbors < 1) throw std::invalid_argument("JetParams.noisy_neighbors must be >= 1");
  if (!(noise_exponent >= 0.0)) throw std::invalid_argument("JetParams.noise_exponent must be >= 0");
  if (scale_degree < 2 || scale_degree > 4) throw std::invalid_argument("JetParams.scale_degree must be 2, 3 or 4");
  if (scale_max_neighbors < 1) throw std::invalid_argument("JetParams.scale_max_neighbors must be >= 1");
  if (pilot_neighbors < 1) throw std::invalid_argument("JetParams.pilot_neighbors must be >= 1");
  if (!(scale_neighbors >= 1.0)) throw std::invalid_argument("JetParams.scale_neighbors must be >= 1");
  if (!(scale_noise_ref > 0.0)) throw std::invalid_argument("JetParams.scale_noise_ref must be > 0");
  if (!(scale_noise_exponent >= 0.0)) throw std::invalid_argument("JetParams.scale_noise_exponent must be >= 0");
  if (!(scale_curvature_exponent >= 0.0))
    throw std::invalid_argument("JetParams.scale_curvature_exponent must be >= 0");
  if (!(minor_curvature_floor >= 0.0 && minor_curvature_floor <= 1.0))
    throw std::invalid_argument("JetParams.minor_curvature_floor must be in [0, 1]");
  if (extremality_factor < 1) throw std::invalid_argument("JetParams.extremality_factor must be >= 1");
  if (!(extremality_anisotropy >= 1.0))
    throw std::invalid_argument("JetParams.extremality_anisotropy must be >= 1");
  if (extremality_max_neighbors < 1) throw std::invalid_argument("JetParams.extremality_max_neighbors must be >= 1");
  if (quartic_neighbors < 0) throw std::invalid_argument("JetParams.quartic_neighbors must be >= 0");
  if (!(quartic_gate >= 0.0)) throw std::invalid_argument("JetParams.quartic_gate must be >= 0");
  if (!(quartic_consistency >= 0.0)) throw std::invalid_argument("JetParams.quartic_consistency must be >= 0");
  if (!(quartic_debias_max >= 0.0)) throw std::invalid_argument("JetParams.quartic_debias_max must be >= 0");
  if (!(quartic_debias_min >= 0.0)) throw std::invalid_argument("JetParams.quartic_debias_min must be >= 0");
  if (!(quartic_debias_wrap >= 0.0)) throw std::invalid_argument("JetParams.quartic_debias_wrap must be >= 0");
  if (!(quartic_blend_variance >= 0.0)) throw std::invalid_argument("JetParams.quartic_blend_variance must be >= 0");
  if (!(quartic_blend_anisotropy >= 0.0)) throw std::invalid_argument("JetParams.quartic_blend_anisotropy must be >= 0");
  if (!(quartic_blend_residual >= 0.0)) throw std::invalid_argument("JetParams.quartic_blend_residual must be >= 0");
  if (!(quartic_blend_gate >= 0.0)) throw std::invalid_argument("JetParams.quartic_blend_gate must be >= 0");
  if (!(quartic_blend_wrap >= 0.0)) throw std::invalid_argument("JetParams.quartic_blend_wrap must be >= 0");
  if (!(refit_outlier_cut >= 0.0)) throw std::invalid_argument("JetParams.refit_outlier_cut must be >= 0");
  if (!(bias_kappa_radius >= 0.0)) throw std::invalid_argument("JetParams.bias_kappa_radius must be >= 0");
  if (!(bias_min_ratio >= 1.0)) throw std::invalid_argument("JetParams.bias_min_ratio must be >= 1");
  if (!(bias_sigma_factor >= 0.0)) throw std::invalid_argument("JetParams.bias_sigma_factor must be >= 0");
  if (!(bias_noise_threshold >= 0.0)) throw std::invalid_argument("JetParams.bias_noise_threshold must be >= 0");
  if (smoothing_neighbors < 0) throw std::invalid_argument("JetParams.smoothing_neighbors must be >= 0");
  if (smoothing_order < 0 || smoothing_order > 3) throw std::invalid_argument("JetParams.smoothing_order must be 0, 1, 2 or 3");
  if (!(smoothing_sigma_floor >= 0.0)) throw std::invalid_argument("JetParams.smoothing_sigma_floor must be >= 0");
  if (!(smoothing_shrink_sigmas >= 0.0)) throw std::invalid_argument("JetParams.smoothing_shrink_sigmas must be >= 0");
  if (smoothing_shrink_min < 1) throw std::invalid_argument("JetParams.smoothing_shrink_min must be >= 1");
  if (smoothing_wide_neighbors < 0) throw std::invalid_argument("JetParams.smoothing_wide_neighbors must be >= 0");
  if (smoothing_wide_order < 0 || smoothing_wide_order > 3)
    throw std::invalid_argument("JetParams.smoothing_wide_order must be 0, 1, 2 or 3");
  if (!(smoothing_wide_sigmas >= 0.0)) throw std::invalid_argument("JetParams.smoothing_wide_sigmas must be >= 0");
  if (!(smoothing_wide_step >= 0.0 && smoothing_wide_step <= 1.0))
    throw std::invalid_argument("JetParams.smoothing_wide_step must be in [0, 1]");
  if (!(smoothing_debias >= 0.0)) throw std::invalid_argument("JetParams.smoothing_debias must be >= 0");
  if (!(smoothing_outlier_cut >= 0.0)) throw std::invalid_argument("JetParams.smoothing_outlier_cut must be >= 0");
  if (!(smoothing_noise_threshold >= 0.0))
    throw std::invalid_argument("JetParams.smoothing_noise_threshold must be >= 0");
  if (circle_iterations < 0) throw std::invalid_argument("JetParams.circle_iterations must be >= 0");
  if (!(circle_clip >= 0.0 && circle_clip < 1.0)) throw std::invalid_argument("JetParams.circle_clip must be in [0, 1)");
  if (!(max_condition > 1.0)) throw std::invalid_argument("JetParams.max_condition must be > 1");
}

namespace {

using detail::JetCore;
using detail::JetWorkspace;

Eigen::Vector3d pcaNormal(const Eigen::Matrix3Xd& d, int n) {
  Eigen::Vector3d mean = d.leftCols(n).rowwise().mean();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) cov.noalias() += (d.col(i) - mean) * (d.col(i) - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  return es.eigenvectors().col(0);
}

JetFit toJetFit(const JetCore& jc) {
  JetFit out;
  out.quality = jc.quality;
  out.degree = jc.degree;
  out.condition = static_cast<float>(jc.fit.condition);
  out.residual = static_cast<float>(jc.fit.scale * jc.h);
  out.inliers = jc.fit.inliers;
  out.radius = static_cast<float>(jc.h);
  if (jc.quality == EstimateQuality::Ok) {
    detail::principalFromMonge(jc.monge, out);
    out.sigma_k_max = static_cast<float>(detail::curvatureSigmaAlong(jc, out.t_max.cast<double>()));
    out.sigma_k_min = static_cast<float>(detail::curvatureSigmaAlong(jc, out.t_min.cast<double>()));
  }
  return out;
}

// Sets up ws.d / ws.w from p and its neighbours (column j of nbr, j < count); returns the
// number of samples (p first).
int loadSamples(JetWorkspace& ws, const Eigen::Vector3d& p, const Eigen::Vector3f* normal_p, int count,
                const float* xyz, const float* normals, bool filter) {
  ws.d.resize(3, std::max<Eigen::Index>(ws.d.cols(), count + 1));
  ws.mask.resize(std::max<Eigen::Index>(ws.mask.size(), count + 1));
  int n = 0;
  ws.d.col(n).setZero();
  ws.mask[n++] = 1.0;
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector3d q(xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]);
    const Eigen::Vector3d d = q - p;
    if (!d.allFinite() || d.squaredNorm() == 0.0) continue;
    double w = 1.0;
    if (filter && normals && normal_p) {
      const Eigen::Vector3f nq(normals[3 * j], normals[3 * j + 1], normals[3 * j + 2]);
      if (nq.allFinite() && nq.dot(*normal_p) < 0.0f) w = 0.0;
    }
    ws.d.col(n) = d;
    ws.mask[n++] = w;
  }
  return n;
}

}  // namespace

JetFit fitJet(const Eigen::Vector3f& p, const Eigen::Ref<const Eigen::Matrix3Xf>& neighbors,
              const Eigen::Vector3f& normal_guess, const JetParams& params, const Eigen::Matrix3Xf* neighbor_normals) {
  params.validate();
  JetFit bad;
  if (!p.allFinite()) {
    bad.quality = EstimateQuality::NonFinitePoint;
    return bad;
  }
  JetWorkspace ws;
  const Eigen::Matrix3Xf nb = neighbors;  // contiguous copy
  const bool filter = params.adjacent_normal_filter && neighbor_normals && normal_guess.allFinite() &&
                      neighbor_normals->cols() == neighbors.cols();
  const Eigen::Vector3d pd = p.cast<double>();
  const int n = loadSamples(ws, pd, &normal_guess, static_cast<int>(nb.cols()), nb.data(),
                            filter ? neighbor_normals->data() : nullptr, filter);
  Eigen::Vector3d n0 = normal_guess.cast<double>();
  if (!n0.allFinite() || n0.norm() < 1e-12) {
    if (n < 3) {
      bad.quality = EstimateQuality::TooFewNeighbors;
      return bad;
    }
    n0 = pcaNormal(ws.d, n);
  }
  n0.normalize();
  const JetCore jc = detail::fitJetCore(ws, n, pd, n0, params, false);
  JetFit out = toJetFit(jc);
  out.samples = n;
  return out;
}

namespace {

// The K nearest samples of point i among its graph rings (BFS up to max_rings), sorted by
// distance; the graph's own list when it is long enough.
class RingGatherer {
 public:
  explicit RingGatherer(int n) : n_(n) {}
  const std::vector<int>& gather(const Eigen::Matrix3Xf& pts, const NeighborGraph& g, int i, int K, int max_rings = 6) {
    out_.clear();
    if (K <= g.degree(i)) {
      out_.assign(g.begin(i), g.begin(i) + K);
      return out_;
    }
    // The n-sized stamps on first use only: the first jets read their rows straight from a graph
    // (no rings), and on a clean cloud few points are refitted.
    if (stamp_.empty()) stamp_.assign(n_, 0);
    if (++gen_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0);
      gen_ = 1;
    }
    cand_.clear();
    stamp_[i] = gen_;
    frontier_.assign(1, i);
    const Eigen::Vector3f p = pts.col(i);
    // Enough candidates that the K nearest among them are the K nearest overall (rings are
    // hop-based, so the last ring overshoots in some directions).
    const std::size_t want = std::size_t(K) * 2;
    for (int ring = 0; ring < max_rings && !frontier_.empty() && cand_.size() < want; ++ring) {
      next_.clear();
      for (int v : frontier_)
        for (const int* j = g.begin(v); j != g.end(v); ++j)
          if (stamp_[*j] != gen_) {
            stamp_[*j] = gen_;
            next_.push_back(*j);
            cand_.push_back(candidateKey((pts.col(*j) - p).squaredNorm(), *j));
          }
      frontier_.swap(next_);
    }
    const std::size_t k = std::min<std::size_t>(K, cand_.size());
    // The k nearest, sorted: what partial_sort gives (the keys are distinct, so the order is
    // total), at about half its cost for k ~ half the candidates (the heap of 400 was 6 % of a
    // noisy run).
    if (k < cand_.size()) std::nth_element(cand_.begin(), cand_.begin() + k, cand_.end());
    std::sort(cand_.begin(), cand_.begin() + k);
    for (std::size_t t = 0; t < k; ++t) out_.push_back(static_cast<int>(cand_[t] & 0xffffffffu));
    return out_;
  }

 private:
  int n_;
  std::vector<unsigned> stamp_;
  unsigned gen_ = 0;
  std::vector<int> frontier_, next_, out_;
  // (squared distance, index) as one integer: the bits of a float >= 0 order as its value, so
  // the key orders exactly as the pair (distance, then index) did, with one integer compare
  // instead of two floating-point ones and their branches (sorting was 5 % of a noisy run).
  std::vector<std::uint64_t> cand_;
  static std::uint64_t candidateKey(float d2, int j) {
    std::uint32_t bits;
    std::memcpy(&bits, &d2, sizeof bits);
    return (std::uint64_t(bits) << 32) | std::uint32_t(j);
  }
};

struct PointFitter {
  const Eigen::Matrix3Xf& pts;
  const Eigen::Matrix3Xf& normals;
  const NeighborGraph& graph;
  const NeighborGraph* near;  // optional kNN graph with >= K neighbours: rows used as they are
  JetWorkspace ws;
  RingGatherer gather;
  std::vector<float> xyz, nrm;
  Eigen::VectorXd z0;  // circle-correction scratch
  Eigen::Matrix3Xd d_keep;  // directional-neighbourhood scratch: the loaded samples, distance order
  Eigen::VectorXd mask_keep;
  Eigen::Matrix3Xd d_bias;  // biasCorrect's copy of the loaded samples
  std::vector<std::pair<double, int>> keys;
  Eigen::Vector3d p, n0;
  int samples = 0;
  PointFitter(const Eigen::Matrix3Xf& pp, const Eigen::Matrix3Xf& n, const NeighborGraph& g, const NeighborGraph* nr)
      : pts(pp), normals(n), graph(g), near(nr), gather(static_cast<int>(pp.cols())) {}

  // Loads p and its K nearest (graph neighbours if K <= 0) into the workspace, nearest first.
  // Returns Ok or why the point cannot be fitted.
  EstimateQuality load(int i, int K, const JetParams& prm) {
    if (!pts.col(i).allFinite()) return EstimateQuality::NonFinitePoint;
    const int want = K > 0 ? K : graph.degree(i);
    // The K nearest straight from a graph that has them (no ring search), else through the rings.
    // curvature_scale gathers up to 400 samples: 6 rings of a 20-NN graph can fall short of the
    // 2K candidates the gatherer wants.
    const int rings = prm.curvature_scale ? 8 : 6;
    const std::vector<int>& nb = near && want <= near->degree(i) ? gather.gather(pts, *near, i, want, rings)
                                                                 : gather.gather(pts, graph, i, want, rings);
    const int deg = static_cast<int>(nb.size());
    xyz.resize(3 * deg);
    nrm.resize(3 * deg);
    for (int k = 0; k < deg; ++k)
      for (int a = 0; a < 3; ++a) {
        xyz[3 * k + a] = pts(a, nb[k]);
        nrm[3 * k + a] = normals(a, nb[k]);
      }
    const Eigen::Vector3f np = normals.col(i);
    p = pts.col(i).cast<double>();
    samples = loadSamples(ws, p, &np, deg, xyz.data(), nrm.data(), prm.adjacent_normal_filter && np.allFinite());
    n0 = np.cast<double>();
    if (!n0.allFinite() || n0.norm() < 1e-12) {
      if (samples < 3) return EstimateQuality::TooFewNeighbors;
      n0 = pcaNormal(ws.d, samples);
    }
    n0.normalize();
    return EstimateQuality::Ok;
  }

  JetCore fitPrefix(int count, const JetParams& prm, bool want_cov, int degree = 0) {
    return detail::fitJetCore(ws, std::min(count, samples), p, n0, prm, want_cov, degree);
  }

  // Fits the `count` loaded samples nearest to p in the metric (d.t)^2 + a^2 (d.s)^2 + (d.n)^2,
  // s = n x t: an ellipse a times longer along t than across (JetParams::extremality_anisotropy).
  // The workspace's samples are restored (distance order) afterwards.
  JetCore fitDirectional(const Eigen::Vector3d& t, const Eigen::Vector3d& n, double a, int count, const JetParams& prm) {
    const int ns = samples;
    count = std::min(count, ns - 1);
    d_keep = ws.d.leftCols(ns);
    mask_keep = ws.mask.head(ns);
    const Eigen::Vector3d s = n.cross(t);
    keys.resize(ns - 1);
    for (int j = 1; j < ns; ++j) {
      const Eigen::Vector3d d = d_keep.col(j);
      const double x = d.dot(t), y = d.dot(s), z = d.dot(n);
      keys[j - 1] = {x * x + a * a * y * y + z * z, j};  // ties (none in practice) broken by index: deterministic
    }
    std::partial_sort(keys.begin(), keys.begin() + count, keys.end());
    for (int q = 0; q < count; ++q) {  // column 0 (p itself) stays
      ws.d.col(q + 1) = d_keep.col(keys[q].second);
      ws.mask[q + 1] = mask_keep[keys[q].second];
    }
    const JetCore jc = detail::fitJetCore(ws, count + 1, p, n0, prm, false);
    ws.d.leftCols(ns) = d_keep;
    ws.mask.head(ns) = mask_keep;
    return jc;
  }
};

void storeFit(CurvatureField& field, int i, const JetCore& jc) {
  if (jc.quality != EstimateQuality::Ok) {
    field.invalidate(i, jc.quality);
    return;
  }
  const JetFit f = toJetFit(jc);
  field.normal.col(i) = f.normal;
  field.t_max.col(i) = f.t_max;
  field.t_min.col(i) = f.t_min;
  field.k_max[i] = f.k_max;
  field.k_min[i] = f.k_min;
  field.e_max[i] = f.e_max;
  field.e_min[i] = f.e_min;
  field.residual[i] = f.residual;
  field.sigma_k_max[i] = f.sigma_k_max;
  field.sigma_k_min[i] = f.sigma_k_min;
  field.quality[i] = static_cast<std::uint8_t>(EstimateQuality::Ok);
}

// Osculating-circle correction of a fit (JetParams::circle_iterations): ws still holds the
// rows, heights and final weights of jc's frame. Each sample's height loses the part of the
// circle of normal curvature kappa(theta) (the fitted quadratic's, |kappa| h capped at clip)
// that a polynomial of the fit's degree cannot follow, and the fit is redone. Even terms only:
// the cubic part (e) is left to the polynomial. Returns jc unchanged if a refit fails.
detail::JetCore circleCorrected(JetWorkspace& ws, Eigen::VectorXd& z0, int n, const Eigen::Vector3d& p,
                                const detail::JetCore& jc, const JetParams& prm) {
  if (jc.quality != EstimateQuality::Ok || prm.circle_iterations <= 0) return jc;
  const int m = detail::jetCoeffCount(jc.degree);
  z0 = ws.z.head(n);
  detail::PolyFit f = jc.fit;
  const double clip = prm.circle_clip;
  for (int it = 0; it < prm.circle_iterations; ++it) {
    for (int t = 0; t < n; ++t) {
      const double x = ws.At(1, t), y = ws.At(2, t);
      const double rho2 = x * x + y * y;
      double g = 0.0;
      if (rho2 > 0.0) {
        // Scaled units (h = 1, rho <= 1): kappa h = Q / rho^2 with Q = f_xx x^2 + 2 f_xy x y + f_yy y^2.
        const double q = 2.0 * (f.c[3] * x * x + f.c[4] * x * y + f.c[5] * y * y);
        const double kap = std::clamp(q / rho2, -clip, clip);
        const double s2 = std::min(kap * kap * rho2, clip * clip);
        // circle height kappa rho^2 / (1 + sqrt(1 - kappa^2 rho^2)) minus its parabola
        g = kap * rho2 / (1.0 + std::sqrt(1.0 - s2)) - 0.5 * kap * rho2;
      }
      ws.z[t] = z0[t] - g;
      ws.w[t] = ws.w_start[t] > 0.0 ? std::max(ws.w[t], 1e-3) : 0.0;
    }
    const detail::PolyFit g = detail::irlsFit(ws, n, m, prm, false, true);
    if (!g.ok || !(g.condition <= prm.max_condition)) return jc;
    f = g;
  }
  detail::JetCore out = jc;
  out.fit = f;
  out.monge = detail::mongeFromPoly(f.c, jc.degree, p, jc.u, jc.v, jc.n, jc.h);
  return out;
}

// Normal curvature of a fit along a world tangent t (projected on its tangent plane).
double normalCurvatureAlong(const detail::JetCore& jc, const Eigen::Vector3d& t) {
  Eigen::Vector2d t2(t.dot(jc.monge.m1), t.dot(jc.monge.m2));
  const double len = t2.norm();
  if (!(len > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  t2 /= len;
  return t2.dot(jc.monge.W * t2);
}

// JetParams::quartic_neighbors: k_max / k_min of point i (the quadratic refits' on K1 samples,
// along t_max / t_min) replaced by those of a degree-4 fit on the quartic_neighbors nearest
// where the two differ significantly and the quartic agrees with itself on half as many.
// Returns which components were replaced (bit 0: k_max, bit 1: k_min).
// refit_spread > 0 (smoothed clouds, JetParams::quartic_blend_variance > 0): k_min is instead
// blended with the quartic's by an estimated-MSE weight (written to blend_min; -1 where it was
// not), where the two principal curvatures are distinct (quartic_blend_anisotropy) and the
// quartic's residual spread is at most quartic_blend_residual x the refit's (refit_spread:
// residual scale x radius); elsewhere k_min takes the replacement test above.
int quarticCheck(PointFitter& f, CurvatureField& out, int i, int K1, const Eigen::Vector3d& t_max,
                 const Eigen::Vector3d& t_min, const JetParams& params, double refit_spread = 0.0,
                 double* blend_min = nullptr) {
  const int K4 = std::min(f.samples - 1, params.quartic_neighbors), Kh = std::max(K1, K4 / 2);
  if (Kh >= K4) return 0;
  JetParams p4 = params;
  p4.degree = 4;
  // Only k is read from these quartics: their IRLS stops on the coefficients of degree <= 2
  // (JetWorkspace::stop_degree; back to 3 on return).
  struct StopDegree {
    JetWorkspace& ws;
    ~StopDegree() { ws.stop_degree = 3; }
  } restore{f.ws};
  f.ws.stop_degree = 2;
  const detail::JetCore j4 = f.fitPrefix(K4 + 1, p4, false, 4);
  if (j4.quality != EstimateQuality::Ok || j4.degree != 4) return 0;
  float* ks[2] = {&out.k_max[i], &out.k_min[i]};
  float* ss[2] = {&out.sigma_k_max[i], &out.sigma_k_min[i]};
  const Eigen::Vector3d* ts[2] = {&t_max, &t_min};
  double k4[2], s4[2], vn = 0.0;
  bool take[2], any = false;
  // The blend's gate: distinct principal curvatures (near an umbilic a noisier k_min widens the
  // smoothed tensors' spread, the sphere's k_max 0.0317 -> 0.034 without it) and a difference
  // larger than quartic_blend_gate x its own sigma (nested fits: sigma_4^2 - sigma_2^2).
  bool blend = refit_spread > 0.0 && params.quartic_blend_variance > 0.0 &&
               out.k_max[i] - out.k_min[i] >
                   params.quartic_blend_anisotropy * std::hypot(out.sigma_k_max[i], out.sigma_k_min[i]);
  for (int a = 0; a < 2; ++a) {
    k4[a] = normalCurvatureAlong(j4, *ts[a]);
    s4[a] = detail::curvatureSigmaAlong(j4, *ts[a]);
    const double d = k4[a] - *ks[a];
    const bool ok = std::isfinite(k4[a]) && std::isfinite(s4[a]);
    if (a == 1 && blend) {
      vn = std::max(s4[1] * s4[1] - double(*ss[1]) * *ss[1], 0.25 * s4[1] * s4[1]);
      blend = ok && d * d > params.quartic_blend_gate * params.quartic_blend_gate * vn;
    }
    take[a] = ok && (a == 1 && blend ? true : d * d > params.quartic_gate * params.quartic_gate * s4[a] * s4[a]);
    any |= take[a];
  }
  if (!any) return 0;
  const detail::JetCore jh = f.fitPrefix(Kh + 1, p4, false, 4);
  if (jh.quality != EstimateQuality::Ok || jh.degree != 4) return 0;
  int replaced = 0;
  for (int a = 0; a < 2; ++a) {
    if (!take[a]) continue;
    const double kh = normalCurvatureAlong(jh, *ts[a]), sh = detail::curvatureSigmaAlong(jh, *ts[a]);
    const double var = std::max(sh * sh - s4[a] * s4[a], 0.25 * sh * sh);
    const double d = kh - k4[a];
    if (a == 1 && blend) {
      // Weight l = b2 / (b2 + c vn + b4): b2 = (k4 - k2)^2 - vn the quadratic's squared bias
      // beyond the difference's noise, b4 the quartic's own from its half-sample fit (a bias
      // ~ r^4 ~ K^2: the half reads a quarter of it, b4 = 16 / 9 x the excess squared
      // difference), c = quartic_blend_variance. Skipped where the quartic wraps (its residual
      // spread above quartic_blend_residual x the refit's).
      if (!(std::isfinite(kh) && std::isfinite(sh)) || j4.fit.scale * j4.h > params.quartic_blend_residual * refit_spread)
        continue;
      const double dk = k4[1] - *ks[1];
      const double b2 = std::max(dk * dk - vn, 0.0), b4 = std::max(d * d - var, 0.0) * 16.0 / 9.0;
      const double l = std::min(1.0, b2 / (b2 + params.quartic_blend_variance * vn + b4));
      *ks[1] = static_cast<float>((1.0 - l) * *ks[1] + l * k4[1]);
      // Its sigma as nested fits' (errors e4 = e2 + an independent part): s2^2 + l^2 (s4^2 - s2^2).
      const double s2 = *ss[1];
      *ss[1] = static_cast<float>(std::sqrt(s2 * s2 + l * l * std::max(s4[1] * s4[1] - s2 * s2, 0.0)));
      if (blend_min) *blend_min = l;
      continue;
    }
    if (!(std::isfinite(kh) && d * d <= params.quartic_consistency * params.quartic_consistency * var)) continue;
    *ks[a] = static_cast<float>(k4[a]);
    *ss[a] = static_cast<float>(s4[a]);
    replaced |= 1 << a;
  }
  // Both taken along fixed directions: keep the order (an umbilic-like point if it flipped).
  if (out.k_min[i] > out.k_max[i]) out.k_min[i] = out.k_max[i] = 0.5f * (out.k_min[i] + out.k_max[i]);
  return replaced;
}

// JetParams::bias_kappa_radius: the bias of the refits (quadratic + osculating-circle
// correction; component a of the fit on na[a] samples) measured by running the same fits on the
// noise-free heights of a quartic fitted on the nq nearest, and subtracted. Components whose fit
// has more than nq / bias_min_ratio samples keep their value (the quartic would barely reach
// past them: its correction is its own noise).
void biasCorrect(PointFitter& f, CurvatureField& out, int i, const int na[2], int nq, const Eigen::Vector3d& t_max,
                 const Eigen::Vector3d& t_min, const JetParams& params, const JetParams& pk) {
  const int nmax = std::max(na[0], na[1]);
  bool use[2];
  for (int a = 0; a < 2; ++a) use[a] = double(nq - 1) >= params.bias_min_ratio * double(na[a] - 1);
  if (!use[0] && !use[1]) return;
  nq = std::max(nq, nmax);
  JetParams p4 = params;
  p4.degree = 4;
  const detail::JetCore j4 = f.fitPrefix(nq, p4, true, 4);
  if (j4.quality != EstimateQuality::Ok || j4.degree != 4) return;
  const Eigen::Vector3d* ts[2] = {&t_max, &t_min};
  // The correction's own variance, to first order: it is linear in the quartic's cubic and
  // quartic coefficients c_6..c_14 (its lower terms cancel), bias = sum_j c_j beta_j with beta_j
  // the curvature along t of the plain quadratic fit of monomial j over the refit's samples
  // (quartic frame, scaled units): var = scale^2 beta^T cov beta / h^2. Added to the sigma_k.
  double var_b[2] = {0.0, 0.0};
  for (int a = 0; a < 2; ++a) {
    if (!use[a]) continue;
    Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 9> R = Eigen::Matrix<double, 6, 9>::Zero();
    for (int t = 0; t < na[a]; ++t) {
      if (!(f.ws.mask[t] > 0.0)) continue;
      const Eigen::Vector3d d = f.ws.d.col(t);
      const double x = d.dot(j4.u) / j4.h, y = d.dot(j4.v) / j4.h;
      Eigen::Matrix<double, 6, 1> q;
      q << 1.0, x, y, x * x, x * y, y * y;
      Eigen::Matrix<double, 1, 9> m;
      m << x * x * x, x * x * y, x * y * y, y * y * y, x * x * x * x, x * x * x * y, x * x * y * y, x * y * y * y,
          y * y * y * y;
      N.noalias() += q * q.transpose();
      R.noalias() += q * m;
    }
    const Eigen::Matrix<double, 6, 9> G = N.ldlt().solve(R);
    const double X = ts[a]->dot(j4.u), Y = ts[a]->dot(j4.v);
    const Eigen::Vector3d g(2.0 * X * X, 2.0 * X * Y, 2.0 * Y * Y);
    const Eigen::Matrix<double, 9, 1> beta = G.bottomRows<3>().transpose() * g;
    const double v = beta.dot(j4.fit.cov.block(6, 6, 9, 9) * beta) * j4.fit.scale * j4.fit.scale / (j4.h * j4.h);
    if (!std::isfinite(v)) return;
    var_b[a] = std::max(v, 0.0) * params.bias_sigma_factor * params.bias_sigma_factor;
  }
  // The quartic's heights at the samples' positions in its frame (p's row too: its projection).
  f.d_bias = f.ws.d.leftCols(nmax);
  const detail::CoeffVec& c = j4.fit.c;
  for (int t = 0; t < nmax; ++t) {
    const Eigen::Vector3d d = f.d_bias.col(t);
    const double x = d.dot(j4.u) / j4.h, y = d.dot(j4.v) / j4.h;
    double z = 0.0, xp[5] = {1.0, x, x * x, x * x * x, x * x * x * x}, yp[5] = {1.0, y, y * y, y * y * y, y * y * y * y};
    for (int deg = 0; deg <= 4; ++deg)
      for (int b = 0; b <= deg; ++b) z += c[detail::jetIndex(deg - b, b)] * xp[deg - b] * yp[b];
    f.ws.d.col(t) = j4.h * (x * j4.u + y * j4.v + z * j4.n);
  }
  // Plain least squares: there is nothing to reject on the quartic.
  JetParams ps = pk;
  ps.robust = RobustLoss::None;
  double bias[2] = {0.0, 0.0};
  detail::JetCore js[2];
  bool ok = true;
  for (int a = 0; a < 2 && ok; ++a) {
    if (!use[a]) continue;
    if (a == 1 && use[0] && na[1] == na[0]) js[1] = js[0];
    else js[a] = circleCorrected(f.ws, f.z0, na[a], f.p, f.fitPrefix(na[a], ps, false), ps);
    ok = js[a].quality == EstimateQuality::Ok;
    if (ok) bias[a] = normalCurvatureAlong(js[a], *ts[a]) - normalCurvatureAlong(j4, *ts[a]);
    ok = ok && std::isfinite(bias[a]);
  }
  f.ws.d.leftCols(nmax) = f.d_bias;
  if (!ok) return;
  out.k_max[i] = static_cast<float>(out.k_max[i] - bias[0]);
  out.k_min[i] = static_cast<float>(out.k_min[i] - bias[1]);
  float* ss[2] = {&out.sigma_k_max[i], &out.sigma_k_min[i]};
  for (int a = 0; a < 2; ++a)
    if (use[a]) *ss[a] = static_cast<float>(std::sqrt(double(*ss[a]) * *ss[a] + var_b[a]));
  // Both corrected along fixed directions: keep the order (an umbilic-like point if it flipped).
  if (out.k_min[i] > out.k_max[i]) out.k_min[i] = out.k_max[i] = 0.5f * (out.k_min[i] + out.k_max[i]);
}

// Minimal rotation taking unit a onto unit b (identity if they are nearly opposite; such
// neighbours are skipped by the caller).
// Frobenius norm of a symmetric tangent tensor given as (s_uu, s_uv, s_vv): s_uv counts twice.
double tangentTensorNorm(double suu, double suv, double svv) { return std::sqrt(suu * suu + 2.0 * suv * suv + svv * svv); }

Eigen::Matrix3d rotationOnto(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d v = a.cross(b);
  const double c = a.dot(b);
  if (c < -0.999) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d vx;
  vx << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return Eigen::Matrix3d::Identity() + vx + vx * vx / (1.0 + c);
}

// JetParams::smoothing_neighbors: the shape operator of every valid point replaced by a local
// polynomial regression (JetParams::smoothing_order) of the shape operators of itself and its
// nearest neighbours, each transported into its tangent plane (read from a copy, so the result
// does not depend on the visit order or the thread count). `fit_radius` (2 per point, may be
// null): the radius of the fit each of k_max / k_min came from (0: a fit without the quadratic's
// bias), for JetParams::smoothing_debias.
void smoothShapeOperators(const Eigen::Matrix3Xf& pts, const NeighborGraph& graph, CurvatureField& field,
                          const JetParams& prm, const std::vector<float>* fit_radius, int threads,
                          const std::vector<char>* subset) {
  const int n = field.size();
  const int M = prm.smoothing_neighbors;
  // JetParams::smoothing_wide_neighbors: the ring gathered is the wider of the two.
  const int Mw = prm.smoothing_shrink_sigmas > 0.0 && prm.smoothing_order > 0 ? prm.smoothing_wide_neighbors : 0;
  const int MG = std::max(M, Mw);
  const double cut = prm.smoothing_outlier_cut;
  const Eigen::Matrix3Xf t_max = field.t_max, t_min = field.t_min, normal = field.normal;
  const Eigen::VectorXf k_max = field.k_max, k_min = field.k_min;
  const Eigen::VectorXf sig_max = field.sigma_k_max, sig_min = field.sigma_k_min;
  std::vector<char> ok(n);
  for (int i = 0; i < n; ++i) ok[i] = field.valid(i);
  const int nt = detail::resolveThreads(threads);
  // The regression's matrices: at most 10 x 10 (the cubic), on the stack.
  using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 10, 10>;
  using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 10, 1>;
#pragma omp parallel num_threads(nt)
  {
    RingGatherer gather(n);
    std::vector<int> use;
    std::vector<double> v0, v1, dev;
    struct Row {
      Eigen::Matrix<double, 10, 1> q;
      Eigen::Vector3d val;
      double w, s, g;
    };
    std::vector<Row, Eigen::aligned_allocator<Row>> rows;
    std::vector<int> level_use;
#pragma omp for schedule(dynamic, 64)
    for (int i = 0; i < n; ++i) {
      if (!ok[i] || (subset && !(*subset)[i])) continue;
      // The M nearest (graph rows, or rings of the graph: the same set for the subset marks).
      const std::vector<int>& nb = gather.gather(pts, graph, i, MG, 8);
      const int m = static_cast<int>(nb.size());
      if (m <= 0) continue;
      const int m_std = std::min(M, m);  // the top of the ring selection's levels
      const Eigen::Vector3d np = normal.col(i).cast<double>(), pi = pts.col(i).cast<double>();
      const double h2 = (pts.col(nb[m - 1]).cast<double>() - pi).squaredNorm();
      if (!(h2 > 0.0)) continue;
      // JetParams::smoothing_outlier_cut: the inverse-variance weights trust a fit's own sigma, so
      // one wild fit with a small sigma (a neighbour, often a spike itself, that fitted a burst of
      // spikes) would take the mean over; neighbours whose k_max or k_min lies more than cut x
      // 1.4826 MAD from the neighbourhood's median are left out.
      use.clear();
      for (int t = -1; t < m; ++t) {
        const int j = t < 0 ? i : nb[t];
        if (ok[j] && normal.col(j).cast<double>().dot(np) >= 0.5) use.push_back(j);
      }
      // JetParams::smoothing_shrink_sigmas (Lepski-style ring selection): the estimate over the
      // nearest smoothing_shrink_min at order 0 (the mean, biased little over so few) is the
      // reference; the full ring's regression is kept if it agrees with it within
      // smoothing_shrink_sigmas x the ring's (spatially weighted rms) fit sigma, else its nearest
      // half is tried, and so on; the reference itself when none agrees. Where the ring reaches
      // across a sharp edge or a fillet the tensor field is not quadratic over it and the
      // regression's centre value moves off (a face point's k pulled up by the edge, an edge's
      // peak flattened); where it is smooth both read the same k within their noise.
      Eigen::Vector3d u = t_max.col(i).cast<double>();
      u = (u - u.dot(np) * np).normalized();
      const Eigen::Vector3d v = np.cross(u);
      const bool shrinking = prm.smoothing_shrink_sigmas > 0.0 && prm.smoothing_order > 0 &&
                             m_std > prm.smoothing_shrink_min;
      int Lr = m_std, level_order = prm.smoothing_order;
      Eigen::Matrix2d S2, Sref = Eigen::Matrix2d::Zero(), Swide = Eigen::Matrix2d::Zero(), Ssel = Eigen::Matrix2d::Zero();
      double sref = 0.0;
      bool done = false;
      bool reference = shrinking;  // the first pass computes the reference
      // JetParams::smoothing_wide_neighbors: after the reference, the wide ring's regression (its
      // ring selection test as for the levels); then the levels from m_std down as before.
      bool wide = shrinking && Mw > M && m > m_std, wide_pass = false, stepping = false;
      if (reference) {
        Lr = prm.smoothing_shrink_min;
        level_order = 0;
      }
      for (;;) {
        double h2L = h2;
        if (Lr < m) {
          const float dl = (pts.col(nb[Lr - 1]) - pts.col(i)).squaredNorm();
          h2L = (pts.col(nb[Lr - 1]).cast<double>() - pi).squaredNorm();
          level_use.clear();
          for (const int j : use)
            if ((pts.col(j) - pts.col(i)).squaredNorm() <= dl) level_use.push_back(j);
        }
        const std::vector<int>& U = Lr < m ? level_use : use;
        double med[2] = {0.0, 0.0}, lim[2] = {INFINITY, INFINITY};
        const int c = static_cast<int>(U.size());
        if (cut > 0.0 && c >= 5) {
          v0.resize(c);
          v1.resize(c);
          dev.resize(c);
          for (int q = 0; q < c; ++q) {
            v0[q] = k_max[U[q]];
            v1[q] = k_min[U[q]];
          }
          for (int a = 0; a < 2; ++a) {
            std::vector<double>& v = a ? v1 : v0;
            std::nth_element(v.begin(), v.begin() + c / 2, v.end());
            med[a] = v[c / 2];
            for (int q = 0; q < c; ++q) dev[q] = std::abs(v[q] - med[a]);
            std::nth_element(dev.begin(), dev.begin() + c / 2, dev.end());
            if (dev[c / 2] > 0.0) lim[a] = cut * 1.4826 * dev[c / 2];
          }
        }
        const double h = std::sqrt(h2L);
        // Weighted least squares of the three tangent components (s_uu, s_uv, s_vv) on the
        // monomials 1, x, y, x^2, x y, y^2 (up to smoothing_order) of the tangent coordinates / h.
        rows.clear();
        for (const int j : U) {
          if (std::abs(k_max[j] - med[0]) > lim[0] || std::abs(k_min[j] - med[1]) > lim[1]) continue;
          const Eigen::Vector3d nq = normal.col(j).cast<double>();
          const Eigen::Vector3d a = t_max.col(j).cast<double>(), b = t_min.col(j).cast<double>();
          const Eigen::Matrix3d Rq = rotationOnto(nq, np);
          const Eigen::Matrix3d Sq =
              Rq * (double(k_max[j]) * a * a.transpose() + double(k_min[j]) * b * b.transpose()) * Rq.transpose();
          const Eigen::Vector3d d = pts.col(j).cast<double>() - pi;
          Row row;
          row.g = std::exp(-2.0 * d.squaredNorm() / h2L);
          row.w = row.g;
          const double s2 = double(sig_max[j]) * sig_max[j] + double(sig_min[j]) * sig_min[j];
          row.s = s2 > 0.0 && std::isfinite(s2) ? std::sqrt(s2) : 0.0;
          if (row.s > 0.0) row.w /= s2;
          const double x = d.dot(u) / h, y = d.dot(v) / h;
          row.q << 1.0, x, y, x * x, x * y, y * y, x * x * x, x * x * y, x * y * y, y * y * y;
          row.val = Eigen::Vector3d(u.dot(Sq * u), u.dot(Sq * v), v.dot(Sq * v));
          rows.push_back(row);
        }
        const int cnt = static_cast<int>(rows.size());
        if (cnt == 0) {
          if (stepping) {  // no level below: the selected level whole
            S2 = Ssel;
            done = true;
          }
          break;
        }
        // No fit weighs more than 1 / smoothing_sigma_floor^2 times one of the ring's median sigma:
        // a fit that matched a burst of spikes exactly reads sigma ~ 1e-13 and would take over
        // any ring it is in (5k Monge, seed 2, 5 % bursts of 8: k_pair 1.06 over 250 without this).
        if (prm.smoothing_sigma_floor > 0.0) {
          dev.clear();
          for (const Row& row : rows)
            if (row.s > 0.0) dev.push_back(row.s);
          if (!dev.empty()) {
            std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
            const double floor = prm.smoothing_sigma_floor * dev[dev.size() / 2];
            for (Row& row : rows)
              if (row.s > 0.0 && row.s < floor) {
                row.w *= (row.s * row.s) / (floor * floor);
                row.s = floor;
              }
          }
        }
        Eigen::Matrix<double, 10, 10> N;
        Eigen::Matrix<double, 10, 3> R, C;
        const int nq = level_order >= 3 ? 10 : 6;
        int order = 0;
        // Weighted least squares over the first `count` rows (weights w) at the highest order
        // up to max_order the rows support (a one-sided ring at a border, few valid neighbours:
        // lower orders where the normal matrix is near singular). False if no weight is left.
        auto solve = [&](int count, int max_order) {
          N.setZero();
          R.setZero();
          for (int q = 0; q < count; ++q) {
            const Row& row = rows[q];
            const double w = row.w;
            if (nq == 6) {
              N.topLeftCorner<6, 6>().noalias() += w * row.q.head<6>() * row.q.head<6>().transpose();
              R.topRows<6>().noalias() += w * row.q.head<6>() * row.val.transpose();
            } else {
              N.noalias() += w * row.q * row.q.transpose();
              R.noalias() += w * row.q * row.val.transpose();
            }
          }
          if (!(N(0, 0) > 0.0)) return false;
          C.setZero();
          order = std::min(max_order, 3);
          for (; order >= 0; --order) {
            const int nc = detail::jetCoeffCount(order);  // order in [0, 3] here
            if (count < 2 * nc) continue;
            const MatN Nn = N.topLeftCorner(nc, nc);
            const Eigen::LDLT<MatN> ldlt(Nn);
            if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-8)) continue;
            C.topRows(nc) = ldlt.solve(R.topRows(nc));
            break;
          }
          if (order < 0) C.row(0) = R.row(0) / N(0, 0);
          return true;
        };
        if (!solve(cnt, level_order)) {
          if (stepping) {
            S2 = Ssel;
            done = true;
          }
          break;
        }
        S2 << C(0, 0), C(0, 1), C(0, 1), C(0, 2);
        if (order >= 2 && prm.smoothing_debias > 0.0 && fit_radius) {
          // A quadratic height fit over a disc of radius r reads the shape operator plus
          // r^2 / 16 times its Laplacian (the quartic terms of the height projected on the
          // quadratic ones); the regression's second-order terms estimate that Laplacian.
          Eigen::Vector3d lap = 2.0 * (C.row(3) + C.row(5)).transpose() / h2L;
          if (prm.smoothing_debias_gate > 0.0) {
            // Shrunk by L^2 / (L^2 + gate^2 var): var = a^T N^-1 a, the Laplacian's variance if the
            // fits' errors were independent with the variances the weights assume (they are
            // correlated: the gate absorbs that factor), so a Laplacian that is noise (the sphere's)
            // corrects little.
            double var;
            if (order == 2) {
              Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
              a[3] = a[5] = 2.0 / h2L;
              const Eigen::Matrix<double, 6, 6> N6 = N.topLeftCorner<6, 6>();
              var = a.dot(N6.ldlt().solve(a));
            } else {  // the cubic terms are in the normal matrix
              Eigen::Matrix<double, 10, 1> a = Eigen::Matrix<double, 10, 1>::Zero();
              a[3] = a[5] = 2.0 / h2L;
              var = a.dot(N.ldlt().solve(a));
            }
            const double g2 = prm.smoothing_debias_gate * prm.smoothing_debias_gate * std::max(var, 0.0);
            for (int c = 0; c < 3; ++c) lap[c] *= lap[c] * lap[c] / (lap[c] * lap[c] + g2 + 1e-300);
          }
          const double r1 = (*fit_radius)[2 * i], r2 = (*fit_radius)[2 * i + 1];
          const double f1 = prm.smoothing_debias * r1 * r1 / 16.0, f2 = prm.smoothing_debias * r2 * r2 / 16.0;
          S2(0, 0) -= f1 * lap[0];
          S2(1, 1) -= f2 * lap[2];
          S2(0, 1) -= 0.5 * (f1 + f2) * lap[1];
          S2(1, 0) = S2(0, 1);
        }
        if (!S2.allFinite()) {
          if (wide && !reference) {  // the wide ring failed: the levels as without it
            wide = false;
            Lr = m_std;
            level_order = prm.smoothing_order;
            continue;
          }
          if (stepping) {  // the level below failed: the selected level whole
            S2 = Ssel;
            done = true;
          }
          break;
        }
        if (!shrinking) {
          done = true;
          break;
        }
        if (reference) {
          Sref = S2;
          double ws = 0.0, wg = 0.0;
          for (const Row& row : rows)
            if (row.s > 0.0) {
              ws += row.g * row.s * row.s;
              wg += row.g;
            }
          sref = wg > 0.0 ? std::sqrt(ws / wg) : 0.0;
          reference = false;
          Lr = wide ? m : m_std;
          level_order = wide ? prm.smoothing_wide_order : prm.smoothing_order;
          continue;
        }
        if (stepping) {  // s_vv moved toward the level below the selected one
          Ssel(1, 1) += prm.smoothing_wide_step * (S2(1, 1) - Ssel(1, 1));
          S2 = Ssel;
          done = true;
          break;
        }
        const Eigen::Matrix2d dS = S2 - Sref;
        const bool pass = tangentTensorNorm(dS(0, 0), dS(0, 1), dS(1, 1)) <= prm.smoothing_shrink_sigmas * sref;
        if (wide) {
          wide = false;
          wide_pass = pass;
          Swide = S2;
          Lr = m_std;
          level_order = prm.smoothing_order;
          continue;
        }
        if (pass && wide_pass) {
          // s_vv (and s_uu, s_uv: JetParams::smoothing_wide_all_components) pulled toward the
          // wide ring's by d t / (t + d^2), d their difference, t = smoothing_wide_sigmas^2 x this
          // level's variance of its centre value (sandwich, the fits independent with variance
          // s^2 / 2 per component).
          // order -1 (solve fell back to the weighted mean) reads the whole 10 x 10 block.
          const int nc = order >= 0 ? detail::jetCoeffCount(order) : 10;
          MatN B = MatN::Zero(nc, nc);
          for (const Row& row : rows) B.noalias() += (0.5 * row.w * row.w * row.s * row.s) * row.q.head(nc) * row.q.head(nc).transpose();
          VecN e0 = VecN::Zero(nc);
          e0[0] = 1.0;
          const MatN Nn = N.topLeftCorner(nc, nc);
          const VecN z = Nn.ldlt().solve(e0);
          const double t = prm.smoothing_wide_sigmas * prm.smoothing_wide_sigmas * z.dot(B * z);
          if (std::isfinite(t) && t > 0.0) {
            auto pull = [&](int r, int c) {
              const double d = Swide(r, c) - S2(r, c);
              S2(r, c) += d * t / (t + d * d);
            };
            pull(1, 1);
            if (prm.smoothing_wide_all_components) {
              pull(0, 0);
              pull(0, 1);
              S2(1, 0) = S2(0, 1);
            }
          }
          done = true;
          break;
        }
        if (pass) {
          if (prm.smoothing_wide_step > 0.0 && Lr == m_std && Mw > M && m > m_std && Lr / 2 > prm.smoothing_shrink_min) {
            // The wide ring failed its test and the top level passed (the field varies over the
            // wide ring, not over this one): s_vv moves smoothing_wide_step of the way to the next
            // level's. Not below a lower level: there the ring meets a feature, and s_vv from
            // fewer fits broke crest lines (README demo 19 lines instead of 16).
            Ssel = S2;
            stepping = true;
            Lr /= 2;
            continue;
          }
          done = true;
          break;
        }
        Lr /= 2;
        if (Lr <= prm.smoothing_shrink_min) {  // none agrees: the reference
          S2 = Sref;
          done = true;
          break;
        }
      }
      if (!done) continue;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S2);
      Eigen::Vector3d tm = (es.eigenvectors()(0, 1) * u + es.eigenvectors()(1, 1) * v).normalized();
      if (!tm.allFinite()) continue;
      if (tm.dot(u) < 0.0) tm = -tm;  // keep the orientation e was taken in
      field.k_min[i] = static_cast<float>(es.eigenvalues()[0]);
      field.k_max[i] = static_cast<float>(es.eigenvalues()[1]);
      field.t_max.col(i) = tm.cast<float>();
      field.t_min.col(i) = np.cross(tm).cast<float>();
    }
  }
}

// Runs body(fitter, i) for every point in chunks, reporting progress between chunks.
// Points are visited in `order` (a Morton order): on a randomly ordered cloud consecutive
// points then share their ring neighbourhoods in cache, where the input order makes every
// neighbour row and coordinate a cache miss. Each point's result depends on that point only,
// so the order changes no bits.
template <typename Body>
void forEachPoint(const Eigen::Matrix3Xf& pts, const Eigen::Matrix3Xf& normals, const NeighborGraph& graph,
                  const NeighborGraph* near, int threads,
                  const std::vector<int>& order, const ProgressCallback& progress, double f0, double f1,
                  Body&& body) {
  const int n = static_cast<int>(order.size());  // the points visited (all, or a subset's)
  const int nt = detail::resolveThreads(threads);
  const int chunk = 1024;
  const int nchunks = (n + chunk - 1) / chunk;
  const int step = std::max(1, nchunks / 50);
  // One fitter per thread for the whole pass, not per progress step: its ring stamps are an
  // n-sized array, so building it 50 times per thread cost O(50 n) for nothing. A fitter's
  // result for a point does not depend on what it fitted before (every buffer entry read is
  // written first), so this changes no bits.
  std::vector<std::unique_ptr<PointFitter>> fitters(nt);
  // One parallel region for the whole pass: a barrier per progress step made every thread wait
  // for the slowest one 50 times, which on a loaded machine (a descheduled thread) cost more
  // than the second thread gained. Progress is reported by the calling thread (thread 0 of the
  // team) as chunks complete.
  std::atomic<int> done_chunks{0};
  int reported = 0;
#pragma omp parallel num_threads(nt)
  {
    std::unique_ptr<PointFitter>& slot = fitters[omp_get_thread_num()];
    if (!slot) slot = std::make_unique<PointFitter>(pts, normals, graph, near);
    PointFitter& fitter = *slot;
#pragma omp for schedule(dynamic, 1) nowait
    for (int c = 0; c < nchunks; ++c) {
      const int i1 = std::min(n, (c + 1) * chunk);
      for (int pos = c * chunk; pos < i1; ++pos) body(fitter, order[pos]);
      const int d = ++done_chunks;
      if (progress && omp_get_thread_num() == 0 && d - reported >= step && d < nchunks) {
        reported = d;
        progress("curvature", f0 + (f1 - f0) * double(d) / double(nchunks));
      }
    }
  }
  if (progress) progress("curvature", f1);
}

}  // namespace

CurvatureField estimateJetCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normal_guess, const JetParams& params, int threads,
                                    const ProgressCallback& progress, const NeighborGraph* jet_graph,
                                    const std::vector<int>* only) {
  params.validate();
  const int n = static_cast<int>(points.cols());
  if (graph.size() != n) throw std::invalid_argument("estimateJetCurvature: graph size does not match the points");
  if (jet_graph && jet_graph->size() != n)
    throw std::invalid_argument("estimateJetCurvature: jet_graph size does not match the points");
  if (normal_guess.cols() != n)
    throw std::invalid_argument("estimateJetCurvature: normal_guess size does not match the points");
  // Allocated, not filled: the first pass visits every point once (order is a permutation of
  // 0..n-1) and writes every entry of it (storeFit or invalidate; eta and spacing on both
  // branches). CurvatureField::resize's NaN fill (~64 MB at 1M points) ran in one thread and
  // took every page fault there; now the pass's threads touch the pages first, in parallel.
  CurvatureField field;
  // `only`: the refits read the first jets of each point's graph neighbours, so the first pass
  // fits those too (mark 1) and they are invalidated again at the end; the rest stays NaN.
  // The shape-operator smoothing (JetParams::smoothing_neighbors) reads the refits of each
  // point's first smoothing_neighbors graph neighbours: those are refitted too (mark 2) and,
  // like the mark-1 points, invalidated at the end (in_only: the points asked for).
  std::vector<char> mark, in_only;
  if (only) {
    field.resize(n);
    mark.assign(n, 0);
    in_only.assign(n, 0);
    for (const int i : *only) {
      if (i < 0 || i >= n) throw std::invalid_argument("estimateJetCurvature: `only` indexes a missing point");
      mark[i] = 2;
      in_only[i] = 1;
    }
    if (params.adaptive_scale && params.smoothing_neighbors > 0) {
      RingGatherer gather(n);  // the neighbours smoothShapeOperators gathers
      for (const int i : *only)
        if (points.col(i).allFinite())
          for (const int j : gather.gather(points, graph, i, std::max(params.smoothing_neighbors, params.smoothing_wide_neighbors), 8)) mark[j] = 2;
    }
    if (params.adaptive_scale)
      for (int i = 0; i < n; ++i)
        if (mark[i] == 2)
          for (const int* j = graph.begin(i); j != graph.end(i); ++j) mark[*j] = std::max<char>(mark[*j], 1);
  } else {
    detail::allocateField(field, n);
  }
  auto finish = [&]() -> CurvatureField {
    for (std::size_t i = 0; i < mark.size(); ++i)
      if (mark[i] != 0 && !in_only[i]) field.invalidate(static_cast<int>(i), EstimateQuality::FitFailed);
    return std::move(field);
  };
  if (progress) progress("curvature", 0.0);
  // Stage 1: a robust jet of the requested degree per point on its jet_neighbors nearest samples.
  // Its residual, in units of the local sample spacing, says how noisy the neighbourhood is.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::unique_ptr<float[]> eta(new float[n]);      // NaN where the first jet failed
  std::unique_ptr<float[]> spacing(new float[n]);  // written by the first pass like the field
  // The graph's visit order when it has one (computeCurvature's graph: the Morton order it
  // searched in), else computed here: any order gives the same bits, only the speed differs.
  const std::vector<int> own_order = graph.visit_order.size() == std::size_t(n) ? std::vector<int>() : mortonOrder(points);
  const std::vector<int>& all_order = own_order.empty() ? graph.visit_order : own_order;
  std::vector<int> first_order, refit_order;  // `only`: the visit order cut to the marked points
  for (std::size_t t = 0; t < mark.size(); ++t) {
    const int i = all_order[t];
    if (mark[i]) first_order.push_back(i);
    if (mark[i] == 2) refit_order.push_back(i);
  }
  const std::vector<int>& order = only ? first_order : all_order;
  const double f1 = params.adaptive_scale ? 0.5 : 1.0;
  forEachPoint(points, normal_guess, graph, jet_graph, threads, order, progress, 0.0, f1, [&](PointFitter& f, int i) {
    const EstimateQuality q = f.load(i, params.jet_neighbors, params);
    if (q != EstimateQuality::Ok) {
      field.invalidate(i, q);
      spacing[i] = eta[i] = nan;
      return;
    }
    const JetCore jc = f.fitPrefix(f.samples, params, false);
    storeFit(field, i, jc);
    if (jc.quality == EstimateQuality::Ok) {
      // Spacing of `samples` points spread over a disc of radius h.
      const double sp = jc.h * std::sqrt(M_PI / f.samples);
      spacing[i] = static_cast<float>(sp);
      eta[i] = static_cast<float>(jc.fit.scale * jc.h / sp);
    } else {
      spacing[i] = eta[i] = nan;
    }
  });
  if (!params.adaptive_scale) return finish();
  // Which refit: Auto reads the cloud's noise from the first jets (the residual-based switch of
  // the focal and tensor estimators).
  JetParams prm = params;
  bool curv = params.curvature_scale || params.noisy_scale == JetParams::NoisyScale::Curvature;
  const double cloud_noise = detail::medianNoiseRatio(field.residual, graph.meanSpacing());
  const bool noisy_cloud = cloud_noise > params.auto_noise_threshold;
  if (!curv && params.noisy_scale == JetParams::NoisyScale::Auto) curv = noisy_cloud;
  prm.curvature_scale = curv;
  // A noisy cloud is noisy everywhere: refit every point whose residual shows noise at all (the
  // first degree-4 jet on 26 samples amplifies even sigma = 0.005 x spacing into k errors of
  // 0.1-0.2), not only those above noise_threshold.
  const double point_threshold = curv || noisy_cloud ? params.curvature_noise_threshold : params.noise_threshold;
  // Stage 2: where the residual shows noise, the jet is refitted on a larger neighbourhood.
  // Default: K from the noise level alone (the curvature noise of a fit of radius r falls like
  // sigma * spacing / r^3) with a lower degree (less variance for the same radius); e, which is
  // a derivative more, gets the largest one. curvature_scale: k and t at degree scale_degree on
  // a per-point K that shrinks with the curvature (JetParams::scale_neighbors), with the
  // osculating-circle correction; e on extremality_factor x as many.
  // Refits overwrite the first jets in place: pass 2 reads field only at the point it writes
  // (the neighbourhood medians read eta / spacing), so no copy of the field is needed.
  CurvatureField& out = field;
  // JetParams::smoothing_debias: the radius of the fit each principal curvature comes from.
  const bool smooth = curv && prm.smoothing_neighbors > 0 && cloud_noise > prm.smoothing_noise_threshold;
  std::vector<float> fit_radius(smooth && prm.smoothing_debias > 0.0 ? 2 * std::size_t(n) : 0, 0.0f);
  // JetParams::refit_outlier_cut: points their own refit rejects (invalidated after the smoothing).
  std::vector<char> rejected(smooth && prm.refit_outlier_cut > 0.0 ? std::size_t(n) : 0, 0);
  forEachPoint(points, normal_guess, graph, nullptr, threads, only ? refit_order : order, progress, f1, 1.0,
               [&](PointFitter& f, int i) {
    if (!field.valid(i)) return;
    // Local noise level and spacing: medians over the point and its graph neighbours (an
    // outlier's own residual should not decide for its neighbourhood, nor one lucky fit).
    float vals[64], sps[64];
    int m = 0, ms = 0;
    if (std::isfinite(eta[i])) vals[m++] = eta[i];
    if (std::isfinite(spacing[i])) sps[ms++] = spacing[i];
    for (const int* j = graph.begin(i); j != graph.end(i) && m < 64; ++j) {
      if (std::isfinite(eta[*j])) vals[m++] = eta[*j];
      if (std::isfinite(spacing[*j])) sps[ms++] = spacing[*j];
    }
    if (m == 0 || ms == 0) return;
    // The median (rank m / 2) is above the threshold iff at least m - m / 2 values are: on a
    // clean cloud almost no point gets that far, so most skip the selection.
    int above = 0;
    for (int t = 0; t < m; ++t) above += vals[t] > point_threshold;
    if (above < m - m / 2) return;
    std::nth_element(vals, vals + m / 2, vals + m);
    const double noise = vals[m / 2];
    if (noise <= point_threshold) return;
    if (!curv) {
      const double grow = std::pow(noise / prm.noise_threshold, prm.noise_exponent);
      const int K = std::min(prm.max_neighbors,
                             std::max(prm.jet_neighbors, static_cast<int>(std::lround(prm.noisy_neighbors * grow))));
      const int Ke = std::min(prm.max_neighbors, 2 * K);
      if (f.load(i, std::max(K, Ke), prm) != EstimateQuality::Ok) return;
      JetParams pk = params;
      pk.degree = std::min(prm.degree, prm.noisy_degree);
      const JetCore jk = f.fitPrefix(K + 1, pk, false);
      if (jk.quality != EstimateQuality::Ok) return;
      storeFit(out, i, jk);
      if (Ke > K) {
        const JetCore je = f.fitPrefix(Ke + 1, pk, false);
        if (je.quality == EstimateQuality::Ok && je.degree >= 3) {
          out.e_max[i] = static_cast<float>(detail::extremalityAlong(je, out.t_max.col(i).cast<double>()));
          out.e_min[i] = static_cast<float>(detail::extremalityAlong(je, out.t_min.col(i).cast<double>()));
        }
      }
      return;
    }
    std::nth_element(sps, sps + ms / 2, sps + ms);
    const double sp = sps[ms / 2];
    // Every fit below: the guess's frame stopped after 2 solves (JetWorkspace::first_frame_iterations).
    f.ws.first_frame_iterations = 2;
    f.ws.stop_sigma = detail::kRefitStopSigma;  // and stopped on the coefficients they read
    const bool directional = prm.extremality_anisotropy != 1.0;
    const int load = std::max({prm.scale_max_neighbors, directional ? prm.extremality_max_neighbors : 0,
                               prm.quartic_neighbors});
    if (f.load(i, load, prm) != EstimateQuality::Ok) return;
    const int avail = std::min(f.samples - 1, prm.scale_max_neighbors);
    JetParams pk = params;
    pk.degree = std::min(prm.degree, prm.scale_degree);
    const detail::JetCore pilot = f.fitPrefix(std::min(prm.pilot_neighbors, avail) + 1, pk, false);
    if (pilot.quality != EstimateQuality::Ok) return;
    const Eigen::Vector2d pk2 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(pilot.monge.W).eigenvalues().cwiseAbs();
    const double kap_major = pk2.maxCoeff();
    const double kap_minor = std::max(pk2.minCoeff(), prm.minor_curvature_floor * kap_major);
    const double noise_factor = std::pow(noise / prm.scale_noise_ref, prm.scale_noise_exponent);
    auto samplesFor = [&](double kappa) {
      const double ks = std::max(kappa * sp, 1e-3) / 0.05;
      const double K = prm.scale_neighbors * noise_factor * std::pow(ks, -prm.scale_curvature_exponent);
      return std::clamp(static_cast<int>(std::lround(K)), std::min(prm.jet_neighbors, avail), avail);
    };
    const int K1 = samplesFor(kap_major), K2 = samplesFor(kap_minor);
    const int n1 = std::min(K1 + 1, f.samples);
    detail::JetCore jk = circleCorrected(f.ws, f.z0, n1, f.p, f.fitPrefix(n1, pk, false), pk);
    if (jk.quality != EstimateQuality::Ok) return;
    storeFit(out, i, jk);
    // p lies at the frame's origin: the fitted height there, c_0 (scaled units), is p's own
    // residual against its refit.
    if (!rejected.empty() && std::abs(jk.fit.c[0]) > prm.refit_outlier_cut * jk.fit.scale) rejected[i] = 1;
    const Eigen::Vector3d t_max = out.t_max.col(i).cast<double>(), t_min = out.t_min.col(i).cast<double>();
    int na[2] = {n1, n1};  // samples of the fit each principal curvature comes from
    if (K2 > K1) {
      // The smaller |k| from the wider fit, along the first fit's direction, kept in order.
      const int n2 = std::min(K2 + 1, f.samples);
      const detail::JetCore j2 = circleCorrected(f.ws, f.z0, n2, f.p, f.fitPrefix(n2, pk, false), pk);
      if (j2.quality == EstimateQuality::Ok) {
        if (std::abs(out.k_min[i]) <= std::abs(out.k_max[i])) {
          const double k = normalCurvatureAlong(j2, t_min);
          if (std::isfinite(k)) {
            out.k_min[i] = static_cast<float>(std::min<double>(k, out.k_max[i]));
            out.sigma_k_min[i] = static_cast<float>(detail::curvatureSigmaAlong(j2, t_min));
            na[1] = n2;
          }
        } else {
          const double k = normalCurvatureAlong(j2, t_max);
          if (std::isfinite(k)) {
            out.k_max[i] = static_cast<float>(std::max<double>(k, out.k_min[i]));
            out.sigma_k_max[i] = static_cast<float>(detail::curvatureSigmaAlong(j2, t_max));
            na[0] = n2;
          }
        }
      }
    }
    if (prm.bias_kappa_radius > 0 && cloud_noise <= prm.bias_noise_threshold) {
      // The quartic's radius: bias_kappa_radius / kappa (samples of a disc of that radius).
      const double r = prm.bias_kappa_radius / (std::max(kap_major, 1e-12) * sp);
      const int nq = static_cast<int>(std::min<double>(avail, std::floor(M_PI * r * r))) + 1;
      biasCorrect(f, out, i, na, nq, t_max, t_min, params, pk);
    }
    // The k_min blend only on smoothed clouds (clean and low-noise clouds keep their bits) and
    // where the refit's neighbourhood spans a small arc (max |k| r <= quartic_blend_wrap).
    double blend_min = -1.0;
    const bool blend_ok = smooth && std::max(std::abs(out.k_max[i]), std::abs(out.k_min[i])) * f.ws.d.col(na[1] - 1).norm() <=
                                        prm.quartic_blend_wrap;
    const int replaced = prm.quartic_neighbors > 0
                             ? quarticCheck(f, out, i, K1, t_max, t_min, params, blend_ok ? jk.fit.scale * jk.h : 0.0, &blend_min)
                             : 0;
    // JetParams::quartic_debias_max / _min: where the quartic check replaced a component, the
    // smoothing's de-biasing still reads that share of the refit's r^2 (none past
    // quartic_debias_wrap: |k| r too large for the r^2 series).
    if (!fit_radius.empty())
      for (int a = 0; a < 2; ++a) {
        const double r = f.ws.d.col(na[a] - 1).norm();
        // The share of r^2 a quartic-check value of component a keeps.
        const double quartic_share = std::abs(a ? out.k_min[i] : out.k_max[i]) * r <= prm.quartic_debias_wrap
                                         ? (a ? prm.quartic_debias_min : prm.quartic_debias_max)
                                         : 0.0;
        double share = 1.0;
        if (replaced & (1 << a))
          share = quartic_share;
        else if (a == 1 && blend_min >= 0.0)  // blended: the quartic's part at its share
          share = 1.0 - blend_min * (1.0 - quartic_share);
        fit_radius[2 * i + a] = static_cast<float>(r * std::sqrt(share));
      }
    // e along the stored directions from degree-3 fits on wider neighbourhoods: e_min (and
    // e_max if not directional) on the extremality_factor x K1 nearest, e_max on as many samples
    // in an ellipse elongated along t_max (JetParams::extremality_anisotropy).
    out.e_max[i] = out.e_min[i] = std::numeric_limits<float>::quiet_NaN();
    const int ne = std::min(prm.extremality_factor * K1 + 1, avail + 1);
    JetParams pe = params;
    pe.degree = std::min(prm.degree, 3);
    const detail::JetCore je = f.fitPrefix(ne, pe, false);
    if (je.quality == EstimateQuality::Ok && je.degree >= 3) {
      out.e_max[i] = static_cast<float>(detail::extremalityAlong(je, t_max));
      out.e_min[i] = static_cast<float>(detail::extremalityAlong(je, t_min));
    }
    if (directional) {  // where this fit fails, e_max stays the isotropic fit's
      const detail::JetCore jd = f.fitDirectional(t_max, out.normal.col(i).cast<double>(), prm.extremality_anisotropy,
                                                  prm.extremality_factor * K1, pe);
      if (jd.quality == EstimateQuality::Ok && jd.degree >= 3)
        out.e_max[i] = static_cast<float>(detail::extremalityAlong(jd, t_max));
    }
  });
  if (smooth)
    smoothShapeOperators(points, graph, field, prm, fit_radius.empty() ? nullptr : &fit_radius, threads,
                         only ? &in_only : nullptr);
  // After the smoothing, which reads the rejected points' fits like any other (their fits are
  // of the surface around them; only their position is off it).
  for (std::size_t i = 0; i < rejected.size(); ++i)
    if (rejected[i]) field.invalidate(static_cast<int>(i), EstimateQuality::Outlier);
  return finish();
}


}  // namespace crest
