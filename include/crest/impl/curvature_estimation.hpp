// Template bodies of crest/curvature_estimation.h (glue only: validation, packing, output).
#pragma once

#include <crest/curvature_estimation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <omp.h>

namespace crest {

template <typename PointInT, typename PointNT, typename PointOutT>
typename CurvatureEstimationBase<PointInT, PointNT, PointOutT>::Prepared
CurvatureEstimationBase<PointInT, PointNT, PointOutT>::prepare() {
  if (!input_) throw std::invalid_argument("CurvatureEstimation: no input cloud (setInputCloud)");
  const int n = static_cast<int>(input_->size());
  if (normals_ && static_cast<int>(normals_->size()) != n)
    throw std::invalid_argument("CurvatureEstimation: input normals (" + std::to_string(normals_->size()) +
                                ") do not match the input cloud (" + std::to_string(n) + ")");
  if (indices_)
    for (const auto i : *indices_)
      if (i < 0 || i >= n) throw std::invalid_argument("CurvatureEstimation: index " + std::to_string(i) + " out of range");
  Prepared prep;
  prep.points.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const PointInT& q = (*input_)[i];
    prep.points.col(i) << q.x, q.y, q.z;
  }
  if (graph_) {
    if (graph_->size() != n)
      throw std::invalid_argument("CurvatureEstimation: the neighbour graph has " + std::to_string(graph_->size()) +
                                  " points, the cloud " + std::to_string(n));
    prep.graph = graph_;
  } else {
    if (k_ > 0 && radius_ > 0.0)
      throw std::invalid_argument("CurvatureEstimation: both setKSearch and setRadiusSearch are set; use one");
    if (k_ <= 0 && !(radius_ > 0.0))
      throw std::invalid_argument("CurvatureEstimation: neither setKSearch nor setRadiusSearch is set");
    if (!search_) {
      const NeighborhoodParams np = k_ > 0 ? NeighborhoodParams::knn(k_) : NeighborhoodParams::radiusSearch(float(radius_));
      prep.graph = std::make_shared<NeighborGraph>(buildNeighborGraph(prep.points, np, threads_));
    } else {
      search_->setInputCloud(input_);
      std::vector<std::vector<std::pair<float, int>>> lists(n);
#pragma omp parallel num_threads(threads_ > 0 ? threads_ : omp_get_max_threads())
      {
        pcl::Indices idx;
        std::vector<float> d2;
#pragma omp for schedule(dynamic, 256)
        for (int i = 0; i < n; ++i) {
          if (!prep.points.col(i).allFinite()) continue;
          if (k_ > 0)
            search_->nearestKSearch(*input_, i, k_ + 1, idx, d2);
          else
            search_->radiusSearch(*input_, i, radius_, idx, d2);
          auto& l = lists[i];
          for (std::size_t t = 0; t < idx.size(); ++t)
            if (idx[t] != i && prep.points.col(idx[t]).allFinite()) l.emplace_back(d2[t], int(idx[t]));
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
      prep.graph = std::move(g);
    }
  }
  graph_used_ = prep.graph;
  if (normals_) {
    prep.normals.resize(3, n);
    for (int i = 0; i < n; ++i) {
      const PointNT& q = (*normals_)[i];
      prep.normals.col(i) << q.normal_x, q.normal_y, q.normal_z;
    }
  } else {
    NormalParams np;
    np.threads = threads_;
    np.has_viewpoint = has_viewpoint_;
    np.viewpoint = viewpoint_;
    prep.normals = estimateNormals(prep.points, *prep.graph, np).normals;
  }
  return prep;
}

template <typename PointInT, typename PointNT, typename PointOutT>
void CurvatureEstimationBase<PointInT, PointNT, PointOutT>::writeOutput(const CurvatureField& field, const Prepared& prep,
                                                                         PointCloudOut& output) const {
  const int n = static_cast<int>(input_->size());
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
    q.x = prep.points(0, i);
    q.y = prep.points(1, i);
    q.z = prep.points(2, i);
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
    dense = dense && field.quality[i] == 0;
  }
  output.is_dense = dense;
}

}  // namespace crest
