#include <crest/normals.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

int NormalResult::countValid() const {
  return static_cast<int>(std::count(valid.begin(), valid.end(), std::uint8_t(1)));
}

NormalResult estimatePcaNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                int min_neighbors, int threads) {
  const int n = static_cast<int>(points.cols());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Allocated, not filled: the loop below visits every point once and writes all three entries
  // (NaN / 0 where there is no normal), so the pages are first touched by the loop's threads in
  // parallel instead of by a serial fill.
  NormalResult r;
  r.normals.resize(3, n);
  r.surface_variation.resize(n);
  r.valid.resize(n);
  // The graph's visit order (Morton order of a kNN build): neighbours of consecutive points share
  // cache lines on a randomly ordered cloud; each point's result depends on that point only, so
  // no bit changes.
#pragma omp parallel for schedule(dynamic, 256) num_threads(detail::resolveThreads(threads))
  for (int pos = 0; pos < n; ++pos) {
    const int i = graph.visit(pos);
    r.normals.col(i).setConstant(nan);
    r.surface_variation[i] = nan;
    r.valid[i] = 0;
    if (graph.degree(i) < min_neighbors || !points.col(i).allFinite()) continue;
    // Centred in double around p itself: float covariances of far-from-origin scans lose digits.
    const Eigen::Vector3d p = points.col(i).cast<double>();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    const int m = graph.degree(i) + 1;
    for (const int* j = graph.begin(i); j != graph.end(i); ++j) {
      const Eigen::Vector3d d = points.col(*j).cast<double>() - p;
      mean += d;
      cov.noalias() += d * d.transpose();
    }
    mean /= m;
    cov = cov / m - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    const Eigen::Vector3d ev = es.eigenvalues();
    const double tr = ev.sum();
    if (!(tr > 0.0) || !(ev(1) > 1e-12 * tr)) continue;  // all identical or collinear
    r.normals.col(i) = es.eigenvectors().col(0).normalized().cast<float>();
    r.surface_variation[i] = static_cast<float>(std::max(0.0, ev(0)) / tr);
    r.valid[i] = 1;
  }
  return r;
}

void orientTowardsViewpoint(const Eigen::Matrix3Xf& points, const Eigen::Vector3f& viewpoint,
                            Eigen::Matrix3Xf& normals) {
  for (int i = 0; i < points.cols(); ++i)
    if (normals.col(i).dot(viewpoint - points.col(i)) < 0.0f) normals.col(i) *= -1.0f;
}

void orientByFaces(const Eigen::Matrix3Xf& points, const std::vector<std::array<int, 3>>& triangles,
                   Eigen::Matrix3Xf& normals) {
  Eigen::Matrix3Xd acc = Eigen::Matrix3Xd::Zero(3, points.cols());
  for (const auto& t : triangles) {
    // Cross product length = twice the area: an area-weighted vote.
    const Eigen::Vector3d a = points.col(t[0]).cast<double>(), b = points.col(t[1]).cast<double>(),
                          c = points.col(t[2]).cast<double>();
    const Eigen::Vector3d fn = (b - a).cross(c - a);
    for (int v : t) acc.col(v) += fn;
  }
  for (int i = 0; i < points.cols(); ++i)
    if (normals.col(i).allFinite() && normals.col(i).cast<double>().dot(acc.col(i)) < 0.0) normals.col(i) *= -1.0f;
}

namespace {

// Orientation propagates over a minimum spanning forest of the neighbour graph with edge weight
// 1 - |n_i . n_j| (Hoppe et al.): across nearly parallel normals first, so a flip decision is
// never taken across a sharp edge when a smooth path exists; each point takes the sign of its
// tree parent. The forest comes from Boruvka rounds instead of Prim's heap: every round each
// component picks its lightest outgoing edge in parallel and the components merge along them.
// Edges are read from the kNN rows as they are (an edge i -> j with no mirror is seen from i
// only, which is enough: it is incident to both components), so no symmetrized graph is built.
// Ties are broken by the edge's position in the rows, a total order: the forest, hence the
// result, does not depend on the thread count.
class SpanningForest {
 public:
  // Points with usable[i] take part; if `merged` is given, the points marked in it start as one
  // component (the already oriented ones: the forest then grows from them, like Prim's from
  // many seeds, and never holds an edge between two of them).
  SpanningForest(const NeighborGraph& graph, const Eigen::Matrix3Xf& normals, const std::vector<char>& usable,
                 const std::vector<char>* merged, int threads)
      : g_(graph), normals_(normals), n_(graph.size()), threads_(threads) {
    comp_.assign(n_, -1);
    int first_merged = -1;
    for (int i = 0; i < n_; ++i) {
      if (!usable[i]) continue;
      if (merged && (*merged)[i]) {
        if (first_merged < 0) first_merged = i;
        comp_[i] = first_merged;
      } else {
        comp_[i] = i;
      }
    }
    for (int i = 0; i < n_; ++i)
      if (comp_[i] == i) roots_.push_back(i);
    for (int i = 0; i < n_; ++i)
      if (comp_[i] >= 0) active_.push_back(i);
    grow();
  }

  // Tree edges, each as (source, target) of its kNN row entry, in the order they were found.
  const std::vector<std::pair<int, int>>& edges() const { return edges_; }

 private:
  static constexpr std::uint64_t kNone = ~std::uint64_t(0);
  static constexpr int kEdgeBits = 34;  // weight bits above (a float in [0, 1] has < 2^30)

  std::uint64_t key(float w, std::int64_t o) const {
    std::uint32_t bits;
    std::memcpy(&bits, &w, sizeof bits);
    return (std::uint64_t(bits) << kEdgeBits) | std::uint64_t(o);
  }
  float weight(int i, int j) const {
    return std::max(0.0f, 1.0f - std::abs(normals_.col(i).dot(normals_.col(j))));
  }
  int source(std::int64_t o) const {
    return int(std::upper_bound(g_.offsets.begin(), g_.offsets.end(), o) - g_.offsets.begin()) - 1;
  }
  static void atomicMin(std::atomic<std::uint64_t>& a, std::uint64_t v) {
    std::uint64_t cur = a.load(std::memory_order_relaxed);
    while (v < cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
    }
  }

  void grow() {
    if (g_.numEdges() >= (std::int64_t(1) << kEdgeBits))
      throw std::invalid_argument("orientation: more than 2^34 graph edges");
    std::vector<std::atomic<std::uint64_t>> best(n_);
    std::vector<int> hook(n_, -1);
    src_.assign(n_, -1);
    std::vector<char> keep(active_.size());
    while (roots_.size() > 1 && !active_.empty()) {
      for (int c : roots_) best[c].store(kNone, std::memory_order_relaxed);
      keep.assign(active_.size(), 0);
      // Lightest outgoing edge per component. A point none of whose own edges leaves its
      // component is dropped for good (components only grow): any edge into it from outside
      // is in the row of a point that stays.
#pragma omp parallel for schedule(dynamic, 512) num_threads(threads_)
      for (std::int64_t a = 0; a < std::int64_t(active_.size()); ++a) {
        const int i = active_[a];
        const int ci = comp_[i];
        std::uint64_t mine = kNone;
        for (std::int64_t o = g_.offsets[i]; o < g_.offsets[i + 1]; ++o) {
          const int j = g_.indices[o];
          const int cj = comp_[j];
          if (cj < 0 || cj == ci) continue;
          const std::uint64_t k = key(weight(i, j), o);
          mine = std::min(mine, k);
          atomicMin(best[cj], k);
        }
        if (mine != kNone) {
          atomicMin(best[ci], mine);
          keep[a] = 1;
        }
      }
      // Merge along the chosen edges. Two components that chose each other chose the same edge
      // (the lightest between them): the smaller one stays the root and the edge is kept once.
#pragma omp parallel for schedule(static) num_threads(threads_)
      for (std::int64_t r = 0; r < std::int64_t(roots_.size()); ++r) {
        const int c = roots_[r];
        const std::uint64_t k = best[c].load(std::memory_order_relaxed);
        if (k == kNone) {
          hook[c] = c;
          continue;
        }
        const std::int64_t o = std::int64_t(k & ((std::uint64_t(1) << kEdgeBits) - 1));
        const int a = source(o), b = g_.indices[o];
        src_[c] = a;
        hook[c] = comp_[a] == c ? comp_[b] : comp_[a];
      }
      bool merged_any = false;
      for (int c : roots_) {
        const int d = hook[c];
        if (d == c) continue;
        if (hook[d] == c && c < d) continue;  // d hooks onto c and records the edge
        const std::int64_t o = std::int64_t(best[c].load(std::memory_order_relaxed) & ((std::uint64_t(1) << kEdgeBits) - 1));
        edges_.emplace_back(src_[c], g_.indices[o]);
        merged_any = true;
      }
      if (!merged_any) break;
      for (int c : roots_)
        if (hook[c] != c && hook[hook[c]] == c && c < hook[c]) hook[c] = c;
      // Pointer jumping to the new roots.
      for (bool changed = true; changed;) {
        changed = false;
        for (int c : roots_)
          if (hook[hook[c]] != hook[c]) {
            hook[c] = hook[hook[c]];
            changed = true;
          }
      }
#pragma omp parallel for schedule(static) num_threads(threads_)
      for (int i = 0; i < n_; ++i)
        if (comp_[i] >= 0) comp_[i] = hook[comp_[i]];
      std::vector<int> next_roots;
      for (int c : roots_)
        if (hook[c] == c) next_roots.push_back(c);
      roots_.swap(next_roots);
      std::size_t w = 0;
      for (std::size_t a = 0; a < active_.size(); ++a)
        if (keep[a]) active_[w++] = active_[a];
      active_.resize(w);
    }
  }

  const NeighborGraph& g_;
  const Eigen::Matrix3Xf& normals_;
  const int n_;
  const int threads_;
  std::vector<int> comp_;   // component representative per point, -1: not taking part
  std::vector<int> roots_;  // current representatives
  std::vector<int> active_; // points whose rows may still hold an outgoing edge
  std::vector<int> src_;    // per root: source point of its chosen edge
  std::vector<std::pair<int, int>> edges_;
};

// The forest as adjacency lists (CSR).
struct Tree {
  std::vector<int> start, next;
  Tree(int n, const std::vector<std::pair<int, int>>& edges) : start(n + 1, 0), next(2 * edges.size()) {
    for (const auto& [a, b] : edges) ++start[a + 1], ++start[b + 1];
    for (int i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (const auto& [a, b] : edges) next[fill[a]++] = b, next[fill[b]++] = a;
  }
};

// Breadth-first over the tree from `sources` (already oriented, marked in `done`): each reached
// point takes the sign of the point it is reached from. Reached points are appended to `reached`.
void orientAlongTree(const Tree& tree, std::vector<int>& queue, std::vector<char>& done, Eigen::Matrix3Xf& normals) {
  for (std::size_t h = 0; h < queue.size(); ++h) {
    const int v = queue[h];
    for (int t = tree.start[v]; t < tree.start[v + 1]; ++t) {
      const int u = tree.next[t];
      if (done[u]) continue;
      done[u] = 1;
      if (normals.col(u).dot(normals.col(v)) < 0.0f) normals.col(u) *= -1.0f;
      queue.push_back(u);
    }
  }
}

std::vector<char> hasNormal(const Eigen::Matrix3Xf& normals) {
  std::vector<char> u(normals.cols());
  for (int i = 0; i < normals.cols(); ++i) u[i] = normals.col(i).allFinite();
  return u;
}

// Points not marked `oriented` (and with a normal) take their sign by propagation from the
// oriented ones; those in components without an oriented point keep theirs.
void propagateFromOriented(const NeighborGraph& graph, const std::vector<char>& oriented, Eigen::Matrix3Xf& normals,
                           int threads) {
  const int n = graph.size();
  const std::vector<char> usable = hasNormal(normals);
  std::vector<char> seed(n);
  for (int i = 0; i < n; ++i) seed[i] = usable[i] && oriented[i];
  const Tree tree(n, SpanningForest(graph, normals, usable, &seed, threads).edges());
  std::vector<char> done(n, 0);
  std::vector<int> queue;
  for (int i = 0; i < n; ++i)
    if (seed[i]) {
      done[i] = 1;
      queue.push_back(i);
    }
  orientAlongTree(tree, queue, done, normals);
}

// The viewpoint rule of estimateNormals. Near the silhouette the line of sight grazes the
// surface and the sign of n . (v - p) is decided by the noise of the normal; there the
// orientation comes by propagation from confident points (line of sight within ~72 degrees of
// the normal) instead.
void orientTowardsViewpointOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Vector3f& viewpoint, Eigen::Matrix3Xf& normals, int threads) {
  constexpr float kConfidentCos = 0.3f;
  orientTowardsViewpoint(points, viewpoint, normals);
  std::vector<char> confident(points.cols(), 0);
  for (int i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3f to_eye = viewpoint - points.col(i);
    confident[i] = normals.col(i).dot(to_eye) >= kConfidentCos * to_eye.norm();
  }
  propagateFromOriented(graph, confident, normals, threads);
}

// The face rule of estimateNormals: points that no triangle touches (stray vertices of a
// soup) take their sign from the face-oriented points through the graph.
void orientByFacesOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                          const std::vector<std::array<int, 3>>& triangles, Eigen::Matrix3Xf& normals, int threads) {
  orientByFaces(points, triangles, normals);
  std::vector<char> in_face(points.cols(), 0);
  for (const auto& t : triangles)
    for (int v : t) in_face[v] = 1;
  propagateFromOriented(graph, in_face, normals, threads);
}

}  // namespace

void orientByPropagation(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, Eigen::Matrix3Xf& normals,
                         int threads) {
  const int n = graph.size();
  const std::vector<char> usable = hasNormal(normals);
  const Tree tree(n, SpanningForest(graph, normals, usable, nullptr, detail::resolveThreads(threads)).edges());
  std::vector<char> done(n, 0);
  std::vector<int> component;
  for (int seed = 0; seed < n; ++seed) {
    if (done[seed] || !usable[seed]) continue;
    component.assign(1, seed);
    done[seed] = 1;
    orientAlongTree(tree, component, done, normals);
    // Outward for the component: sum of n . (p - c) is 3 x enclosed volume for a closed
    // surface sampled uniformly (divergence theorem), so its sign says in or out; it is a
    // sum over all points, so a few noisy normals cannot decide it.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : component) c += points.col(v).cast<double>();
    c /= double(component.size());
    double s = 0.0;
    for (int v : component) s += normals.col(v).cast<double>().dot(points.col(v).cast<double>() - c);
    if (s < 0.0)
      for (int v : component) normals.col(v) *= -1.0f;
  }
}

NormalResult estimateNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const NormalParams& params, const std::vector<std::array<int, 3>>* triangles) {
  NormalResult r = estimatePcaNormals(points, graph, params.min_neighbors, params.threads);
  const int threads = detail::resolveThreads(params.threads);
  using O = NormalParams::Orientation;
  O mode = params.orientation;
  if (mode == O::Auto)
    mode = params.has_viewpoint ? O::Viewpoint : (triangles && !triangles->empty()) ? O::Faces : O::Mst;
  switch (mode) {
    case O::Viewpoint: orientTowardsViewpointOnGraph(points, graph, params.viewpoint, r.normals, threads); break;
    case O::Faces:
      if (triangles) orientByFacesOnGraph(points, graph, *triangles, r.normals, threads);
      break;
    case O::Mst: orientByPropagation(points, graph, r.normals, threads); break;
    case O::None:
    case O::Auto: break;
  }
  return r;
}

}  // namespace crest
