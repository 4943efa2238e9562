// Template body of CrestLineExtraction: packing only; the work is in extractCrestLines.
#pragma once

#include <crest/crest_line_extraction.h>

#include <stdexcept>
#include <string>
#include <type_traits>

namespace crest {

template <typename PointT>
void CrestLineExtraction<PointT>::compute(CrestLines& output) const {
  const std::string who = "CrestLineExtraction: ";
  if (!cloud_) throw std::invalid_argument(who + "no input cloud (setInputCloud)");
  CurvatureCloudConstPtr curvatures = curvatures_;
  if constexpr (std::is_same_v<PointT, PointCurvature>)
    if (!curvatures) curvatures = cloud_;  // the cloud carries its own curvature fields
  if (!curvatures) throw std::invalid_argument(who + "no input curvatures (setInputCurvatures)");
  const int n = static_cast<int>(cloud_->size());
  const int c = static_cast<int>(curvatures->size());
  std::vector<int> labels;  // old -> new label of the subset (empty: the whole cloud)
  if (indices_) labels = detail::subsetLabels(*indices_, n, "CrestLineExtraction");
  const int m = indices_ ? static_cast<int>(indices_->size()) : n;
  if (c != n && c != m)
    throw std::invalid_argument(who + "curvatures (" + std::to_string(c) + ") and cloud (" + std::to_string(n) +
                                ") differ in size" +
                                (indices_ ? " and from the indices (" + std::to_string(m) + ")"
                                          : std::string(" (computed with setIndices? give the same indices)")));
  if (graph_ && graph_->size() != n)
    throw std::invalid_argument(who + "the neighbour graph has " + std::to_string(graph_->size()) +
                                " points, the cloud " + std::to_string(n));
  params_.validate();

  Eigen::Matrix3Xf points(3, m);
  for (int r = 0; r < m; ++r) {
    const PointT& p = (*cloud_)[indices_ ? (*indices_)[r] : r];
    points.col(r) << p.x, p.y, p.z;
  }
  const CurvatureField field =
      indices_ && c == n ? toCurvatureField(CurvatureCloud(*curvatures, *indices_)) : toCurvatureField(*curvatures);
  if (graph_) {
    if (!indices_) {
      output = extractCrestLines(points, *graph_, field, params_, progress_);
    } else {
      output = extractCrestLines(points, detail::restrictGraph(*graph_, *indices_, labels), field, params_, progress_);
    }
    return;
  }
  try {
    neighborhood_.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(who + "setKSearch / setRadiusSearch: " + e.what());
  }
  output = extractCrestLines(points, buildNeighborGraph(points, neighborhood_, params_.threads), field, params_, progress_);
}

}  // namespace crest
