// Sampled test clouds shared by the estimator tests: seeded analytic samples with their graph
// and oriented normal guesses, and random PCL spheres for the facade tests.
#pragma once

#include <crest/analytic_surface.h>
#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>

#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include <cstdint>
#include <random>

namespace crest_test {

struct Cloud {
  crest::SurfaceSamples samples;
  crest::NeighborGraph graph;
  Eigen::Matrix3Xf guess;  ///< PCA normals, oriented with the exact normal (test-only shortcut)
};

/// `count` seeded samples of `surface` (noise along the normal in units of the spacing), their
/// 20-NN graph and PCA normals flipped to agree with the exact ones.
inline Cloud makeCloud(const crest::AnalyticSurface& surface, int count, double noise = 0.0, std::uint64_t seed = 1) {
  Cloud c;
  crest::SampleParams sp;
  sp.count = count;
  sp.seed = seed;
  sp.noise = noise;
  c.samples = crest::sampleSurface(surface, sp);
  c.graph = crest::buildNeighborGraph(c.samples.points, crest::NeighborhoodParams::knn(20), 1);
  c.guess = crest::estimatePcaNormals(c.samples.points, c.graph, 3, 1).normals;
  for (int i = 0; i < c.samples.size(); ++i)
    if (c.guess.col(i).dot(c.samples.normals.col(i)) < 0) c.guess.col(i) *= -1.0f;
  return c;
}

/// n points uniformly on a sphere of radius R about the origin, as an unorganized PCL cloud.
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr sphereCloud(int n, float R, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> G(0.f, 1.f);
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  c->resize(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3f d(G(rng), G(rng), G(rng));
    d = R * d.normalized();
    (*c)[i].x = d.x();
    (*c)[i].y = d.y();
    (*c)[i].z = d.z();
  }
  c->width = n;
  c->height = 1;
  return c;
}

/// Two estimates the same to the bit on every valid point (same quality flags everywhere).
inline void expectSameField(const crest::CurvatureField& a, const crest::CurvatureField& b) {
  ASSERT_EQ(a.quality, b.quality);
  for (int i = 0; i < a.size(); ++i) {
    if (!a.valid(i)) continue;
    ASSERT_EQ(a.k_max[i], b.k_max[i]) << i;
    ASSERT_EQ(a.k_min[i], b.k_min[i]) << i;
    ASSERT_EQ(a.e_max[i], b.e_max[i]) << i;
    ASSERT_EQ(a.e_min[i], b.e_min[i]) << i;
    ASSERT_EQ(a.residual[i], b.residual[i]) << i;
    ASSERT_EQ(a.normal.col(i), b.normal.col(i)) << i;
    ASSERT_EQ(a.t_max.col(i), b.t_max.col(i)) << i;
  }
}

}  // namespace crest_test
