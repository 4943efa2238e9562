// The focal (and tensor) estimators' working copy of a problem relabelled in the graph's visit
// order. On a randomly ordered cloud the per-point loops follow visit_order (Morton), but every
// neighbour read (points, normals, areas, kernel times, curvatures: five to eight arrays) still
// lands at a random address: at 1,000,000 points those misses made the Laplacian and Jacobian
// passes grow ~1.5x faster than the point count. Relabelled, the neighbours of consecutive
// points sit at nearby indices. The relabelling keeps every row's neighbour order, so each
// per-point computation sees exactly the same numbers in the same order (results are
// bit-identical, see missingReverseInOrder for the one list whose order depends on labels).
#pragma once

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
  bool identity = true;      ///< the graph had no visit_order: nothing to relabel
};

inline VisitOrder visitOrder(const NeighborGraph& graph) {
  VisitOrder v;
  const int n = graph.size();
  v.identity = graph.visit_order.empty();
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

/// graph.missingReverse() of a relabelled graph, each row re-sorted into increasing old label:
/// the order missingReverse() gives on the original graph (its rows run in increasing source
/// label), so that the Laplacian rows sum their neighbours in the same order as before.
inline NeighborGraph missingReverseInOrder(const NeighborGraph& graph, const VisitOrder& v) {
  NeighborGraph extra = graph.missingReverse();
  if (v.identity) return extra;
  std::vector<std::pair<int, float>> row;
  for (int i = 0; i < extra.size(); ++i) {
    const int deg = extra.degree(i);
    if (deg < 2) continue;
    int* nb = extra.indices.data() + extra.offsets[i];
    float* d = extra.sq_dists.data() + extra.offsets[i];
    row.clear();
    for (int a = 0; a < deg; ++a) row.emplace_back(nb[a], d[a]);
    std::sort(row.begin(), row.end(),
              [&](const std::pair<int, float>& x, const std::pair<int, float>& y) { return v.order[x.first] < v.order[y.first]; });
    for (int a = 0; a < deg; ++a) {
      nb[a] = row[a].first;
      d[a] = row[a].second;
    }
  }
  return extra;
}

}  // namespace detail
}  // namespace crest
