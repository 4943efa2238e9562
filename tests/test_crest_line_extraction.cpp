// The PCL-style facade gives the same lines as the functional core and rejects bad input.
#include <crest/crest_line_extraction.h>

#include "support/crest_exact_fields.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace {

TEST(CrestLineExtraction, MatchesTheFunctionalCore) {
  const Eigen::Matrix3Xf pts = crest_test::ellipsoidSamples(1.5, 1.0, 0.6, 6000, 7);
  const crest::CurvatureField f = crest_test::exactField(crest_test::ellipsoid(1.5, 1.0, 0.6), pts);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto curv = std::make_shared<pcl::PointCloud<crest::PointCurvature>>();
  for (int i = 0; i < pts.cols(); ++i) {
    cloud->push_back(pcl::PointXYZ(pts(0, i), pts(1, i), pts(2, i)));
    crest::PointCurvature c;
    c.x = pts(0, i), c.y = pts(1, i), c.z = pts(2, i);
    c.normal_x = f.normal(0, i), c.normal_y = f.normal(1, i), c.normal_z = f.normal(2, i);
    c.k_max = f.k_max[i], c.k_min = f.k_min[i];
    c.tmax_x = f.t_max(0, i), c.tmax_y = f.t_max(1, i), c.tmax_z = f.t_max(2, i);
    c.tmin_x = f.t_min(0, i), c.tmin_y = f.t_min(1, i), c.tmin_z = f.t_min(2, i);
    c.e_max = f.e_max[i], c.e_min = f.e_min[i];
    c.residual = 0.0f;
    c.quality = 0;
    curv->push_back(c);
  }
  crest::CrestLineExtraction<pcl::PointXYZ> ex;
  EXPECT_THROW(
      {
        crest::CrestLines l;
        ex.compute(l);
      },
      std::invalid_argument);
  ex.setInputCloud(cloud);
  ex.setInputCurvatures(curv);
  ex.setKSearch(16);
  crest::CrestLines a;
  ex.compute(a);
  const crest::CrestLines b =
      crest::extractCrestLines(pts, crest::buildNeighborGraph(pts, crest::NeighborhoodParams::knn(16)), f);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 1);
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all());

  auto small = std::make_shared<pcl::PointCloud<crest::PointCurvature>>(*curv);
  small->resize(10);
  ex.setInputCurvatures(small);
  crest::CrestLines c;
  EXPECT_THROW(ex.compute(c), std::invalid_argument);
}

}  // namespace
