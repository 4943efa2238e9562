#include <crest/tensor_curvature.h>

#include <crest/focal_curvature.h>  // pointwiseNormals

#include "detail/focal_kernels.h"
#include "detail/relabel.h"

#include <algorithm>
#include <functional>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

void TensorParams::validate() const {
  if (normal_degree < 2 || normal_degree > 4) throw std::invalid_argument("TensorParams.normal_degree must be 2, 3 or 4");
  if (tensor_neighbors < 0) throw std::invalid_argument("TensorParams.tensor_neighbors must be >= 0");
  if (derivative_neighbors < 0) throw std::invalid_argument("TensorParams.derivative_neighbors must be >= 0");
  if (!(noise_threshold >= 0.0) || !std::isfinite(noise_threshold))
    throw std::invalid_argument("TensorParams.noise_threshold must be finite and >= 0");
  if (noisy_neighbors < 1) throw std::invalid_argument("TensorParams.noisy_neighbors must be >= 1");
  if (!(weight_sigma >= 0.0) || !std::isfinite(weight_sigma))
    throw std::invalid_argument("TensorParams.weight_sigma must be finite and >= 0");
}

namespace {

// Minimal rotation taking unit a to unit b (Rodrigues; a = -b never happens here because
// neighbours with obtuse normals are skipped).
Eigen::Matrix3d minimalRotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d v = a.cross(b);
  const double c = a.dot(b);
  Eigen::Matrix3d vx;
  vx << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return Eigen::Matrix3d::Identity() + vx + vx * vx / (1.0 + c);
}

double pairWeight(double d2, double r2, double sigma) {
  return sigma > 0.0 && r2 > 0.0 ? std::exp(-d2 / (sigma * sigma * r2)) : 1.0;
}

// Farthest of the first `count` neighbours (graph lists are sorted by distance).
double farthestSq(const NeighborGraph& g, int i, int count) {
  return count > 0 ? g.sqDistBegin(i)[count - 1] : 0.0;
}

}  // namespace

namespace {

// The estimator on a problem whose labels are the visit order. `knn(k)` builds a k-NN graph in
// those labels (on the points at their original labels, then relabelled: the same lists, ties
// included, as before relabelling); `mean_spacing` is the original graph's.
CurvatureField tensorCurvature(const Eigen::Matrix3Xf& input_points, const NeighborGraph& graph,
                               const Eigen::Matrix3Xf& normal_guess, const TensorParams& params, int nt,
                               double mean_spacing, const std::function<NeighborGraph(int)>& knn,
                               const ProgressCallback& progress) {
  const int n = graph.size();
  const Eigen::Matrix3Xf& points = input_points;
  Eigen::VectorXf residual;
  Eigen::Matrix3Xf normals = params.refine_normals
                                 ? pointwiseNormals(points, graph, normal_guess, params.normal_degree, nt, &residual)
                                 : normal_guess;
  // Noise adaptation: a wider graph for everything when the fits' residuals say the cloud is
  // noisy (the finite differences below divide normal noise by the spacing).
  NeighborGraph noisy_graph;
  const NeighborGraph* g1 = &graph;
  int derivative_neighbors = params.derivative_neighbors;
  if (params.refine_normals && params.noise_threshold > 0.0) {
    if (detail::medianNoiseRatio(residual, mean_spacing) > params.noise_threshold) {
      noisy_graph = knn(params.noisy_neighbors);
      g1 = &noisy_graph;
      normals = pointwiseNormals(points, noisy_graph, normal_guess, params.normal_degree, nt);
      derivative_neighbors = std::max(derivative_neighbors, params.noisy_neighbors);
    }
  }
  const NeighborGraph& tgraph = *g1;
  if (progress) progress("curvature", 0.4);

  // Stage 1: II per point, stored as the ambient tensor T = E II E^T (E = [e1 e2]) so that
  // stage 2 can carry it into any neighbour's frame.
  std::vector<Eigen::Matrix3d> tensor(n, Eigen::Matrix3d::Zero());
  std::vector<char> ok(n, 0);
  CurvatureField out;
  out.resize(n, EstimateQuality::FitFailed);
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (int i = 0; i < n; ++i) {
    if (!points.col(i).allFinite()) {
      out.invalidate(i, EstimateQuality::NonFinitePoint);
      continue;
    }
    const Eigen::Vector3d np = normals.col(i).cast<double>();
    if (!np.allFinite()) {
      out.invalidate(i, EstimateQuality::NoNormal);
      continue;
    }
    Eigen::Vector3d e1, e2;
    detail::tangentBasis(np, e1, e2);
    const Eigen::Vector3d p = points.col(i).cast<double>();
    const int deg = params.tensor_neighbors > 0 ? std::min(params.tensor_neighbors, tgraph.degree(i)) : tgraph.degree(i);
    const double r2 = farthestSq(tgraph, i, deg);
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    double bb = 0.0;
    int used = 0;
    const int* nb = tgraph.begin(i);
    const float* d2 = tgraph.sqDistBegin(i);
    for (int a = 0; a < deg; ++a) {
      const Eigen::Vector3d nq = normals.col(nb[a]).cast<double>();
      if (!nq.allFinite() || nq.dot(np) <= 0.0) continue;  // other side of a thin sheet
      const Eigen::Vector3d d = points.col(nb[a]).cast<double>() - p;
      const double u = d.dot(e1), v = d.dot(e2);
      const double du = nq.dot(e1), dv = nq.dot(e2);  // (n_q - n_p) . e, n_p . e = 0
      const double w = pairWeight(d2[a], r2, params.weight_sigma);
      // rows [u v 0] . (e f g) = du and [0 u v] . (e f g) = dv
      ata(0, 0) += w * u * u;
      ata(0, 1) += w * u * v;
      ata(1, 1) += w * (u * u + v * v);
      ata(1, 2) += w * u * v;
      ata(2, 2) += w * v * v;
      atb += w * Eigen::Vector3d(u * du, v * du + u * dv, v * dv);
      bb += w * (du * du + dv * dv);
      ++used;
    }
    ata(1, 0) = ata(0, 1);
    ata(2, 1) = ata(1, 2);
    if (used < 3) {
      out.invalidate(i, EstimateQuality::TooFewNeighbors);
      continue;
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
    const Eigen::Vector3d ev = ata.selfadjointView<Eigen::Upper>().eigenvalues();
    if (ldlt.info() != Eigen::Success || !(ev.minCoeff() > 1e-6 * ev.maxCoeff())) {
      out.invalidate(i, EstimateQuality::IllConditioned);
      continue;
    }
    const Eigen::Vector3d efg = ldlt.solve(atb);
    Eigen::Matrix2d ii;
    ii << efg[0], efg[1], efg[1], efg[2];
    Eigen::Matrix<double, 3, 2> basis;
    basis << e1, e2;
    tensor[i] = basis * ii * basis.transpose();
    // sum |b - A x|^2 = b.b - x . A^T b for the least-squares x.
    out.residual[i] = static_cast<float>(std::sqrt(std::max(0.0, bb - efg.dot(atb)) / used));
    ok[i] = efg.allFinite();
    if (!ok[i]) out.invalidate(i, EstimateQuality::FitFailed);
  }
  if (progress) progress("curvature", 0.7);

  // Stage 2: the derivative tensor from differences of the fitted tensors.
  NeighborGraph wide;
  const NeighborGraph* dg = &tgraph;
  int max_degree = 0;
  for (int i = 0; i < n; ++i) max_degree = std::max(max_degree, tgraph.degree(i));
  if (derivative_neighbors > max_degree) {
    wide = knn(derivative_neighbors);
    dg = &wide;
  }
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (int i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    const Eigen::Vector3d np = normals.col(i).cast<double>();
    Eigen::Vector3d e1, e2;
    detail::tangentBasis(np, e1, e2);
    Eigen::Matrix<double, 3, 2> basis;
    basis << e1, e2;
    const Eigen::Matrix2d iip = basis.transpose() * tensor[i] * basis;
    const Eigen::Vector3d p = points.col(i).cast<double>();
    const int deg = derivative_neighbors > 0 ? std::min(derivative_neighbors, dg->degree(i)) : dg->degree(i);
    const double r2 = farthestSq(*dg, i, deg);
    Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
    Eigen::Vector4d atb = Eigen::Vector4d::Zero();
    int used = 0;
    const int* nb = dg->begin(i);
    const float* d2 = dg->sqDistBegin(i);
    for (int a = 0; a < deg; ++a) {
      const int j = nb[a];
      if (!ok[j]) continue;
      const Eigen::Vector3d nq = normals.col(j).cast<double>();
      if (nq.dot(np) <= 0.0) continue;
      const Eigen::Matrix3d r = minimalRotation(nq, np);
      const Eigen::Matrix2d iiq = basis.transpose() * (r * tensor[j] * r.transpose()) * basis;
      const Eigen::Matrix2d dii = iiq - iip;
      const Eigen::Vector3d d = points.col(j).cast<double>() - p;
      const double u = d.dot(e1), v = d.dot(e2);
      const double w = pairWeight(d2[a], r2, params.weight_sigma);
      // rows: uu [u v 0 0], uv [0 u v 0] (twice: the Frobenius norm counts it twice), vv [0 0 u v]
      ata(0, 0) += w * u * u;
      ata(0, 1) += w * u * v;
      ata(1, 1) += w * (v * v + 2 * u * u);
      ata(1, 2) += w * 2 * u * v;
      ata(2, 2) += w * (2 * v * v + u * u);
      ata(2, 3) += w * u * v;
      ata(3, 3) += w * v * v;
      atb += w * Eigen::Vector4d(u * dii(0, 0), v * dii(0, 0) + 2 * u * dii(0, 1), 2 * v * dii(0, 1) + u * dii(1, 1),
                                 v * dii(1, 1));
      ++used;
    }
    if (used < 4) {
      out.invalidate(i, EstimateQuality::TooFewNeighbors);
      continue;
    }
    const Eigen::Matrix4d sym = ata.selfadjointView<Eigen::Upper>();
    const Eigen::Vector4d ev = sym.selfadjointView<Eigen::Upper>().eigenvalues();
    if (!(ev.minCoeff() > 1e-6 * ev.maxCoeff())) {
      out.invalidate(i, EstimateQuality::IllConditioned);
      continue;
    }
    const Eigen::Vector4d abcd = sym.ldlt().solve(atb);
    double kmax, kmin;
    const double theta = detail::eigenAngle2(iip(0, 0), iip(0, 1), iip(1, 1), &kmax, &kmin);
    const double c = std::cos(theta), s = std::sin(theta);
    auto cubic = [&](double x, double y) {
      return abcd[0] * x * x * x + 3 * abcd[1] * x * x * y + 3 * abcd[2] * x * y * y + abcd[3] * y * y * y;
    };
    const Eigen::Vector3d tmax = c * e1 + s * e2, tmin = -s * e1 + c * e2;  // tmax x tmin = n
    out.normal.col(i) = np.cast<float>();
    out.t_max.col(i) = tmax.cast<float>();
    out.t_min.col(i) = tmin.cast<float>();
    out.k_max[i] = static_cast<float>(kmax);
    out.k_min[i] = static_cast<float>(kmin);
    out.e_max[i] = static_cast<float>(cubic(c, s));
    out.e_min[i] = static_cast<float>(cubic(-s, c));
    out.quality[i] = static_cast<std::uint8_t>(EstimateQuality::Ok);
    if (!abcd.allFinite() || !std::isfinite(kmax) || !std::isfinite(kmin)) out.invalidate(i, EstimateQuality::FitFailed);
  }
  return out;
}

}  // namespace

CurvatureField estimateTensorCurvature(const Eigen::Matrix3Xf& input_points, const NeighborGraph& graph,
                                       const Eigen::Matrix3Xf& normal_guess, const TensorParams& params, int threads,
                                       const ProgressCallback& progress) {
  params.validate();
  const int n = graph.size();
  if (input_points.cols() != n || normal_guess.cols() != n)
    throw std::invalid_argument("estimateTensorCurvature: points, graph and normals differ in size");
  const int nt = detail::resolveThreads(threads);
  if (progress) progress("curvature", 0.0);
  // Run on the problem relabelled in the graph's visit order (neighbour reads of consecutive
  // points at nearby addresses, see relabel.h); same numbers to the bit.
  const detail::VisitOrder vo = detail::visitOrder(graph);
  auto knn = [&](int k) {
    return detail::relabelGraph(buildNeighborGraph(input_points, NeighborhoodParams::knn(k), nt), vo, nt);
  };
  CurvatureField out;
  if (vo.identity) {
    out = tensorCurvature(input_points, graph, normal_guess, params, nt, graph.meanSpacing(), knn, progress);
  } else {
    const NeighborGraph relabelled = detail::relabelGraph(graph, vo, nt);
    out = detail::scatterField(tensorCurvature(detail::gatherColumns(input_points, vo), relabelled,
                                               detail::gatherColumns(normal_guess, vo), params, nt,
                                               graph.meanSpacing(), knn, progress),
                               vo);
  }
  if (progress) progress("curvature", 1.0);
  return out;
}

}  // namespace crest
