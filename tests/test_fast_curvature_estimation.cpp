// PCL-style facades of the focal and tensor estimators: the same numbers as their functional
// cores on the same graph and normals, index-aligned output, indices, and the instantiations link.
#include <crest/focal_curvature_estimation.h>
#include <crest/normals.h>
#include <crest/tensor_curvature_estimation.h>

#include "support/test_clouds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace {

using crest_test::sphereCloud;

template <typename Estimator, typename Core>
void checkFacade(Core core) {
  auto cloud = sphereCloud<pcl::PointXYZ>(3000, 2.0f, 3);
  (*cloud)[17].z = std::numeric_limits<float>::quiet_NaN();  // a hole: NaN out, flagged
  Estimator est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  est.setNumberOfThreads(2);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  ASSERT_EQ(out.size(), cloud->size());
  int good = 0, outward = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& q = out[i];
    if (q.quality != 0) continue;
    good += std::abs(q.k_max - 0.5f) < 0.02f && std::abs(q.k_min - 0.5f) < 0.02f;  // exact 1/R
    outward += q.normal_x * q.x + q.normal_y * q.y + q.normal_z * q.z > 0.f;
  }
  EXPECT_GE(good, int(0.98 * out.size()));
  EXPECT_GE(outward, good);
  EXPECT_FALSE(out.is_dense);
  EXPECT_EQ(out[17].quality, unsigned(crest::EstimateQuality::NonFinitePoint));
  EXPECT_TRUE(std::isnan(out[17].k_max) && std::isnan(out[17].e_min) && std::isnan(out[17].normal_x));
  EXPECT_TRUE(std::isnan(out[18].sigma_k_max));  // no fit covariance: NaN, consumers fall back

  // Functional core on the graph and the normals the facade used: identical numbers.
  const auto graph = est.getNeighborGraph();
  Eigen::Matrix3Xf pts(3, cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i) pts.col(i) << (*cloud)[i].x, (*cloud)[i].y, (*cloud)[i].z;
  crest::NormalParams np;
  np.threads = 2;
  const Eigen::Matrix3Xf guess = crest::estimateNormals(pts, *graph, np).normals;
  const crest::CurvatureField f = core(pts, *graph, guess);
  for (int i = 0; i < f.size(); ++i) {
    ASSERT_EQ(f.quality[i], out[i].quality);
    if (!f.valid(i)) continue;
    ASSERT_EQ(f.k_max[i], out[i].k_max);
    ASSERT_EQ(f.e_min[i], out[i].e_min);
  }

  // Indices: one output point per index, in that order.
  pcl::IndicesPtr idx(new pcl::Indices{5, 1, 2999});
  Estimator sub;
  sub.setInputCloud(cloud);
  sub.setNeighborGraph(graph);
  sub.setIndices(idx);
  pcl::PointCloud<crest::PointCurvature> out3;
  sub.compute(out3);
  ASSERT_EQ(out3.size(), 3u);
  EXPECT_EQ(out3[0].k_max, out[5].k_max);
  EXPECT_EQ(out3[2].e_max, out[2999].e_max);
}

}  // namespace

TEST(FastCurvatureEstimation, FocalFacadeMatchesCore) {
  checkFacade<crest::FocalCurvatureEstimation<pcl::PointXYZ, pcl::Normal>>(
      [](const Eigen::Matrix3Xf& p, const crest::NeighborGraph& g, const Eigen::Matrix3Xf& n) {
        return crest::estimateFocalCurvature(p, g, n, {}, 1);
      });
}

TEST(FastCurvatureEstimation, TensorFacadeMatchesCore) {
  checkFacade<crest::TensorCurvatureEstimation<pcl::PointXYZ, pcl::Normal>>(
      [](const Eigen::Matrix3Xf& p, const crest::NeighborGraph& g, const Eigen::Matrix3Xf& n) {
        return crest::estimateTensorCurvature(p, g, n, {}, 1);
      });
}

TEST(FastCurvatureEstimation, MissingInputThrows) {
  crest::FocalCurvatureEstimation<pcl::PointXYZ, pcl::Normal> f;
  pcl::PointCloud<crest::PointCurvature> out;
  EXPECT_THROW(f.compute(out), std::invalid_argument);
  crest::TensorCurvatureEstimation<pcl::PointNormal, pcl::PointNormal> t;
  t.setInputCloud(sphereCloud<pcl::PointNormal>(100, 1.0f, 1));
  EXPECT_THROW(t.compute(out), std::invalid_argument);  // neither k nor radius
}
