#include <crest/jet_fit.h>

#include "detail/jet_kernel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>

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

void JetParams::validate() const {
  if (degree < 2 || degree > 4) throw std::invalid_argument("JetParams.degree must be 2, 3 or 4");
  if (max_iterations < 0) throw std::invalid_argument("JetParams.max_iterations must be >= 0");
  if (!(tolerance > 0.0)) throw std::invalid_argument("JetParams.tolerance must be > 0");
  if (!(scale_floor >= 0.0)) throw std::invalid_argument("JetParams.scale_floor must be >= 0");
  if (min_neighbors < 1) throw std::invalid_argument("JetParams.min_neighbors must be >= 1");
  if (max_neighbors < min_neighbors) throw std::invalid_argument("JetParams.max_neighbors must be >= min_neighbors");
  if (!(ici_gamma > 0.0)) throw std::invalid_argument("JetParams.ici_gamma must be > 0");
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
  if (jc.quality == EstimateQuality::Ok) detail::principalFromMonge(jc.monge, out);
  return out;
}

// Sets up ws.d / ws.w from p and its neighbours (column j of nbr, j < count); returns the
// number of samples (p first).
int loadSamples(JetWorkspace& ws, const Eigen::Vector3d& p, const Eigen::Vector3f* normal_p, int count,
                const float* xyz, const float* normals, bool filter) {
  ws.d.resize(3, std::max<Eigen::Index>(ws.d.cols(), count + 1));
  ws.w.resize(std::max<Eigen::Index>(ws.w.size(), count + 1));
  int n = 0;
  ws.d.col(n).setZero();
  ws.w[n++] = 1.0;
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
    ws.w[n++] = w;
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

CurvatureField estimateJetCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normal_guess, const JetParams& params, int threads,
                                    const ProgressCallback& progress) {
  params.validate();
  const int n = static_cast<int>(points.cols());
  if (graph.size() != n) throw std::invalid_argument("estimateJetCurvature: graph size does not match the points");
  if (normal_guess.cols() != n) throw std::invalid_argument("estimateJetCurvature: normal_guess size does not match the points");
  CurvatureField field;
  field.resize(n, EstimateQuality::FitFailed);
  const int nt = threads > 0 ? threads : omp_get_max_threads();
  const int chunk = 4096;
  const int nchunks = (n + chunk - 1) / chunk;
  int done_chunks = 0;
  if (progress) progress("curvature", 0.0);
  for (int c0 = 0; c0 < nchunks; c0 += std::max(1, nchunks / 100)) {
    const int c1 = std::min(nchunks, c0 + std::max(1, nchunks / 100));
#pragma omp parallel num_threads(nt)
    {
      JetWorkspace ws;
      std::vector<float> xyz, nrm;
#pragma omp for schedule(dynamic, 1)
      for (int c = c0; c < c1; ++c) {
        const int i1 = std::min(n, (c + 1) * chunk);
        for (int i = c * chunk; i < i1; ++i) {
          if (!points.col(i).allFinite()) {
            field.invalidate(i, EstimateQuality::NonFinitePoint);
            continue;
          }
          const int deg = graph.degree(i);
          xyz.resize(3 * deg);
          nrm.resize(3 * deg);
          int k = 0;
          for (const int* j = graph.begin(i); j != graph.end(i); ++j, ++k) {
            for (int a = 0; a < 3; ++a) {
              xyz[3 * k + a] = points(a, *j);
              nrm[3 * k + a] = normal_guess(a, *j);
            }
          }
          const Eigen::Vector3f np = normal_guess.col(i);
          const Eigen::Vector3d pd = points.col(i).cast<double>();
          const int ns = loadSamples(ws, pd, &np, deg, xyz.data(), nrm.data(),
                                     params.adjacent_normal_filter && np.allFinite());
          Eigen::Vector3d n0 = np.cast<double>();
          if (!n0.allFinite() || n0.norm() < 1e-12) {
            if (ns < 3) {
              field.invalidate(i, EstimateQuality::TooFewNeighbors);
              continue;
            }
            n0 = pcaNormal(ws.d, ns);
          }
          n0.normalize();
          const JetCore jc = detail::fitJetCore(ws, ns, pd, n0, params, false);
          if (jc.quality != EstimateQuality::Ok) {
            field.invalidate(i, jc.quality);
            continue;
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
          field.quality[i] = static_cast<std::uint8_t>(EstimateQuality::Ok);
        }
      }
    }
    done_chunks = c1;
    if (progress) progress("curvature", double(done_chunks) / double(nchunks));
  }
  return field;
}

}  // namespace crest
