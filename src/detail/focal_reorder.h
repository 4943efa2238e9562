// The focal (and tensor) estimators' working copy of a problem relabelled in the graph's visit
// order. On a randomly ordered cloud the per-point loops follow visit_order (Morton), but every
// neighbour read (points, normals, areas, kernel times, curvatures: five to eight arrays) still
// lands at a random address: at 1,000,000 points those misses made the Laplacian and Jacobian
// passes grow ~1.5x faster than the point count. Relabelled, the neighbours of consecutive
// points sit at nearby indices. The relabelling keeps every row's neighbour order, so each
// per-point computation sees exactly the same numbers in the same order (results are
// bit-identical, see missingReverseInOrder for the one list whose order depends on labels).
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace crest {
namespace detail {

struct VisitOrder {
  std::vector<int> order;    ///< new label -> old label (graph.visit(new))
  std::vector<int> inverse;  ///< old label -> new label
  bool identity = true;      ///< visit order 0..N-1 (none given or already sorted): nothing to relabel
};

inline VisitOrder visitOrder(const NeighborGraph& graph) {
  VisitOrder v;
  const int n = graph.size();
  v.identity = true;  // no visit_order, or the points are already in it (a Morton-sorted cloud)
  for (int pos = 0; pos < static_cast<int>(graph.visit_order.size()) && v.identity; ++pos)
    v.identity = graph.visit_order[pos] == pos;
  if (v.identity) return v;
  v.order = graph.visit_order;
  v.inverse.assign(n, 0);
  for (int pos = 0; pos < n; ++pos) v.inverse[v.order[pos]] = pos;
  return v;
}

/// Columns gathered into the new order: out.col(new) = in.col(order[new]).
template <typename Matrix>
Matrix gatherColumns(const Matrix& in, const VisitOrder& v) {
  if (v.identity) return in;
  Matrix out(in.rows(), in.cols());
  const int n = static_cast<int>(v.order.size());
  for (int pos = 0; pos < n; ++pos) out.col(pos) = in.col(v.order[pos]);
  return out;
}

/// The inverse of gatherColumns: out.col(order[new]) = in.col(new).
template <typename Matrix>
Matrix scatterColumns(const Matrix& in, const VisitOrder& v) {
  if (v.identity) return in;
  Matrix out(in.rows(), in.cols());
  const int n = static_cast<int>(v.order.size());
  for (int pos = 0; pos < n; ++pos) out.col(v.order[pos]) = in.col(pos);
  return out;
}

/// A field computed at the new labels moved back to the old ones (every CurvatureField member;
/// a member added to CurvatureField must be added here too).
inline CurvatureField scatterField(const CurvatureField& in, const VisitOrder& v) {
  if (v.identity) return in;
  CurvatureField out;
  out.resize(in.size());
  for (int pos = 0; pos < in.size(); ++pos) {
    const int o = v.order[pos];
    out.normal.col(o) = in.normal.col(pos);
    out.t_max.col(o) = in.t_max.col(pos);
    out.t_min.col(o) = in.t_min.col(pos);
    out.k_max[o] = in.k_max[pos];
    out.k_min[o] = in.k_min[pos];
    out.e_max[o] = in.e_max[pos];
    out.e_min[o] = in.e_min[pos];
    out.residual[o] = in.residual[pos];
    out.sigma_k_max[o] = in.sigma_k_max[pos];
    out.sigma_k_min[o] = in.sigma_k_min[pos];
    out.quality[o] = in.quality[pos];
  }
  return out;
}

/// The graph with rows and neighbour indices relabelled; neighbour order (by distance, ties as
/// built) and squared distances kept; visit_order empty (the new labels are the visit order).
inline NeighborGraph relabelGraph(const NeighborGraph& graph, const VisitOrder& v, int threads) {
  if (v.identity) return graph;
  const int n = graph.size();
  NeighborGraph g;
  g.offsets.resize(n + 1);
  g.offsets[0] = 0;
  for (int pos = 0; pos < n; ++pos) g.offsets[pos + 1] = g.offsets[pos] + graph.degree(v.order[pos]);
  g.indices.resize(g.offsets.back());
  g.sq_dists.resize(g.offsets.back());
#pragma omp parallel for schedule(static, 4096) num_threads(threads)
  for (int pos = 0; pos < n; ++pos) {
    const int i = v.order[pos];
    const int deg = graph.degree(i);
    const int* nb = graph.begin(i);
    const float* d = graph.sqDistBegin(i);
    int* out = g.indices.data() + g.offsets[pos];
    float* out_d = g.sq_dists.data() + g.offsets[pos];
    for (int a = 0; a < deg; ++a) {
      out[a] = v.inverse[nb[a]];
      out_d[a] = d[a];
    }
  }
  return g;
}

/// The edges of graph.missingReverse() (j -> i for every edge i -> j whose mirror is not in row
/// j, found the same way: i among j's neighbours at the same squared distance), found in
/// parallel over row blocks; each row's edges in increasing i. Unlike missingReverse() no serial
/// pass over every edge.
inline NeighborGraph missingReverseUnsorted(const NeighborGraph& graph, int threads) {
  const int n = graph.size();
  // Per block of rows, the missing edges (target j, source i, squared distance).
  struct Edge {
    int target, source;
    float sq_dist;
  };
  constexpr int kBlock = 8192;
  const int blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::vector<Edge>> found(blocks);
  std::vector<std::int64_t> count(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int blk = 0; blk < blocks; ++blk) {
    auto& list = found[blk];
    const int end = std::min(n, (blk + 1) * kBlock);
    for (int i = blk * kBlock; i < end; ++i) {
      for (std::int64_t o = graph.offsets[i]; o < graph.offsets[i + 1]; ++o) {
        const int j = graph.indices[o];
        const float* b = graph.sq_dists.data() + graph.offsets[j];
        const float* e = graph.sq_dists.data() + graph.offsets[j + 1];
        // i among j's neighbours at the same squared distance (rows are sorted by distance).
        bool present = false;
        const float sq = graph.sq_dists[o];
        if (b != e && !(sq > e[-1])) {
          const auto range = std::equal_range(b, e, sq);
          for (const float* q = range.first; q != range.second && !present; ++q)
            present = graph.indices[graph.offsets[j] + (q - b)] == i;
        }
        if (!present) list.push_back({j, i, graph.sq_dists[o]});
      }
    }
  }
  // Rows: counts, then each block's edges appended (blocks in order: sources increase).
  for (int blk = 0; blk < blocks; ++blk)
    for (const Edge& e : found[blk]) ++count[e.target + 1];
  NeighborGraph extra;
  extra.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) extra.offsets[i + 1] = extra.offsets[i] + count[i + 1];
  extra.indices.resize(extra.offsets.back());
  extra.sq_dists.resize(extra.offsets.back());
  std::vector<std::int64_t> fill(extra.offsets.begin(), extra.offsets.end() - 1);
  for (int blk = 0; blk < blocks; ++blk)
    for (const Edge& e : found[blk]) {
      const std::int64_t f = fill[e.target]++;
      extra.indices[f] = e.source;
      extra.sq_dists[f] = e.sq_dist;
    }
  return extra;
}

/// missingReverseUnsorted() of a relabelled graph, each row sorted into increasing old label
/// of i: the order missingReverse() gives on the original graph (its rows run in increasing
/// source label), so that the Laplacian rows sum their neighbours in the same order as without
/// relabelling.
inline NeighborGraph missingReverseInOrder(const NeighborGraph& graph, const VisitOrder& v, int threads) {
  if (v.identity) return graph.missingReverse();
  NeighborGraph extra = missingReverseUnsorted(graph, threads);
  const int n = graph.size();
#pragma omp parallel for schedule(dynamic, 4096) num_threads(threads)
  for (int j = 0; j < n; ++j) {
    const std::int64_t b = extra.offsets[j], e = extra.offsets[j + 1];
    // Insertion sort by old label (rows hold a few edges).
    for (std::int64_t x = b + 1; x < e; ++x) {
      const int idx = extra.indices[x];
      const float d = extra.sq_dists[x];
      std::int64_t y = x;
      for (; y > b && v.order[extra.indices[y - 1]] > v.order[idx]; --y) {
        extra.indices[y] = extra.indices[y - 1];
        extra.sq_dists[y] = extra.sq_dists[y - 1];
      }
      extra.indices[y] = idx;
      extra.sq_dists[y] = d;
    }
  }
  return extra;
}

}  // namespace detail
}  // namespace crest
