#include <crest/focal_curvature.h>

#include "detail/focal_kernels.h"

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
  if (!(matrix_free_support > 0.0) || !std::isfinite(matrix_free_support))
    throw std::invalid_argument("FocalParams.matrix_free_support must be a positive finite number");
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
  for (int i = 0; i < graph.size(); ++i) {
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
  for (int i = 0; i < graph.size(); ++i) {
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

// s = -(Delta r) . n and q = -(Delta n) . n at every point, matrix-free on the graph itself:
// row i uses its own neighbours only (no symmetrisation, no assembly), with the same heat
// kernel, second-order quadrature correction and self-normalisation as the assembled
// operator's pointwise rows (crest/laplacian.h), the kernel time tied to the neighbourhood
// radius r_i (sqrt(t_i) = r_i / support) and a density area weight A_j ~ r_j^2 / degree_j.
// Exact for quadratic surfaces once the corrected moments vanish:
//   sum w' (d . n) / (sum w' |d|^2 / 4) = -(k1 + k2),  (n_j - n_i) . n_i = -|S x|^2 / 2 + ...
void matrixFreeSQ(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, const Eigen::Matrix3Xf& normals,
                  double support, int threads, Eigen::VectorXd& s_out, Eigen::VectorXd& q_out, std::vector<char>& ok) {
  const int n = graph.size();
  s_out.setZero(n);
  q_out.setZero(n);
  ok.assign(n, 0);
  Eigen::VectorXd area(n);
  for (int i = 0; i < n; ++i) {
    const int deg = graph.degree(i);
    area[i] = deg > 0 ? static_cast<double>(graph.sqDistBegin(i)[deg - 1]) / deg : 0.0;
  }
#pragma omp parallel num_threads(threads)
  {
    std::vector<Eigen::Vector4d> phis;
    std::vector<double> ws, dn, nn, r2s;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const int deg = graph.degree(i);
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      if (deg < 5 || !points.col(i).allFinite() || !nrm.allFinite()) continue;
      const Eigen::Vector3d p = points.col(i).cast<double>();
      Eigen::Vector3d e1, e2;
      detail::tangentBasis(nrm, e1, e2);
      const double reach2 = graph.sqDistBegin(i)[deg - 1];
      const double t = reach2 / (support * support);
      phis.clear();
      ws.clear();
      dn.clear();
      nn.clear();
      r2s.clear();
      Eigen::Vector4d first = Eigen::Vector4d::Zero();
      Eigen::Matrix4d second = Eigen::Matrix4d::Zero();
      double wsum = 0.0;
      const int* nb = graph.begin(i);
      for (int a = 0; a < deg; ++a) {
        const int j = nb[a];
        const Eigen::Vector3d nj = normals.col(j).cast<double>();
        if (!nj.allFinite() || !(area[j] > 0.0)) continue;
        const Eigen::Vector3d d = points.col(j).cast<double>() - p;
        const double r2 = d.squaredNorm();
        const double w = area[j] * std::exp(-r2 / (4.0 * t));
        const double u = d.dot(e1), v = d.dot(e2);
        const Eigen::Vector4d phi(u, v, u * u - v * v, 2.0 * u * v);
        phis.push_back(phi);
        ws.push_back(w);
        dn.push_back(d.dot(nrm));
        nn.push_back((nj - nrm).dot(nrm));
        r2s.push_back(r2);
        first += w * phi;
        second.noalias() += w * phi * phi.transpose();
        wsum += w;
      }
      if (ws.size() < 5 || !(wsum > 0.0)) continue;
      Eigen::Vector4d c = Eigen::Vector4d::Zero();
      const double l2 = (second(0, 0) + second(1, 1)) / wsum;
      if (l2 > 0.0) {
        const Eigen::Vector4d s4(1.0 / std::sqrt(l2), 1.0 / std::sqrt(l2), 1.0 / l2, 1.0 / l2);
        const Eigen::Matrix4d a = s4.asDiagonal() * second * s4.asDiagonal();
        const Eigen::LDLT<Eigen::Matrix4d> ldlt(a);
        if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-8) c = s4.asDiagonal() * ldlt.solve(-(s4.asDiagonal() * first));
      }
      double moment = 0.0, sd = 0.0, sn = 0.0;
      for (int attempt = 0; attempt < 2; ++attempt) {
        moment = sd = sn = 0.0;
        for (std::size_t a = 0; a < ws.size(); ++a) {
          const double w = ws[a] * (1.0 + c.dot(phis[a]));
          moment += w * r2s[a];
          sd += w * dn[a];
          sn += w * nn[a];
        }
        if (moment > 0.0) break;
        c.setZero();  // a correction that flips the second moment (lopsided rows) is worse than none
      }
      if (!(moment > 0.0)) continue;
      s_out[i] = -sd / (0.25 * moment);
      q_out[i] = -sn / (0.25 * moment);
      ok[i] = std::isfinite(s_out[i]) && std::isfinite(q_out[i]);
    }
  }
}

}  // namespace

CurvatureField estimateFocalCurvature(const Eigen::Matrix3Xf& input_points, const NeighborGraph& graph,
                                      const Eigen::Matrix3Xf& normal_guess, const FocalParams& params, int threads,
                                      const ProgressCallback& progress) {
  params.validate();
  const int n = graph.size();
  if (input_points.cols() != n || normal_guess.cols() != n)
    throw std::invalid_argument("estimateFocalCurvature: points, graph and normals differ in size");
  const int nt = resolveThreads(threads);
  LaplacianParams lp = params.laplacian;
  lp.threads = nt;

  if (progress) progress("curvature", 0.0);
  // Normals on the raw points first: their fit residuals measure the noise (see FocalParams).
  bool presmooth = params.presmooth;
  Eigen::VectorXf residual;
  const bool detect = params.noise_threshold > 0.0 && !params.matrix_free && params.refine_normals;
  Eigen::Matrix3Xf normals =
      params.refine_normals
          ? pointwiseNormals(input_points, graph, normal_guess, params.normal_degree, nt, detect ? &residual : nullptr)
          : normal_guess;
  if (detect) {
    std::vector<float> r;
    r.reserve(n);
    for (int i = 0; i < n; ++i)
      if (std::isfinite(residual[i])) r.push_back(residual[i]);
    const double h = graph.meanSpacing();
    if (!r.empty() && h > 0.0) {
      std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
      if (r[r.size() / 2] / (2.0 * h) > params.noise_threshold) {
        presmooth = true;
        lp.kernel_width = std::max(lp.kernel_width, params.noisy_kernel_width);
      }
    }
  }
  Eigen::Matrix3Xf points = presmooth ? neighbourAverage(input_points, graph, nt) : input_points;
  if (params.lowpass_modes > 0) points = spectralLowpass(points, graph, normal_guess, lp, params.lowpass_modes);
  if (params.refine_normals && (presmooth || params.lowpass_modes > 0))
    normals = pointwiseNormals(points, graph, normal_guess, params.normal_degree, nt);
  if (progress) progress("curvature", 0.3);

  Eigen::VectorXd kmax(n), kmin(n), sv, qv;
  std::vector<char> ok(n, 0);
  if (params.matrix_free) {
    matrixFreeSQ(points, graph, normals, params.matrix_free_support, nt, sv, qv, ok);
  } else {
    // s and q from one application of the assembled operator to [x y z nx ny nz].
    const PointLaplacian L = buildPointLaplacian(points, laplacianGraph(points, graph, lp), normals, lp);
    Eigen::MatrixXd f(n, 6);
    f.leftCols(3) = points.cast<double>().transpose();
    f.rightCols(3) = normals.cast<double>().transpose();
    for (int i = 0; i < n; ++i)
      if (!f.row(i).allFinite()) f.row(i).setZero();  // invalid points have empty rows anyway
    const Eigen::MatrixXd lf = L.apply(f);
    sv.resize(n);
    qv.resize(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      sv[i] = -lf.row(i).head<3>().dot(nrm);
      qv[i] = -lf.row(i).tail<3>().dot(nrm);
      ok[i] = nrm.allFinite() && L.area[i] > 0.0 && std::isfinite(sv[i]) && std::isfinite(qv[i]);
    }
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

  const int jn = params.jacobian_neighbors;
  const bool area_element = params.derivative == FocalParams::Derivative::AreaElement;
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (int i = 0; i < n; ++i) {
    if (!input_points.col(i).allFinite()) {
      out.invalidate(i, EstimateQuality::NonFinitePoint);
      continue;
    }
    if (!ok[i]) {
      out.invalidate(i, normals.col(i).allFinite() ? EstimateQuality::TooFewNeighbors : EstimateQuality::NoNormal);
      continue;
    }
    const Eigen::Vector3d p = points.col(i).cast<double>();
    const Eigen::Vector3d nrm = normals.col(i).cast<double>();
    Eigen::Vector3d e1, e2;
    detail::tangentBasis(nrm, e1, e2);
    const double k[2] = {kmax[i], kmin[i]};
    // Focal points relative to p: f - p = -n / k (|k| floored: a flat point's focal point is
    // at infinity, but its neighbours' differences stay finite in double).
    auto focal = [](const Eigen::Vector3d& nn, double kk) {
      const double kf = std::abs(kk) > 1e-12 ? kk : (kk < 0 ? -1e-12 : 1e-12);
      return Eigen::Vector3d(-nn / kf);
    };
    detail::LinearFit2<3> fit[2];
    const int deg = jn > 0 ? std::min(jn, graph.degree(i)) : graph.degree(i);
    const int* nb = graph.begin(i);
    const Eigen::Vector3d fi[2] = {focal(nrm, k[0]), focal(nrm, k[1])};
    for (int a = 0; a < deg; ++a) {
      const int j = nb[a];
      if (!ok[j]) continue;
      const Eigen::Vector3d d = points.col(j).cast<double>() - p;
      const Eigen::Vector2d x(d.dot(e1), d.dot(e2));
      const Eigen::Vector3d nj = normals.col(j).cast<double>();
      const double kj[2] = {kmax[j], kmin[j]};
      for (int sfc = 0; sfc < 2; ++sfc) {
        if ((kj[sfc] > 0) != (k[sfc] > 0)) continue;  // other sheet of the focal surface
        fit[sfc].add(x, d + focal(nj, kj[sfc]) - fi[sfc]);
      }
    }
    Eigen::Matrix<double, 3, 2> J[2];
    double res2 = 0.0;
    const bool have[2] = {fit[0].count >= 3 && fit[0].solve(J[0], &res2), fit[1].count >= 3 && fit[1].solve(J[1])};
    if (!have[0] || !have[1]) {
      out.invalidate(i, EstimateQuality::TooFewNeighbors);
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
    out.normal.col(i) = nrm.cast<float>();
    out.t_max.col(i) = tmax.cast<float>();
    out.t_min.col(i) = tmin.cast<float>();
    out.k_max[i] = static_cast<float>(k[0]);
    out.k_min[i] = static_cast<float>(k[1]);
    out.e_max[i] = static_cast<float>(emax);
    out.e_min[i] = static_cast<float>(emin);
    out.residual[i] = static_cast<float>(std::sqrt(res2 / fit[0].count));
    out.quality[i] = static_cast<std::uint8_t>(EstimateQuality::Ok);
  }
  if (progress) progress("curvature", 1.0);
  return out;
}

}  // namespace crest
