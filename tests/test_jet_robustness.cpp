// Robust jets vs plain least squares on outliers that land inside the neighbourhoods (issue 3:
// "the robust fit at least 2x better on k than the plain least-squares fit at the same scale").
//
// The issue-3 table (tests/test_jet_accuracy.cpp) draws its 2 % outliers uniformly in the grown
// bounding box (SampleParams::OutlierModel::Box): "sparse" outliers, which a density filter such
// as PCL's StatisticalOutlierRemoval removes and which rarely fall inside a jet neighbourhood, so
// they cost plain least squares only ~7-11 % on k and no fit can be 2x better there. Range scans
// also have outliers near the surface: spikes along the line of sight, mixed ("flying") pixels
// between a surface and its background, which come in runs along silhouettes (ifm3d / pmd
// "flying pixel" filter notes; the "non-isolated" outliers of Ning et al., PLOS ONE 2018, that
// only a deviation-from-the-local-fit test removes). Here they are OutlierModel::Spike: a sample
// moved along its exact normal by +-[1, 3] x spacing (5-15 sigma at the noise of 0.2 x spacing:
// every spike beyond Tukey's 4.685 sigma cut, and inside the ring-grown neighbourhoods; see
// crest/analytic_surface.h), isolated or in bursts of 8 nearest samples (a ghost patch).
//
// Same clouds for both fits (5k samples, seed 7, Gaussian noise 0.2 x spacing along the normal):
// the default pipeline (computeCurvature, CurvatureParams{}) against plain least squares
// (jet.robust = None and no adjacent-normal filter; everything else the same), and, at exactly
// the same neighbourhoods, the jet kernel alone (fitJet, degree 2 on the 150 nearest samples of
// a 3D kNN search, the curvature path's reference K; guesses = the pipeline's normals).
//
// What can be asserted: the outlier-free cloud (the same samples with the outliers left at their
// noisy surface positions: the noise is drawn before the outliers) gives the ceiling of any
// estimator, bound = plain(with outliers) / plain(outlier-free). The robust fit reaches that
// ceiling: at 2 % its k with outliers is within 1 % of its own outlier-free k ("immunity") and
// its gain over plain LS is 96-100 % of the bound (5 % bursts: 1.16 / 1.04 and 82 / 96 %). So the 2x of the issue depends on how much the
// outliers cost least squares, not on the M-estimator: at 2 % the bound is ~1.3x (isolated
// spikes) and ~1.7-1.95x (bursts of 8); at 5 % in bursts of 8 it is 2.7-3.2x, and there the
// robust fit is asserted >= 2x. The limits are measured + ~10 %.
#include "jet_accuracy_eval.h"
#include "support/crest_eval.h"

#include <crest/analytic_surface.h>
#include <crest/crest_lines.h>
#include <crest/curvature.h>
#include <crest/jet_fit.h>
#include <crest/neighbor_graph.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using Model = crest::SampleParams::OutlierModel;
constexpr double kBoundaryMargin = 0.15;
constexpr int kKernelK = 150;

// The 5k clouds of the comparisons: seed 7, noise 0.2 x spacing.
crest::SurfaceSamples cloud(const std::string& surface, Model model, double fraction, int burst) {
  return crest_test::seededSamples(surface, 0.2, fraction, 5000, 7, model, burst);
}

crest::CurvatureParams plainParams() {
  crest::CurvatureParams p;
  p.jet.robust = crest::RobustLoss::None;
  p.jet.adjacent_normal_filter = false;
  return p;
}

struct Pair {
  crest_test::JetMetrics robust, plain;
};

// The default pipeline and plain least squares on one cloud; keeps the robust run's normals for
// the kernel comparison.
Pair pipeline(const crest::SurfaceSamples& s, bool closed, crest::NormalResult* normals = nullptr) {
  crest::CurvatureInput in;
  in.points = &s.points;
  crest::CurvatureResult r = crest::computeCurvature(in, crest::CurvatureParams{});
  const crest::CurvatureResult p = crest::computeCurvature(in, plainParams());
  Pair out{crest_test::evaluateField(s, r.field, closed, kBoundaryMargin),
           crest_test::evaluateField(s, p.field, closed, kBoundaryMargin)};
  if (normals) *normals = std::move(r.normals);
  return out;
}

// The jet kernel on the kKernelK nearest samples (3D kNN, outliers included where they are
// near): robust default loss vs plain least squares, same neighbourhoods, degree 2.
Pair kernel(const crest::SurfaceSamples& s, bool closed, const crest::NormalResult& normals) {
  const crest::NeighborGraph g = crest::buildNeighborGraph(s.points, crest::NeighborhoodParams::knn(kKernelK));
  crest::JetParams rob;
  rob.degree = 2;
  crest::JetParams pl = rob;
  pl.robust = crest::RobustLoss::None;
  pl.adjacent_normal_filter = false;
  Pair out;
  for (int pass = 0; pass < 2; ++pass) {
    crest::CurvatureField f;
    f.resize(s.size(), crest::EstimateQuality::FitFailed);
    for (int i = 0; i < s.size(); ++i) {
      if (s.outlier[i] || !(s.boundary_distance[i] > kBoundaryMargin)) continue;  // not evaluated
      Eigen::Matrix3Xf nb(3, g.degree(i)), nn(3, g.degree(i));
      int c = 0;
      for (const int* j = g.begin(i); j != g.end(i); ++j, ++c) {
        nb.col(c) = s.points.col(*j);
        nn.col(c) = normals.normals.col(*j);
      }
      const crest::JetFit jf = crest::fitJet(s.points.col(i), nb, normals.normals.col(i), pass ? pl : rob, &nn);
      if (!jf.ok()) continue;
      f.k_max[i] = jf.k_max;
      f.k_min[i] = jf.k_min;
      f.e_max[i] = f.e_min[i] = 0.0f;  // degree 2: no e (not compared here)
      f.normal.col(i) = jf.normal;
      f.t_max.col(i) = jf.t_max;
      f.t_min.col(i) = jf.t_min;
      f.quality[i] = static_cast<std::uint8_t>(crest::EstimateQuality::Ok);
    }
    (pass ? out.plain : out.robust) = crest_test::evaluateField(s, f, closed, kBoundaryMargin);
  }
  return out;
}

void printRow(const char* surface, const char* what, const Pair& free, const Pair& with) {
  const double ratio = with.plain.k_pair / with.robust.k_pair;
  const double bound = with.plain.k_pair / free.plain.k_pair;
  std::printf("%-9s %-22s robust %.4f / %.4f (%.4f)  plain %.4f / %.4f (%.4f)  ratio %.2fx  bound %.2fx  "
              "ratio/bound %.2f  robust with/without outliers %.3f\n",
              surface, what, with.robust.k_max, with.robust.k_min, with.robust.k_pair, with.plain.k_max,
              with.plain.k_min, with.plain.k_pair, ratio, bound, ratio / bound, with.robust.k_pair / free.robust.k_pair);
  std::fflush(stdout);
}

// Limits of one outlier case per surface (ellipsoid, Monge), measured + ~10 %.
struct Case {
  const char* label;
  Model model;
  double fraction;
  int burst;
  double ratio_min[2];     // plain / robust on k_pair (the pipeline)
  double immunity_max[2];  // robust with / without the outliers
  double of_bound_min[2];  // ratio / bound
  double kernel_ratio_min[2];
};

TEST(JetRobustness, SampledSpikesLieAlongTheNormalAtTheirDistance) {
  // Exact: noise-free spikes sit at s x d x spacing along the exact normal, d in [spike_min,
  // spike_max]; bursts move spike_burst neighbours by one amount; Box ignores the spike fields.
  const auto surf = crest::makeSurface("ellipsoid");
  for (int burst : {1, 8}) {
    crest::SampleParams sp;
    sp.count = 4000;
    sp.seed = 3;
    sp.outlier_fraction = 0.05;
    sp.outlier_model = Model::Spike;
    sp.spike_burst = burst;
    const crest::SurfaceSamples s = crest::sampleSurface(*surf, sp);
    int outliers = 0;
    std::vector<double> shifts;
    for (int i = 0; i < s.size(); ++i) {
      const Eigen::Vector3d exact = surf->position(s.uv(0, i), s.uv(1, i));
      const Eigen::Vector3d d = s.points.col(i).cast<double>() - exact;
      if (!s.outlier[i]) {
        EXPECT_LT(d.norm(), 1e-5) << i;
        continue;
      }
      ++outliers;
      const double along = d.dot(s.normals.col(i).cast<double>()) / s.mean_spacing;
      EXPECT_GE(std::abs(along), 1.0 - 1e-4) << i;
      EXPECT_LE(std::abs(along), 3.0 + 1e-4) << i;
      EXPECT_LT((d - along * s.mean_spacing * s.normals.col(i).cast<double>()).norm(), 1e-5) << i;
      shifts.push_back(along);
    }
    EXPECT_EQ(outliers, 200) << burst;
    std::sort(shifts.begin(), shifts.end());
    int distinct = 1;
    for (size_t k = 1; k < shifts.size(); ++k) distinct += std::abs(shifts[k] - shifts[k - 1]) > 1e-4;
    if (burst == 1) EXPECT_GT(distinct, 190);
    else EXPECT_LE(distinct, 200 / 8 + 3);  // one amount per burst (float rounding may split a few)
    int neg = 0;
    for (double v : shifts) neg += v < 0;
    EXPECT_GT(neg, 0);
    EXPECT_LT(neg, outliers);
  }
  crest::SampleParams a, b;
  a.outlier_fraction = b.outlier_fraction = 0.02;
  a.noise = b.noise = 0.2;
  b.spike_min = 0.5;
  b.spike_max = 7;
  b.spike_burst = 4;  // Box reads none of these
  const auto sa = crest::sampleSurface(*surf, a), sb = crest::sampleSurface(*surf, b);
  EXPECT_TRUE(sa.points == sb.points);
  EXPECT_TRUE(sa.outlier == sb.outlier);
  b.spike_max = 0.4;
  EXPECT_THROW(b.validate(), std::invalid_argument);
}

// Measured (pipeline k_pair ratio, ellipsoid / Monge; at 92b221a + the smoothing cut): isolated
// 2 % 1.24 / 1.31 (bound 1.31 / 1.32), bursts of 8 at 2 % 1.83 / 1.70 (1.95 / 1.70), bursts of 8
// at 5 % 2.57 / 2.60 (3.18 / 2.72); robust with / without outliers 0.99 / 1.00, 1.00 / 0.99,
// 1.16 / 1.04 (before 92b221a: 1.26 / 1.31, 1.87 / 1.70, 2.62 / 2.60). Over seeds 1, 2, 3, 7
// (both surfaces): 2 % isolated 1.20-1.44, 2 % bursts of 8 1.59-2.40, 5 % bursts of 8 2.32-3.10
// (the test pins seed 7). Kernel at K =
// 150: 1.07 / 1.34 (isolated), 1.57 / 1.80 (bursts), see the table. Tukey (the default) against
// the other losses on 2 % bursts of 8: Welsch 1.87 / 1.69, Huber 1.76 / 1.56 (Huber's
// unbounded influence keeps a share of every spike); Tukey with c = 3.5 instead of 4.685 on 5 %
// bursts: 2.41 / 2.63 (ellipsoid worse); 3 Huber iterations before Tukey (a convex start, tried
// in the IRLS loop and not kept): 5 % bursts 2.56 / 2.60, kernel ellipsoid k_min 0.158 -> 0.156,
// so no local minimum traps the redescending fit. No default moved. Mixed (half Box, half Spike)
// at 2 %: 1.22 / 1.05. Where the robust k still degrades (ellipsoid k_min 0.085 without
// outliers): 5 % bursts -> 0.120, all of it on the rim (27 of the 919 points with k_max > 2.5 off
// by > 0.3 in k_min, max 0.83; there the spikes' 3 spacings, 0.15, are most of the radius of
// curvature, 0.24, and the neighbourhoods wrap around); 10 % isolated -> 0.148, all of it ONE
// point whose PCA normal guess is 85 degrees off (spikes in its 20 nearest): the jet fitted in
// that frame reads k = -4.24 / -4.24 (exact 0.81 / 0.47), with sigma_k 1.05 flagging it.
// With the quadratic smoothing over 250 and its ring selection (the default since; JetParams::
// smoothing_shrink_sigmas), seed 7: isolated 2 % 1.23 / 1.29 (bound 1.34 / 1.28), bursts of 8 at
// 2 % 1.82 / 1.47 (1.93 / 1.43), at 5 % 2.44 / 2.39 (3.29 / 2.40); robust with / without outliers
// 1.03 / 1.01, 1.00 / 0.99, 1.27 / 1.02 (outlier-free robust k_pair 0.0455 / 0.1000, from 0.054 /
// 0.115 with the mean over 16). Moved and re-pinned at measured -/+ ~10 %: Monge bursts of 8 at
// 2 % ratio 1.53 -> 1.32 (plain LS gains from the wider smoothing too: its k_pair 0.150 -> 0.145),
// ellipsoid 5 % bursts immunity 1.27 -> 1.40 and ratio / bound 0.74 -> 0.67 (the outlier-free
// robust k fell more than the one with the bursts: 0.0580 against 0.0455).
const Case kCases[] = {
    {"spike 2%", Model::Spike, 0.02, 1, {1.14, 1.18}, {1.06, 1.06}, {0.9, 0.9}, {0.96, 1.2}},
    {"spike 2% bursts of 8", Model::Spike, 0.02, 8, {1.68, 1.32}, {1.06, 1.06}, {0.9, 0.9}, {1.41, 1.62}},
    {"spike 5% bursts of 8", Model::Spike, 0.05, 8, {2.0, 2.0}, {1.40, 1.14}, {0.67, 0.86}, {0.0, 0.0}},
};

void robustVsPlain(int si) {
  const char* name = si == 0 ? "ellipsoid" : "monge";
  const bool closed = crest::makeSurface(name)->closed();
  crest::NormalResult normals_free;
  const crest::SurfaceSamples free_cloud = cloud(name, Model::Spike, 0.0, 1);
  const Pair free = pipeline(free_cloud, closed, &normals_free);
  const Pair free_k = kernel(free_cloud, closed, normals_free);
  std::printf("%-9s %-22s robust %.4f / %.4f (%.4f)  plain %.4f / %.4f (%.4f)   [k_max / k_min (k_pair)]\n", name,
              "outlier-free", free.robust.k_max, free.robust.k_min, free.robust.k_pair, free.plain.k_max,
              free.plain.k_min, free.plain.k_pair);
  bool two_x_at_2pct = true;
  for (const Case& c : kCases) {
    const crest::SurfaceSamples s = cloud(name, c.model, c.fraction, c.burst);
    crest::NormalResult normals;
    const Pair with = pipeline(s, closed, &normals);
    printRow(name, c.label, free, with);
    const double ratio = with.plain.k_pair / with.robust.k_pair;
    const double bound = with.plain.k_pair / free.plain.k_pair;
    EXPECT_EQ(with.robust.invalid, 0) << name << " " << c.label;
    EXPECT_GE(ratio, c.ratio_min[si]) << name << " " << c.label << ": robust vs plain least squares";
    EXPECT_LE(with.robust.k_pair, c.immunity_max[si] * free.robust.k_pair) << name << " " << c.label;
    EXPECT_GE(ratio / bound, c.of_bound_min[si]) << name << " " << c.label;
    if (c.fraction == 0.02 && ratio < 2.0) two_x_at_2pct = false;
    if (c.kernel_ratio_min[si] > 0) {
      const Pair k = kernel(s, closed, normals);
      printRow(name, (std::string(c.label) + " K150").c_str(), free_k, k);
      EXPECT_GE(k.plain.k_pair / k.robust.k_pair, c.kernel_ratio_min[si]) << name << " " << c.label << " kernel";
    }
  }
  if (!::testing::Test::HasFailure()) {
    std::printf("NOTE %s, issue 3 bar robust >= 2x plain least squares: met on spikes in bursts at 5 %% (asserted "
                ">= 2); %s at the issue's 2 %%, where the bound plain(outliers) / plain(outlier-free) itself is < 2 "
                "(isolated spikes ~1.3x, bursts of 8 ~1.7-1.95x); the Box table of test_jet_accuracy stays at ~1.1x "
                "because box outliers rarely enter a neighbourhood (bound ~1.1x)\n",
                name, two_x_at_2pct ? "also met" : "NOT met");
  }
}

// A burst of spikes can make one fit wild with a small predicted sigma (it fits the burst); the
// shape-operator smoothing weights neighbours by 1 / sigma^2, so without its outlier cut that fit
// took over its neighbours' k. Measured, Monge bumps, seed 2, 5 % bursts of 8, k_pair (k_min):
// without the cut 0.271 (0.364), with it (JetParams::smoothing_outlier_cut 12; 5 and 8 read the
// same) 0.1195 (0.137); on the same cloud without outliers 0.104. The cut moves the issue-3
// table by <= 0.4 % on k (torus k_max 0.0514 -> 0.0516; ellipsoid, Monge, sphere within 1e-4)
// and the 20k crest lines by <= 0.001.
TEST(JetRobustness, SmoothingIgnoresAWildFitInABurst) {
  const crest::SurfaceSamples s = crest_test::seededSamples("monge", 0.2, 0.05, 5000, 2, Model::Spike, 8);
  const crest::SurfaceSamples free_cloud = crest_test::seededSamples("monge", 0.2, 0.0, 5000, 2, Model::Spike, 8);
  bool mean16 = false;
  auto run = [&](const crest::SurfaceSamples& c, double cut) {
    crest::CurvatureInput in;
    in.points = &c.points;
    crest::CurvatureParams p;
    p.jet.smoothing_outlier_cut = cut;
    // Plain PCA starts: the wild fit came from a normal guess the burst tilted. With the robust
    // normal pass (the default since) that fit is gone and the cut has nothing to do here: cut on
    // or off, k_pair 0.1199 (k_min 0.1368).
    p.normals.robust.enabled = false;
    if (mean16) {  // the smoothing the cut was made for: the weighted mean over 16, no sigma floor
      p.jet.smoothing_neighbors = 16;
      p.jet.smoothing_order = 0;
      p.jet.smoothing_debias = 0.0;
      p.jet.smoothing_sigma_floor = 0.0;
    }
    return crest_test::evaluateField(c, crest::computeCurvature(in, p).field, false, kBoundaryMargin);
  };
  const double cut = crest::JetParams{}.smoothing_outlier_cut;
  const auto def = run(s, cut), off = run(s, 0.0), free = run(free_cloud, cut);
  mean16 = true;
  const auto def16 = run(s, cut), off16 = run(s, 0.0), free16 = run(free_cloud, cut);
  std::printf("monge seed 2, 5%% bursts of 8: k_pair (k_min) default %.4f (%.4f), cut off %.4f (%.4f), "
              "without outliers %.4f (%.4f); mean over 16: %.4f (%.4f), cut off %.4f (%.4f), without outliers "
              "%.4f (%.4f)\n", def.k_pair, def.k_min, off.k_pair, off.k_min, free.k_pair, free.k_min, def16.k_pair,
              def16.k_min, off16.k_pair, off16.k_min, free16.k_pair, free16.k_min);
  EXPECT_GT(cut, 0.0);
  // The default quadratic over 250 (JetParams::smoothing_shrink_sigmas): its sigma floor takes the
  // wild fit's weight away with or without the cut (1.12 / 1.28 x the outlier-free k_pair).
  EXPECT_LE(def.k_pair, 1.25 * free.k_pair);
  // Cut off: 1.37 x at 634c583 (0.1111 / 0.0809), 1.41 x since the quartic blend and the wide
  // ring on every component (0.1081 / 0.0769: both better, the outlier-free cloud more).
  EXPECT_LE(off.k_pair, 1.5 * free.k_pair);
  EXPECT_LE(def16.k_pair, 1.25 * free16.k_pair);  // 1.15 measured
  EXPECT_GT(off16.k_pair, 1.8 * def16.k_pair);    // 2.27 measured: the failure the cut removes
}

// The jets start from the PCA normal guesses, and a start far off is one the robust jet does not
// come back from: ellipsoid, seed 1, 10 % isolated spikes, plain PCA starts put one point's guess
// 85 degrees off (spikes in its 20 nearest), its jet read k = -4.2 / -4.2 (exact 0.81 / 0.47), and
// that one point took k_min from 0.085 (outlier-free) to 0.189. The robust normal pass
// (NormalParams::robust, crest/normals.h) re-fits that plane: k_min 0.0828 (0.0823 with the
// one-ring fit of 7d6476a). Measured at seed 7 the same case reads 0.085 either way (no such
// point), so the seed is pinned.
TEST(JetRobustness, RobustNormalStartSurvivesTenPercentSpikes) {
  const crest::SurfaceSamples s = crest_test::seededSamples("ellipsoid", 0.2, 0.10, 5000, 1, Model::Spike);
  crest::CurvatureInput in;
  in.points = &s.points;
  crest::CurvatureParams plain_start;
  plain_start.normals.robust.enabled = false;
  const auto def = crest_test::evaluateField(s, crest::computeCurvature(in, crest::CurvatureParams{}).field, true,
                                             kBoundaryMargin);
  const auto old = crest_test::evaluateField(s, crest::computeCurvature(in, plain_start).field, true, kBoundaryMargin);
  std::printf("ellipsoid seed 1, 10%% isolated spikes: k_max / k_min robust normal start %.4f / %.4f, plain PCA start "
              "%.4f / %.4f\n", def.k_max, def.k_min, old.k_max, old.k_min);
  EXPECT_LE(def.invalid, 1);    // 1 measured (a fit failed, NaN and flagged): 0 with plain starts
  EXPECT_LE(def.k_min, 0.09);   // 0.0828 measured (outlier-free cloud 0.0845)
  EXPECT_LE(def.k_max, 0.07);   // 0.0633 measured
  EXPECT_GT(old.k_min, 0.15);   // 0.1886 measured: the failure the robust start removes
}

// The 20k ellipsoid's rim (its one salient crest line, as in test_crest_lines_accuracy) under
// noise 0.2 x spacing and 5 % outliers in bursts of 8, default pipeline and crest lines. Measured
// P / R, seed 1 (seeds 2, 3): Spike 0.969 / 0.942 (0.988 / 0.991, 0.951 / 0.913), Mixed 0.908 /
// 0.930 (0.967 / 0.931, 0.987 / 0.990). Normals off by > 30 degrees, seed 1 (2, 3): Spike 26
// (6, 19), Mixed 21 (16, 23) of 19,000. With the one-ring plane fit of 7d6476a
// (RobustPlaneParams::score_factor 1): Spike 0.963 / 0.947 (0.993 / 0.990, 0.993 / 0.891), Mixed
// 0.898 / 0.895 (0.990 / 0.953, 0.962 / 0.986), > 30 degrees 71 (50, 40), 58 (51, 53); with plain
// PCA starts Spike 0.967 / 0.915 (0.990 / 0.982, 0.963 / 0.956), Mixed 0.906 / 0.930 (0.992 /
// 0.962, 0.950 / 0.982); with the exact normals as the guesses Spike 0.958 / 0.935 (0.993 / 0.991,
// 0.983 / 0.859), Mixed 0.905 / 0.926 (0.979 / 0.938, 0.989 / 0.969). So the lines sit at the
// level exact normals give; what is left of the spread is in the jets' e near the bursts.
TEST(JetRobustness, CrestLinesUnderSpikeAndMixedBursts) {
  std::vector<Eigen::Vector3f> rim;
  for (int i = 0; i < 8000; ++i) {
    const double t = 2 * M_PI * i / 8000;
    rim.push_back(Eigen::Vector3f(float(1.5 * std::cos(t)), float(std::sin(t)), 0.0f));
  }
  for (const Model m : {Model::Spike, Model::Mixed}) {
    const crest::SurfaceSamples s = crest_test::seededSamples("ellipsoid", 0.2, 0.05, 20000, 1, m, 8);
    crest::CurvatureInput in;
    in.points = &s.points;
    const crest::CurvatureResult r = crest::computeCurvature(in, crest::CurvatureParams{});
    const crest::CrestLines cl = crest::extractCrestLines(s.points, r.graph, r.field);
    std::vector<int> keep;
    for (int i = 0; i < s.size(); ++i)
      if (!s.outlier[i]) keep.push_back(i);
    Eigen::Matrix3Xf on(3, int(keep.size()));
    for (int t = 0; t < int(keep.size()); ++t) on.col(t) = s.points.col(keep[t]);
    const float tol = float(0.01 * crest_test::bboxDiagonal(on));
    const crest_test::PR pr = crest_test::precisionRecall(crest_test::densify(cl, tol / 4), rim, tol);
    std::printf("ellipsoid 20k noise 0.2 + 5%% %s bursts of 8: lines %d -> %d, P %.3f R %.3f\n", crest::toString(m),
                cl.report.lines_before, cl.report.lines_after, pr.precision, pr.recall);
    // The noisy ellipsoid's bar of test_crest_lines_accuracy, met on both models.
    EXPECT_GE(pr.precision, 0.9) << crest::toString(m);
    EXPECT_GE(pr.recall, 0.9) << crest::toString(m);
  }
}

TEST(JetRobustness, RobustBeatsPlainLeastSquaresOnSpikesEllipsoid) { robustVsPlain(0); }
TEST(JetRobustness, RobustBeatsPlainLeastSquaresOnSpikesMonge) { robustVsPlain(1); }

}  // namespace

// JetParams::refit_outlier_cut on the issue-3 noisy clouds (5k, 0.2 x spacing + 2 % box outliers,
// seed 7): points far off the surface their own refit found get no estimate and the quality
// Outlier. Measured: 71 / 60 / 67 of the 100 box outliers flagged (ellipsoid / Monge / sphere;
// those left are near the surface or sit in clusters of outliers), no surface sample. Asserted:
// no surface sample flagged, at least half of the outliers, their fields NaN, and none with the
// cut off.
TEST(JetRobustness, RefitOutlierCutFlagsBoxOutliersOnly) {
  crest::CurvatureParams off;
  off.jet.refit_outlier_cut = 0.0;
  for (const char* name : {"ellipsoid", "monge", "sphere"}) {
    const crest::SurfaceSamples s = crest_test::seededSamples(name, 0.2, 0.02);
    crest::CurvatureInput in;
    in.points = &s.points;
    const crest::CurvatureField f = crest::computeCurvature(in).field;
    const crest::CurvatureField g = crest::computeCurvature(in, off).field;
    int outliers = 0, flagged = 0, surface = 0, without = 0;
    for (int i = 0; i < s.size(); ++i) {
      outliers += s.outlier[i];
      without += g.quality[i] == std::uint8_t(crest::EstimateQuality::Outlier);
      if (f.quality[i] != std::uint8_t(crest::EstimateQuality::Outlier)) continue;
      ++flagged;
      surface += !s.outlier[i];
      EXPECT_TRUE(std::isnan(f.k_max[i]) && std::isnan(f.e_max[i]) && std::isnan(f.normal(0, i))) << name << " " << i;
    }
    std::printf("%s: %d of %d box outliers flagged, %d surface samples\n", name, flagged, outliers, surface);
    EXPECT_EQ(surface, 0) << name;
    EXPECT_GE(2 * flagged, outliers) << name;
    EXPECT_EQ(without, 0) << name;
  }
}
