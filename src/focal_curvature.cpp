#include <crest/focal_curvature.h>

#include "detail/focal_kernels.h"
#include "detail/focal_laplacian.h"
#include "detail/relabel.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

void FocalParams::validate() const {
  laplacian.validate();
  if (lowpass_modes < 0) throw std::invalid_argument("FocalParams.lowpass_modes must be >= 0");
  if (!(noise_threshold >= 0.0) || !std::isfinite(noise_threshold))
    throw std::invalid_argument("FocalParams.noise_threshold must be finite and >= 0");
  if (!(noisy_kernel_width > 0.0) || !std::isfinite(noisy_kernel_width))
    throw std::invalid_argument("FocalParams.noisy_kernel_width must be a positive finite number");
  if (normal_degree < 2 || normal_degree > 4) throw std::invalid_argument("FocalParams.normal_degree must be 2, 3 or 4");
  if (jacobian_neighbors < 0) throw std::invalid_argument("FocalParams.jacobian_neighbors must be >= 0");
}

Eigen::Matrix3Xf pointwiseNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                  const Eigen::Matrix3Xf& normal_guess, int degree, int threads,
                                  Eigen::VectorXf* residual) {
  if (degree < 2 || degree > 4) throw std::invalid_argument("pointwiseNormals: degree must be 2, 3 or 4");
  Eigen::Matrix3Xf n = normal_guess;
  if (residual) residual->setConstant(graph.size(), std::numeric_limits<float>::quiet_NaN());
  const int nt = detail::resolveThreads(threads);
#pragma omp parallel for schedule(dynamic, 512) num_threads(nt)
  for (int pos = 0; pos < graph.size(); ++pos) {
    const int i = graph.visit(pos);
    const Eigen::Vector3d g = normal_guess.col(i).cast<double>();
    if (!points.col(i).allFinite() || !g.allFinite() || g.squaredNorm() == 0.0) continue;
    Eigen::Vector3d m;
    double res = 0.0;
    if (detail::jetNormal(points, points.col(i).cast<double>(), graph.begin(i), graph.degree(i), g.normalized(), degree, m,
                          &res)) {
      n.col(i) = m.cast<float>();
      if (residual) (*residual)[i] = static_cast<float>(res);
    }
  }
  return n;
}

namespace {

using detail::resolveThreads;

Eigen::Matrix3Xf neighbourAverage(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, int threads) {
  Eigen::Matrix3Xf out = points;
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int pos = 0; pos < graph.size(); ++pos) {
    const int i = graph.visit(pos);
    if (!points.col(i).allFinite() || graph.degree(i) == 0) continue;
    Eigen::Vector3d s = points.col(i).cast<double>();
    for (const int* j = graph.begin(i); j != graph.end(i); ++j) s += points.col(*j).cast<double>();
    out.col(i) = (s / (graph.degree(i) + 1)).cast<float>();
  }
  return out;
}

// Positions projected on the lowest `modes` eigenvectors of the Laplacian (M-orthogonal
// projection: x <- Phi Phi^T M x).
Eigen::Matrix3Xf spectralLowpass(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                 const Eigen::Matrix3Xf& normals, const LaplacianParams& lp, int modes) {
  const PointLaplacian L = buildPointLaplacian(points, laplacianGraph(points, graph, lp), normals, lp);
  const LaplacianSpectrum sp = smallestEigenpairs(L, std::min(modes, L.size() - 1));
  if (!sp.converged) return points;
  const Eigen::MatrixXd x = points.cast<double>().transpose();
  const Eigen::MatrixXd coeff = sp.eigenvectors.transpose() * (L.mass.asDiagonal() * x);
  return (sp.eigenvectors * coeff).transpose().cast<float>();
}

}  // namespace

CurvatureField estimateFocalCurvature(const Eigen::Matrix3Xf& original_points, const NeighborGraph& original_graph,
                                      const Eigen::Matrix3Xf& original_guess, const FocalParams& params, int threads,
                                      const ProgressCallback& progress) {
  params.validate();
  const int n = original_graph.size();
  if (original_points.cols() != n || original_guess.cols() != n)
    throw std::invalid_argument("estimateFocalCurvature: points, graph and normals differ in size");
  const int nt = resolveThreads(threads);
  LaplacianParams lp = params.laplacian;
  lp.threads = nt;

  if (progress) progress("curvature", 0.0);
  // Everything below runs on the problem relabelled in the graph's visit order (cache locality
  // of the neighbour reads, see relabel.h); the output is written back at the old labels.
  const detail::VisitOrder vo = detail::visitOrder(original_graph);
  NeighborGraph relabelled;
  if (!vo.identity) relabelled = detail::relabelGraph(original_graph, vo, nt);
  const NeighborGraph& graph = vo.identity ? original_graph : relabelled;
  const Eigen::Matrix3Xf input_points = detail::gatherColumns(original_points, vo);
  const Eigen::Matrix3Xf normal_guess = detail::gatherColumns(original_guess, vo);
  auto label = [&](int i) { return vo.identity ? i : vo.order[i]; };

  // Normals on the raw points first: their fit residuals measure the noise (see FocalParams).
  bool presmooth = params.presmooth;
  Eigen::VectorXf residual;
  const bool detect = params.noise_threshold > 0.0 && params.refine_normals;
  Eigen::Matrix3Xf normals =
      params.refine_normals
          ? pointwiseNormals(input_points, graph, normal_guess, params.normal_degree, nt, detect ? &residual : nullptr)
          : normal_guess;
  if (detect) {
    // meanSpacing() of the original graph: the same sum in the same order as before relabelling.
    if (detail::medianNoiseRatio(residual, original_graph.meanSpacing()) > params.noise_threshold) {
      presmooth = true;
      lp.kernel_width = std::max(lp.kernel_width, params.noisy_kernel_width);
    }
  }
  Eigen::Matrix3Xf points = presmooth ? neighbourAverage(input_points, graph, nt) : input_points;
  if (params.lowpass_modes > 0) points = spectralLowpass(points, graph, normal_guess, lp, params.lowpass_modes);
  if (params.refine_normals && (presmooth || params.lowpass_modes > 0))
    normals = pointwiseNormals(points, graph, normal_guess, params.normal_degree, nt);
  if (progress) progress("curvature", 0.3);

  Eigen::VectorXd kmax(n), kmin(n), sv(n), qv(n);
  std::vector<char> ok(n, 0);
  {
    // s and q from one application of the operator to [x y z nx ny nz]; the graph is widened
    // only if its neighbourhoods fall short of the kernel support (not on the 20-NN default).
    NeighborGraph wide;
    const bool widen = laplacianNeedsWidening(original_graph, lp);
    if (widen) {
      // Built on the points at their old labels, then relabelled: the same kNN lists (ties
      // included) as without relabelling.
      wide = detail::relabelGraph(laplacianGraph(detail::scatterColumns(points, vo), original_graph, lp), vo, nt);
    }
    const NeighborGraph& lg = widen ? wide : graph;
    Eigen::VectorXd area;
    if (params.matrix_free && lp.weights == LaplacianParams::Weights::HeatKernel) {
      // s and q straight from the rows (no 6 x N input and output copies).
      const NeighborGraph extra = detail::missingReverseInOrder(lg, vo, nt);
      detail::heatKernelNormalSums(points, lg, extra, normals, lp, area, sv, qv);
    } else {
      Eigen::MatrixXd f(6, n);
      f.topRows(3) = points.cast<double>();
      f.bottomRows(3) = normals.cast<double>();
      for (int i = 0; i < n; ++i)
        if (!f.col(i).allFinite()) f.col(i).setZero();  // invalid points have empty rows anyway
      Eigen::MatrixXd lf;
      if (params.matrix_free) {
        lf = applyPointLaplacian(points, lg, normals, f, lp, &area);
      } else {
        const PointLaplacian L = buildPointLaplacian(points, lg, normals, lp);
        lf = L.apply(f.transpose()).transpose();
        area = L.area;
      }
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d nrm = normals.col(i).cast<double>();
        sv[i] = -lf.col(i).head<3>().dot(nrm);
        qv[i] = -lf.col(i).tail<3>().dot(nrm);
      }
    }
    for (int i = 0; i < n; ++i)
      ok[i] = normals.col(i).allFinite() && area[i] > 0.0 && std::isfinite(sv[i]) && std::isfinite(qv[i]);
  }
  if (progress) progress("curvature", 0.7);

  CurvatureField out;
  out.resize(n, EstimateQuality::FitFailed);
  for (int i = 0; i < n; ++i) {
    if (!ok[i] || !input_points.col(i).allFinite()) {
      ok[i] = 0;
      continue;
    }
    const double root = std::sqrt(std::max(0.0, 2.0 * qv[i] - sv[i] * sv[i]));
    kmax[i] = 0.5 * (sv[i] + root);
    kmin[i] = 0.5 * (sv[i] - root);
  }

  // Focal points relative to their points: f - p = -n / k (|k| floored: a flat point's focal
  // point is at infinity, but its neighbours' differences stay finite in double). Once per
  // point (the fits below read each about 20 times).
  Eigen::Matrix3Xd focal[2] = {Eigen::Matrix3Xd::Zero(3, n), Eigen::Matrix3Xd::Zero(3, n)};
#pragma omp parallel for schedule(static) num_threads(nt)
  for (int i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    const Eigen::Vector3d nn = normals.col(i).cast<double>();
    const double k[2] = {kmax[i], kmin[i]};
    for (int sfc = 0; sfc < 2; ++sfc) {
      const double kf = std::abs(k[sfc]) > 1e-12 ? k[sfc] : (k[sfc] < 0 ? -1e-12 : 1e-12);
      focal[sfc].col(i) = -nn / kf;
    }
  }
  const int jn = params.jacobian_neighbors;
  const bool area_element = params.derivative == FocalParams::Derivative::AreaElement;
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (int pos = 0; pos < n; ++pos) {
    const int i = graph.visit(pos);
    const int o = label(i);  // where the output goes
    if (!input_points.col(i).allFinite()) {
      out.invalidate(o, EstimateQuality::NonFinitePoint);
      continue;
    }
    if (!ok[i]) {
      out.invalidate(o, normals.col(i).allFinite() ? EstimateQuality::TooFewNeighbors : EstimateQuality::NoNormal);
      continue;
    }
    const Eigen::Vector3d p = points.col(i).cast<double>();
    const Eigen::Vector3d nrm = normals.col(i).cast<double>();
    Eigen::Vector3d e1, e2;
    detail::tangentBasis(nrm, e1, e2);
    const double k[2] = {kmax[i], kmin[i]};
    detail::LinearFit2<3> fit[2];
    const int deg = jn > 0 ? std::min(jn, graph.degree(i)) : graph.degree(i);
    const int* nb = graph.begin(i);
    const Eigen::Vector3d fi[2] = {focal[0].col(i), focal[1].col(i)};
    for (int a = 0; a < deg; ++a) {
      const int j = nb[a];
      if (!ok[j]) continue;
      const Eigen::Vector3d d = points.col(j).cast<double>() - p;
      const Eigen::Vector2d x(d.dot(e1), d.dot(e2));
      const double kj[2] = {kmax[j], kmin[j]};
      for (int sfc = 0; sfc < 2; ++sfc) {
        if ((kj[sfc] > 0) != (k[sfc] > 0)) continue;  // other sheet of the focal surface
        fit[sfc].add(x, d + focal[sfc].col(j) - fi[sfc]);
      }
    }
    Eigen::Matrix<double, 3, 2> J[2];
    double res2 = 0.0;
    const bool have[2] = {fit[0].count >= 3 && fit[0].solve(J[0], &res2), fit[1].count >= 3 && fit[1].solve(J[1])};
    if (!have[0] || !have[1]) {
      out.invalidate(o, EstimateQuality::TooFewNeighbors);
      continue;
    }
    // Shape operator from the tangential blocks: W = k (I - E^T J), averaged over both sheets.
    Eigen::Matrix<double, 3, 2> basis;
    basis << e1, e2;
    Eigen::Matrix2d w = Eigen::Matrix2d::Zero();
    for (int sfc = 0; sfc < 2; ++sfc) w += 0.5 * k[sfc] * (Eigen::Matrix2d::Identity() - basis.transpose() * J[sfc]);
    const double theta = detail::eigenAngle2(w(0, 0), 0.5 * (w(0, 1) + w(1, 0)), w(1, 1));
    const Eigen::Vector2d a_max(std::cos(theta), std::sin(theta)), a_min(-a_max.y(), a_max.x());
    const Eigen::Vector3d tmax = basis * a_max, tmin = basis * a_min;  // tmax x tmin = n
    double emax, emin;
    if (area_element) {
      const Eigen::Vector3d dmax = J[0].col(0).cross(J[0].col(1)), dmin = J[1].col(0).cross(J[1].col(1));
      const double gap = k[0] - k[1];
      emax = gap > 0 ? -dmax.dot(tmax) * k[0] * k[0] * k[0] / gap : 0.0;
      emin = gap > 0 ? dmin.dot(tmin) * k[1] * k[1] * k[1] / gap : 0.0;
    } else {
      emax = k[0] * k[0] * nrm.dot(J[0] * a_max);
      emin = k[1] * k[1] * nrm.dot(J[1] * a_min);
    }
    out.normal.col(o) = nrm.cast<float>();
    out.t_max.col(o) = tmax.cast<float>();
    out.t_min.col(o) = tmin.cast<float>();
    out.k_max[o] = static_cast<float>(k[0]);
    out.k_min[o] = static_cast<float>(k[1]);
    out.e_max[o] = static_cast<float>(emax);
    out.e_min[o] = static_cast<float>(emin);
    out.residual[o] = static_cast<float>(std::sqrt(res2 / fit[0].count));
    out.quality[o] = static_cast<std::uint8_t>(EstimateQuality::Ok);
  }
  if (progress) progress("curvature", 1.0);
  return out;
}

}  // namespace crest
