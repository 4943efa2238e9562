// Template bodies of crest/curvature_estimation.h (glue only: validation, packing, the PCL
// search-method graph, output; the stages are computeCurvature's, crest/curvature.h).
#pragma once

#include <crest/curvature_estimation.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <omp.h>

namespace crest {

template <typename PointInT, typename PointNT, typename PointOutT>
void CurvatureEstimationBase<PointInT, PointNT, PointOutT>::run(PointCloudOut& output,
                                                                 const std::function<void(CurvatureParams&)>& configure) {
  const std::string who = "CurvatureEstimation: ";
  if (!input_) throw std::invalid_argument(who + "no input cloud (setInputCloud)");
  const int n = static_cast<int>(input_->size());
  if (normals_ && static_cast<int>(normals_->size()) != n)
    throw std::invalid_argument(who + "input normals (" + std::to_string(normals_->size()) +
                                ") do not match the input cloud (" + std::to_string(n) + ")");
  // setIndices: each index once and in range (detail::subsetLabels throws naming the index).
  if (indices_) detail::subsetLabels(*indices_, n, "CurvatureEstimation");
  if (graph_ && graph_->size() != n)
    throw std::invalid_argument(who + "the neighbour graph has " + std::to_string(graph_->size()) +
                                " points, the input cloud " + std::to_string(n));
  if (!graph_) {
    if (k_ < 0) throw std::invalid_argument(who + "setKSearch(" + std::to_string(k_) + "): k must be >= 1 (0: not used)");
    if (radius_ < 0.0 || !std::isfinite(radius_))
      throw std::invalid_argument(who + "setRadiusSearch(" + std::to_string(radius_) + "): the radius must be finite and > 0 (0: not used)");
    if (k_ > 0 && radius_ > 0.0)
      throw std::invalid_argument(who + "both setKSearch and setRadiusSearch are set; use one");
    if (k_ == 0 && radius_ == 0.0)
      throw std::invalid_argument(who + "neither setKSearch nor setRadiusSearch is set (nor setNeighborGraph)");
  }

  Eigen::Matrix3Xf points(3, n), normals;
  for (int i = 0; i < n; ++i) {
    const PointInT& q = (*input_)[i];
    points.col(i) << q.x, q.y, q.z;
  }
  if (normals_) {
    normals.resize(3, n);
    for (int i = 0; i < n; ++i) {
      const PointNT& q = (*normals_)[i];
      normals.col(i) << q.normal_x, q.normal_y, q.normal_z;
    }
  }
  CurvatureField field;
  if (n > 0 && !(indices_ && indices_->empty())) {
    CurvatureInput in;
    in.points = &points;
    in.normals = normals_ ? &normals : nullptr;
    in.normal_use = CurvatureInput::NormalUse::Guesses;  // used as given, holes filled
    in.has_viewpoint = has_viewpoint_;
    in.viewpoint = viewpoint_;
    in.indices = indices_ ? indices_.get() : nullptr;
    CurvatureParams params;
    configure(params);
    if (!graph_) params.neighborhood = k_ > 0 ? NeighborhoodParams::knn(k_) : NeighborhoodParams::radiusSearch(float(radius_));
    params.threads = threads_;
    params.reorder = reorder_;
    // The PCL queries too walk the cloud in Morton order (the tree's nodes stay in cache); the
    // pipeline then runs in the order the graph carries (CurvatureInput::reorder_graph).
    std::shared_ptr<const NeighborGraph> given =
        graph_ ? graph_ : search_ ? searchGraph(points, reorder_ ? mortonOrder(points) : std::vector<int>()) : nullptr;
    in.graph = given.get();
    in.reorder_graph = !graph_;
    params.keep_graph = !given;  // a given graph is handed back as it is, not copied
    CurvatureResult res = computeCurvature(in, params);
    field = std::move(res.field);
    graph_used_ = given ? given : std::make_shared<const NeighborGraph>(std::move(res.graph));
  } else {
    field.resize(0);
    graph_used_ = std::make_shared<const NeighborGraph>();
  }

  const bool all = !indices_;
  const int m = all ? n : static_cast<int>(indices_->size());
  output.header = input_->header;
  output.resize(m);
  if (all) {
    output.width = input_->width;
    output.height = input_->height;
  } else {
    output.width = m;
    output.height = 1;
  }
  bool dense = true;
  for (int o = 0; o < m; ++o) {
    const int i = all ? o : static_cast<int>((*indices_)[o]);
    PointOutT& q = output[o];
    q.x = points(0, i);
    q.y = points(1, i);
    q.z = points(2, i);
    q.normal_x = field.normal(0, i);
    q.normal_y = field.normal(1, i);
    q.normal_z = field.normal(2, i);
    q.k_max = field.k_max[i];
    q.k_min = field.k_min[i];
    q.tmax_x = field.t_max(0, i);
    q.tmax_y = field.t_max(1, i);
    q.tmax_z = field.t_max(2, i);
    q.tmin_x = field.t_min(0, i);
    q.tmin_y = field.t_min(1, i);
    q.tmin_z = field.t_min(2, i);
    q.e_max = field.e_max[i];
    q.e_min = field.e_min[i];
    q.residual = field.residual[i];
    q.quality = field.quality[i];
    q.sigma_k_max = field.sigma_k_max[i];
    q.sigma_k_min = field.sigma_k_min[i];
    dense = dense && field.quality[i] == 0;
  }
  output.is_dense = dense;
}

// The graph from the user's PCL search method, in input order (computeCurvature relabels it);
// points queried in the order `visit` (empty: 0..n-1), rows the same either way; `visit` is the
// graph's visit_order, which computeCurvature then runs in.
template <typename PointInT, typename PointNT, typename PointOutT>
std::shared_ptr<const NeighborGraph> CurvatureEstimationBase<PointInT, PointNT, PointOutT>::searchGraph(
    const Eigen::Matrix3Xf& points, const std::vector<int>& visit) {
  const int n = static_cast<int>(points.cols());
  search_->setInputCloud(input_);
  std::vector<std::vector<std::pair<float, int>>> lists(n);
#pragma omp parallel num_threads(threads_ > 0 ? threads_ : omp_get_max_threads())
  {
    pcl::Indices idx;
    std::vector<float> d2;
#pragma omp for schedule(dynamic, 256)
    for (int pos = 0; pos < n; ++pos) {
      const int i = visit.empty() ? pos : visit[pos];
      if (!points.col(i).allFinite()) continue;
      if (k_ > 0)
        search_->nearestKSearch(*input_, i, k_ + 1, idx, d2);
      else
        search_->radiusSearch(*input_, i, radius_, idx, d2);
      auto& l = lists[i];
      for (std::size_t t = 0; t < idx.size(); ++t)
        if (idx[t] != i && points.col(idx[t]).allFinite()) l.emplace_back(d2[t], int(idx[t]));
      std::sort(l.begin(), l.end());
      if (k_ > 0 && static_cast<int>(l.size()) > k_) l.resize(k_);
    }
  }
  auto g = std::make_shared<NeighborGraph>();
  g->offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) g->offsets[i + 1] = g->offsets[i] + static_cast<std::int64_t>(lists[i].size());
  g->indices.resize(g->offsets.back());
  g->sq_dists.resize(g->offsets.back());
  for (int i = 0; i < n; ++i) {
    std::int64_t o = g->offsets[i];
    for (const auto& [d, j] : lists[i]) {
      g->indices[o] = j;
      g->sq_dists[o++] = d;
    }
  }
  g->visit_order = visit;
  return g;
}

}  // namespace crest
