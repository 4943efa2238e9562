// crestSignificance: the absolute test of the auto threshold, on a plane grid whose crest
// curvature is a Gaussian ridge across x plus seeded Gaussian noise of known sigma, so the
// noise estimate and z have closed-form values.
#include <crest/crest_lines.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace {

constexpr int kHalf = 100;     // grid (2 kHalf + 1)^2 on [-1, 1]^2
constexpr float kH = 0.01f;    // spacing
constexpr float kSigma = 0.01f;

struct Plane {
  Eigen::Matrix3Xf pts;
  crest::CurvatureField field;
};

// k_max = amp exp(-x^2 / w^2) + sigma N(0, 1), k_min = 0, lengths scaled by `scale` (and k by 1 / scale).
Plane ridgePlane(float amp, float w, float scale = 1.0f) {
  const int n = (2 * kHalf + 1) * (2 * kHalf + 1);
  Plane p;
  p.pts.resize(3, n);
  p.field.resize(n, crest::EstimateQuality::Ok);
  std::mt19937 rng(11);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  int i = 0;
  for (int r = -kHalf; r <= kHalf; ++r)
    for (int c = -kHalf; c <= kHalf; ++c, ++i) {
      const float x = c * kH, y = r * kH;
      p.pts.col(i) = Eigen::Vector3f(x, y, 0.0f) * scale;
      p.field.normal.col(i) = Eigen::Vector3f::UnitZ();
      p.field.t_max.col(i) = Eigen::Vector3f::UnitX();
      p.field.t_min.col(i) = Eigen::Vector3f::UnitY();
      p.field.k_max[i] = (amp * std::exp(-x * x / (w * w)) + kSigma * gauss(rng)) / scale;
      p.field.k_min[i] = 0.0f;
      p.field.e_max[i] = p.field.e_min[i] = 0.0f;
      p.field.residual[i] = 0.0f;
    }
  return p;
}

// Ridge crest points along x = x0, |y| <= 0.5 (every second grid row), running along y.
crest::CrestPoints ridgeLine(float x0, float scale = 1.0f) {
  crest::CrestPoints cp;
  const int m = 51;
  cp.position.resize(3, m);
  cp.direction.resize(3, m);
  cp.normal.resize(3, m);
  cp.type.assign(m, crest::CrestType::Ridge);
  cp.k = cp.k_other = cp.e = cp.e_other = cp.sharpness = cp.saliency = Eigen::VectorXf::Zero(m);
  cp.spacing = Eigen::VectorXf::Constant(m, kH * scale);
  cp.edge.assign(m, {0, 1});
  for (int i = 0; i < m; ++i) {
    cp.position.col(i) = Eigen::Vector3f(x0, (i - 25) * 2 * kH, 0.0f) * scale;
    cp.direction.col(i) = Eigen::Vector3f::UnitY();
    cp.normal.col(i) = Eigen::Vector3f::UnitZ();
  }
  return cp;
}

float median(Eigen::VectorXf v) {
  std::vector<float> a(v.data(), v.data() + v.size());
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return a[a.size() / 2];
}

// A ridge of width w = 2 h under the default window R = 16 h: the on-line band |s| <= 4 h holds
// the columns |x| = 0..4 h, of nearly equal size, so its median is the |x| = 2 h value
// exp(-1) amp (shifted by -0.65 sigma: the median falls in the lower quarter of that column);
// the flanks (|x| >= 8 h) are noise around 0; sigma is estimated from them.
TEST(CrestSignificance, SharpRidgeStandsOutByItsHeightOverTheNoise) {
  const Plane p = ridgePlane(1.0f, 2 * kH);
  const crest::CrestPoints cp = ridgeLine(0.0f);
  double noise = 0.0;
  const Eigen::MatrixXf z = crest::crestSignificance(p.pts, p.field, cp, {}, &noise);
  ASSERT_EQ(z.rows(), 1);
  ASSERT_EQ(z.cols(), cp.size());
  EXPECT_NEAR(noise, kSigma, 0.05 * kSigma);
  const double expect = (std::exp(-1.0) - 0.65 * kSigma) / kSigma;  // 36.1
  std::printf("sharp ridge: noise %.5f (sigma %.5f), z median %.2f min %.2f (expected %.2f)\n", noise, kSigma,
              median(z.row(0).transpose()), z.row(0).minCoeff(), expect);
  EXPECT_NEAR(median(z.row(0).transpose()), expect, 0.05 * expect);
  EXPECT_GT(z.row(0).minCoeff(), 0.8 * expect);
}

// Noise only (a Dupin-like field: k constant up to noise): medians of ~280 independent values
// move by ~0.08 sigma, so |z| stays far below the default bar of 2.5.
TEST(CrestSignificance, NoiseOnlyIsNotSignificant) {
  const Plane p = ridgePlane(0.0f, 2 * kH);
  const crest::CrestPoints cp = ridgeLine(0.0f);
  double noise = 0.0;
  const Eigen::MatrixXf z = crest::crestSignificance(p.pts, p.field, cp, {}, &noise);
  std::printf("noise only: noise %.5f, max |z| %.3f\n", noise, z.cwiseAbs().maxCoeff());
  EXPECT_NEAR(noise, kSigma, 0.05 * kSigma);
  EXPECT_LT(z.cwiseAbs().maxCoeff(), 0.5f);
  EXPECT_LT(z.row(0).maxCoeff(), crest::CrestLineParams{}.significance_min);
}

// Dimensionless: lengths x 10 and curvatures / 10 give the same z.
TEST(CrestSignificance, ScaleIndependent) {
  const Plane a = ridgePlane(1.0f, 4 * kH), b = ridgePlane(1.0f, 4 * kH, 10.0f);
  const Eigen::MatrixXf za = crest::crestSignificance(a.pts, a.field, ridgeLine(0.0f));
  const Eigen::MatrixXf zb = crest::crestSignificance(b.pts, b.field, ridgeLine(0.0f, 10.0f));
  ASSERT_EQ(za.cols(), zb.cols());
  for (int i = 0; i < za.cols(); ++i) EXPECT_NEAR(za(0, i), zb(0, i), 1e-3 * std::abs(za(0, i))) << i;
}

// More scales: one row each; a broad ridge (w = 12 h) barely rises inside R = 16 h but clearly
// inside 2 R. No surface point within the window: NaN. One flank only (the grid edge): finite.
TEST(CrestSignificance, ScalesBoundariesAndThreads) {
  const Plane p = ridgePlane(0.2f, 12 * kH);
  crest::CrestLineParams two;
  two.significance_scales = 2;
  const Eigen::MatrixXf z = crest::crestSignificance(p.pts, p.field, ridgeLine(0.0f), two);
  ASSERT_EQ(z.rows(), 2);
  std::printf("broad ridge: z median %.2f at R, %.2f at 2R\n", median(z.row(0).transpose()), median(z.row(1).transpose()));
  EXPECT_GT(median(z.row(1).transpose()), median(z.row(0).transpose()));

  crest::CrestPoints far = ridgeLine(0.0f);
  far.position.row(2).setConstant(5.0f);  // 5 units above the plane
  EXPECT_TRUE(crest::crestSignificance(p.pts, p.field, far).array().isNaN().all());
  const Eigen::MatrixXf edge = crest::crestSignificance(p.pts, p.field, ridgeLine(-1.0f));
  EXPECT_TRUE(edge.allFinite());

  crest::CrestLineParams t1, t2;
  t1.threads = 1;
  t2.threads = 2;
  const Eigen::MatrixXf a = crest::crestSignificance(p.pts, p.field, ridgeLine(0.0f), t1);
  const Eigen::MatrixXf b = crest::crestSignificance(p.pts, p.field, ridgeLine(0.0f), t2);
  EXPECT_TRUE((a.array() == b.array()).all());
}

}  // namespace
