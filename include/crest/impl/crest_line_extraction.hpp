// Template body of CrestLineExtraction: packing only; the work is in extractCrestLines.
#pragma once

#include <crest/crest_line_extraction.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace crest {

template <typename PointT>
void CrestLineExtraction<PointT>::compute(CrestLines& output) const {
  if (!cloud_) throw std::invalid_argument("CrestLineExtraction: no input cloud (setInputCloud)");
  if (!curvatures_) throw std::invalid_argument("CrestLineExtraction: no input curvatures (setInputCurvatures)");
  const int n = static_cast<int>(cloud_->size());
  if (static_cast<int>(curvatures_->size()) != n)
    throw std::invalid_argument("CrestLineExtraction: curvatures (" + std::to_string(curvatures_->size()) +
                                ") and cloud (" + std::to_string(n) + ") differ in size");
  if (graph_ && graph_->size() != n)
    throw std::invalid_argument("CrestLineExtraction: neighbour graph size differs from the cloud");
  Eigen::Matrix3Xf points(3, n);
  for (int i = 0; i < n; ++i) {
    const PointT& p = (*cloud_)[i];
    points.col(i) << p.x, p.y, p.z;
  }
  const CurvatureField field = toCurvatureField(*curvatures_);
  if (graph_) {
    output = extractCrestLines(points, *graph_, field, params_, progress_);
  } else {
    if (k_ < 1) throw std::invalid_argument("CrestLineExtraction: setKSearch needs k >= 1");
    const NeighborGraph g = buildNeighborGraph(points, NeighborhoodParams::knn(k_), params_.threads);
    output = extractCrestLines(points, g, field, params_, progress_);
  }
}

}  // namespace crest
