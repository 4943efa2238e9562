// Extremalities from the gradient of the k field (crest/extremality.h): exact values on analytic
// surfaces fed with their exact k and t, the conventions (sign follows t, umbilics and invalid
// points never a silent zero), and the pipeline hook (computeCurvature's extremality_mode Auto
// on noisy jets, off on clean clouds).
#include "jet_accuracy_eval.h"

#include <crest/analytic_surface.h>
#include <crest/curvature.h>
#include <crest/curvature_estimation.h>
#include <crest/extremality.h>
#include <crest/neighbor_graph.h>

#include "detail/focal_kernels.h"  // medianNoiseRatio
#include "support/pcl_cloud.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <limits>
#include <stdexcept>

namespace {

struct Exact {
  crest::SurfaceSamples s;
  crest::NeighborGraph graph;
  crest::CurvatureField field;  ///< exact k, t, normal; e_max / e_min = `input_e`; sigma_k NaN
};

// Clean samples with their exact fields, as if an estimator had returned them.
Exact exactField(const std::string& surface, int count, float input_e = std::numeric_limits<float>::quiet_NaN()) {
  Exact x;
  crest::SampleParams sp;
  sp.count = count;
  sp.seed = 3;
  x.s = crest::sampleSurface(*crest::makeSurface(surface), sp);
  x.graph = crest::buildNeighborGraph(x.s.points, crest::NeighborhoodParams::knn(20), 1);
  x.field.resize(count, crest::EstimateQuality::Ok);
  x.field.normal = x.s.normals;
  x.field.t_max = x.s.t_max;
  x.field.t_min = x.s.t_min;
  x.field.k_max = x.s.k_max;
  x.field.k_min = x.s.k_min;
  x.field.e_max.setConstant(input_e);
  x.field.e_min.setConstant(input_e);
  x.field.residual.setZero();
  return x;
}

// The jets alone (extremality post-pass off) on a sample: the field the post-pass reads.
crest::CurvatureResult jetsAlone(const crest::SurfaceSamples& s, crest::CurvatureParams cp = {}) {
  crest::CurvatureInput in;
  in.points = &s.points;
  cp.extremality_mode = crest::ExtremalityMode::Off;
  return crest::computeCurvature(in, cp);
}

// Signed relative L2 of e against the exact e (same t orientation), over points whose e came
// from the gradient and that lie farther than `margin` from a patch boundary.
double signedRel(const Exact& x, const crest::ExtremalityResult& r, bool max_dir, double margin = 0.0) {
  double d = 0, e = 0;
  for (int i = 0; i < x.s.size(); ++i) {
    if (r.source[i] != static_cast<std::uint8_t>(crest::ExtremalitySource::Gradient)) continue;
    if (!(x.s.boundary_distance[i] > margin)) continue;
    const double est = max_dir ? r.e_max[i] : r.e_min[i], ex = max_dir ? x.s.e_max[i] : x.s.e_min[i];
    d += (est - ex) * (est - ex);
    e += ex * ex;
  }
  return std::sqrt(d / e);
}

// Ellipsoid (1.5, 1, 0.6), 5,000 samples, exact k and t: the gradient of k along t is e, sign
// included. Measured: e_max 0.165, e_min 0.127 (the bias of a plane over a 16-spacing ring on
// which k is not linear; radius 8: 0.130 / 0.073). Near-umbilic points keep their input e, and
// so do ~120 points near the tight rim whose ring the feature cut (normal_limit) shortens.
TEST(Extremality, EllipsoidExactCurvatureGivesExactExtremalities) {
  const Exact x = exactField("ellipsoid", 5000);
  const crest::ExtremalityResult r = crest::estimateExtremalities(x.s.points, x.field, x.graph);
  const double emax = signedRel(x, r, true), emin = signedRel(x, r, false);
  const int grad = r.countFrom(crest::ExtremalitySource::Gradient), umb = r.countFrom(crest::ExtremalitySource::NearUmbilic);
  const int feature = r.countFrom(crest::ExtremalitySource::NearFeature);
  std::printf("ellipsoid exact k: signed rel L2 e_max %.4f e_min %.4f; gradient %d, near-umbilic %d, near-feature %d\n",
              emax, emin, grad, umb, feature);
  // Ring 24 (the default with the fine ring of 8, which needs sigma_k and so only takes over
  // where the feature cut shortens the ring): 0.173 / 0.152, every point a gradient (ring 16
  // alone: 0.165 / 0.127, 4878 points).
  EXPECT_LE(emax, 0.19);
  EXPECT_LE(emin, 0.167);
  EXPECT_GE(grad, 4850);  // measured 5000
  EXPECT_EQ(grad + umb + feature, 5000);
  // A finer ring has less bias (it is the curvature of k over the ring).
  crest::ExtremalityParams fine;
  fine.radius_factor = 8;
  fine.fine_radius_factor = 0;
  const crest::ExtremalityResult rf = crest::estimateExtremalities(x.s.points, x.field, x.graph, fine);
  const double fmax = signedRel(x, rf, true), fmin = signedRel(x, rf, false);
  std::printf("ellipsoid exact k, radius 8: e_max %.4f e_min %.4f\n", fmax, fmin);
  EXPECT_LE(fmax, 0.82 * emax);  // measured 0.75x
  EXPECT_LE(fmin, 0.65 * emin);  // 0.58x
}

// Torus (R 1, r 0.4): e = 0 everywhere, but k_min = cos v / (R + r cos v) changes fast along
// t_max (the meridian): d k_min / ds = -R sin v / (r (R + r cos v)^2). The gradient must not
// leak that cross derivative into e_min (nor anything into e_max, k_max = 1/r is constant).
TEST(Extremality, TorusCrossDerivativeDoesNotLeak) {
  const Exact x = exactField("torus", 5000);
  const crest::ExtremalityResult r = crest::estimateExtremalities(x.s.points, x.field, x.graph);
  double cross = 0, emax = 0, emin = 0;
  int n = 0;
  for (int i = 0; i < x.s.size(); ++i) {
    if (r.source[i] != 0) continue;
    const double v = x.s.uv(1, i);
    cross += std::pow(1.0 * std::sin(v) / (0.4 * std::pow(1.0 + 0.4 * std::cos(v), 2)), 2);
    emax += double(r.e_max[i]) * r.e_max[i];
    emin += double(r.e_min[i]) * r.e_min[i];
    ++n;
  }
  cross = std::sqrt(cross / n);
  emax = std::sqrt(emax / n);
  emin = std::sqrt(emin / n);
  std::printf("torus exact k: rms |e_max| %.4f |e_min| %.4f against rms cross derivative %.3f (%d points)\n", emax,
              emin, cross, n);
  EXPECT_EQ(n, 5000);
  EXPECT_LE(emax, 1e-4);          // k_max constant: exact up to float rounding
  EXPECT_LE(emin, 0.018 * cross);  // measured 1.6 % (0.033 of 2.05)
  EXPECT_GE(cross, 1.0);
}

// Flipping t flips e; the magnitude does not move.
TEST(Extremality, SignFollowsDirection) {
  Exact x = exactField("ellipsoid", 3000);
  const crest::ExtremalityResult a = crest::estimateExtremalities(x.s.points, x.field, x.graph);
  for (int i = 0; i < x.s.size(); i += 2) {  // every other point: t_max x t_min = n still holds
    x.field.t_max.col(i) *= -1.0f;
    x.field.t_min.col(i) *= -1.0f;
  }
  const crest::ExtremalityResult b = crest::estimateExtremalities(x.s.points, x.field, x.graph);
  int checked = 0;
  for (int i = 0; i < x.s.size(); ++i) {
    if (a.source[i] != 0) continue;
    const float s = i % 2 == 0 ? -1.0f : 1.0f;
    EXPECT_NEAR(b.e_max[i], s * a.e_max[i], 1e-4f * (1.0f + std::abs(a.e_max[i]))) << i;
    EXPECT_NEAR(b.e_min[i], s * a.e_min[i], 1e-4f * (1.0f + std::abs(a.e_min[i]))) << i;
    ++checked;
  }
  EXPECT_GT(checked, 2700);  // measured 2743 (the rest near-umbilic or near the rim: NearFeature)
}

// Sphere: umbilic everywhere, t undefined: every point keeps its input e (here NaN and 0.25),
// flagged; an invalid point stays NaN and Invalid.
TEST(Extremality, UmbilicsAndInvalidPointsKeepTheirInput) {
  for (const float input : {std::numeric_limits<float>::quiet_NaN(), 0.25f}) {
    Exact x = exactField("sphere", 2000, input);
    x.field.invalidate(7, crest::EstimateQuality::FitFailed);
    const crest::ExtremalityResult r = crest::estimateExtremalities(x.s.points, x.field, x.graph);
    EXPECT_EQ(r.countFrom(crest::ExtremalitySource::NearUmbilic), 1999);
    EXPECT_EQ(r.source[7], static_cast<std::uint8_t>(crest::ExtremalitySource::Invalid));
    EXPECT_TRUE(std::isnan(r.e_max[7]) && std::isnan(r.e_min[7]));
    for (int i = 0; i < 2000; ++i) {
      if (i == 7) continue;
      if (std::isnan(input)) {
        EXPECT_TRUE(std::isnan(r.e_max[i]) && std::isnan(r.e_min[i])) << i;
      } else {
        EXPECT_EQ(r.e_max[i], input) << i;
        EXPECT_EQ(r.e_min[i], input) << i;
      }
    }
  }
}

TEST(Extremality, BadParametersThrow) {
  const Exact x = exactField("sphere", 200);
  crest::ExtremalityParams p;
  p.radius_factor = 0;
  EXPECT_THROW(crest::estimateExtremalities(x.s.points, x.field, x.graph, p), std::invalid_argument);
  p = {};
  p.degree = 3;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.input_weight_min = 1.5;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.max_samples = 5;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.fine_radius_factor = p.radius_factor;  // the fine ring must be inside the ring
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.fine_sigmas = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.shape_neighbors = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.shape_sigmas = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.shape_level = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.shape_bias_sigmas = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.shape_bias_gap = std::numeric_limits<double>::infinity();
  EXPECT_THROW(p.validate(), std::invalid_argument);
  const Eigen::Matrix3Xf fewer = x.s.points.leftCols(100);
  EXPECT_THROW(crest::estimateExtremalities(fewer, x.field, x.graph), std::invalid_argument);
  EXPECT_EQ(crest::extremalityModeFromString("auto"), crest::ExtremalityMode::Auto);
  EXPECT_THROW(crest::extremalityModeFromString("yes"), std::invalid_argument);
}

// 5,000 seeded samples through computeCurvature twice: defaults (extremality_mode Auto) and Off.
struct AutoAndOff {
  crest::SurfaceSamples s;
  crest::CurvatureResult a, b;  ///< Auto, Off
};
AutoAndOff autoAndOff(const char* surface, double noise, double outliers) {
  AutoAndOff r;
  r.s = crest_test::seededSamples(surface, noise, outliers);
  crest::CurvatureInput in;
  in.points = &r.s.points;
  crest::CurvatureParams off;
  off.extremality_mode = crest::ExtremalityMode::Off;
  r.a = crest::computeCurvature(in);
  r.b = crest::computeCurvature(in, off);
  return r;
}

// The pipeline hook on the issue-3 noisy case (0.2 x spacing + 2 % outliers, 5k ellipsoid):
// Auto turns the post-pass on and |e| falls from the jets' 0.58 / 0.71 to 0.25 / 0.32; k, t and
// everything else are the jets' bit for bit; 1 and 2 threads agree bit for bit.
TEST(ExtremalityPipeline, NoisyEllipsoidAutoBeatsJetExtremalities) {
  const AutoAndOff r = autoAndOff("ellipsoid", 0.2, 0.02);
  const crest::SurfaceSamples& s = r.s;
  const crest::CurvatureResult &a = r.a, &b = r.b;
  crest_test::printMetricsHeader();
  const auto ma = crest_test::evaluateField(s, a.field, true, 0.0), mb = crest_test::evaluateField(s, b.field, true, 0.0);
  crest_test::printMetrics("ellipsoid noisy auto", ma);
  crest_test::printMetrics("ellipsoid noisy jet e", mb);
  EXPECT_EQ(ma.invalid, 0);
  EXPECT_LE(ma.e_max, 0.27);   // measured 0.246 + ~10 % (ring 16 alone: 0.293); issue 3 bar 0.4
  EXPECT_LE(ma.e_min, 0.355);  // 0.322 (ring 16 alone: 0.383)
  EXPECT_LE(ma.e_max, 0.6 * mb.e_max);
  EXPECT_LE(ma.e_min, 0.6 * mb.e_min);
  ASSERT_EQ(a.field.quality, b.field.quality);
  int same_k = 0, changed_e = 0, valid = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (!a.field.valid(i)) continue;
    ++valid;
    same_k += a.field.k_max[i] == b.field.k_max[i] && a.field.k_min[i] == b.field.k_min[i] &&
              a.field.t_max.col(i) == b.field.t_max.col(i) && a.field.normal.col(i) == b.field.normal.col(i);
    changed_e += a.field.e_max[i] != b.field.e_max[i];
  }
  EXPECT_EQ(same_k, valid);
  EXPECT_GT(changed_e, valid * 9 / 10);
  // The hook is exactly the functional core on the jets' field (input order), any thread count.
  const crest::ExtremalityResult r1 = crest::estimateExtremalities(s.points, b.field, b.graph, {}, 1);
  const crest::ExtremalityResult r2 = crest::estimateExtremalities(s.points, b.field, b.graph, {}, 2);
  EXPECT_EQ(r1.source, r2.source);
  EXPECT_TRUE((r1.e_max.array() == r2.e_max.array() || (r1.e_max.array().isNaN() && r2.e_max.array().isNaN())).all());
  EXPECT_TRUE((r1.e_min.array() == r2.e_min.array() || (r1.e_min.array().isNaN() && r2.e_min.array().isNaN())).all());
  int differ = 0;
  for (int i = 0; i < s.size(); ++i)
    if (a.field.valid(i) && std::abs(r1.e_max[i] - a.field.e_max[i]) > 1e-5f * (1.0f + std::abs(r1.e_max[i]))) ++differ;
  EXPECT_EQ(differ, 0);
  std::printf("sources: gradient %d, near-umbilic %d, too few %d, failed %d, invalid %d\n",
              r1.countFrom(crest::ExtremalitySource::Gradient), r1.countFrom(crest::ExtremalitySource::NearUmbilic),
              r1.countFrom(crest::ExtremalitySource::TooFewSamples), r1.countFrom(crest::ExtremalitySource::FitFailed),
              r1.countFrom(crest::ExtremalitySource::Invalid));
}

// The fine ring (ExtremalityParams::fine_radius_factor) on the issue-3 noisy clouds (5k, 0.2 x
// spacing + 2 % box outliers, seed 7, the jets' field with the default and with the opt-in
// quadratic smoothing): a ring of 24 with a fine ring of 8 mixed in by significance against the
// ring of 16 alone. Measured (|e_max| / |e_min| relative L2; sphere: rms |e|), default jets:
// Monge 0.587 / 0.397 -> 0.535 / 0.310, ellipsoid 0.292 / 0.382 -> 0.246 / 0.322, sphere 0.072 /
// 0.066 -> 0.053 / 0.047; opt-in smoothing, Monge 0.552 / 0.383 -> 0.470 / 0.298. Asserted at
// measured + ~10 % and strictly better than the ring alone. Monge |e_max| is still above the
// issue-3 bar 0.4.
TEST(ExtremalityPipeline, FineRingCutsTheBiasOnNoisyClouds) {
  crest::ExtremalityParams ring;  // the ring alone
  ring.radius_factor = 16;
  ring.fine_radius_factor = 0;
  ring.shape_neighbors = 0;  // the rings as they were measured, without the shape-operator slope
  crest::ExtremalityParams two = ring;
  two.radius_factor = 24;
  two.fine_radius_factor = 8;
  two.fine_sigmas = 4;
  const struct {
    const char* name;
    bool smoothing;
    double e_max, e_min;  // limits of the two rings
  } cases[] = {{"monge", false, 0.59, 0.34}, {"ellipsoid", false, 0.27, 0.355}, {"sphere", false, 0.058, 0.052},
               {"monge", true, 0.52, 0.33}};
  crest_test::printMetricsHeader();
  for (const auto& c : cases) {
    const crest::SurfaceSamples s = crest_test::seededSamples(c.name, 0.2, 0.02);
    crest::CurvatureParams cp;
    if (c.smoothing) {
      cp.jet.smoothing_neighbors = 250;
      cp.jet.smoothing_order = 2;
      cp.jet.smoothing_debias = 1.0;
      cp.jet.smoothing_sigma_floor = 0.5;
    }
    const crest::CurvatureResult r = jetsAlone(s, cp);
    const bool closed = crest::makeSurface(c.name)->closed();
    crest::CurvatureField a = r.field, b = r.field;
    crest::applyExtremalities(a, crest::estimateExtremalities(s.points, r.field, r.graph, ring));
    const crest::ExtremalityResult rb = crest::estimateExtremalities(s.points, r.field, r.graph, two);
    crest::applyExtremalities(b, rb);
    const auto ma = crest_test::evaluateField(s, a, closed, 0.15), mb = crest_test::evaluateField(s, b, closed, 0.15);
    const std::string label = std::string(c.name) + (c.smoothing ? " noisy, quadratic smoothing" : " noisy");
    crest_test::printMetrics(label + ", ring 16", ma);
    crest_test::printMetrics(label + ", rings 24 + 8", mb);
    EXPECT_LE(mb.e_max, c.e_max) << label;
    EXPECT_LE(mb.e_min, c.e_min) << label;
    EXPECT_LT(mb.e_max, ma.e_max) << label;
    EXPECT_LT(mb.e_min, ma.e_min) << label;
    EXPECT_TRUE(std::isfinite(mb.e_abs_max)) << label;
    EXPECT_GE(rb.countFrom(crest::ExtremalitySource::Gradient), s.size() * 9 / 10) << label;
  }
}

// The post-pass with params a and with params b on the same jets of a seeded issue-3 noisy cloud
// (5k, 0.2 x spacing + 2 % box outliers, seed 7), both printed; and the checks every variant of
// the e_max slope keeps: no blow-up of max |e|, the same sources, e_min untouched.
struct PassPair {
  crest::ExtremalityResult ra, rb;
  crest_test::JetMetrics ma, mb;
};
PassPair twoPasses(const char* name, const crest::ExtremalityParams& a_params, const crest::ExtremalityParams& b_params,
                   const char* a_label, const char* b_label) {
  const crest::SurfaceSamples s = crest_test::seededSamples(name, 0.2, 0.02);
  const crest::CurvatureResult r = jetsAlone(s);
  const bool closed = crest::makeSurface(name)->closed();
  PassPair p;
  crest::CurvatureField a = r.field, b = r.field;
  p.ra = crest::estimateExtremalities(s.points, r.field, r.graph, a_params);
  p.rb = crest::estimateExtremalities(s.points, r.field, r.graph, b_params);
  crest::applyExtremalities(a, p.ra);
  crest::applyExtremalities(b, p.rb);
  p.ma = crest_test::evaluateField(s, a, closed, 0.15);
  p.mb = crest_test::evaluateField(s, b, closed, 0.15);
  crest_test::printMetrics(std::string(name) + " noisy, " + a_label, p.ma);
  crest_test::printMetrics(std::string(name) + " noisy, " + b_label, p.mb);
  return p;
}
void expectOnlyEmaxMoved(const PassPair& p, const char* name) {
  EXPECT_LE(p.mb.e_abs_max, 1.1 * p.ma.e_abs_max) << name;  // also false for inf / NaN
  EXPECT_EQ(p.ra.source, p.rb.source) << name;
  EXPECT_TRUE((p.ra.e_min.array() == p.rb.e_min.array() || (p.ra.e_min.array().isNaN() && p.rb.e_min.array().isNaN())).all())
      << name;
}

// The shape-operator slope (ExtremalityParams::shape_neighbors) on the issue-3 noisy clouds (5k,
// 0.2 x spacing + 2 % box outliers, seed 7, the default jets with the quadratic smoothing):
// against the same pass without it, |e_max| relative L2 (sphere: rms |e|), measured: Monge 0.4695
// -> 0.4041, ellipsoid 0.2399 -> 0.2301 (max |e| 8.93 -> 9.43), sphere 0.0402 -> 0.0402 (max 0.155); e_min is not
// touched (shape_min off). Asserted at measured + ~10 % and against the pass without it. Without
// sigma_k (an exact field) the slope has no noise scale and is not used: the same bits.
TEST(ExtremalityPipeline, ShapeSlopeCutsTheFlankBias) {
  crest::ExtremalityParams off;
  off.shape_neighbors = 0;
  const struct {
    const char* name;
    double e_max, ratio;  // limit, and limit of default / off
  } cases[] = {{"monge", 0.445, 0.9}, {"ellipsoid", 0.255, 1.0}, {"sphere", 0.044, 1.02}};
  crest_test::printMetricsHeader();
  for (const auto& c : cases) {
    const PassPair p = twoPasses(c.name, off, crest::ExtremalityParams{}, "ring only", "shape slope");
    EXPECT_LE(p.mb.e_max, c.e_max) << c.name;
    EXPECT_LE(p.mb.e_max, c.ratio * p.ma.e_max) << c.name;
    expectOnlyEmaxMoved(p, c.name);  // max |e| measured <= 1.056x
  }
  const Exact x = exactField("ellipsoid", 3000);
  const crest::ExtremalityResult ea = crest::estimateExtremalities(x.s.points, x.field, x.graph, off);
  const crest::ExtremalityResult eb = crest::estimateExtremalities(x.s.points, x.field, x.graph);
  EXPECT_TRUE((ea.e_max.array() == eb.e_max.array() || (ea.e_max.array().isNaN() && eb.e_max.array().isNaN())).all());
}

// The bias gate of the shape slope (ExtremalityParams::shape_bias_sigmas, default 2) on the issue-3
// noisy clouds (5k, 0.2 x spacing + 2 % box outliers, seed 7, default jets), against the opt-out
// (0): |e_max| relative L2 (sphere: rms |e|) measured, before the quartic blend and the refit's
// outlier cut, Monge 0.4064 -> 0.3855 (the issue-3 bar 0.4 met), ellipsoid 0.1938 -> 0.1938,
// sphere 0.0388 -> 0.0388. Asserted: Monge under the bar and >= 0.015 better, the others within
// 1 %, e_min and the sources untouched.
TEST(ExtremalityPipeline, ShapeBiasGateTakesTheFeet) {
  crest::ExtremalityParams on, off;
  off.shape_bias_sigmas = 0;
  const struct {
    const char* name;
    double e_max;  // limit with the gate
  } cases[] = {{"monge", 0.395}, {"ellipsoid", 0.21}, {"sphere", 0.043}};
  crest_test::printMetricsHeader();
  for (const auto& c : cases) {
    const PassPair p = twoPasses(c.name, off, on, "no bias gate", "default (bias gate)");
    EXPECT_LE(p.mb.e_max, c.e_max) << c.name;
    if (std::string(c.name) == "monge") {
      EXPECT_LE(p.mb.e_max, 0.4) << "issue-3 bar";
      EXPECT_LE(p.mb.e_max, p.ma.e_max - 0.015);
    } else {
      EXPECT_LE(p.mb.e_max, 1.01 * p.ma.e_max) << c.name;
    }
    expectOnlyEmaxMoved(p, c.name);
  }
}

// Clean clouds: Auto leaves the jets' e alone, bit for bit (clean bars are met by the jets).
TEST(ExtremalityPipeline, CleanCloudKeepsJetExtremalities) {
  const AutoAndOff r = autoAndOff("ellipsoid", 0.0, 0.0);
  const crest::CurvatureResult &a = r.a, &b = r.b;
  ASSERT_EQ(a.field.quality, b.field.quality);
  for (int i = 0; i < a.field.size(); ++i) {
    if (!a.field.valid(i)) continue;
    ASSERT_EQ(a.field.e_max[i], b.field.e_max[i]) << i;
    ASSERT_EQ(a.field.e_min[i], b.field.e_min[i]) << i;
  }
  EXPECT_FALSE(crest::isNoisyCloud(a.field, a.graph, crest::ExtremalityParams{}.auto_noise_threshold));
}

// Slightly noisy clouds (0.02 x spacing) are noisy for the jets' scale choice but keep the jets'
// e: the post-pass starts at a noise ratio of 0.05 (ExtremalityParams::auto_noise_threshold).
TEST(ExtremalityPipeline, SlightNoiseKeepsJetExtremalities) {
  const crest::SurfaceSamples s = crest_test::seededSamples("ellipsoid", 0.02, 0.0);
  crest::CurvatureInput in;
  in.points = &s.points;
  const crest::CurvatureResult r = crest::computeCurvature(in);
  const double ratio = crest::detail::medianNoiseRatio(r.field.residual, r.graph.meanSpacing());
  std::printf("ellipsoid noise 0.02: cloud noise ratio %.4f\n", ratio);
  EXPECT_TRUE(crest::isNoisyCloud(r.field, r.graph, crest::JetParams{}.auto_noise_threshold));
  EXPECT_FALSE(crest::isNoisyCloud(r.field, r.graph, crest::ExtremalityParams{}.auto_noise_threshold));
}

// The PCL jet class runs the same post-pass as computeCurvature in every mode
// (setExtremalityMode, default Auto): on a noisy 3k ellipsoid Off and Auto each equal
// computeCurvature with that mode bit for bit, and Auto moves e (the cloud is noisy) but not k.
TEST(ExtremalityPipeline, PclClassModeMatchesComputeCurvature) {
  const crest::SurfaceSamples s = crest_test::seededSamples("ellipsoid", 0.2, 0.02, 3000);
  auto cloud = crest_test::toPcl(s.points);
  crest::CurvatureInput in;
  in.points = &s.points;
  std::vector<pcl::PointCloud<crest::PointCurvature>> outs;
  for (crest::ExtremalityMode m : {crest::ExtremalityMode::Off, crest::ExtremalityMode::Auto}) {
    crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
    EXPECT_EQ(est.getExtremalityMode(), crest::ExtremalityMode::Auto);
    est.setInputCloud(cloud);
    est.setKSearch(20);
    est.setExtremalityMode(m);
    EXPECT_EQ(est.getExtremalityMode(), m);
    outs.emplace_back();
    est.compute(outs.back());
    crest::CurvatureParams p;
    p.extremality_mode = m;
    const crest::CurvatureResult r = crest::computeCurvature(in, p);
    const auto& out = outs.back();
    ASSERT_EQ(out.size(), 3000u);
    int valid = 0;
    for (int i = 0; i < 3000; ++i) {
      ASSERT_EQ(out[i].quality, r.field.quality[i]) << toString(m) << " " << i;
      if (out[i].quality != 0) continue;
      ++valid;
      ASSERT_EQ(out[i].k_max, r.field.k_max[i]) << toString(m) << " " << i;
      ASSERT_EQ(out[i].k_min, r.field.k_min[i]) << toString(m) << " " << i;
      ASSERT_EQ(out[i].e_max, r.field.e_max[i]) << toString(m) << " " << i;
      ASSERT_EQ(out[i].e_min, r.field.e_min[i]) << toString(m) << " " << i;
    }
    EXPECT_GE(valid, 2900) << toString(m);
  }
  int e_moved = 0, k_moved = 0;
  for (int i = 0; i < 3000; ++i) {
    if (outs[0][i].quality != 0) continue;
    e_moved += outs[0][i].e_max != outs[1][i].e_max;
    k_moved += outs[0][i].k_max != outs[1][i].k_max;
  }
  EXPECT_EQ(k_moved, 0);
  EXPECT_GE(e_moved, 2000);  // the gradient e replaces the jets' at most points
}

}  // namespace

namespace {

// A sharp edge: face A (z = 0, x in [-1, 0]) meets face B (going down from x = 0 at 45 deg, so
// the normals differ by 45 deg, less than the obtuse-normal test drops), y in [-1, 1]. Exact
// synthetic fields: on A k_max = 2 + x / 2 along t_max = x (e_max = 1/2), on B k_max = 5 (e = 0),
// k_min = 0 on both. Without the feature cut the rings of A's points near the edge run onto B
// and take its step of k into the slope; with it (defaults: normal_limit 0.6 rad) no B sample
// enters an A ring, so every gradient e on A is the exact 1/2 and on B the exact 0, and the
// points next to the edge, whose ring the cut shortens most, keep their input e (NearFeature).
TEST(Extremality, SharpEdgeIsNotCrossed) {
  const int n = 6000;
  const float c = std::sqrt(0.5f);
  Eigen::Matrix3Xf pts(3, n);
  crest::CurvatureField f;
  f.resize(n, crest::EstimateQuality::Ok);
  std::uint64_t state = 12345;
  auto uniform = [&state]() {  // splitmix64: the same samples on every platform
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return float((z ^ (z >> 31)) >> 40) / float(1ull << 24);
  };
  for (int i = 0; i < n; ++i) {
    const float s = uniform(), y = 2.0f * uniform() - 1.0f;
    const bool a = i % 2 == 0;
    pts.col(i) = a ? Eigen::Vector3f(-s, y, 0.0f) : Eigen::Vector3f(c * s, y, -c * s);
    f.normal.col(i) = a ? Eigen::Vector3f(0, 0, 1) : Eigen::Vector3f(c, 0, c);
    f.t_max.col(i) = a ? Eigen::Vector3f(1, 0, 0) : Eigen::Vector3f(c, 0, -c);
    f.t_min.col(i) = Eigen::Vector3f(0, 1, 0);
    f.k_max[i] = a ? 2.0f - 0.5f * s : 5.0f;
    f.k_min[i] = 0.0f;
  }
  f.e_max.setConstant(7.0f);  // the input e: kept where the gradient is not taken
  f.e_min.setConstant(7.0f);
  f.residual.setZero();
  const crest::NeighborGraph g = crest::buildNeighborGraph(pts, crest::NeighborhoodParams::knn(20), 1);
  crest::ExtremalityParams old;
  old.normal_limit = 0.0;
  old.feature_fraction = 0.0;
  const crest::ExtremalityResult r = crest::estimateExtremalities(pts, f, g), o = crest::estimateExtremalities(pts, f, g, old);
  double worst = 0.0, old_err = 0.0;
  int near_edge = 0, near_kept = 0, kept = 0, grad_a = 0;
  for (int i = 0; i < n; ++i) {
    const bool a = i % 2 == 0;
    const double exact = a ? 0.5 : 0.0;
    if (r.source[i] == static_cast<std::uint8_t>(crest::ExtremalitySource::Gradient)) {
      worst = std::max(worst, std::abs(r.e_max[i] - exact));
      grad_a += a;
    } else {
      EXPECT_EQ(r.source[i], static_cast<std::uint8_t>(crest::ExtremalitySource::NearFeature)) << i;
      EXPECT_EQ(r.e_max[i], 7.0f) << i;
      ++kept;
    }
    if (a && pts(0, i) > -0.02f) {  // within ~1.5 spacings of the edge
      ++near_edge;
      old_err = std::max(old_err, std::abs(o.e_max[i] - exact));
      // Kept, or (the default fine ring, fine_radius_factor) the slope of the fine ring where the
      // cut does not shorten it past feature_fraction: then exact too (worst below).
      near_kept += r.source[i] == static_cast<std::uint8_t>(crest::ExtremalitySource::NearFeature);
    }
  }
  std::printf("sharp edge: worst gradient |e_max - exact| %.2e (without the cut %.3f next to the edge); kept %d, "
              "gradient on A %d of %d, %d points next to the edge (%d kept)\n",
              worst, old_err, kept, grad_a, n / 2, near_edge, near_kept);
  EXPECT_LE(worst, 1e-3);
  EXPECT_GE(old_err, 1.0);  // the step of k (2 -> 5) leaks into the slope without the cut
  EXPECT_GE(near_edge, 40);
  EXPECT_GE(grad_a, n / 2 * 8 / 10);
}

}  // namespace
