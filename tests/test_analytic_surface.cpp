// The analytic fixtures are the ground truth of every other test, so they are checked here
// against closed forms and against independent finite differences (not against themselves).
#include <crest/analytic_surface.h>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <stdexcept>

using namespace crest;

namespace {

constexpr double kPi = 3.14159265358979323846;

void expectRightHandedFrame(const SurfaceFrame& f, double tol = 1e-12) {
  EXPECT_NEAR(f.normal.norm(), 1, tol);
  EXPECT_NEAR(f.t_max.norm(), 1, tol);
  EXPECT_NEAR(f.t_min.norm(), 1, tol);
  EXPECT_NEAR(f.t_max.dot(f.normal), 0, tol);
  EXPECT_NEAR(f.t_min.dot(f.normal), 0, tol);
  EXPECT_LT((f.t_max.cross(f.t_min) - f.normal).norm(), 10 * tol);
  EXPECT_GE(f.k_max, f.k_min);
}

// Closed-form Gaussian and mean curvature of x^2/a^2 + y^2/b^2 + z^2/c^2 = 1, outward normal,
// convex positive. Returns (k_max, k_min).
Eigen::Vector2d ellipsoidCurvatures(const Eigen::Vector3d& A, const Eigen::Vector3d& p) {
  const double a2 = A(0) * A(0), b2 = A(1) * A(1), c2 = A(2) * A(2);
  const double h2 = p(0) * p(0) / (a2 * a2) + p(1) * p(1) / (b2 * b2) + p(2) * p(2) / (c2 * c2);
  const double K = 1.0 / (a2 * b2 * c2 * h2 * h2);
  const double H = (a2 + b2 + c2 - p.squaredNorm()) / (2 * a2 * b2 * c2 * std::pow(h2, 1.5));
  const double d = std::sqrt(std::max(0.0, H * H - K));
  return {H + d, H - d};
}

// Radial projection onto the ellipsoid: its derivative at a surface point is the identity on
// tangent vectors, so s -> project(p + s t) has unit speed and tangent t at s = 0.
Eigen::Vector3d projectEllipsoid(const Eigen::Vector3d& A, const Eigen::Vector3d& x) {
  return x / x.cwiseQuotient(A).norm();
}

double diff5(const std::function<double(double)>& f, double h) {
  return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h);
}

// Chi-square statistic of observed counts against expected fractions.
double chiSquare(const std::vector<int>& counts, const std::vector<double>& fractions) {
  int n = 0;
  for (int c : counts) n += c;
  double chi = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double e = n * fractions[i];
    chi += (counts[i] - e) * (counts[i] - e) / e;
  }
  return chi;
}

}  // namespace

TEST(AnalyticSurface, SphereIsUmbilicWithCurvatureOneOverR) {
  const double R = 2.5;
  auto s = makeSphere(R);
  EXPECT_TRUE(s->closed());
  for (double u : {0.0, 0.7, 2.0, 4.5, 6.2})
    for (double v : {1e-6, 0.01, 0.8, 1.57, 2.9, kPi - 1e-6}) {
      const SurfaceFrame f = s->frame(u, v);
      expectRightHandedFrame(f);
      EXPECT_NEAR(f.point.norm(), R, 1e-12);
      EXPECT_LT((f.normal - f.point / R).norm(), 1e-12);  // outward
      EXPECT_DOUBLE_EQ(f.k_max, 1 / R);
      EXPECT_DOUBLE_EQ(f.k_min, 1 / R);
      EXPECT_EQ(f.e_max, 0);
      EXPECT_EQ(f.e_min, 0);
      EXPECT_TRUE(f.umbilic);
      EXPECT_EQ(s->distanceToBoundary(u, v), std::numeric_limits<double>::infinity());
    }
  EXPECT_NEAR(s->area(), 4 * kPi * R * R, 1e-12);
}

TEST(AnalyticSurface, CylinderHasOneZeroCurvature) {
  const double R = 0.8, h = 3;
  auto s = makeCylinder(R, h);
  EXPECT_FALSE(s->closed());
  for (double u : {0.0, 1.0, 3.0, 5.5})
    for (double v : {-1.4, 0.0, 0.9}) {
      const SurfaceFrame f = s->frame(u, v);
      expectRightHandedFrame(f);
      EXPECT_NEAR(f.k_max, 1 / R, 1e-12);
      EXPECT_NEAR(f.k_min, 0, 1e-12);
      EXPECT_NEAR(std::abs(f.t_min.z()), 1, 1e-12);
      const Eigen::Vector3d radial(f.point.x() / R, f.point.y() / R, 0);
      EXPECT_LT((f.normal - radial).norm(), 1e-12);
      EXPECT_NEAR(f.e_max, 0, 1e-9);
      EXPECT_NEAR(f.e_min, 0, 1e-9);
      EXPECT_FALSE(f.umbilic);
      EXPECT_NEAR(s->distanceToBoundary(u, v), h / 2 - std::abs(v), 1e-15);
    }
  EXPECT_NEAR(s->area(), 2 * kPi * R * h, 1e-12);
}

TEST(AnalyticSurface, TorusMatchesClosedForm) {
  const double R = 1.2, r = 0.35;
  auto s = makeTorus(R, r);
  for (double u : {0.0, 0.9, 2.5, 4.0})
    for (double v : {0.0, 0.5, 1.5707963, 2.2, kPi, 4.0, 5.9}) {
      const SurfaceFrame f = s->frame(u, v);
      expectRightHandedFrame(f);
      EXPECT_NEAR(f.k_max, 1 / r, 1e-10);
      EXPECT_NEAR(f.k_min, std::cos(v) / (R + r * std::cos(v)), 1e-10);
      // Outward: away from the core circle.
      const Eigen::Vector3d core(R * std::cos(u), R * std::sin(u), 0);
      EXPECT_LT((f.normal - (f.point - core) / r).norm(), 1e-12);
      // t_max along the meridian (no component along the core circle's tangent).
      EXPECT_NEAR(f.t_max.dot(Eigen::Vector3d(-std::sin(u), std::cos(u), 0)), 0, 1e-9);
      EXPECT_NEAR(f.e_max, 0, 1e-8);
      EXPECT_NEAR(f.e_min, 0, 1e-8);
    }
  // The outer equator is convex in both directions, the inner one saddle-shaped.
  EXPECT_GT(s->frame(0.3, 0).k_min, 0);
  EXPECT_LT(s->frame(0.3, kPi).k_min, 0);
}

TEST(AnalyticSurface, EllipsoidCurvaturesMatchGaussAndMeanCurvature) {
  const Eigen::Vector3d A(1.5, 1.0, 0.6);
  auto s = makeEllipsoid(A(0), A(1), A(2));
  std::mt19937_64 rng(7);
  int checked_e = 0;
  for (int t = 0; t < 300; ++t) {
    // Include the chart poles (v near 0 and pi) on purpose.
    const double u = 2 * kPi * double(rng() >> 11) * 0x1.0p-53;
    double v = kPi * double(rng() >> 11) * 0x1.0p-53;
    if (t % 10 == 0) v = 1e-3 * (t % 20 == 0 ? 1 : kPi * 1000 - 1);
    const SurfaceFrame f = s->frame(u, v);
    expectRightHandedFrame(f, 1e-11);
    EXPECT_NEAR(f.point.cwiseQuotient(A).norm(), 1, 1e-12);
    // Outward normal = normalized gradient of the implicit function.
    const Eigen::Vector3d g = f.point.cwiseQuotient(A.cwiseProduct(A)).normalized();
    EXPECT_LT((f.normal - g).norm(), 1e-10);
    const Eigen::Vector2d k = ellipsoidCurvatures(A, f.point);
    EXPECT_NEAR(f.k_max, k(0), 1e-9 * k(0));
    EXPECT_NEAR(f.k_min, k(1), 1e-9 * k(0));
    if (k(0) - k(1) < 1e-3) continue;  // near the umbilics e is ill-conditioned
    // Independent e: closed-form k along the projected 3D line through p along t.
    const double h = 1e-4;
    const double e_max = diff5([&](double s_) { return ellipsoidCurvatures(A, projectEllipsoid(A, f.point + s_ * f.t_max))(0); }, h);
    const double e_min = diff5([&](double s_) { return ellipsoidCurvatures(A, projectEllipsoid(A, f.point + s_ * f.t_min))(1); }, h);
    const double scale = 1 + std::abs(e_max) + std::abs(e_min);
    EXPECT_NEAR(f.e_max, e_max, 2e-6 * scale) << "u=" << u << " v=" << v;
    EXPECT_NEAR(f.e_min, e_min, 2e-6 * scale) << "u=" << u << " v=" << v;
    ++checked_e;
  }
  EXPECT_GT(checked_e, 250);
}

TEST(AnalyticSurface, EllipsoidRimIsARidgeWithZeroEmax) {
  // a > b > c: across the rim z = 0 the curvature of the vertical section is the largest and,
  // by the z -> -z symmetry, extremal: e_max = 0 with t_max vertical and k_max maximal.
  auto s = makeEllipsoid(1.5, 1.0, 0.6);
  for (double u : {0.0, 0.4, 1.2, 2.0, 3.3, 5.0}) {
    const SurfaceFrame f = s->frame(u, kPi / 2);
    EXPECT_NEAR(std::abs(f.t_max.z()), 1, 1e-9);
    EXPECT_NEAR(f.e_max, 0, 1e-8);
    for (double dv : {0.02, 0.1}) {
      EXPECT_LT(s->frame(u, kPi / 2 + dv).k_max, f.k_max);
      EXPECT_LT(s->frame(u, kPi / 2 - dv).k_max, f.k_max);
    }
    // e_max changes sign across the rim: a zero crossing, as the crest extractor expects
    // (compare with t aligned).
    SurfaceFrame above = s->frame(u, kPi / 2 - 0.05), below = s->frame(u, kPi / 2 + 0.05);
    if (above.t_max.dot(below.t_max) < 0) below.e_max = -below.e_max;
    EXPECT_LT(above.e_max * below.e_max, 0);
  }
}

TEST(AnalyticSurface, OblateSpheroidAreaMatchesClosedForm) {
  // Exercises the default Gauss-Legendre area(): S = 2 pi a^2 (1 + (1 - e^2)/e atanh(e)).
  const double a = 1.5, c = 0.6;
  const double e = std::sqrt(1 - c * c / (a * a));
  const double exact = 2 * kPi * a * a * (1 + (1 - e * e) / e * std::atanh(e));
  EXPECT_NEAR(makeEllipsoid(a, a, c)->area(), exact, 1e-9 * exact);
}

TEST(AnalyticSurface, MongePatchOriginFromCoefficients) {
  struct Case {
    double a, b, c, c0, c1, c2, c3;
  };
  const Case cases[] = {{1.2, 0.3, -0.6, 0.8, -0.4, 0.5, 1.1},
                        {2.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0},
                        {-0.7, 0.9, 0.4, -1.3, 0.6, 0.2, -0.8},
                        {3.0, -1.0, 1.0, 0.0, 2.0, -1.5, 0.7}};
  for (const Case& k : cases) {
    auto s = makeMongePatch(k.a, k.b, k.c, k.c0, k.c1, k.c2, k.c3, 0.5);
    EXPECT_FALSE(s->closed());
    const SurfaceFrame f = s->frame(0, 0);
    expectRightHandedFrame(f);
    EXPECT_LT((f.normal - Eigen::Vector3d::UnitZ()).norm(), 1e-14);
    // Normal up: the Hessian bends the surface towards +n, so k = eigenvalues of -Hessian.
    Eigen::Matrix2d W;
    W << -k.a, -k.b, -k.b, -k.c;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(W);
    EXPECT_NEAR(f.k_max, es.eigenvalues()(1), 1e-12);
    EXPECT_NEAR(f.k_min, es.eigenvalues()(0), 1e-12);
    const Eigen::Vector2d tx = f.t_max.head<2>(), ty = f.t_min.head<2>();
    EXPECT_NEAR(std::abs(tx.dot(es.eigenvectors().col(1))), 1, 1e-12);
    // e = -(third directional derivative of the height) along each principal direction.
    auto cubic = [&](const Eigen::Vector2d& t) {
      const double x = t(0), y = t(1);
      return k.c0 * x * x * x + 3 * k.c1 * x * x * y + 3 * k.c2 * x * y * y + k.c3 * y * y * y;
    };
    EXPECT_NEAR(f.e_max, -cubic(tx), 1e-8);
    EXPECT_NEAR(f.e_min, -cubic(ty), 1e-8);
    EXPECT_NEAR(s->distanceToBoundary(0, 0), 0.5, 1e-15);
    EXPECT_NEAR(s->distanceToBoundary(0.4, -0.1), 0.1, 1e-15);
  }
}

TEST(AnalyticSurface, DefaultFiniteDifferenceFrameMatchesClosedForm) {
  // A surface that only provides position(): the base class differentiates it numerically.
  struct PositionOnly final : AnalyticSurface {
    Eigen::Vector3d A{1.3, 0.9, 0.7};
    std::string name() const override { return "position_only"; }
    bool closed() const override { return true; }
    Eigen::Vector4d domain() const override { return {0, 2 * kPi, 0, kPi}; }
    double orientation() const override { return -1; }
    Eigen::Vector3d position(double u, double v) const override {
      return {A(0) * std::cos(u) * std::sin(v), A(1) * std::sin(u) * std::sin(v), A(2) * std::cos(v)};
    }
  } s;
  for (double u : {0.3, 1.9, 4.1})
    for (double v : {0.6, 1.3, 2.4}) {
      const SurfaceFrame f = s.frame(u, v);
      const Eigen::Vector2d k = ellipsoidCurvatures(s.A, f.point);
      EXPECT_NEAR(f.k_max, k(0), 1e-6);
      EXPECT_NEAR(f.k_min, k(1), 1e-6);
      const double e = diff5([&](double t) { return ellipsoidCurvatures(s.A, projectEllipsoid(s.A, f.point + t * f.t_max))(0); }, 1e-4);
      EXPECT_NEAR(f.e_max, e, 1e-4 * (1 + std::abs(e)));
    }
  EXPECT_NEAR(s.area(), makeEllipsoid(1.3, 0.9, 0.7)->area(), 1e-6);
}

TEST(AnalyticSurface, MongeBumpsHaveSaneCurvature) {
  auto s = makeMongeBumps();
  EXPECT_EQ(s->name(), "monge");
  const SurfaceFrame top = s->frame(-0.35, -0.2);
  EXPECT_NEAR(top.k_max, 2 * 0.25 / (0.35 * 0.35), 0.01);  // convex cap under the +z normal
  EXPECT_NEAR(top.k_min, 2 * 0.25 / (0.35 * 0.35), 0.01);
  double kmax = 0;
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j) {
      const SurfaceFrame f = s->frame(-1 + i / 30.0, -1 + j / 30.0);
      expectRightHandedFrame(f, 1e-10);
      EXPECT_GT(f.normal.z(), 0);
      kmax = std::max({kmax, std::abs(f.k_max), std::abs(f.k_min)});
    }
  EXPECT_LT(kmax, 4.2);
}

TEST(AnalyticSurface, SharpBoxFacesAreFlatAndEdgesAreTheTwelveEdges) {
  const Eigen::Vector3d h(1, 0.7, 0.5);
  auto s = makeSharpBox(h);
  SampleParams sp;
  sp.count = 3000;
  const SurfaceSamples smp = sampleSurface(*s, sp);
  for (int i = 0; i < smp.size(); ++i) {
    EXPECT_EQ(smp.k_max(i), 0);
    EXPECT_EQ(smp.k_min(i), 0);
    EXPECT_EQ(smp.e_max(i), 0);
    EXPECT_TRUE(smp.umbilic[i]);
    // On a face: the coordinate along the normal is at +-h, outward.
    const Eigen::Vector3f n = smp.normals.col(i), p = smp.points.col(i);
    int axis;
    n.cwiseAbs().maxCoeff(&axis);
    EXPECT_EQ(n.cwiseAbs().sum(), 1.0f);
    EXPECT_NEAR(p(axis) * n(axis), h(axis), 1e-6);
    EXPECT_TRUE((p.cast<double>().cwiseAbs().array() <= h.array() + 1e-6).all());
  }
  const auto edges = s->sharpEdges();
  ASSERT_EQ(edges.size(), 12u);
  std::map<std::array<int, 3>, int> corner_use;
  for (const auto& e : edges) {
    const Eigen::Vector3d d = e[1] - e[0];
    int axis;
    d.cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(d.norm(), 2 * h(axis), 1e-15);  // axis-aligned, full length
    for (const auto& c : e) {
      EXPECT_LT((c.cwiseAbs() - h).norm(), 1e-15);  // a corner
      ++corner_use[{c(0) > 0, c(1) > 0, c(2) > 0}];
    }
  }
  EXPECT_EQ(corner_use.size(), 8u);
  for (const auto& [c, uses] : corner_use) EXPECT_EQ(uses, 3);
  EXPECT_NEAR(smp.area, 8 * (h(0) * h(1) + h(1) * h(2) + h(0) * h(2)), 1e-12);
}

TEST(AnalyticSurface, RoundedBoxIsTheOffsetOfItsInnerBox) {
  const Eigen::Vector3d h(1, 0.7, 0.5);
  const double rho = 0.15;
  auto s = makeRoundedBox(h, rho);
  const Eigen::Vector3d g = h - Eigen::Vector3d::Constant(rho);
  SampleParams sp;
  sp.count = 4000;
  const SurfaceSamples smp = sampleSurface(*s, sp);
  int faces = 0, edges = 0, corners = 0;
  for (int i = 0; i < smp.size(); ++i) {
    const Eigen::Vector3d p = smp.points.col(i).cast<double>();
    const Eigen::Vector3d q = p.cwiseMax(-g).cwiseMin(g);  // closest point of the inner box
    EXPECT_NEAR((p - q).norm(), rho, 1e-6);
    EXPECT_LT((smp.normals.col(i).cast<double>() - (p - q) / rho).norm(), 1e-5);
    EXPECT_LT((smp.t_max.col(i).cross(smp.t_min.col(i)) - smp.normals.col(i)).norm(), 1e-6);
    const int outside = ((p.cwiseAbs() - g).array() > 1e-9).count();
    if (outside == 1) {
      ++faces;
      EXPECT_EQ(smp.k_max(i), 0);
    } else if (outside == 2) {
      ++edges;
      EXPECT_FLOAT_EQ(smp.k_max(i), float(1 / rho));
      EXPECT_EQ(smp.k_min(i), 0);
      EXPECT_NEAR(smp.t_min.col(i).cwiseAbs().maxCoeff(), 1, 1e-6);  // along the edge
    } else {
      ++corners;
      EXPECT_FLOAT_EQ(smp.k_min(i), float(1 / rho));
    }
  }
  // Part fractions against their exact areas.
  const double af = 8 * (g(0) * g(1) + g(1) * g(2) + g(0) * g(2)), ae = 4 * kPi * rho * g.sum(),
               ac = 4 * kPi * rho * rho;
  EXPECT_NEAR(smp.area, af + ae + ac, 1e-12);
  const double chi = chiSquare({faces, edges, corners}, {af / smp.area, ae / smp.area, ac / smp.area});
  EXPECT_LT(chi, 13.8);  // chi^2, 2 dof, p = 0.001
}

TEST(SampleSurface, SphereSamplesAreUniformInArea) {
  // Archimedes: equal-height bands of a sphere have equal area.
  SampleParams sp;
  sp.count = 20000;
  sp.seed = 42;
  const SurfaceSamples smp = sampleSurface(*makeSphere(1), sp);
  std::vector<int> bins(10, 0);
  for (int i = 0; i < smp.size(); ++i) ++bins[std::min(9, int((smp.points(2, i) + 1) * 5))];
  const double chi = chiSquare(bins, std::vector<double>(10, 0.1));
  std::printf("sphere z-band chi^2 = %.2f (9 dof)\n", chi);
  EXPECT_LT(chi, 27.9);  // p = 0.001
  EXPECT_NEAR(smp.mean_spacing, std::sqrt(4 * kPi / 20000), 1e-12);
}

TEST(SampleSurface, TorusSamplesAreUniformInArea) {
  // Area between meridian angles v1 < v2: 2 pi r (R (v2 - v1) + r (sin v2 - sin v1)).
  const double R = 1, r = 0.4;
  SampleParams sp;
  sp.count = 20000;
  const SurfaceSamples smp = sampleSurface(*makeTorus(R, r), sp);
  const int nb = 12;
  std::vector<int> bins(nb, 0);
  std::vector<double> frac(nb);
  for (int b = 0; b < nb; ++b) {
    const double v1 = 2 * kPi * b / nb, v2 = 2 * kPi * (b + 1) / nb;
    frac[b] = (R * (v2 - v1) + r * (std::sin(v2) - std::sin(v1))) / (2 * kPi * R);
  }
  for (int i = 0; i < smp.size(); ++i) {
    double v = smp.uv(1, i);
    ++bins[std::min(nb - 1, int(v / (2 * kPi) * nb))];
    // The stored uv reproduces the point.
    EXPECT_LT((makeTorus(R, r)->position(smp.uv(0, i), v).cast<float>() - smp.points.col(i)).norm(), 1e-5f);
    if (i > 200) break;
  }
  std::fill(bins.begin(), bins.end(), 0);
  for (int i = 0; i < smp.size(); ++i) ++bins[std::min(nb - 1, int(smp.uv(1, i) / (2 * kPi) * nb))];
  const double chi = chiSquare(bins, frac);
  std::printf("torus meridian-band chi^2 = %.2f (11 dof)\n", chi);
  EXPECT_LT(chi, 31.3);  // p = 0.001
}

TEST(SampleSurface, SharpBoxFaceFractionsFollowFaceAreas) {
  const Eigen::Vector3d h(1, 0.7, 0.5);
  SampleParams sp;
  sp.count = 12000;
  sp.seed = 3;
  const SurfaceSamples smp = sampleSurface(*makeSharpBox(h), sp);
  std::vector<int> bins(3, 0);
  for (int i = 0; i < smp.size(); ++i) {
    int axis;
    smp.normals.col(i).cwiseAbs().maxCoeff(&axis);
    ++bins[axis];
  }
  const double total = h(1) * h(2) + h(0) * h(2) + h(0) * h(1);
  EXPECT_LT(chiSquare(bins, {h(1) * h(2) / total, h(0) * h(2) / total, h(0) * h(1) / total}), 13.8);
}

TEST(SampleSurface, NoiseSigmaIsMeasuredBack) {
  SampleParams sp;
  sp.count = 20000;
  sp.noise = 0.2;
  sp.seed = 5;
  const SurfaceSamples smp = sampleSurface(*makeSphere(1), sp);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < smp.size(); ++i) {
    const double d = (smp.points.col(i).cast<double>().norm() - 1) / smp.mean_spacing;
    sum += d;
    sum2 += d * d;
    EXPECT_NEAR(smp.normals.col(i).norm(), 1, 1e-6);  // exact fields stay clean
  }
  const double mean = sum / smp.size(), sigma = std::sqrt(sum2 / smp.size() - mean * mean);
  std::printf("noise 0.2 x spacing: measured sigma %.4f, mean %.4f (spacing units)\n", sigma, mean);
  EXPECT_NEAR(sigma, 0.2, 0.2 * 0.03);  // 20000 samples: relative sd of sigma ~ 0.5%
  EXPECT_NEAR(mean, 0, 0.01);
}

TEST(SampleSurface, OutliersAreFlaggedAndInsideTheGrownBox) {
  SampleParams sp;
  sp.count = 5000;
  sp.outlier_fraction = 0.05;
  const SurfaceSamples smp = sampleSurface(*makeEllipsoid(), sp);
  int flagged = 0;
  const Eigen::Vector3f lim = Eigen::Vector3f(1.5f, 1.0f, 0.6f) * 1.2f + Eigen::Vector3f::Constant(1e-5f);
  for (int i = 0; i < smp.size(); ++i) {
    const Eigen::Vector3f p = smp.points.col(i);
    if (smp.outlier[i]) {
      ++flagged;
      EXPECT_TRUE((p.cwiseAbs().array() <= lim.array()).all());
    } else {
      EXPECT_NEAR(p.cwiseQuotient(Eigen::Vector3f(1.5f, 1.0f, 0.6f)).norm(), 1, 1e-5);
    }
  }
  EXPECT_EQ(flagged, 250);
}

TEST(SampleSurface, DeterministicPerSeed) {
  SampleParams sp;
  sp.count = 2000;
  sp.noise = 0.1;
  sp.outlier_fraction = 0.02;
  auto s = makeTorus();
  const SurfaceSamples a = sampleSurface(*s, sp), b = sampleSurface(*s, sp);
  EXPECT_TRUE(a.points == b.points);
  EXPECT_TRUE(a.e_min == b.e_min);
  EXPECT_EQ(a.outlier, b.outlier);
  sp.seed = 2;
  EXPECT_FALSE(sampleSurface(*s, sp).points == a.points);
  // The stream is pinned across standard libraries (our own transforms of mt19937_64): the
  // cylinder's constant area element accepts every candidate, so uv is the raw stream.
  SampleParams one;
  one.count = 1;
  one.seed = 1;
  const SurfaceSamples c = sampleSurface(*makeCylinder(1, 2), one);
  std::mt19937_64 rng(1);
  const double u = 2 * kPi * double(rng() >> 11) * 0x1.0p-53;
  const double v = -1 + 2 * double(rng() >> 11) * 0x1.0p-53;
  EXPECT_DOUBLE_EQ(c.uv(0, 0), u);
  EXPECT_DOUBLE_EQ(c.uv(1, 0), v);
}

TEST(SampleSurface, EveryFieldIsConsistent) {
  for (const std::string& name : analyticSurfaceNames()) {
    auto s = makeSurface(name);
    EXPECT_EQ(s->name(), name);
    SampleParams sp;
    sp.count = 1500;
    const SurfaceSamples smp = sampleSurface(*s, sp);
    ASSERT_EQ(smp.size(), 1500);
    for (int i = 0; i < smp.size(); ++i) {
      const Eigen::Vector3f n = smp.normals.col(i), t1 = smp.t_max.col(i), t2 = smp.t_min.col(i);
      ASSERT_NEAR(n.norm(), 1, 1e-5) << name;
      ASSERT_LT((t1.cross(t2) - n).norm(), 1e-5) << name;
      ASSERT_GE(smp.k_max(i), smp.k_min(i)) << name;
      ASSERT_TRUE(std::isfinite(smp.e_max(i)) && std::isfinite(smp.e_min(i))) << name;
      if (s->closed()) {
        ASSERT_TRUE(std::isinf(smp.boundary_distance(i)));
      } else {
        ASSERT_GE(smp.boundary_distance(i), 0);
      }
    }
    EXPECT_GT(smp.area, 0);
  }
}

TEST(MakeSurface, UnknownNameListsTheKnownOnes) {
  try {
    makeSurface("klein_bottle");
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("klein_bottle"), std::string::npos);
    for (const char* n : {"sphere", "cylinder", "torus", "ellipsoid", "monge", "rounded_box", "sharp_box"})
      EXPECT_NE(msg.find(n), std::string::npos) << n;
  }
  EXPECT_THROW(makeTorus(0.3, 0.5), std::invalid_argument);
  EXPECT_THROW(makeRoundedBox({1, 1, 0.1}, 0.2), std::invalid_argument);
  SampleParams bad;
  bad.count = 0;
  EXPECT_THROW(sampleSurface(*makeSphere(), bad), std::invalid_argument);
}
