// The PCL-style facade gives the same lines as the functional core, reads every PointCurvature
// field the core reads (sigma_k included), works on a subset (setIndices), with a radius graph,
// on a PointCurvature cloud alone and with NaN points, and rejects bad input by name.
#include <crest/analytic_surface.h>
#include <crest/crest_line_extraction.h>
#include <crest/curvature.h>
#include <crest/curvature_estimation.h>

#include "support/crest_exact_fields.h"
#include "support/expect_invalid.h"
#include "support/pcl_cloud.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace {

using crest_test::expectInvalid;

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Same polylines to the bit: vertices, types, lines and their strengths.
void expectSameLines(const crest::CrestLines& a, const crest::CrestLines& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.vertices.cols(), b.vertices.cols());
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all());
  EXPECT_EQ(a.vertex_type, b.vertex_type);
  for (int l = 0; l < a.size(); ++l) {
    EXPECT_EQ(a.lines[l].vertices, b.lines[l].vertices) << l;
    EXPECT_EQ(a.lines[l].length, b.lines[l].length) << l;
    EXPECT_EQ(a.lines[l].T1, b.lines[l].T1) << l;
  }
}

struct ExactEllipsoid {
  Eigen::Matrix3Xf pts;
  crest::CurvatureField f;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::PointCloud<crest::PointCurvature>::Ptr curv = std::make_shared<pcl::PointCloud<crest::PointCurvature>>();
};

// 6000 samples of the ellipsoid (1.5, 1, 0.6) with its exact fields, as PCL clouds.
ExactEllipsoid exactEllipsoid() {
  ExactEllipsoid e;
  e.pts = crest_test::ellipsoidSamples(1.5, 1.0, 0.6, 6000, 7);
  e.f = crest_test::exactField(crest_test::ellipsoid(1.5, 1.0, 0.6), e.pts);
  for (int i = 0; i < e.pts.cols(); ++i) {
    e.cloud->push_back(pcl::PointXYZ(e.pts(0, i), e.pts(1, i), e.pts(2, i)));
    crest::PointCurvature c;
    c.x = e.pts(0, i), c.y = e.pts(1, i), c.z = e.pts(2, i);
    c.normal_x = e.f.normal(0, i), c.normal_y = e.f.normal(1, i), c.normal_z = e.f.normal(2, i);
    c.k_max = e.f.k_max[i], c.k_min = e.f.k_min[i];
    c.tmax_x = e.f.t_max(0, i), c.tmax_y = e.f.t_max(1, i), c.tmax_z = e.f.t_max(2, i);
    c.tmin_x = e.f.t_min(0, i), c.tmin_y = e.f.t_min(1, i), c.tmin_z = e.f.t_min(2, i);
    c.e_max = e.f.e_max[i], c.e_min = e.f.e_min[i];
    c.residual = 0.0f;
    c.quality = 0;
    e.curv->push_back(c);
  }
  return e;
}

TEST(CrestLineExtraction, MatchesTheFunctionalCore) {
  const ExactEllipsoid e = exactEllipsoid();
  crest::CrestLineExtraction<pcl::PointXYZ> ex;
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "setInputCloud");
  ex.setInputCloud(e.cloud);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "setInputCurvatures");
  ex.setInputCurvatures(e.curv);
  ex.setKSearch(16);
  crest::CrestLines a;
  ex.compute(a);
  const crest::CrestLines b =
      crest::extractCrestLines(e.pts, crest::buildNeighborGraph(e.pts, crest::NeighborhoodParams::knn(16)), e.f);
  ASSERT_GE(a.size(), 1);
  expectSameLines(a, b);

  // A PointCurvature cloud carries its own curvatures: no setInputCurvatures needed.
  crest::CrestLineExtraction<crest::PointCurvature> self;
  self.setInputCloud(e.curv);
  self.setKSearch(16);
  crest::CrestLines s;
  self.compute(s);
  expectSameLines(s, b);

  // Radius graph: the last of setKSearch / setRadiusSearch wins.
  ex.setRadiusSearch(0.08);
  EXPECT_EQ(ex.getKSearch(), 0);
  EXPECT_FLOAT_EQ(ex.getRadiusSearch(), 0.08);
  crest::CrestLines r;
  ex.compute(r);
  expectSameLines(r, crest::extractCrestLines(
                         e.pts, crest::buildNeighborGraph(e.pts, crest::NeighborhoodParams::radiusSearch(0.08f)), e.f));
  ex.setRadiusSearch(-1.0);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "radius");
  ex.setKSearch(16);

  auto small = std::make_shared<pcl::PointCloud<crest::PointCurvature>>(*e.curv);
  small->resize(10);
  ex.setInputCurvatures(small);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "setIndices");
  ex.setInputCurvatures(e.curv);
  ex.setNeighborGraph(std::make_shared<crest::NeighborGraph>());
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "neighbour graph has 0 points");
  ex.setNeighborGraph(nullptr);
  crest::CrestLineParams bad;
  bad.link_radius = -1.0f;
  ex.setParams(bad);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "link_radius");
}

// The rim of the ellipsoid (z = 0, length 7.93) is its only crest; on the half x > 0 the
// extraction finds the half rim, whether the curvatures are given for the whole cloud or per
// index, and a whole-cloud graph is restricted to the subset.
TEST(CrestLineExtraction, IndicesExtractOnTheSubset) {
  const ExactEllipsoid e = exactEllipsoid();
  pcl::IndicesPtr half(new pcl::Indices);
  for (int i = 0; i < e.pts.cols(); ++i)
    if (e.pts(0, i) > 0.0f) half->push_back(i);
  const int m = static_cast<int>(half->size());
  Eigen::Matrix3Xf sub_pts(3, m);
  auto sub_curv = std::make_shared<pcl::PointCloud<crest::PointCurvature>>(*e.curv, *half);
  for (int r = 0; r < m; ++r) sub_pts.col(r) = e.pts.col((*half)[r]);
  const crest::CrestLines expect = crest::extractCrestLines(
      sub_pts, crest::buildNeighborGraph(sub_pts, crest::NeighborhoodParams::knn(16)), crest::toCurvatureField(*sub_curv));
  double rim = 0.0, max_z = 0.0;
  for (const auto& l : expect.lines) rim += l.type == crest::CrestType::Ridge ? l.length : 0.0;
  for (int v = 0; v < expect.vertices.cols(); ++v) {
    max_z = std::max(max_z, double(std::abs(expect.vertices(2, v))));
    EXPECT_GT(expect.vertices(0, v), -0.02f);  // on the half
  }
  std::printf("half ellipsoid: %d lines, ridge length %.3f (half rim 3.96), max |z| %.4f\n", expect.size(), rim, max_z);
  EXPECT_NEAR(rim, 3.96, 0.4);  // measured 3.63: the ends at the cut lose a little
  EXPECT_LT(max_z, 0.05);

  crest::CrestLineExtraction<pcl::PointXYZ> ex;
  ex.setInputCloud(e.cloud);
  ex.setIndices(half);
  ex.setKSearch(16);
  for (const auto& curv : {e.curv, sub_curv}) {  // per cloud point, then per index
    ex.setInputCurvatures(curv);
    crest::CrestLines a;
    ex.compute(a);
    expectSameLines(a, expect);
  }

  // A whole-cloud graph: row r of the restriction is row half[r] without the other half.
  const auto whole = std::make_shared<crest::NeighborGraph>(crest::buildNeighborGraph(e.pts, crest::NeighborhoodParams::knn(16)));
  const std::vector<int> labels = crest::detail::subsetLabels(*half, e.cloud->size(), "test");
  const crest::NeighborGraph g = crest::detail::restrictGraph(*whole, *half, labels);
  ASSERT_EQ(g.size(), m);
  for (int r = 0; r < m; r += 97) {
    std::vector<int> kept;
    for (const int* j = whole->begin((*half)[r]); j != whole->end((*half)[r]); ++j)
      if (e.pts(0, *j) > 0.0f) kept.push_back(labels[*j]);
    EXPECT_EQ(std::vector<int>(g.begin(r), g.end(r)), kept) << r;
  }
  ex.setNeighborGraph(whole);
  crest::CrestLines a;
  ex.compute(a);
  expectSameLines(a, crest::extractCrestLines(sub_pts, g, crest::toCurvatureField(*sub_curv)));

  pcl::IndicesPtr twice(new pcl::Indices{3, 5, 3});
  ex.setIndices(twice);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "index 3 given twice");
  pcl::IndicesPtr out(new pcl::Indices{3, 6000});
  ex.setIndices(out);
  expectInvalid([&] { crest::CrestLines l; ex.compute(l); }, "index 6000 out of range");
}

// Empty input (an empty cloud, or an empty subset): no lines, no throw.
TEST(CrestLineExtraction, EmptyInputGivesNoLines) {
  crest::CrestLineExtraction<crest::PointCurvature> ex;
  ex.setInputCloud(std::make_shared<pcl::PointCloud<crest::PointCurvature>>());
  crest::CrestLines a;
  ex.compute(a);
  EXPECT_EQ(a.size(), 0);
  EXPECT_EQ(a.vertices.cols(), 0);
  const ExactEllipsoid e = exactEllipsoid();
  ex.setInputCloud(e.curv);
  ex.setIndices(pcl::IndicesPtr(new pcl::Indices));
  crest::CrestLines b;
  ex.compute(b);
  EXPECT_EQ(b.size(), 0);
}

// NaN points (a depth image's holes, PCL's convention) are skipped, not propagated.
TEST(CrestLineExtraction, NanPointsAreSkipped) {
  ExactEllipsoid e = exactEllipsoid();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>(*e.cloud);
  auto curv = std::make_shared<pcl::PointCloud<crest::PointCurvature>>(*e.curv);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 6000; i += 50) {
    (*cloud)[i].x = nan;
    (*curv)[i] = crest::PointCurvature();  // not estimated: NaN fields, quality != 0
    (*curv)[i].x = nan;
  }
  EXPECT_NE((*curv)[0].quality, 0u);
  EXPECT_TRUE(std::isnan((*curv)[0].k_max) && std::isnan((*curv)[0].sigma_k_min));
  crest::CrestLineExtraction<pcl::PointXYZ> ex;
  ex.setInputCloud(cloud);
  ex.setInputCurvatures(curv);
  crest::CrestLines a;
  ex.compute(a);
  ASSERT_GE(a.size(), 1);
  EXPECT_TRUE(a.vertices.allFinite());
  double rim = 0.0;
  for (const auto& l : a.lines) rim += l.type == crest::CrestType::Ridge ? l.length : 0.0;
  EXPECT_NEAR(rim, 7.93, 0.5);
}

// The PCL path (JetCurvatureEstimation -> PointCurvature -> CrestLineExtraction) on a noisy
// cloud gives what `crest extract` computes (computeCurvature + extractCrestLines): the same
// fields to the bit, sigma_k included, hence the same lines. A noisy cylinder (a Dupin cyclide:
// no line is salient, issue 5 wants < 2 % of the unfiltered length kept) keeps nothing; without
// sigma_k in the point type (the class path before) the significance test fell back to the
// local spread of k and kept a spurious line (measured: 1 line, 0.872 of 33.5 = 2.6 %; with e
// from the gradient of k, crest/extremality.h: 2 lines, 1.41 of 17.6 = 8 %).
TEST(CrestLineExtraction, PclPathMatchesTheCoreOnANoisyCloud) {
  crest::SampleParams sp;
  sp.count = 8000;
  sp.seed = 11;
  // 0.5 x spacing: at 0.2 / 0.3 the quadratic smoothing's field keeps no line even without
  // sigma_k (0.000 measured), so the filter's use of sigma_k would go unchecked.
  sp.noise = 0.5;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("cylinder"), sp);
  auto cloud = crest_test::toPcl(s.points);

  crest::CurvatureInput in;
  in.points = &s.points;
  const crest::CurvatureResult core = crest::computeCurvature(in);
  const crest::CrestLines core_lines = crest::extractCrestLines(s.points, core.graph, core.field);

  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  auto curv = std::make_shared<pcl::PointCloud<crest::PointCurvature>>();
  est.compute(*curv);
  const crest::CurvatureField f = crest::toCurvatureField(*curv);
  ASSERT_EQ(f.quality, core.field.quality);
  int finite_sigma = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (!f.valid(i)) continue;
    ASSERT_TRUE(sameBits(f.k_max[i], core.field.k_max[i])) << i;
    ASSERT_TRUE(sameBits(f.e_min[i], core.field.e_min[i])) << i;
    ASSERT_TRUE(sameBits(f.sigma_k_max[i], core.field.sigma_k_max[i])) << i;
    ASSERT_TRUE(sameBits(f.sigma_k_min[i], core.field.sigma_k_min[i])) << i;
    ASSERT_EQ(f.t_max.col(i), core.field.t_max.col(i)) << i;
    finite_sigma += std::isfinite(f.sigma_k_max[i]) && f.sigma_k_max[i] > 0.0f;
  }
  EXPECT_GE(finite_sigma, int(0.99 * s.size()));
  ASSERT_EQ(est.getNeighborGraph()->indices, core.graph.indices);
  EXPECT_EQ(est.getNeighborGraph()->visit_order, core.graph.visit_order);

  crest::CrestLineExtraction<pcl::PointXYZ> ex;
  ex.setInputCloud(cloud);
  ex.setInputCurvatures(curv);
  ex.setNeighborGraph(est.getNeighborGraph());
  crest::CrestLines lines;
  ex.compute(lines);
  auto stripped = std::make_shared<pcl::PointCloud<crest::PointCurvature>>(*curv);
  for (auto& q : *stripped) q.sigma_k_max = q.sigma_k_min = std::numeric_limits<float>::quiet_NaN();
  ex.setInputCurvatures(stripped);
  crest::CrestLines without;
  ex.compute(without);
  const double before = core_lines.report.length_before;
  std::printf("noisy cylinder 8k (0.5 x spacing): unfiltered length %.3f; core keeps %d lines (%.3f), PCL path %d (%.3f), "
              "without sigma_k %d (%.3f); noise_k %.4f / %.4f / %.4f\n",
              before, core_lines.size(), core_lines.totalLength(), lines.size(), lines.totalLength(), without.size(),
              without.totalLength(), core_lines.report.noise_k, lines.report.noise_k, without.report.noise_k);
  // 8.95 measured with the quadratic smoothing over 250 (JetParams::smoothing_shrink_sigmas),
  // asserted at - ~10 %.
  ASSERT_GT(before, 8.0);
  EXPECT_EQ(lines.report.length_before, before);
  EXPECT_EQ(lines.report.noise_k, core_lines.report.noise_k);
  expectSameLines(lines, core_lines);
  EXPECT_LT(lines.totalLength(), 0.02 * before);    // issue 5's bar for Dupin cyclides
  // Without sigma_k the filter reads the noise from k alone and keeps spurious lines: 3 lines,
  // 1.18 long (0.13 x before) measured; with it none.
  EXPECT_GT(without.totalLength(), 0.05 * before);
}

}  // namespace
