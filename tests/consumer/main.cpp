// A downstream project: finds the installed package, builds a neighbour graph on a tiny
// grid and checks it, so the installed headers, library and dependencies all resolve; then runs
// the PCL-style jet estimator (compiled in the library, extern template here) on a sphere, so the
// library and this translation unit agree on crest::PointCurvature's layout (a mismatch would
// scramble the fields read back here), and on a subset (setIndices).
#include <crest/curvature_estimation.h>
#include <crest/neighbor_graph.h>

#include <cmath>
#include <cstdio>

int main() {
  Eigen::Matrix3Xf pts(3, 25);
  for (int i = 0; i < 25; ++i) pts.col(i) << float(i % 5), float(i / 5), 0.0f;
  const crest::NeighborGraph g = crest::buildNeighborGraph(pts, crest::NeighborhoodParams::knn(4));
  if (g.size() != 25 || g.degree(12) != 4 || g.sq_dists[g.offsets[12]] != 1.0f) {
    std::fprintf(stderr, "crest_consumer: unexpected neighbour graph\n");
    return 1;
  }

  // 2000 points on the unit sphere (Fibonacci spiral): k_max = k_min = 1, outward normals.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z), phi = 2.399963229728653 * i;
    cloud->push_back(pcl::PointXYZ(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z)));
  }
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setKSearch(20);
  pcl::PointCloud<crest::PointCurvature> out;
  est.compute(out);
  int good = 0;
  for (int i = 0; i < n; ++i) {
    const crest::PointCurvature& q = out[i];
    good += q.quality == 0 && q.x == (*cloud)[i].x && std::abs(q.k_max - 1.0f) < 0.01f &&
            std::abs(q.k_min - 1.0f) < 0.01f && q.normal_x * q.x + q.normal_y * q.y + q.normal_z * q.z > 0.99f &&
            q.sigma_k_max > 0.0f && q.sigma_k_max < 0.01f && q.sigma_k_min > 0.0f && q.sigma_k_min < 0.01f;
  }
  if (good < n * 99 / 100) {
    std::fprintf(stderr, "crest_consumer: %d of %d sphere points with k = 1 and a small sigma_k\n", good, n);
    return 1;
  }
  // setIndices (pcl::Feature's convention): one output point per index, the whole cloud's numbers.
  est.setIndices(pcl::IndicesPtr(new pcl::Indices{1000, 7}));
  pcl::PointCloud<crest::PointCurvature> sub;
  est.compute(sub);
  if (sub.size() != 2 || sub[0].k_max != out[1000].k_max || sub[1].e_min != out[7].e_min) {
    std::fprintf(stderr, "crest_consumer: setIndices output differs from the whole-cloud output\n");
    return 1;
  }
  std::printf("crest_consumer: ok (%lld edges; sphere %d / %d points k = 1, sizeof(PointCurvature) %zu)\n",
              static_cast<long long>(g.numEdges()), good, n, sizeof(crest::PointCurvature));
  return 0;
}
