// The PCL-style facade: same results as the functional core, PCL's k/radius rules, indices,
// NaN handling, reuse of a graph, input normals, the Morton reorder, the PointCurvature layout
// and PCD round trip, errors naming the problem, and the explicit instantiations link.
#include <crest/analytic_surface.h>
#include <crest/curvature.h>
#include <crest/crest_line_extraction.h>
#include <crest/curvature_estimation.h>
#include <crest/tensor_curvature_estimation.h>

#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

#include "jet_accuracy_eval.h"
#include "support/pcl_cloud.h"
#include "support/test_clouds.h"
#include "test_cli_util.h"
#include "support/expect_invalid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <random>
#include <string>

namespace {

using crest_test::expectInvalid;
using crest_test::sphereCloud;
using crest_test::toPcl;

TEST(CurvatureEstimation, SphereWithKdTreeMatchesCore) {
  auto cloud = sphereCloud<pcl::PointXYZ>(3000, 2.0f, 1);
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  est.setKSearch(20);
  est.setNumberOfThreads(2);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  ASSERT_EQ(out.size(), cloud->size());
  EXPECT_EQ(out.width, cloud->width);
  EXPECT_TRUE(out.is_dense);
  int good = 0, outward = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& q = out[i];
    ASSERT_EQ(q.quality, 0u);
    good += std::abs(q.k_max - 0.5f) < 0.01f && std::abs(q.k_min - 0.5f) < 0.01f;
    outward += q.normal_x * q.x + q.normal_y * q.y + q.normal_z * q.z > 0.f;
  }
  EXPECT_GE(good, int(0.99 * out.size()));
  EXPECT_EQ(outward, int(out.size()));

  // The functional core on the same graph gives the same numbers.
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est2;
  est2.setInputCloud(cloud);
  est2.setNeighborGraph(est.getNeighborGraph());
  pcl::PointCloud<crest::PointCurvature> out2;
  est2.compute(out2);
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].k_max, out2[i].k_max);
    EXPECT_EQ(out[i].e_min, out2[i].e_min);
  }
}

TEST(CurvatureEstimation, KAndRadiusAreExclusive) {
  auto cloud = sphereCloud<pcl::PointXYZ>(200, 1.0f, 2);
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  pcl::PointCloud<crest::PointCurvature> out;
  EXPECT_THROW(est.compute(out), std::invalid_argument);  // no input
  est.setInputCloud(cloud);
  EXPECT_THROW(est.compute(out), std::invalid_argument);  // neither
  est.setKSearch(20);
  est.setRadiusSearch(0.3);
  EXPECT_THROW(est.compute(out), std::invalid_argument);  // both
  est.setKSearch(0);
  EXPECT_NO_THROW(est.compute(out));  // radius only
  EXPECT_EQ(out.size(), cloud->size());
}

TEST(CurvatureEstimation, IndicesNanAndInputNormals) {
  auto cloud = sphereCloud<pcl::PointNormal>(2000, 1.0f, 3);
  for (auto& q : *cloud) {  // exact outward normals as input
    q.normal_x = q.x;
    q.normal_y = q.y;
    q.normal_z = q.z;
  }
  (*cloud)[7].x = std::numeric_limits<float>::quiet_NaN();
  (*cloud)[9].z = std::numeric_limits<float>::infinity();
  crest::JetCurvatureEstimation<pcl::PointNormal, pcl::PointNormal> est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  EXPECT_FALSE(out.is_dense);
  EXPECT_EQ(out[7].quality, unsigned(crest::EstimateQuality::NonFinitePoint));
  EXPECT_TRUE(std::isnan(out[7].k_max));
  EXPECT_TRUE(std::isnan(out[7].e_max));
  EXPECT_TRUE(std::isnan(out[7].sigma_k_max));
  EXPECT_TRUE(std::isnan(out[7].normal_x));
  EXPECT_EQ(out[9].quality, unsigned(crest::EstimateQuality::NonFinitePoint));
  EXPECT_TRUE(std::isnan(out[9].k_min) && std::isinf(out[9].z));  // position kept as given
  EXPECT_GT(out[8].sigma_k_max, 0.0f);  // the jets' predicted std of k
  EXPECT_LT(out[8].sigma_k_max, 0.01f);
  EXPECT_NEAR(out[8].k_max, 1.0f, 0.01f);

  pcl::IndicesPtr idx(new pcl::Indices{8, 7, 100});
  est.setIndices(idx);
  pcl::PointCloud<crest::PointCurvature> sub;
  est.compute(sub);
  ASSERT_EQ(sub.size(), 3u);
  EXPECT_EQ(sub.width, 3u);
  EXPECT_EQ(sub[0].k_max, out[8].k_max);
  EXPECT_NE(sub[1].quality, 0u);
  EXPECT_EQ(sub[2].x, (*cloud)[100].x);
  // Inward input normals flip the signs: the estimator follows the given orientation.
  for (auto& q : *cloud) {
    q.normal_x = -q.x;
    q.normal_y = -q.y;
    q.normal_z = -q.z;
  }
  est.compute(sub);
  EXPECT_NEAR(sub[0].k_max, -1.0f, 0.01f);
}

TEST(CurvatureEstimation, OtherPointTypesInstantiate) {
  auto cloud = sphereCloud<pcl::PointXYZRGBA>(500, 1.0f, 4);
  crest::JetCurvatureEstimation<pcl::PointXYZRGBA, pcl::Normal> a;
  a.setInputCloud(cloud);
  a.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> out;
  a.compute(out);
  EXPECT_EQ(out.size(), 500u);
  auto ci = sphereCloud<pcl::PointXYZI>(500, 1.0f, 4);
  crest::JetCurvatureEstimation<pcl::PointXYZI, pcl::PointNormal> b;
  b.setInputCloud(ci);
  b.setKSearch(20);
  b.compute(out);
  EXPECT_EQ(out.size(), 500u);
  // A coloured scan with its own normals (the cloud is its own normal cloud); the instantiations
  // are in the library (extern here: a missing one fails to link).
  auto cn = sphereCloud<pcl::PointXYZRGBNormal>(500, 1.0f, 4);
  for (auto& q : *cn) q.normal_x = q.x, q.normal_y = q.y, q.normal_z = q.z;
  crest::JetCurvatureEstimation<pcl::PointXYZRGBNormal, pcl::PointXYZRGBNormal> c;
  c.setInputCloud(cn);
  c.setInputNormals(cn);
  c.setKSearch(20);
  auto jet_out = std::make_shared<pcl::PointCloud<crest::PointCurvature>>();
  c.compute(*jet_out);
  ASSERT_EQ(jet_out->size(), 500u);
  EXPECT_NEAR((*jet_out)[0].k_max, 1.0f, 0.01f);
  crest::TensorCurvatureEstimation<pcl::PointXYZINormal, pcl::Normal> t;
  t.setInputCloud(sphereCloud<pcl::PointXYZINormal>(500, 1.0f, 4));
  t.setKSearch(20);
  t.compute(out);
  EXPECT_EQ(out.size(), 500u);
  crest::CrestLineExtraction<pcl::PointXYZRGBNormal> ex;
  ex.setInputCloud(cn);
  ex.setInputCurvatures(jet_out);
  crest::CrestLines lines;
  ex.compute(lines);
  EXPECT_EQ(lines.size(), 0);  // a sphere: every point umbilic, no crest
}

TEST(Curvature, PipelineOnSphere) {
  auto cloud = sphereCloud<pcl::PointXYZ>(2000, 1.0f, 5);
  Eigen::Matrix3Xf pts = cloud->getMatrixXfMap(3, 4, 0);
  crest::CurvatureInput in;
  in.points = &pts;
  const crest::CurvatureResult r = crest::computeCurvature(in);
  ASSERT_EQ(r.field.size(), 2000);
  EXPECT_EQ(r.field.countValid(), 2000);
  EXPECT_EQ(r.stage_seconds.size(), 3u);
  double err = 0.0;
  for (int i = 0; i < 2000; ++i) err += std::pow(r.field.k_max[i] - 1.0, 2) + std::pow(r.field.k_min[i] - 1.0, 2);
  EXPECT_LT(std::sqrt(err / 4000), 0.02);  // smoke test; the accuracy bars are in test_jet_accuracy
  // The other estimators write the same fields (their accuracy bars: test_focal_curvature,
  // test_tensor_curvature).
  for (const auto method : {crest::CurvatureMethod::Tensor, crest::CurvatureMethod::Focal}) {
    crest::CurvatureParams p;
    p.method = method;
    const crest::CurvatureResult rm = crest::computeCurvature(in, p);
    ASSERT_EQ(rm.field.size(), 2000);
    EXPECT_GT(rm.field.countValid(), 1980) << crest::toString(method);
    double e2 = 0.0;
    int m = 0;
    for (int i = 0; i < 2000; ++i) {
      if (!rm.field.valid(i)) continue;
      e2 += std::pow(rm.field.k_max[i] - 1.0, 2) + std::pow(rm.field.k_min[i] - 1.0, 2);
      ++m;
    }
    EXPECT_LT(std::sqrt(e2 / (2 * m)), 0.1) << crest::toString(method);
  }
  crest::CurvatureParams bad;
  bad.method = crest::CurvatureMethod::Focal;
  bad.focal.lowpass_modes = -1;
  EXPECT_THROW(crest::computeCurvature(in, bad), std::invalid_argument);
  EXPECT_THROW(crest::computeCurvature(crest::CurvatureInput{}), std::invalid_argument);
}

// Output points that differ in any byte (PointCurvature's padding is zeroed).
int differingPoints(const pcl::PointCloud<crest::PointCurvature>& a, const pcl::PointCloud<crest::PointCurvature>& b) {
  if (a.size() != b.size()) return -1;
  int diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff += std::memcmp(&a[i], &b[i], sizeof(crest::PointCurvature)) != 0;
  return diff;
}


TEST(PointCurvature, LayoutFieldsAndPcdRoundTrip) {
  using crest::PointCurvature;
  // The older fields kept their offsets; sigma_k comes last.
  EXPECT_EQ(offsetof(PointCurvature, k_max), 32u);
  EXPECT_EQ(offsetof(PointCurvature, quality), 76u);
  EXPECT_EQ(offsetof(PointCurvature, sigma_k_max), 80u);
  EXPECT_EQ(offsetof(PointCurvature, sigma_k_min), 84u);
  std::vector<pcl::PCLPointField> fields;
  pcl::for_each_type<typename pcl::traits::fieldList<PointCurvature>::type>(pcl::detail::FieldAdder<PointCurvature>(fields));
  ASSERT_EQ(fields.size(), 20u);
  EXPECT_EQ(fields[18].name, "sigma_k_max");
  EXPECT_EQ(fields[18].offset, 80u);
  EXPECT_EQ(fields[19].name, "sigma_k_min");
  // Not estimated by default: never a silent zero.
  const PointCurvature d;
  EXPECT_TRUE(std::isnan(d.k_max) && std::isnan(d.sigma_k_max) && std::isnan(d.normal_x));
  EXPECT_EQ(d.quality, unsigned(crest::EstimateQuality::FitFailed));

  auto cloud = sphereCloud<pcl::PointXYZ>(800, 1.0f, 9);
  (*cloud)[3].y = std::numeric_limits<float>::quiet_NaN();
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  pcl::PointCloud<PointCurvature> out;
  est.compute(out);
  const std::string path = std::string(CREST_TEST_TMP_DIR) + "/point_curvature_roundtrip.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(path, out), 0);
  pcl::PointCloud<PointCurvature> back;
  ASSERT_EQ(pcl::io::loadPCDFile(path, back), 0);
  EXPECT_EQ(differingPoints(out, back), 0);  // sigma_k and the NaN point included, bit for bit
  EXPECT_TRUE(std::isnan(back[3].k_max));
  EXPECT_GT(back[4].sigma_k_min, 0.0f);
  // A cloud written before the sigma_k fields existed: they load as NaN, the rest unchanged.
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(out, blob);
  blob.fields.resize(18);
  pcl::PointCloud<PointCurvature> old;
  pcl::fromPCLPointCloud2(blob, old);
  ASSERT_EQ(old.size(), out.size());
  EXPECT_TRUE(std::isnan(old[4].sigma_k_max) && std::isnan(old[4].sigma_k_min));
  EXPECT_EQ(old[4].k_max, out[4].k_max);
  EXPECT_EQ(old[4].quality, 0u);
}

#ifdef CREST_CLI_PATH
// A `crest curvature ... -o out.pcd` file loads into pcl::PointCloud<PointCurvature> with every
// field, quality included (one byte in both: PCL matches fields by name and type), and holds what
// the class computes on the same cloud, bit for bit.
TEST(PointCurvature, LoadsTheFilesOfCrestCurvature) {
  crest::SampleParams sp;
  sp.count = 3000;
  sp.seed = 2;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("ellipsoid"), sp);
  auto cloud = toPcl(s.points);
  (*cloud)[5].x = std::numeric_limits<float>::quiet_NaN();
  cloud->is_dense = false;
  const std::string in = crest_test::tmpPath("pcd_interop_in.pcd"), out = crest_test::tmpPath("pcd_interop_out.pcd");
  ASSERT_EQ(pcl::io::savePCDFileBinary(in, *cloud), 0);
  const crest_test::CliRun r = crest_test::runCrest("curvature '" + in + "' -o '" + out + "' --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  pcl::PointCloud<crest::PointCurvature> file;
  ASSERT_EQ(pcl::io::loadPCDFile(out, file), 0);
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> mine;
  est.compute(mine);
  ASSERT_EQ(file.size(), mine.size());
  EXPECT_EQ(file[5].quality, unsigned(crest::EstimateQuality::NonFinitePoint));
  int valid = 0;
  for (std::size_t i = 0; i < file.size(); ++i) valid += file[i].quality == 0;
  EXPECT_GE(valid, 2990);
  // The reader makes a non-finite point NaN in all three coordinates, the class keeps them as
  // given; every other byte compares (NaN fields included).
  file[5].x = mine[5].x, file[5].y = mine[5].y, file[5].z = mine[5].z;
  EXPECT_EQ(differingPoints(file, mine), 0);
}
#endif

// Input normals with holes (NaN or zero where PCL's NormalEstimation failed): those points get
// the PCA normal signed like the given normals around them, so k keeps the given orientation
// (a random sign there would flip k from +1/R to -1/R).
TEST(CurvatureEstimation, MissingInputNormalsFollowTheGivenOrientation) {
  auto cloud = sphereCloud<pcl::PointXYZ>(3000, 1.0f, 8);
  for (const float sign : {1.0f, -1.0f}) {
    auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      const auto& p = (*cloud)[i];
      normals->push_back(pcl::Normal(sign * p.x, sign * p.y, sign * p.z));
      if (i % 7 == 0) (*normals)[i].normal_x = std::numeric_limits<float>::quiet_NaN();
      if (i % 7 == 3) (*normals)[i].normal_x = (*normals)[i].normal_y = (*normals)[i].normal_z = 0.0f;
    }
    crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
    est.setInputCloud(cloud);
    est.setInputNormals(normals);
    est.setKSearch(20);
    pcl::PointCloud<crest::PointCurvature> out;
    est.compute(out);
    int right = 0, holes = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (i % 7 != 0 && i % 7 != 3) continue;
      ++holes;
      right += out[i].quality == 0 && std::abs(out[i].k_max - sign) < 0.01f && std::abs(out[i].k_min - sign) < 0.01f;
    }
    EXPECT_EQ(right, holes) << "sign " << sign;
  }
}

// The class builds its graph on a Morton-sorted copy (as computeCurvature): on a randomly ordered
// cloud the output is the same to the bit as the run in input order, index-aligned, and the same
// on 1 and 2 threads; likewise with a PCL search method.
TEST(CurvatureEstimation, ReorderChangesSpeedOnly) {
  crest::SampleParams sp;
  sp.count = 10000;
  sp.seed = 4;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("ellipsoid"), sp);  // random order
  const auto cloud = toPcl(s.points);
  const auto run = [&](bool reorder, int threads, bool kdtree, pcl::PointCloud<crest::PointCurvature>& out) {
    crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
    est.setInputCloud(cloud);
    est.setKSearch(20);
    est.setReorder(reorder);
    est.setNumberOfThreads(threads);
    if (kdtree) est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    est.compute(out);
    return est.getNeighborGraph();
  };
  pcl::PointCloud<crest::PointCurvature> sorted2, sorted1, plain, kd_sorted, kd_plain;
  const auto g_sorted = run(true, 2, false, sorted2);
  run(true, 1, false, sorted1);
  const auto g_plain = run(false, 2, false, plain);
  EXPECT_EQ(differingPoints(sorted2, sorted1), 0);
  EXPECT_EQ(differingPoints(sorted2, plain), 0);
  ASSERT_EQ(sorted2.size(), 10000u);
  EXPECT_EQ(sorted2[1234].x, s.points(0, 1234));  // index-aligned with the input
  EXPECT_EQ(sorted2.is_dense, plain.is_dense);
  // The graph handed back is in input numbering; it visits in Morton order.
  EXPECT_EQ(g_sorted->visit_order, crest::mortonOrder(s.points));
  EXPECT_EQ(g_sorted->offsets, g_plain->offsets);
  EXPECT_EQ(g_sorted->sq_dists, g_plain->sq_dists);
  const auto g_kd = run(true, 2, true, kd_sorted);
  run(false, 2, true, kd_plain);
  EXPECT_EQ(differingPoints(kd_sorted, kd_plain), 0);
  EXPECT_EQ(g_kd->indices.size(), g_plain->indices.size());
  int valid = 0;
  for (const auto& q : sorted2) valid += q.quality == 0;
  EXPECT_GE(valid, 9990);
}

// setRadiusSearch runs what computeCurvature runs with a radius neighbourhood.
TEST(CurvatureEstimation, RadiusSearchMatchesComputeCurvature) {
  auto cloud = sphereCloud<pcl::PointXYZ>(3000, 1.0f, 6);
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setRadiusSearch(0.15);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  Eigen::Matrix3Xf pts = cloud->getMatrixXfMap(3, 4, 0);
  crest::CurvatureInput in;
  in.points = &pts;
  crest::CurvatureParams p;
  p.neighborhood = crest::NeighborhoodParams::radiusSearch(0.15f);
  const crest::CurvatureResult r = crest::computeCurvature(in, p);
  int good = 0;
  for (int i = 0; i < 3000; ++i) {
    ASSERT_EQ(out[i].quality, r.field.quality[i]) << i;
    if (out[i].quality != 0) continue;
    ASSERT_EQ(out[i].k_max, r.field.k_max[i]) << i;
    ASSERT_EQ(out[i].e_max, r.field.e_max[i]) << i;
    ASSERT_EQ(out[i].sigma_k_min, r.field.sigma_k_min[i]) << i;
    good += std::abs(out[i].k_max - 1.0f) < 0.01f && std::abs(out[i].k_min - 1.0f) < 0.01f;
  }
  EXPECT_GE(good, 2970);
  EXPECT_EQ(est.getNeighborGraph()->indices, r.graph.indices);
}

// setIndices estimates the subset only (pcl::Feature's convention: output r belongs to input
// point idx[r]) and gives each indexed point the whole cloud's numbers to the bit: the graph and
// normals are the whole cloud's, the jets run at the subset and at what its refits read, and where
// the extremality post-pass runs, at the union of its rings (detail::extremalityRings).
pcl::IndicesPtr randomSubset(int n, int m, unsigned seed) {
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  std::mt19937 rng(seed);
  std::shuffle(all.begin(), all.end(), rng);
  return pcl::IndicesPtr(new pcl::Indices(all.begin(), all.begin() + m));  // in random order
}

void expectSubsetOf(const pcl::PointCloud<crest::PointCurvature>& whole, const pcl::Indices& idx,
                    const pcl::PointCloud<crest::PointCurvature>& sub) {
  ASSERT_EQ(sub.size(), idx.size());
  EXPECT_EQ(sub.width, idx.size());
  EXPECT_EQ(sub.height, 1u);
  int diff = 0;
  for (std::size_t r = 0; r < idx.size(); ++r)
    diff += std::memcmp(&sub[r], &whole[idx[r]], sizeof(crest::PointCurvature)) != 0;
  EXPECT_EQ(diff, 0) << "of " << idx.size() << " indexed points";
}

TEST(CurvatureEstimation, IndicesEstimateTheSubsetWithTheWholeCloudsNumbers) {
  crest::SampleParams sp;
  sp.count = 6000;
  sp.seed = 8;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("ellipsoid"), sp);  // random order
  auto cloud = toPcl(s.points);
  (*cloud)[17].y = std::numeric_limits<float>::quiet_NaN();
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> whole, sub;
  est.compute(whole);
  const auto graph = est.getNeighborGraph();
  auto idx = randomSubset(6000, 600, 3);
  idx->push_back(17);  // a NaN point: flagged, NaN fields
  est.setIndices(idx);
  est.compute(sub);
  expectSubsetOf(whole, *idx, sub);
  EXPECT_EQ(sub.back().quality, unsigned(crest::EstimateQuality::NonFinitePoint));
  EXPECT_TRUE(std::isnan(sub.back().k_max));
  EXPECT_FALSE(sub.is_dense);
  // Without the Morton reorder, and on the user's graph (its numbering), the same.
  est.setReorder(false);
  est.compute(sub);
  expectSubsetOf(whole, *idx, sub);
  est.setNeighborGraph(graph);
  est.compute(sub);
  expectSubsetOf(whole, *idx, sub);
  // The extremality post-pass forced on (clean cloud): the jets also run on the subset's rings.
  est.setNeighborGraph(nullptr);
  est.setReorder(true);
  est.setIndices(nullptr);
  est.setExtremalityMode(crest::ExtremalityMode::On);
  est.compute(whole);
  est.setIndices(idx);
  est.compute(sub);
  expectSubsetOf(whole, *idx, sub);
}

// On a noisy cloud Auto runs the post-pass (the subset's jets read noisy too): same bits.
TEST(CurvatureEstimation, IndicesOnANoisyCloudKeepThePostPass) {
  crest::SampleParams sp;
  sp.count = 2000;
  sp.seed = 5;
  sp.noise = 0.2;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("ellipsoid"), sp);
  const auto cloud = toPcl(s.points);
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> whole, off, sub;
  est.compute(whole);
  est.setExtremalityMode(crest::ExtremalityMode::Off);
  est.compute(off);
  int moved = 0;  // the post-pass ran on the whole cloud
  for (int i = 0; i < 2000; ++i) moved += whole[i].e_max != off[i].e_max;
  ASSERT_GE(moved, 1300);
  // A cap (one spatial tenth of the cloud) and a random tenth, Auto and Off.
  pcl::IndicesPtr cap(new pcl::Indices);
  for (int i = 0; i < 2000; ++i)
    if (s.points(0, i) > 1.05f) cap->push_back(i);
  ASSERT_GT(cap->size(), 100u);
  ASSERT_LT(cap->size(), 400u);
  for (const auto& idx : {cap, randomSubset(2000, 200, 9)}) {
    est.setIndices(idx);
    est.setExtremalityMode(crest::ExtremalityMode::Auto);
    est.compute(sub);
    expectSubsetOf(whole, *idx, sub);
    est.setExtremalityMode(crest::ExtremalityMode::Off);
    est.compute(sub);
    expectSubsetOf(off, *idx, sub);
    est.setIndices(nullptr);
  }
}

// The inputs the PCL classes hand computeCurvature (CurvatureInput::graph, ::normal_use,
// ::indices), on the core directly.
TEST(Curvature, GivenGraphNormalGuessesAndIndices) {
  crest::SampleParams sp;
  sp.count = 4000;
  sp.seed = 12;
  const crest::SurfaceSamples s = crest::sampleSurface(*crest::makeSurface("ellipsoid"), sp);  // random order
  const crest::NeighborGraph g = crest::buildNeighborGraph(s.points, crest::NeighborhoodParams::knn(20));
  crest::CurvatureInput in;
  in.points = &s.points;
  in.graph = &g;
  crest::CurvatureParams p;
  p.method = crest::CurvatureMethod::Tensor;
  const crest::CurvatureResult mine = crest::computeCurvature(in, p);  // the caller's numbering
  in.reorder_graph = true;
  const crest::CurvatureResult sorted = crest::computeCurvature(in, p);  // run Morton-sorted
  EXPECT_EQ(mine.graph.indices, g.indices);
  EXPECT_EQ(sorted.graph.indices, g.indices);
  int same = 0;
  for (int i = 0; i < s.size(); ++i)
    same += std::memcmp(&mine.field.k_max[i], &sorted.field.k_max[i], 4) == 0 &&
            std::memcmp(&mine.field.e_min[i], &sorted.field.e_min[i], 4) == 0;
  EXPECT_EQ(same, s.size());
  const crest::NeighborGraph empty;
  in.graph = &empty;
  expectInvalid([&] { crest::computeCurvature(in, p); }, "computeCurvature: the input graph does not match the points");
  // Normal guesses as given: inward normals give k < 0; a zero one is filled, signed like its
  // neighbours'.
  Eigen::Matrix3Xf inward = -s.normals;
  inward.col(5).setZero();
  crest::CurvatureInput gi;
  gi.points = &s.points;
  gi.normals = &inward;
  gi.normal_use = crest::CurvatureInput::NormalUse::Guesses;
  const crest::CurvatureResult r = crest::computeCurvature(gi);
  EXPECT_LT(r.field.k_max[5], 0.0f);
  EXPECT_LT(r.field.normal.col(5).dot(s.normals.col(5)), -0.99f);
  EXPECT_LT(r.normals.normals.col(5).dot(s.normals.col(5)), -0.99f);
  // Indices: the subset's points, each the whole cloud's bits.
  std::vector<int> idx = {3999, 0, 17, 2500};
  gi.indices = &idx;
  const crest::CurvatureResult sub = crest::computeCurvature(gi);
  for (const int i : idx) {
    EXPECT_EQ(std::memcmp(&sub.field.k_min[i], &r.field.k_min[i], 4), 0) << i;
    EXPECT_EQ(std::memcmp(&sub.field.e_max[i], &r.field.e_max[i], 4), 0) << i;
    EXPECT_EQ(sub.field.t_max.col(i), r.field.t_max.col(i)) << i;
  }
  idx.push_back(17);
  expectInvalid([&] { crest::computeCurvature(gi); }, "computeCurvature: index 17 given twice");
}

// A subset on a noisy cloud with box outliers, with the defaults and with the opt-in quadratic
// smoothing over 250 neighbours (JetParams::smoothing_order 2, which gathers its rings through
// the graph, further than the post-pass ring): each subset point keeps the whole cloud's bits,
// at 1 and 2 threads, bit for bit (NaN fields of the points JetParams::refit_outlier_cut
// invalidates, 3 of them here, included). Measured at 93de574: 0 of ~80 points differ in either
// setting.
TEST(Curvature, IndicesOnANoisyCloudWithOutliersKeepTheWholeCloudsBits) {
  const crest::SurfaceSamples s = crest_test::seededSamples("ellipsoid", 0.2, 0.02, 3000, 7);
  std::vector<int> idx;
  std::mt19937 rng(3);
  for (int i = 0; i < s.size(); ++i)
    if (rng() % 37 == 0) idx.push_back(i);
  ASSERT_GT(idx.size(), 50u);
  crest::CurvatureInput in;
  in.points = &s.points;
  crest::CurvatureParams wide;
  wide.jet.smoothing_neighbors = 250;
  wide.jet.smoothing_order = 2;
  wide.jet.smoothing_debias = 1.0;
  wide.jet.smoothing_sigma_floor = 0.5;
  for (crest::CurvatureParams p : {crest::CurvatureParams{}, wide}) {
    in.indices = nullptr;
    const crest::CurvatureField whole = crest::computeCurvature(in, p).field;
    in.indices = &idx;
    for (const int threads : {1, 2}) {
      p.threads = threads;
      const crest::CurvatureField sub = crest::computeCurvature(in, p).field;
      int differ = 0;
      for (const int i : idx)
        differ += std::memcmp(&sub.k_max[i], &whole.k_max[i], 4) != 0 || std::memcmp(&sub.k_min[i], &whole.k_min[i], 4) != 0 ||
                  std::memcmp(&sub.e_max[i], &whole.e_max[i], 4) != 0 || std::memcmp(&sub.e_min[i], &whole.e_min[i], 4) != 0 ||
                  std::memcmp(sub.normal.col(i).data(), whole.normal.col(i).data(), 12) != 0;  // NaN too
      EXPECT_EQ(differ, 0) << "smoothing_order " << p.jet.smoothing_order << ", " << threads << " thread(s)";
    }
  }
}

TEST(CurvatureEstimation, MisSetInputsThrowNamingTheProblem) {
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  pcl::PointCloud<crest::PointCurvature> out;
  const auto compute = [&] { est.compute(out); };
  expectInvalid(compute, "setInputCloud");
  auto cloud = sphereCloud<pcl::PointXYZ>(300, 1.0f, 2);
  est.setInputCloud(cloud);
  expectInvalid(compute, "neither setKSearch nor setRadiusSearch");
  est.setKSearch(-3);
  expectInvalid(compute, "setKSearch(-3)");
  est.setKSearch(0);
  est.setRadiusSearch(-0.5);
  expectInvalid(compute, "setRadiusSearch(-0.5");
  est.setRadiusSearch(std::numeric_limits<double>::quiet_NaN());
  expectInvalid(compute, "setRadiusSearch(nan");
  est.setRadiusSearch(0.3);
  est.setKSearch(20);
  expectInvalid(compute, "both setKSearch and setRadiusSearch");
  est.setRadiusSearch(0.0);
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>(10, 1);
  est.setInputNormals(normals);
  expectInvalid(compute, "input normals (10)");
  est.setInputNormals(nullptr);
  est.setIndices(pcl::IndicesPtr(new pcl::Indices{1, 300}));
  expectInvalid(compute, "CurvatureEstimation: index 300 out of range (the cloud has 300 points)");
  est.setIndices(pcl::IndicesPtr(new pcl::Indices{4, -1}));
  expectInvalid(compute, "index -1 out of range");
  est.setIndices(pcl::IndicesPtr(new pcl::Indices{3, 5, 3}));
  expectInvalid(compute, "CurvatureEstimation: index 3 given twice (at 0 and 2)");
  est.setIndices(nullptr);
  est.setNeighborGraph(std::make_shared<crest::NeighborGraph>());
  expectInvalid(compute, "neighbour graph has 0 points");
  est.setNeighborGraph(nullptr);
  crest::JetParams bad;
  bad.degree = 7;
  est.setParams(bad);
  expectInvalid(compute, "JetParams.degree");
  est.setParams({});
  EXPECT_NO_THROW(est.compute(out));
  EXPECT_EQ(out.size(), 300u);
  // Empty indices: an empty, dense output (nothing is estimated), no throw.
  est.setIndices(pcl::IndicesPtr(new pcl::Indices));
  est.compute(out);
  EXPECT_EQ(out.size(), 0u);
  EXPECT_TRUE(out.is_dense);
  est.setIndices(nullptr);
  // An empty cloud: an empty, dense output (PCL's behaviour), no throw.
  est.setInputCloud(std::make_shared<pcl::PointCloud<pcl::PointXYZ>>());
  est.compute(out);
  EXPECT_EQ(out.size(), 0u);
  EXPECT_TRUE(out.is_dense);
}

}  // namespace
