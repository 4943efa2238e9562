// The PCL-style facade: same results as the functional core, PCL's k/radius rules, indices,
// NaN handling, reuse of a graph, input normals, and the explicit instantiations link.
#include <crest/curvature.h>
#include <crest/curvature_estimation.h>

#include <pcl/search/kdtree.h>

#include "support/test_clouds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using crest_test::sphereCloud;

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
  crest::JetCurvatureEstimation<pcl::PointNormal, pcl::PointNormal> est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  EXPECT_FALSE(out.is_dense);
  EXPECT_NE(out[7].quality, 0u);
  EXPECT_TRUE(std::isnan(out[7].k_max));
  EXPECT_TRUE(std::isnan(out[7].e_max));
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

}  // namespace
