// Heat-kernel point Laplacian against exact values on random unit spheres:
// Delta x = -2 x for the coordinate functions, and the spectrum of -Delta is l (l + 1) with
// multiplicity 2 l + 1.
#include <crest/laplacian.h>
#include <crest/neighbor_graph.h>

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <random>
#include <algorithm>
#include <vector>

namespace {

// Uniform random points on the unit sphere (exact outward normal = the point).
Eigen::Matrix3Xf randomSphere(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xf p(3, n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d v(g(rng), g(rng), g(rng));
    p.col(i) = v.normalized().cast<float>();
  }
  return p;
}

// Area-uniform random points on the ellipsoid x^2/a^2 + y^2/b^2 + z^2/c^2 = 1 with exact
// outward normals and mean curvature H (convex positive).
struct Ellipsoid {
  Eigen::Matrix3Xf points, normals;
  Eigen::VectorXd mean_curvature;
};
Ellipsoid randomEllipsoid(int n, unsigned seed, double a = 1.5, double b = 1.0, double c = 0.6) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Ellipsoid e;
  e.points.resize(3, n);
  e.normals.resize(3, n);
  e.mean_curvature.resize(n);
  // Area element of (a sx, b sy, c sz) relative to the unit sphere: abc |(sx/a, sy/b, sz/c)|.
  const double max_ratio = 1.0 / std::min({a, b, c});
  for (int i = 0; i < n;) {
    const Eigen::Vector3d s = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d grad(s.x() / a, s.y() / b, s.z() / c);
    if (u(rng) * max_ratio > grad.norm()) continue;
    const Eigen::Vector3d x(a * s.x(), b * s.y(), c * s.z());
    const Eigen::Vector3d m(x.x() / (a * a), x.y() / (b * b), x.z() / (c * c));
    const double h = m.norm();
    e.points.col(i) = x.cast<float>();
    e.normals.col(i) = (m / h).cast<float>();
    e.mean_curvature[i] = (a * a + b * b + c * c - x.squaredNorm()) / (2.0 * a * a * b * b * c * c * h * h * h);
    ++i;
  }
  return e;
}

// Relative RMS error of H = -(Delta x) . n / 2 with the exact normal.
double ellipsoidMeanCurvatureError(int n, const crest::LaplacianParams& params, unsigned seed = 13) {
  const Ellipsoid e = randomEllipsoid(n, seed);
  const bool fan = params.weights == crest::LaplacianParams::Weights::DelaunayFan;
  const crest::NeighborGraph g0 =
      crest::buildNeighborGraph(e.points, crest::NeighborhoodParams::knn(fan ? 24 : 16), params.threads);
  const crest::NeighborGraph g = crest::laplacianGraph(e.points, g0, params);
  const crest::PointLaplacian L = crest::buildPointLaplacian(e.points, g, e.normals, params);
  const Eigen::MatrixXd lx = L.apply(e.points.cast<double>().transpose());
  double se = 0, sh = 0;
  for (int i = 0; i < n; ++i) {
    const double h = -0.5 * lx.row(i).dot(e.normals.col(i).cast<double>().transpose());
    se += (h - e.mean_curvature[i]) * (h - e.mean_curvature[i]);
    sh += e.mean_curvature[i] * e.mean_curvature[i];
  }
  return std::sqrt(se / sh);
}

struct DeltaXError {
  double rms_vector = 0;  ///< RMS of |L x + 2 x| / 2 (relative to |Delta x| = 2)
  double rms_normal = 0;  ///< RMS of (-(L x) . n / 2 - 1): mean-curvature error
  double max_vector = 0;
  int undersupported = 0;
  bool widened = false;
};

// A random unit sphere with the graph the operator is built on (a 16-NN graph, widened by
// laplacianGraph(); 24-NN for the fans): shared by evaluations that differ only in the weights.
struct SphereInput {
  Eigen::Matrix3Xf p;
  crest::NeighborGraph g;
  bool widened = false;
};

SphereInput sphereInput(int n, const crest::LaplacianParams& params, unsigned seed = 7) {
  SphereInput in;
  in.p = randomSphere(n, seed);
  const bool fan = params.weights == crest::LaplacianParams::Weights::DelaunayFan;
  const crest::NeighborGraph g0 =
      crest::buildNeighborGraph(in.p, crest::NeighborhoodParams::knn(fan ? 24 : 16), params.threads);
  in.g = crest::laplacianGraph(in.p, g0, params, &in.widened);
  return in;
}

DeltaXError deltaXError(const SphereInput& in, const crest::LaplacianParams& params) {
  const Eigen::Matrix3Xf& p = in.p;
  const crest::NeighborGraph& g = in.g;
  const int n = static_cast<int>(p.cols());
  DeltaXError e;
  e.widened = in.widened;
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, params);
  const Eigen::MatrixXd x = p.cast<double>().transpose();
  const Eigen::MatrixXd lx = L.apply(x);
  double sv = 0, sn = 0;
  for (int i = 0; i < n; ++i) {
    const double ev = (lx.row(i) + 2.0 * x.row(i)).norm() / 2.0;
    const double en = -lx.row(i).dot(x.row(i)) / 2.0 - 1.0;
    sv += ev * ev;
    sn += en * en;
    e.max_vector = std::max(e.max_vector, ev);
  }
  e.rms_vector = std::sqrt(sv / n);
  e.rms_normal = std::sqrt(sn / n);
  e.undersupported = L.undersupported;
  return e;
}

crest::LaplacianParams serialParams() {
  crest::LaplacianParams params;
  params.threads = 1;
  return params;
}

// The convergence tables (80k points): two threads halve their wall time on a loaded machine;
// the operator and the graphs do not depend on the thread count (MatrixFreeEqualsAssembled,
// test_neighbor_graph).
crest::LaplacianParams tableParams() {
  crest::LaplacianParams params;
  params.threads = 2;
  return params;
}

}  // namespace

TEST(Laplacian, ValidateRejectsBadFields) {
  crest::LaplacianParams p;
  p.kernel_width = 0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.support = 1.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.area_neighbors = 2;
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

TEST(Laplacian, AreasSumToSphereArea) {
  const int n = 5000;
  const Eigen::Matrix3Xf p = randomSphere(n, 3);
  const crest::NeighborGraph g = crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(16), 1);
  const Eigen::VectorXd a = crest::pointAreas(p, g, p, 16, 1);
  // Tangent-plane cells overestimate the curved area slightly (measured +1.0 % at 5k).
  EXPECT_NEAR(a.sum(), 4.0 * M_PI, 0.02 * 4.0 * M_PI);
  EXPECT_GT(a.minCoeff(), 0.0);
}

TEST(Laplacian, RowsSumToZeroAndStiffnessIsSymmetric) {
  const Eigen::Matrix3Xf p = randomSphere(3000, 5);
  const auto params = serialParams();
  const crest::NeighborGraph g =
      crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(crest::laplacianNeighbors(params)), 1);
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, params);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(p.cols());
  EXPECT_LT((L.stiffness * ones).cwiseAbs().maxCoeff(), 1e-9 * L.stiffness.diagonal().cwiseAbs().maxCoeff());
  const Eigen::SparseMatrix<double, Eigen::RowMajor> st = L.stiffness.transpose();
  EXPECT_LT((L.stiffness - st).norm(), 1e-12 * L.stiffness.norm());
  // Negative semidefinite: off-diagonal weights are non-negative, diagonal = -row sum.
  for (int i = 0; i < L.stiffness.outerSize(); ++i)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(L.stiffness, i); it; ++it)
      if (it.col() != i) {
        ASSERT_GE(it.value(), 0.0);
      }
  // A few points have a locally larger spacing than the kNN count was sized for.
  EXPECT_LT(L.undersupported, p.cols() / 20);
  // The pointwise operator annihilates constants too.
  EXPECT_LT((L.pointwise * ones).cwiseAbs().maxCoeff(), 1e-9 * L.pointwise.diagonal().cwiseAbs().maxCoeff());
}

// The matrix-free evaluation computes the assembled pointwise rows: the graph's own neighbours
// plus missingReverse() are exactly the symmetrised neighbourhoods, and applyPointLaplacian
// equals pointwise * f to round-off (summation order only).
TEST(Laplacian, MatrixFreeEqualsAssembled) {
  const Eigen::Matrix3Xf p = randomSphere(4000, 21);
  auto params = serialParams();
  params.support = 3.5;
  const crest::NeighborGraph g = crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(20), 1);
  const crest::NeighborGraph sym = g.symmetrized(), extra = g.missingReverse();
  ASSERT_EQ(g.numEdges() + extra.numEdges(), sym.numEdges());
  for (int i = 0; i < g.size(); ++i) {
    std::vector<int> a(g.begin(i), g.end(i)), b(sym.begin(i), sym.end(i));
    a.insert(a.end(), extra.begin(i), extra.end(i));
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    ASSERT_EQ(a, b) << i;
  }
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, params);
  Eigen::MatrixXd f(4, p.cols());
  f.topRows(3) = p.cast<double>();
  f.row(3) = p.row(0).cast<double>().array().square().matrix();
  const Eigen::MatrixXd mf = crest::applyPointLaplacian(p, g, p, f, params);
  const Eigen::MatrixXd as = L.apply(f.transpose()).transpose();
  EXPECT_LT((mf - as).cwiseAbs().maxCoeff(), 1e-10 * as.cwiseAbs().maxCoeff());
  auto two = params;
  two.threads = 2;
  EXPECT_EQ(crest::applyPointLaplacian(p, g, p, f, two), mf);  // independent of the thread count
}

// The default graph of 16 neighbours is too short for the kernel: laplacianGraph widens it.
TEST(Laplacian, NarrowGraphIsWidened) {
  const Eigen::Matrix3Xf p = randomSphere(4000, 9);
  const auto params = serialParams();
  const crest::NeighborGraph g0 = crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(16), 1);
  bool widened = false;
  const crest::NeighborGraph g = crest::laplacianGraph(p, g0, params, &widened);
  EXPECT_TRUE(widened);
  EXPECT_EQ(g.degree(0), crest::laplacianNeighbors(params));
  bool again = true;
  crest::laplacianGraph(p, g, params, &again);
  EXPECT_FALSE(again);
}

// Delta x = -2 x on the unit sphere. The quadrature-corrected, self-normalised operator is
// exact on any sphere (n . (x_j - x_i) = -|x_j - x_i|^2 / 2 there) up to float rounding of the
// positions, so the tolerance is tight. The plain Belkin operator (no quadrature correction,
// absolute 1/(4 pi t^2) scale) is printed for comparison: its tangential error grows like
// 1 / spacing (measured 1.8 / 3.7 / 7.5 at 5k / 20k / 80k).
TEST(Laplacian, DeltaOfCoordinatesOnSphere) {
  const auto params = tableParams();
  auto belkin = params;
  belkin.normalization = crest::LaplacianParams::Normalization::Absolute;
  belkin.correction_order = 0;
  const int sizes[] = {5000, 20000, 80000};
  std::printf("  N       rms|Lx+2x|/2  max|Lx+2x|/2  rms(H-1)  | plain Belkin rms|Lx+2x|/2\n");
  for (int n : sizes) {
    const SphereInput in = sphereInput(n, params);  // belkin differs in the weights only
    const DeltaXError e = deltaXError(in, params);
    const DeltaXError b = deltaXError(in, belkin);
    std::printf("  %-7d %-13.2e %-13.2e %-9.2e | %.4f\n", n, e.rms_vector, e.max_vector, e.rms_normal, b.rms_vector);
    EXPECT_LT(e.rms_vector, 1e-3) << n;
    EXPECT_LT(e.max_vector, 1e-2) << n;
    EXPECT_LT(e.undersupported, n / 20);
  }
}

// The real convergence test: H = -(Delta x) . n / 2 on the ellipsoid (1.5, 1, 0.6) against the
// closed form. Tolerances: measured 1.2 / 0.45 / 0.21 % with ~30 % margin.
TEST(Laplacian, MeanCurvatureOnEllipsoidConverges) {
  const auto params = tableParams();
  const int sizes[] = {5000, 20000, 80000};
  const double tol[] = {0.016, 0.006, 0.003};
  std::printf("  N       rel RMS error of H\n");
  double prev = INFINITY;
  for (int s = 0; s < 3; ++s) {
    const double e = ellipsoidMeanCurvatureError(sizes[s], params);
    std::printf("  %-7d %.4f\n", sizes[s], e);
    EXPECT_LT(e, tol[s]) << sizes[s];
    EXPECT_LT(e, prev) << "no convergence at " << sizes[s];
    prev = e;
  }
}

// Not run by default: the kernel-width study behind LaplacianParams' defaults.
TEST(Laplacian, DISABLED_KernelWidthStudy) {
  for (auto norm : {crest::LaplacianParams::Normalization::Absolute, crest::LaplacianParams::Normalization::SelfNormalized})
    for (double w : {0.6, 0.8, 1.0, 1.4})
      for (int n : {5000, 20000, 80000}) {
        auto params = serialParams();
        if (const char* o = std::getenv("CREST_CORRECTION_ORDER")) params.correction_order = std::atoi(o);
        params.kernel_width = w;
        params.normalization = norm;
        const DeltaXError e = deltaXError(sphereInput(n, params), params);
        std::printf("norm=%d width=%.1f k=%d N=%-6d sphere rms_vec=%.4f max_vec=%.4f rms_H=%.4f ellipsoid rel_H=%.4f\n",
                    int(norm), w, crest::laplacianNeighbors(params), n, e.rms_vector, e.max_vector, e.rms_normal,
                    ellipsoidMeanCurvatureError(n, params));
      }
}

// Smallest eigenvalues of -Delta: 0, 2 (x3), 6 (x5), 12 (x7). The symmetric operator is biased
// low (heat-kernel smoothing, (1 - exp(-t l)) / t, plus quadrature noise): measured
// -1.5..-2.4 % at l = 1 and -1.7..-4.6 % at l = 3 for 5k points, about the same at 20k; the
// tolerance is 6 %, and the multiplicity must show as a gap between the groups.
TEST(Laplacian, SpectrumOfSphereMatchesSphericalHarmonics) {
  const int n = 5000;
  const Eigen::Matrix3Xf p = randomSphere(n, 11);
  const auto params = serialParams();
  const crest::NeighborGraph g =
      crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(crest::laplacianNeighbors(params)), 1);
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, params);
  const crest::LaplacianSpectrum sp = crest::smallestEigenpairs(L, 16);
  ASSERT_TRUE(sp.converged);
  ASSERT_EQ(sp.eigenvalues.size(), 16);
  EXPECT_NEAR(sp.eigenvalues[0], 0.0, 1e-6);
  int idx = 1;
  std::printf("  l  l(l+1)  computed\n");
  for (int l = 1; l <= 3; ++l) {
    const double exact = l * (l + 1.0);
    std::printf("  %d  %-6.0f", l, exact);
    for (int m = 0; m < 2 * l + 1; ++m, ++idx) {
      std::printf(" %.4f", sp.eigenvalues[idx]);
      EXPECT_NEAR(sp.eigenvalues[idx], exact, 0.06 * exact) << "l=" << l << " m=" << m;
    }
    std::printf("\n");
  }
  for (int last : {0, 3, 8}) EXPECT_GT(sp.eigenvalues[last + 1] - sp.eigenvalues[last], 1.5) << last;
  // M-orthonormal eigenvectors.
  const Eigen::MatrixXd gram = sp.eigenvectors.transpose() * L.mass.asDiagonal() * sp.eigenvectors;
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-6);
}

// The Sharp-Crane style alternative (LaplacianParams::Weights::DelaunayFan: cotan weights of the
// local tangent-plane Delaunay fans, symmetrised, mass = fan area / 3) through the same tests.
crest::LaplacianParams fanParams() {
  auto p = tableParams();  // its 80k table too; results do not depend on the thread count
  p.weights = crest::LaplacianParams::Weights::DelaunayFan;
  return p;
}

TEST(LaplacianFan, SymmetricPositiveRowsSumToZero) {
  const Eigen::Matrix3Xf p = randomSphere(3000, 5);
  const crest::NeighborGraph g = crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(24), 1);
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, fanParams());
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(p.cols());
  EXPECT_LT((L.stiffness * ones).cwiseAbs().maxCoeff(), 1e-12 * L.stiffness.diagonal().cwiseAbs().maxCoeff());
  const Eigen::SparseMatrix<double, Eigen::RowMajor> st = L.stiffness.transpose();
  EXPECT_LT((L.stiffness - st).norm(), 1e-14 * L.stiffness.norm());
  for (int i = 0; i < L.stiffness.outerSize(); ++i)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(L.stiffness, i); it; ++it)
      if (it.col() != i) {
        ASSERT_GT(it.value(), 0.0);
      }
  // Fans tile the sphere about three times over in area (each triangle is in up to three fans)
  // and the mass is a third of it: sum ~ 4 pi.
  EXPECT_NEAR(L.mass.sum(), 4.0 * M_PI, 0.03 * 4.0 * M_PI);
  EXPECT_EQ(L.undersupported, 0);
  // Average degree of a planar Delaunay vertex is 6; symmetrised rows hold a few more.
  EXPECT_LT(double(L.stiffness.nonZeros()) / p.cols(), 10.0);
  EXPECT_GT(double(L.stiffness.nonZeros()) / p.cols(), 6.5);
}

// Delta x = -2 x: cotan weights of random (irregular) fans are not pointwise consistent (the
// known non-convergence of the cotan Laplacian on irregular meshes, made worse here by fans of
// neighbouring points that disagree), so the pointwise error does not shrink with density.
// Measured (24-NN graph): rms |Lx+2x|/2 0.54 / 1.04 / 3.49, ellipsoid rel RMS of H 0.56 / 0.53 /
// 0.53 at 5k / 20k / 80k, against 5e-6..8e-5 and 0.012 / 0.0045 / 0.0021 for the heat kernel
// (Laplacian.DeltaOfCoordinatesOnSphere, Laplacian.MeanCurvatureOnEllipsoidConverges). Asserted:
// measured + ~15 %, and that it stays far above the heat kernel's tolerance, i.e. the heat kernel
// is the right pointwise operator for the focal estimator.
TEST(LaplacianFan, DeltaOfCoordinatesOnSphere) {
  const auto params = fanParams();
  const int sizes[] = {5000, 20000, 80000};
  const double rms_bound[] = {0.63, 1.2, 4.0};
  std::printf("  Delaunay fan: N  rms|Lx+2x|/2  max|Lx+2x|/2  rms(H-1)   | ellipsoid rel RMS H\n");
  for (int s = 0; s < 3; ++s) {
    const int n = sizes[s];
    const DeltaXError e = deltaXError(sphereInput(n, params), params);
    // The ellipsoid at 5k / 20k only (test time): the 80k value was 0.53 as well.
    const double eh = n <= 20000 ? ellipsoidMeanCurvatureError(n, params) : NAN;
    std::printf("  %-7d %-13.3e %-13.3e %-10.3e | %.4f\n", n, e.rms_vector, e.max_vector, e.rms_normal, eh);
    EXPECT_FALSE(e.widened);
    EXPECT_LT(e.rms_vector, rms_bound[s]) << n;
    if (n <= 20000) {
      EXPECT_LT(eh, 0.65) << n;
      EXPECT_GT(eh, 0.1) << n;
    }
  }
  std::printf("  NOTE: bar (Delta x = -2 x within a tolerance that shrinks with density) not met by the "
              "Delaunay-fan operator; met by the heat kernel (the default)\n");
}

// The spectrum is where the fans shine: their weak form is the cotan Laplacian of a locally
// Delaunay surface mesh. Measured at 5k points: worst relative error 1.1 % (heat kernel: 4.6 %,
// biased low); tolerance 2 %.
TEST(LaplacianFan, SpectrumOfSphereMatchesSphericalHarmonics) {
  const int n = 5000;
  const Eigen::Matrix3Xf p = randomSphere(n, 11);
  const crest::NeighborGraph g = crest::buildNeighborGraph(p, crest::NeighborhoodParams::knn(24), 1);
  const crest::PointLaplacian L = crest::buildPointLaplacian(p, g, p, fanParams());
  const crest::LaplacianSpectrum sp = crest::smallestEigenpairs(L, 16);
  ASSERT_TRUE(sp.converged);
  EXPECT_NEAR(sp.eigenvalues[0], 0.0, 1e-6);
  int idx = 1;
  double worst = 0;
  std::printf("  Delaunay fan  l  l(l+1)  computed\n");
  for (int l = 1; l <= 3; ++l) {
    const double exact = l * (l + 1.0);
    std::printf("  %d  %-6.0f", l, exact);
    for (int m = 0; m < 2 * l + 1; ++m, ++idx) {
      std::printf(" %.4f", sp.eigenvalues[idx]);
      worst = std::max(worst, std::abs(sp.eigenvalues[idx] / exact - 1.0));
      EXPECT_NEAR(sp.eigenvalues[idx], exact, 0.02 * exact) << "l=" << l << " m=" << m;
    }
    std::printf("\n");
  }
  std::printf("  worst relative eigenvalue error %.4f\n", worst);
  for (int last : {0, 3, 8}) EXPECT_GT(sp.eigenvalues[last + 1] - sp.eigenvalues[last], 1.5) << last;
}
