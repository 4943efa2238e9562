#include <crest/normals.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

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
  NormalResult r;
  r.normals.setConstant(3, n, nan);
  r.surface_variation.setConstant(n, nan);
  r.valid.assign(n, 0);
  // Morton order: neighbours of consecutive points share cache lines on a randomly ordered
  // cloud; each point's result depends on that point only, so no bit changes.
  const std::vector<int> order = mortonOrder(points);
#pragma omp parallel for schedule(dynamic, 256) num_threads(detail::resolveThreads(threads))
  for (int pos = 0; pos < n; ++pos) {
    const int i = order[pos];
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

// Prim's algorithm on weight 1 - |n_i . n_j| from already oriented seeds: propagate across
// nearly parallel normals first, so a flip decision is never taken across a sharp edge when a
// smooth path exists. Each reached point takes the sign of the point it is reached from.
// `done` marks oriented (or excluded) points; the reached points are appended to `reached`.
// Speed: a candidate edge is pushed only if it beats the best one already queued for its node
// (`best`, (weight, parent) as the heap orders them). A dominated item could only ever pop after
// its node is done and be skipped, so the pops that orient are exactly those of the plain lazy
// Prim, in the same order (the heap order is total), while the heap holds a few items per node
// instead of one per edge.
void propagateOrientation(const NeighborGraph& sym, const std::vector<int>& seeds, std::vector<char>& done,
                          Eigen::Matrix3Xf& normals, std::vector<int>& reached,
                          std::vector<std::pair<float, int>>& best) {
  using Item = std::pair<float, std::pair<int, int>>;  // weight, (node, parent)
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  for (int s : seeds) heap.push({0.0f, {s, -1}});
  while (!heap.empty()) {
    const auto [w, np] = heap.top();
    heap.pop();
    const auto [v, parent] = np;
    if (parent >= 0 && done[v]) continue;
    done[v] = 1;
    if (parent >= 0 && normals.col(v).dot(normals.col(parent)) < 0.0f) normals.col(v) *= -1.0f;
    reached.push_back(v);
    for (const int* j = sym.begin(v); j != sym.end(v); ++j)
      if (!done[*j] && normals.col(*j).allFinite()) {
        const std::pair<float, int> cand(1.0f - std::abs(normals.col(v).dot(normals.col(*j))), v);
        if (!(cand < best[*j])) continue;
        best[*j] = cand;
        heap.push({cand.first, {*j, v}});
      }
  }
}

std::vector<std::pair<float, int>> unqueued(int n) {
  return std::vector<std::pair<float, int>>(n, {std::numeric_limits<float>::infinity(), -1});
}

// Points not marked `oriented` (and with a normal) take their sign by propagation from the
// oriented ones; those in components without an oriented point keep theirs.
void propagateFromOriented(const NeighborGraph& graph, const std::vector<char>& oriented, Eigen::Matrix3Xf& normals) {
  const NeighborGraph sym = graph.symmetrized();
  const int n = sym.size();
  std::vector<char> done(n, 0);
  std::vector<int> seeds, reached;
  for (int i = 0; i < n; ++i) {
    if (!normals.col(i).allFinite() || oriented[i]) done[i] = 1;
    if (normals.col(i).allFinite() && oriented[i]) seeds.push_back(i);
  }
  std::vector<std::pair<float, int>> best = unqueued(n);
  propagateOrientation(sym, seeds, done, normals, reached, best);
}

// The viewpoint rule of estimateNormals. Near the silhouette the line of sight grazes the
// surface and the sign of n . (v - p) is decided by the noise of the normal; there the
// orientation comes by propagation from confident points (line of sight within ~72 degrees of
// the normal) instead.
void orientTowardsViewpointOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Vector3f& viewpoint, Eigen::Matrix3Xf& normals) {
  constexpr float kConfidentCos = 0.3f;
  orientTowardsViewpoint(points, viewpoint, normals);
  std::vector<char> confident(points.cols(), 0);
  for (int i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3f to_eye = viewpoint - points.col(i);
    confident[i] = normals.col(i).dot(to_eye) >= kConfidentCos * to_eye.norm();
  }
  propagateFromOriented(graph, confident, normals);
}

// The face rule of estimateNormals: points that no triangle touches (stray vertices of a
// soup) take their sign from the face-oriented points through the graph.
void orientByFacesOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                          const std::vector<std::array<int, 3>>& triangles, Eigen::Matrix3Xf& normals) {
  orientByFaces(points, triangles, normals);
  std::vector<char> in_face(points.cols(), 0);
  for (const auto& t : triangles)
    for (int v : t) in_face[v] = 1;
  propagateFromOriented(graph, in_face, normals);
}

}  // namespace

void orientByPropagation(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                         Eigen::Matrix3Xf& normals) {
  const NeighborGraph sym = graph.symmetrized();
  const int n = sym.size();
  std::vector<char> done(n, 0);
  std::vector<int> component;
  std::vector<std::pair<float, int>> best = unqueued(n);
  for (int seed = 0; seed < n; ++seed) {
    if (done[seed] || !normals.col(seed).allFinite()) continue;
    component.clear();
    done[seed] = 1;
    propagateOrientation(sym, {seed}, done, normals, component, best);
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
  using O = NormalParams::Orientation;
  O mode = params.orientation;
  if (mode == O::Auto)
    mode = params.has_viewpoint ? O::Viewpoint : (triangles && !triangles->empty()) ? O::Faces : O::Mst;
  switch (mode) {
    case O::Viewpoint: orientTowardsViewpointOnGraph(points, graph, params.viewpoint, r.normals); break;
    case O::Faces:
      if (triangles) orientByFacesOnGraph(points, graph, *triangles, r.normals);
      break;
    case O::Mst: orientByPropagation(points, graph, r.normals); break;
    case O::None:
    case O::Auto: break;
  }
  return r;
}

}  // namespace crest
