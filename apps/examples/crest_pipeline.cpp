// crest inside a PCL pipeline: a pcl::PointCloud goes through PCL's own NaN filter and k-d
// tree, crest::JetCurvatureEstimation (used like pcl::NormalEstimationOMP) gives per-point
// curvature as a pcl::PointCloud<crest::PointCurvature>, and crest::CrestLineExtraction turns
// it into ridge and valley polylines, reusing the estimator's neighbour graph.
//
//   example_crest_pipeline [cloud.pcd]
//
// Without an argument it samples the ellipsoid x^2/1.5^2 + y^2 + z^2/0.6^2 = 1, whose only crest
// line is its rim z = 0 (a ridge of length 7.93), and exits 0 only if that is what it finds.
#include <crest/crest_line_extraction.h>
#include <crest/curvature_estimation.h>
#include <crest/io.h>

#include <pcl/filters/filter.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  Cloud::Ptr raw(new Cloud);
  if (argc > 1) {
    if (pcl::io::loadPCDFile(argv[1], *raw) < 0) {
      std::fprintf(stderr, "%s: cannot read as PCD\n", argv[1]);
      return 2;
    }
  } else {
    // 6000 points on a Fibonacci spiral, mapped onto the ellipsoid.
    const int n = 6000;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z), phi = golden * i;
      raw->push_back(pcl::PointXYZ(static_cast<float>(1.5 * r * std::cos(phi)),
                                   static_cast<float>(r * std::sin(phi)), static_cast<float>(0.6 * z)));
    }
  }

  // 1. PCL: drop NaN points (a depth image would also be fine as it is: crest skips NaNs).
  Cloud::Ptr cloud(new Cloud);
  pcl::Indices kept;
  pcl::removeNaNFromPointCloud(*raw, *cloud, kept);

  // 2. Curvature, the NormalEstimationOMP way. No input normals: crest estimates PCA normals and
  //    orients them outward (or towards setViewPoint for a scan).
  crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
  est.setInputCloud(cloud);
  est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  est.setKSearch(20);
  est.setNumberOfThreads(0);
  pcl::PointCloud<crest::PointCurvature>::Ptr curvature(new pcl::PointCloud<crest::PointCurvature>);
  est.compute(*curvature);  // index-aligned with `cloud`; invalid points: NaN fields, quality != 0

  // 3. Crest lines on the same neighbourhoods, automatic threshold.
  crest::CrestLineExtraction<pcl::PointXYZ> extraction;
  extraction.setInputCloud(cloud);
  extraction.setInputCurvatures(curvature);
  extraction.setNeighborGraph(est.getNeighborGraph());
  crest::CrestLines lines;
  extraction.compute(lines);

  // 4. Use the result: per-line summary, the crest vertices back as a PCL cloud, a lines file.
  Cloud ridge_points;
  for (int v = 0; v < lines.vertices.cols(); ++v)
    if (lines.vertex_type[v] == crest::CrestType::Ridge)
      ridge_points.push_back(pcl::PointXYZ(lines.vertices(0, v), lines.vertices(1, v), lines.vertices(2, v)));
  double ridge_length = 0.0, max_abs_z = 0.0;
  for (const crest::CrestLine& l : lines.lines) {
    std::printf("%-6s  %4zu vertices  length %7.4f  T1 %7.3f  T2 %8.3f  integral |k| %7.3f%s\n",
                crest::toString(l.type), l.vertices.size(), l.length, l.T1, l.T2, l.integral_k,
                l.closed ? "  closed" : "");
    if (l.type == crest::CrestType::Ridge) ridge_length += l.length;
  }
  for (const auto& p : ridge_points) max_abs_z = std::max(max_abs_z, static_cast<double>(std::abs(p.z)));
  std::printf("%zu points -> %d lines (auto threshold: saliency %.3g), %zu ridge vertices\n", cloud->size(),
              lines.size(), lines.report.saliency_threshold, ridge_points.size());

  crest::Polylines out;
  out.vertices = lines.vertices;
  for (const crest::CrestLine& l : lines.lines)
    for (std::size_t j = 1; j < l.vertices.size(); ++j) out.edges.push_back({l.vertices[j - 1], l.vertices[j]});
  crest::writePolylines("example_crest_lines.obj", out);
  std::printf("wrote example_crest_lines.obj\n");

  if (argc > 1) return 0;
  // The self-check of the default input: one ridge, the rim (length 7.93), nothing else.
  const bool ok = lines.size() >= 1 && std::abs(ridge_length - 7.93) < 0.4 && max_abs_z < 0.1 &&
                  ridge_length > 0.9 * lines.totalLength();
  std::printf("ellipsoid rim: %s (ridge length %.4f, expected 7.93; max |z| %.4f)\n", ok ? "found" : "NOT FOUND",
              ridge_length, max_abs_z);
  return ok ? 0 : 1;
}
