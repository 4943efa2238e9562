// JetParams::noisy_scale: which refit the noisy points get, and Auto's per-cloud switch.
//   - Auto on a clean cloud (median first-jet residual / twice the mean nearest-neighbour
//     distance <= auto_noise_threshold) is the Noise path bit for bit, Auto on a noisy cloud the
//     Curvature path bit for bit;
//   - low noise (sigma 0.01 and 0.03 x spacing, below the 0.2): the Noise path leaves
//     most points on the first degree-4 jet of 26 samples (their eta is under noise_threshold
//     0.02), whose k error is large; the Curvature path refits every point above
//     curvature_noise_threshold 0.001.
// Metrics as in test_jet_accuracy (jet_accuracy_eval.h), 5,000 samples, seed 7.
#include "jet_accuracy_eval.h"

#include <crest/analytic_surface.h>
#include <crest/curvature.h>

#include "detail/focal_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

namespace {

using Scale = crest::JetParams::NoisyScale;

crest::SurfaceSamples samples(const std::string& surface, double noise, double outliers) {
  crest::SampleParams sp;
  sp.count = 5000;
  sp.seed = 7;
  sp.noise = noise;
  sp.outlier_fraction = outliers;
  return crest::sampleSurface(*crest::makeSurface(surface), sp);
}

crest::CurvatureResult run(const crest::SurfaceSamples& s, Scale scale) {
  crest::CurvatureInput in;
  in.points = &s.points;
  crest::CurvatureParams cp;
  cp.jet.noisy_scale = scale;
  return crest::computeCurvature(in, cp);
}

// Bitwise equality of every field (NaN == NaN).
template <typename M>
bool sameBits(const M& a, const M& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
}
bool sameField(const crest::CurvatureField& a, const crest::CurvatureField& b) {
  return sameBits(a.normal, b.normal) && sameBits(a.t_max, b.t_max) && sameBits(a.t_min, b.t_min) &&
         sameBits(a.k_max, b.k_max) && sameBits(a.k_min, b.k_min) && sameBits(a.e_max, b.e_max) &&
         sameBits(a.e_min, b.e_min) && sameBits(a.residual, b.residual) && sameBits(a.sigma_k_max, b.sigma_k_max) &&
         sameBits(a.sigma_k_min, b.sigma_k_min) && a.quality == b.quality;
}

double cloudRatio(const crest::CurvatureResult& r) {
  return crest::detail::medianNoiseRatio(r.field.residual, r.graph.meanSpacing());
}

TEST(JetScale, AutoIsTheNoisePathOnCleanClouds) {
  // The rounded box has the largest clean ratio of the analytic surfaces (its fillets), the
  // sharp box many refitted points (its edges): both must stay on the Noise path.
  for (const char* name : {"ellipsoid", "rounded_box", "sharp_box"}) {
    const crest::SurfaceSamples s = samples(name, 0.0, 0.0);
    const crest::CurvatureResult a = run(s, Scale::Auto), n = run(s, Scale::Noise);
    std::printf("%-11s clean: cloud noise ratio %.5f (Auto threshold %.4f)\n", name, cloudRatio(n),
                crest::JetParams{}.auto_noise_threshold);
    EXPECT_LT(cloudRatio(n), crest::JetParams{}.auto_noise_threshold) << name;
    EXPECT_TRUE(sameField(a.field, n.field)) << name << ": Auto differs from Noise on a clean cloud";
  }
}

TEST(JetScale, AutoIsTheCurvaturePathOnNoisyClouds) {
  const crest::SurfaceSamples s = samples("ellipsoid", 0.2, 0.02);
  const crest::CurvatureResult a = run(s, Scale::Auto), c = run(s, Scale::Curvature), n = run(s, Scale::Noise);
  std::printf("ellipsoid 0.2 + 2%% outliers: cloud noise ratio (first jets) %.4f\n", cloudRatio(n));
  EXPECT_TRUE(sameField(a.field, c.field)) << "Auto differs from Curvature on a noisy cloud";
  EXPECT_FALSE(sameField(a.field, n.field));
}

TEST(JetScale, LowNoiseCurvaturePathRefitsWhatTheNoisePathLeaves) {
  crest_test::printMetricsHeader();
  // Measured (Auto) + ~10 %; the Noise path's figures are printed next to them:
  //                   Noise k_max / k_min    Auto k_max / k_min
  //   ellipsoid 0.01    0.154 / 0.472         0.037 / 0.038
  //   ellipsoid 0.03    0.217 / 0.633         0.044 / 0.049
  //   monge 0.01        0.456 / 0.460         0.059 / 0.068
  //   monge 0.03        0.652 / 0.743         0.071 / 0.087
  const struct { const char* name; double noise, k_max, k_min, e_max, e_min; } cases[] = {
      {"ellipsoid", 0.01, 0.041, 0.042, 0.30, 0.34},
      {"ellipsoid", 0.03, 0.049, 0.054, 0.35, 0.43},
      {"monge", 0.01, 0.065, 0.075, 0.68, 0.15},
      {"monge", 0.03, 0.078, 0.096, 0.71, 0.21}};
  for (const auto& c : cases) {
    const auto surf = crest::makeSurface(c.name);
    const crest::SurfaceSamples s = samples(c.name, c.noise, 0.0);
    const crest::CurvatureResult n = run(s, Scale::Noise), a = run(s, Scale::Auto);
    const auto mn = crest_test::evaluateField(s, n.field, surf->closed(), 0.15);
    const auto ma = crest_test::evaluateField(s, a.field, surf->closed(), 0.15);
    const std::string label = std::string(c.name) + " " + std::to_string(c.noise).substr(0, 4);
    crest_test::printMetrics(label + " Noise", mn);
    crest_test::printMetrics(label + " Auto", ma);
    EXPECT_GT(cloudRatio(n), crest::JetParams{}.auto_noise_threshold) << label;
    EXPECT_EQ(ma.invalid, 0) << label;
    EXPECT_LE(ma.k_max, c.k_max) << label;
    EXPECT_LE(ma.k_min, c.k_min) << label;
    EXPECT_LE(ma.e_max, c.e_max) << label;
    EXPECT_LE(ma.e_min, c.e_min) << label;
    EXPECT_LE(3.0 * ma.k_pair, mn.k_pair) << label << ": Auto must beat the Noise path 3x on k";
    EXPECT_GE(ma.outward, 0.99) << label;
  }
}

}  // namespace
