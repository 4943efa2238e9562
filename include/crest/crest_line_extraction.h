// PCL-style facade over extractCrestLines: drop-in for pipelines that hold pcl::PointCloud<T>
// clouds and a per-point curvature cloud (crest::PointCurvature, e.g. from the jet estimator).
//
//   crest::CrestLineExtraction<pcl::PointXYZ> ex;
//   ex.setInputCloud(cloud);
//   ex.setInputCurvatures(curvatures);   // same size and order as cloud
//   ex.setKSearch(20);                   // or setNeighborGraph(graph) to reuse the estimator's
//                                        // (then the same lines as `crest extract`)
//   crest::CrestLines lines;
//   ex.compute(lines);
//
// Errors in the configuration (no input, size mismatch, bad parameter) throw
// std::invalid_argument prefixed "CrestLineExtraction".
#pragma once

#include <crest/crest_lines.h>
#include <crest/indices.h>
#include <crest/neighbor_graph.h>
#include <crest/point_types.h>

#include <pcl/point_cloud.h>
#include <pcl/pcl_base.h>
#include <pcl/point_types.h>

#include <memory>
#include <vector>

namespace crest {

/// CurvatureField from a PointCurvature cloud (quality != 0 or non-finite fields: invalid),
/// sigma_k included.
CurvatureField toCurvatureField(const pcl::PointCloud<PointCurvature>& cloud);

namespace detail {
/// The graph restricted to the subset: row r is row indices[r] without the neighbours outside
/// it, relabelled by `labels` (subsetLabels); neighbour order and distances kept.
NeighborGraph restrictGraph(const NeighborGraph& graph, const pcl::Indices& indices, const std::vector<int>& labels);
}  // namespace detail

template <typename PointT>
class CrestLineExtraction {
 public:
  using Cloud = pcl::PointCloud<PointT>;
  using CloudConstPtr = typename Cloud::ConstPtr;
  using CurvatureCloud = pcl::PointCloud<PointCurvature>;
  using CurvatureCloudConstPtr = typename CurvatureCloud::ConstPtr;

  void setInputCloud(const CloudConstPtr& cloud) { cloud_ = cloud; }
  /// One curvature per cloud point, or one per index of setIndices (what the estimators write
  /// with the same indices). Optional when PointT is PointCurvature: the cloud's own fields.
  void setInputCurvatures(const CurvatureCloudConstPtr& curvatures) { curvatures_ = curvatures; }
  /// Extract on this subset of the cloud only (each index once); the lines then lie on it.
  void setIndices(const pcl::IndicesConstPtr& indices) { indices_ = indices; }
  /// Optional: the graph the curvatures were estimated on, over the whole cloud (with
  /// setIndices, its restriction to them is used). Else a graph is built (setKSearch /
  /// setRadiusSearch) over the points extracted on.
  void setNeighborGraph(std::shared_ptr<const NeighborGraph> graph) { graph_ = std::move(graph); }
  /// Neighbours per point of the graph built when none is set (default 20). Replaces a radius.
  void setKSearch(int k) { neighborhood_ = NeighborhoodParams::knn(k); }
  /// All neighbours within r for the graph built when none is set. Replaces k.
  void setRadiusSearch(double r) { neighborhood_ = NeighborhoodParams::radiusSearch(static_cast<float>(r)); }
  /// 0 when a radius is set.
  int getKSearch() const { return neighborhood_.mode == NeighborhoodParams::Mode::Knn ? neighborhood_.k : 0; }
  /// 0 when k is set.
  double getRadiusSearch() const {
    return neighborhood_.mode == NeighborhoodParams::Mode::Radius ? neighborhood_.radius : 0.0;
  }

  void setParams(const CrestLineParams& params) { params_ = params; }
  const CrestLineParams& getParams() const { return params_; }
  void setThreshold(CrestThresholdMode mode, double value = 0.0) {
    params_.threshold_mode = mode;
    params_.threshold_value = value;
  }
  void setRegion(const Eigen::Vector3f& center, float radius, float top_fraction = 0.3f) {
    params_.region_center = center;
    params_.region_radius = radius;
    params_.region_top_fraction = top_fraction;
  }
  void setLinkRadius(float times_spacing) { params_.link_radius = times_spacing; }
  void setMaxGap(float times_spacing) { params_.max_gap = times_spacing; }
  void setNumberOfThreads(int threads) { params_.threads = threads; }
  void setProgressCallback(ProgressCallback cb) { progress_ = std::move(cb); }

  /// Runs the extraction. Throws std::invalid_argument on a missing or mismatched input.
  void compute(CrestLines& output) const;

 private:
  CloudConstPtr cloud_;
  CurvatureCloudConstPtr curvatures_;
  pcl::IndicesConstPtr indices_;
  std::shared_ptr<const NeighborGraph> graph_;
  NeighborhoodParams neighborhood_ = NeighborhoodParams::knn(20);
  CrestLineParams params_;
  ProgressCallback progress_;
};

}  // namespace crest

#include <crest/impl/crest_line_extraction.hpp>

#define CREST_CRESTLINE_POINT_TYPES(X)                                                                    \
  X(pcl::PointXYZ) X(pcl::PointXYZI) X(pcl::PointNormal) X(pcl::PointXYZRGB) X(pcl::PointXYZRGBA)          \
  X(pcl::PointXYZINormal) X(pcl::PointXYZRGBNormal) X(crest::PointCurvature)
#define CREST_EXTERN_CrestLineExtraction(T) extern template class crest::CrestLineExtraction<T>;
CREST_CRESTLINE_POINT_TYPES(CREST_EXTERN_CrestLineExtraction)
#undef CREST_EXTERN_CrestLineExtraction
