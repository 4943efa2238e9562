// A cloud relabelled into a locality order (Morton), and the way back. On a randomly ordered
// cloud every neighbour read (points, normals, areas, kernel times, curvatures: five to eight
// arrays) lands at a random address: at 1,000,000 points those misses made the per-point passes
// grow ~1.5x faster than the point count. Relabelled, the neighbours of consecutive points sit at
// nearby indices. computeCurvature relabels the whole pipeline (kNN, normals, estimator) this
// way; the focal and tensor estimators relabel a problem handed to them in the graph's
// visit_order. Relabelling keeps every row's neighbour order, so each per-point computation sees
// the same numbers in the same order (results are bit-identical, see missingReverseInOrder for
// the one list whose order depends on labels).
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

/// A permutation of point labels: new label pos holds old label order[pos].
struct VisitOrder {
  std::vector<int> order;    ///< new label -> old label
  std::vector<int> inverse;  ///< old label -> new label
  bool identity = true;      ///< 0..N-1 (nothing to relabel); order and inverse are then empty
};

/// The relabelling that puts old label order[pos] at new label pos.
inline VisitOrder relabelling(std::vector<int> order) {
  VisitOrder v;
  const int n = static_cast<int>(order.size());
  for (int pos = 0; pos < n && v.identity; ++pos) v.identity = order[pos] == pos;
  if (v.identity) return v;
  v.order = std::move(order);
  v.inverse.assign(n, 0);
  for (int pos = 0; pos < n; ++pos) v.inverse[v.order[pos]] = pos;
  return v;
}

/// The way back: new and old labels swapped.
inline VisitOrder inverted(const VisitOrder& v) {
  VisitOrder w;
  w.identity = v.identity;
  w.order = v.inverse;
  w.inverse = v.order;
  return w;
}

/// The graph's visit_order as a relabelling (identity when there is none or the points are
/// already in it, e.g. a Morton-sorted cloud).
inline VisitOrder visitOrder(const NeighborGraph& graph) { return relabelling(graph.visit_order); }

/// Columns (or entries, for a vector) gathered into the new order: out[new] = in[order[new]].
/// Each output is written once, so the thread count does not change a bit.
template <typename Matrix>
Matrix gatherColumns(const Matrix& in, const VisitOrder& v, int threads = 1) {
  if (v.identity) return in;
  const int n = static_cast<int>(v.order.size());
  Matrix out(in.rows(), in.cols());
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int pos = 0; pos < n; ++pos) out.col(pos) = in.col(v.order[pos]);
  return out;
}
template <typename Vector>
Vector gatherEntries(const Vector& in, const VisitOrder& v, int threads = 1) {
  if (v.identity) return in;
  const int n = static_cast<int>(v.order.size());
  Vector out(in.size());
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int pos = 0; pos < n; ++pos) out[pos] = in[v.order[pos]];
  return out;
}

/// The inverse of gatherColumns: out[order[new]] = in[new].
template <typename Matrix>
Matrix scatterColumns(const Matrix& in, const VisitOrder& v, int threads = 1) {
  return gatherColumns(in, inverted(v), threads);
}

// scatterField must move every field: a member added to CurvatureField has to be added there.
static_assert(sizeof(CurvatureField) == 3 * sizeof(Eigen::Matrix3Xf) + 7 * sizeof(Eigen::VectorXf) +
                                            sizeof(std::vector<std::uint8_t>),
              "scatterField does not know every CurvatureField member");

/// A field computed at the new labels moved back to the old ones.
inline CurvatureField scatterField(const CurvatureField& in, const VisitOrder& v, int threads = 1) {
  if (v.identity) return in;
  const VisitOrder back = inverted(v);
  CurvatureField out;
  out.normal = gatherColumns(in.normal, back, threads);
  out.t_max = gatherColumns(in.t_max, back, threads);
  out.t_min = gatherColumns(in.t_min, back, threads);
  out.k_max = gatherEntries(in.k_max, back, threads);
  out.k_min = gatherEntries(in.k_min, back, threads);
  out.e_max = gatherEntries(in.e_max, back, threads);
  out.e_min = gatherEntries(in.e_min, back, threads);
  out.residual = gatherEntries(in.residual, back, threads);
  out.sigma_k_max = gatherEntries(in.sigma_k_max, back, threads);
  out.sigma_k_min = gatherEntries(in.sigma_k_min, back, threads);
  out.quality = gatherEntries(in.quality, back, threads);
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

/// A graph built on the relabelled problem (graph labels = positions of v) back in input
/// numbering: rows and distances kept, so rows stay sorted by distance, and v's order becomes
/// the graph's visit order (the order it was searched in, which later stages reuse).
inline NeighborGraph graphInInputNumbering(const NeighborGraph& relabelled, const VisitOrder& v, int threads) {
  NeighborGraph g = relabelGraph(relabelled, inverted(v), threads);
  g.visit_order = v.order;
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
