// The per-point jet kernel against exact Monge patches:
// z = -1/2 (k1 x^2 + k2 y^2) - 1/6 (e1 x^3 + 3 b1 x^2 y + 3 b2 x y^2 + e2 y^3) - q x^2 y^2 / 4
// with the normal +z, so (convex positive) k_max = k1 along +x, k_min = k2 along +y,
// e_max = e1, e_min = e2 at the origin. Patches are rotated and moved so no axis is special.
#include <crest/analytic_surface.h>
#include <crest/jet_fit.h>
#include <crest/normals.h>

#include "detail/jet_kernel.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace {

struct Patch {
  double k1 = 1.0, k2 = 0.3, e1 = 0.5, b1 = 0.2, b2 = -0.1, e2 = 0.3, q = 0.4;
  double z(double x, double y) const {
    return -0.5 * (k1 * x * x + k2 * y * y) - (e1 * x * x * x + 3 * b1 * x * x * y + 3 * b2 * x * y * y + e2 * y * y * y) / 6.0 -
           q * x * x * y * y / 4.0;
  }
};

struct Sampled {
  Eigen::Vector3f p, n;
  Eigen::Matrix3Xf nbrs;
  Eigen::Matrix3d R;
};

// count samples uniform in a disk of radius rd around the origin (plus the origin itself as p),
// rotated by a random rotation R and shifted; noise along z.
Sampled samplePatch(const Patch& s, int count, double rd, double noise, double outliers, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> G(0.0, 1.0);
  Sampled out;
  out.R = Eigen::Quaterniond(G(rng), G(rng), G(rng), G(rng)).normalized().toRotationMatrix();
  const Eigen::Vector3d shift(3.0, -2.0, 5.0);
  out.nbrs.resize(3, count);
  int k = 0;
  while (k < count) {
    const double x = U(rng) * rd, y = U(rng) * rd;
    if (x * x + y * y > rd * rd) continue;
    double z = s.z(x, y) + noise * G(rng);
    if (U(rng) * 0.5 + 0.5 < outliers) z += (U(rng) > 0 ? 1 : -1) * rd * (0.3 + 0.3 * (U(rng) + 1));
    out.nbrs.col(k++) = (out.R * Eigen::Vector3d(x, y, z) + shift).cast<float>();
  }
  out.p = shift.cast<float>();
  out.n = (out.R * Eigen::Vector3d::UnitZ()).cast<float>();
  return out;
}

double angleDeg(const Eigen::Vector3f& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(double(a.normalized().cast<double>().dot(b))))) * 180.0 / M_PI;
}

TEST(JetFit, ExactMongePatchSignsAndValues) {
  const Patch s;
  crest::JetParams prm;
  prm.robust = crest::RobustLoss::None;
  for (int deg : {3, 4}) {
    prm.degree = deg;
    const Sampled smp = samplePatch(s, 60, 0.15, 0.0, 0.0, 3u + deg);
    // A tilted guess: the fit must find the true normal.
    const Eigen::Vector3f guess = (smp.n + 0.1f * smp.R.col(0).cast<float>()).normalized();
    const crest::JetFit f = crest::fitJet(smp.p, smp.nbrs, guess, prm);
    ASSERT_TRUE(f.ok()) << crest::toString(f.quality);
    const double tol_k = deg == 4 ? 2e-4 : 5e-3;
    EXPECT_NEAR(f.k_max, s.k1, tol_k) << "degree " << deg;
    EXPECT_NEAR(f.k_min, s.k2, tol_k) << "degree " << deg;
    EXPECT_LT(angleDeg(f.normal, smp.R.col(2)), 0.05);
    EXPECT_GT(f.normal.dot(smp.n), 0.99f);
    EXPECT_LT(angleDeg(f.t_max, smp.R.col(0)), deg == 4 ? 0.05 : 1.0);
    EXPECT_NEAR(f.t_max.cross(f.t_min).dot(f.normal), 1.0f, 1e-5f);
    // e follows the stored orientation of t.
    const float sx = f.t_max.dot(smp.R.col(0).cast<float>()) > 0 ? 1.f : -1.f;
    const float sy = f.t_min.dot(smp.R.col(1).cast<float>()) > 0 ? 1.f : -1.f;
    const double tol_e = deg == 4 ? 0.01 : 0.1;
    EXPECT_NEAR(sx * f.e_max, s.e1, tol_e) << "degree " << deg;
    EXPECT_NEAR(sy * f.e_min, s.e2, tol_e) << "degree " << deg;
  }
}

// JetParams::refit_tilt: the refit in the frame of the fitted normal is skipped only where that
// normal is within refit_tilt of the guess. A guess 0.1 off (tilt 0.1 > 0.003) is refitted: the
// same bits as refit_tilt = 0 (always refit). A guess 0.001 off is not refitted, and the fit in
// the guess frame is as exact as the refitted one on the exact quartic patch.
TEST(JetFit, RefitSkippedOnlyWhereTheNormalBarelyMoved) {
  const Patch s;
  crest::JetParams skip, always;
  always.refit_tilt = 0.0;
  ASSERT_EQ(skip.refit_tilt, 0.003);
  const Sampled smp = samplePatch(s, 60, 0.15, 0.0, 0.0, 7u);
  auto bits = [](const crest::JetFit& f) {
    const float v[] = {f.k_max, f.k_min, f.e_max, f.e_min, f.normal.x(), f.normal.y(), f.normal.z(), f.t_max.x(), f.residual};
    return std::vector<float>(v, v + 9);
  };
  const Eigen::Vector3f far = (smp.n + 0.1f * smp.R.col(0).cast<float>()).normalized();
  const crest::JetFit a = crest::fitJet(smp.p, smp.nbrs, far, skip), b = crest::fitJet(smp.p, smp.nbrs, far, always);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(bits(a), bits(b));
  const Eigen::Vector3f near = (smp.n + 0.001f * smp.R.col(0).cast<float>()).normalized();
  const crest::JetFit c = crest::fitJet(smp.p, smp.nbrs, near, skip), d = crest::fitJet(smp.p, smp.nbrs, near, always);
  ASSERT_TRUE(c.ok() && d.ok());
  EXPECT_NE(bits(c), bits(d));  // not refitted: another frame, other rounding
  for (const crest::JetFit* f : {&c, &d}) {
    EXPECT_NEAR(f->k_max, s.k1, 2e-4);
    EXPECT_NEAR(f->k_min, s.k2, 2e-4);
    EXPECT_LT(angleDeg(f->normal, smp.R.col(2)), 0.05);
    EXPECT_NEAR(std::abs(f->e_max), s.e1, 0.01);
    EXPECT_NEAR(std::abs(f->e_min), s.e2, 0.01);
  }
  EXPECT_NEAR(c.k_max, d.k_max, 1e-5);
  EXPECT_NEAR(c.k_min, d.k_min, 1e-5);
  EXPECT_NEAR(c.e_max, d.e_max, 1e-4);
  EXPECT_NEAR(c.e_min, d.e_min, 1e-4);
  crest::JetParams bad;
  bad.refit_tilt = -1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(JetFit, SphereIsConvexPositiveWithOutwardNormal) {
  const double R = 2.0;
  std::mt19937 rng(5);
  std::normal_distribution<double> G(0.0, 1.0);
  Eigen::Matrix3Xf nb(3, 40);
  for (int i = 0; i < 40; ++i) {
    Eigen::Vector3d d(G(rng) * 0.1, G(rng) * 0.1, 1.0);
    nb.col(i) = (R * d.normalized()).cast<float>();
  }
  const Eigen::Vector3f p(0, 0, float(R));
  crest::JetFit f = crest::fitJet(p, nb, Eigen::Vector3f(0, 0, 1));
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f.k_max, 1.0 / R, 1e-3);
  EXPECT_NEAR(f.k_min, 1.0 / R, 1e-3);
  EXPECT_NEAR(f.e_max, 0.0, 1e-2);
  // Inward guess: the same surface seen from inside is concave.
  f = crest::fitJet(p, nb, Eigen::Vector3f(0, 0, -1));
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f.k_max, -1.0 / R, 1e-3);
  EXPECT_LT(f.normal.z(), 0.0f);
}

TEST(JetFit, RobustLossesRejectOutliers) {
  const Patch s;
  const int trials = 40;
  double err[4] = {};
  const crest::RobustLoss losses[4] = {crest::RobustLoss::None, crest::RobustLoss::Huber, crest::RobustLoss::Tukey,
                                       crest::RobustLoss::Welsch};
  for (int t = 0; t < trials; ++t) {
    const Sampled smp = samplePatch(s, 80, 0.3, 0.002, 0.08, 100u + t);
    for (int l = 0; l < 4; ++l) {
      crest::JetParams prm;
      prm.degree = 3;
      prm.robust = losses[l];
      const crest::JetFit f = crest::fitJet(smp.p, smp.nbrs, smp.n, prm);
      ASSERT_TRUE(f.ok());
      err[l] += std::pow(f.k_max - s.k1, 2) + std::pow(f.k_min - s.k2, 2);
    }
  }
  for (int l = 0; l < 4; ++l) {
    err[l] = std::sqrt(err[l] / (2 * trials));
    std::printf("loss %-7s rms k error %.4f\n", crest::toString(losses[l]), err[l]);
  }
  EXPECT_LT(err[2], 0.25 * err[0]);  // Tukey
  EXPECT_LT(err[3], 0.25 * err[0]);  // Welsch
  EXPECT_LT(err[1], err[0]);         // Huber
}

TEST(JetFit, FailuresAreFlaggedNotZero) {
  Eigen::Matrix3Xf nb(3, 4);
  nb.setRandom();
  crest::JetFit f = crest::fitJet(Eigen::Vector3f::Zero(), nb, Eigen::Vector3f::UnitZ());
  EXPECT_EQ(f.quality, crest::EstimateQuality::TooFewNeighbors);
  EXPECT_TRUE(std::isnan(f.k_max));
  EXPECT_TRUE(std::isnan(f.sigma_k_max) && std::isnan(f.sigma_k_min));
  f = crest::fitJet(Eigen::Vector3f::Constant(NAN), nb, Eigen::Vector3f::UnitZ());
  EXPECT_EQ(f.quality, crest::EstimateQuality::NonFinitePoint);
  // Collinear samples: the 2D fit is singular.
  Eigen::Matrix3Xf line(3, 30);
  for (int i = 0; i < 30; ++i) line.col(i) << float(i + 1) * 0.01f, 0.0f, 0.0f;
  f = crest::fitJet(Eigen::Vector3f::Zero(), line, Eigen::Vector3f::UnitZ());
  EXPECT_NE(f.quality, crest::EstimateQuality::Ok);
  EXPECT_TRUE(std::isnan(f.k_max));
}

// The predicted sigma_k of a fit is its variance, not its bias: on a patch the polynomial
// represents exactly (quadratic for degrees 2 and 3, the quartic Patch for degree 4) the spread of
// k over many noisy draws must match the rms of the predicted sigma, with and without the
// robust loss (whose weights and MAD scale enter the prediction), and with outliers.
TEST(JetFit, PredictedSigmaMatchesMonteCarloSpread) {
  Patch quad;
  quad.e1 = quad.b1 = quad.b2 = quad.e2 = quad.q = 0.0;
  const Patch quartic;
  const int trials = 400;
  for (int deg : {2, 3, 4})
    for (crest::RobustLoss loss : {crest::RobustLoss::None, crest::RobustLoss::Tukey})
      for (double outliers : {0.0, 0.05}) {
        if (loss == crest::RobustLoss::None && outliers > 0) continue;
        crest::JetParams prm;
        prm.degree = deg;
        prm.robust = loss;
        const Patch& s = deg == 4 ? quartic : quad;
        double m[2] = {}, m2[2] = {}, p2[2] = {};
        int n = 0;
        for (int t = 0; t < trials; ++t) {
          const Sampled smp = samplePatch(s, 100, 0.3, 0.003, outliers, 1000u + t);
          const crest::JetFit f = crest::fitJet(smp.p, smp.nbrs, smp.n, prm);
          ASSERT_TRUE(f.ok());
          ASSERT_TRUE(std::isfinite(f.sigma_k_max) && std::isfinite(f.sigma_k_min));
          const double k[2] = {f.k_max, f.k_min}, sg[2] = {f.sigma_k_max, f.sigma_k_min};
          for (int a = 0; a < 2; ++a) {
            m[a] += k[a];
            m2[a] += k[a] * k[a];
            p2[a] += sg[a] * sg[a];
          }
          ++n;
        }
        for (int a = 0; a < 2; ++a) {
          const double spread = std::sqrt(std::max(0.0, m2[a] / n - (m[a] / n) * (m[a] / n)));
          const double predicted = std::sqrt(p2[a] / n);
          std::printf("degree %d %-5s outliers %.2f %s: spread %.5f predicted %.5f ratio %.3f\n", deg,
                      crest::toString(loss), outliers, a ? "k_min" : "k_max", spread, predicted, spread / predicted);
          EXPECT_GT(spread / predicted, 0.8) << "degree " << deg << " " << crest::toString(loss) << " " << outliers;
          EXPECT_LT(spread / predicted, 1.25) << "degree " << deg << " " << crest::toString(loss) << " " << outliers;
        }
      }
}

TEST(JetKernel, PivotedLdltMatchesEigenLdlt) {
  // The IRLS kernel's fixed-size LDL^T must pick Eigen::LDLT's pivots and give its D (the
  // condition estimate) and solutions: a well-posed SPD matrix, an ill-conditioned one (the
  // monomial Gram matrix of clustered samples) and a singular PSD one.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  using Mat = Eigen::Matrix<double, 15, 15>;
  using Vec = Eigen::Matrix<double, 15, 1>;
  Eigen::Matrix<double, 15, 40> B;
  for (int i = 0; i < B.size(); ++i) B(i) = g(rng);
  Eigen::Matrix<double, 15, 40> V;  // monomials x^a y^b, |x|, |y| <= 0.1
  for (int c = 0; c < 40; ++c) {
    const double x = 0.1 * std::tanh(g(rng)), y = 0.1 * std::tanh(g(rng));
    int r = 0;
    for (int t = 0; t <= 4; ++t)
      for (int b = 0; b <= t; ++b) V(r++, c) = std::pow(x, t - b) * std::pow(y, b);
  }
  Eigen::Matrix<double, 15, 10> R;
  for (int i = 0; i < R.size(); ++i) R(i) = g(rng);
  const Mat cases[] = {B * B.transpose(), V * V.transpose(), R * R.transpose()};
  for (int c = 0; c < 3; ++c) {
    const Mat& A = cases[c];
    Vec rhs;
    for (int i = 0; i < 15; ++i) rhs[i] = g(rng);
    const Eigen::LDLT<Mat> ref(A);
    crest::detail::PivotedLdlt<15> ours;
    EXPECT_EQ(ours.compute(A), ref.info() == Eigen::Success) << c;
    for (int k = 0; k < 15; ++k) EXPECT_EQ(ours.t[k], ref.transpositionsP().indices()[k]) << c << " pivot " << k;
    const Vec d = ours.vectorD(), dr = ref.vectorD();
    for (int k = 0; k < 15; ++k) EXPECT_NEAR(d[k], dr[k], 1e-9 * dr.cwiseAbs().maxCoeff()) << c << " D " << k;
    if (c < 2) {  // solutions of the regular systems agree to the conditioning
      const Vec x = ours.solve(rhs), xr = ref.solve(rhs);
      const double tol = c == 0 ? 1e-10 : 1e-4;
      EXPECT_LE((x - xr).norm(), tol * xr.norm()) << c;
      EXPECT_LE((A * x - rhs).norm(), (c == 0 ? 1e-10 : 1e-6) * rhs.norm()) << c;
    }
    // The 3 x 3 inverse block behind sigma_k (forward substitutions only) is that of the
    // pseudo-inverse the full solves give, for every position of the block.
    const Mat inv = ours.inverse();
    for (int first = 0; first + 3 <= 15; first += 3) {
      const Eigen::Matrix3d blk = ours.inverseBlock3(first);
      const Eigen::Matrix3d ref_blk = inv.block(first, first, 3, 3);
      EXPECT_LE((blk - ref_blk).norm(), 1e-9 * ref_blk.norm() + 1e-300) << c << " block " << first;
    }
  }
}

TEST(JetFit, ParamsValidate) {
  crest::JetParams p;
  p.degree = 5;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  for (double crest::JetParams::*f :
       {&crest::JetParams::quartic_debias_max, &crest::JetParams::quartic_debias_min, &crest::JetParams::quartic_debias_wrap,
        &crest::JetParams::quartic_blend_variance, &crest::JetParams::quartic_blend_anisotropy,
        &crest::JetParams::quartic_blend_residual, &crest::JetParams::quartic_blend_wrap,
        &crest::JetParams::quartic_blend_gate, &crest::JetParams::refit_outlier_cut}) {
    crest::JetParams q;
    q.*f = -0.1;
    EXPECT_THROW(q.validate(), std::invalid_argument);
    q.*f = 0.0;  // 0: the behaviour before (no de-biasing where the quartic check replaced k; no k_min blend; no outlier rejection)
    EXPECT_NO_THROW(q.validate());
  }
  for (auto set : {+[](crest::JetParams& q) { q.smoothing_order = 4; }, +[](crest::JetParams& q) { q.smoothing_wide_neighbors = -1; },
                   +[](crest::JetParams& q) { q.smoothing_wide_order = 4; }, +[](crest::JetParams& q) { q.smoothing_wide_sigmas = -1.0; },
                   +[](crest::JetParams& q) { q.smoothing_wide_step = 1.5; }}) {
    crest::JetParams q;
    EXPECT_NO_THROW(q.validate());
    set(q);
    EXPECT_THROW(q.validate(), std::invalid_argument);
  }
  EXPECT_EQ(crest::robustLossFromString("welsch"), crest::RobustLoss::Welsch);
  EXPECT_THROW(crest::robustLossFromString("l1"), std::invalid_argument);
}

}  // namespace

// The cloud estimator, both stages (noisy samples trigger the per-point rescaling), gives
// bit-identical results with 1 and 2 threads.
TEST(JetCurvature, SameResultWithOneAndTwoThreads) {
  const auto surf = crest::makeSurface("ellipsoid");
  crest::SampleParams sp;
  sp.count = 3000;
  sp.seed = 3;
  sp.noise = 0.2;
  sp.outlier_fraction = 0.02;
  const auto s = crest::sampleSurface(*surf, sp);
  const crest::NeighborGraph g = crest::buildNeighborGraph(s.points, crest::NeighborhoodParams::knn(20), 1);
  crest::NormalParams np;
  const crest::NormalResult nr = crest::estimateNormals(s.points, g, np);
  const crest::CurvatureField a = crest::estimateJetCurvature(s.points, g, nr.normals, {}, 1);
  const crest::CurvatureField b = crest::estimateJetCurvature(s.points, g, nr.normals, {}, 2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_GT(a.countValid(), 2900);
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), sizeof(*x.data()) * x.size()) == 0;
  };
  EXPECT_TRUE(same(a.k_max, b.k_max));
  EXPECT_TRUE(same(a.k_min, b.k_min));
  EXPECT_TRUE(same(a.e_max, b.e_max));
  EXPECT_TRUE(same(a.e_min, b.e_min));
  EXPECT_TRUE(same(a.t_max, b.t_max));
  EXPECT_TRUE(same(a.normal, b.normal));
  EXPECT_TRUE(a.quality == b.quality);
}
