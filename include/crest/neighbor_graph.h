// The neighbour graph: every later stage reads the neighbours of each point from here, so the
// k-d tree is queried once per run. CSR layout keeps it compact (one int + one float per edge)
// and cache-friendly for the per-point loops of the estimators.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace crest {

/// How neighbourhoods are chosen. Exactly one mode; build with the named constructors.
struct NeighborhoodParams {
  enum class Mode { Knn, Radius };
  Mode mode = Mode::Knn;
  int k = 20;           ///< Knn: neighbours per point, the point itself excluded (>= 1).
  float radius = 0.0f;  ///< Radius: search radius in input units (> 0).
  int max_k = 0;        ///< Radius: keep at most this many nearest (0 = no limit).

  static NeighborhoodParams knn(int k) { NeighborhoodParams p; p.mode = Mode::Knn; p.k = k; return p; }
  static NeighborhoodParams radiusSearch(float r, int max_k = 0) {
    NeighborhoodParams p; p.mode = Mode::Radius; p.radius = r; p.max_k = max_k; return p;
  }
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Neighbours of organized clouds (depth images) come from the pixel grid.
struct OrganizedNeighborParams {
  int window = 2;               ///< half-width of the square pixel window (2 gives 5x5).
  float depth_jump = 4.0f;      ///< cut an edge longer than depth_jump x the local pixel pitch
                                ///< x its pixel distance (a depth discontinuity, not the same
                                ///< surface); the pitch is the lower quartile over the window
                                ///< of 3D distance / pixel distance.
  void validate() const;
};

/// kNN / radius graph in CSR form: neighbours of point i are
/// indices[offsets[i] .. offsets[i+1]), sorted by increasing distance, self excluded.
/// Non-finite points have no neighbours and are nobody's neighbour.
struct NeighborGraph {
  std::vector<std::int64_t> offsets{0};  ///< size() + 1 entries.
  std::vector<int> indices;              ///< neighbour indices.
  std::vector<float> sq_dists;           ///< squared distances, same layout as indices.

  /// A cache-friendly order to visit the points in: the Morton order buildNeighborGraph()
  /// queried them in (consecutive points are close, so their neighbours stay in cache on a
  /// randomly ordered cloud). Empty: visit 0..N-1. Changes speed only, never results.
  std::vector<int> visit_order;

  int size() const { return static_cast<int>(offsets.size()) - 1; }
  /// The point to visit at position pos of the loop (see visit_order).
  int visit(int pos) const { return visit_order.empty() ? pos : visit_order[pos]; }
  std::int64_t numEdges() const { return offsets.back(); }
  int degree(int i) const { return static_cast<int>(offsets[i + 1] - offsets[i]); }
  const int* begin(int i) const { return indices.data() + offsets[i]; }
  const int* end(int i) const { return indices.data() + offsets[i + 1]; }
  const float* sqDistBegin(int i) const { return sq_dists.data() + offsets[i]; }

  /// The symmetric closure: j in N(i) or i in N(j). Neighbours sorted by distance.
  NeighborGraph symmetrized() const;
  /// The edges the symmetric closure adds: j -> i for every edge i -> j whose mirror is
  /// missing. Rows hold them in increasing i (not sorted by distance). Together with the graph
  /// itself this is the neighbourhood of symmetrized(), without sorting or copying the graph
  /// (on a 20-NN graph about a quarter of its size).
  NeighborGraph missingReverse() const;
  /// The first (nearest) min(k, degree) neighbours of every point. A kNN graph built with k' > k
  /// and cut to k holds the k nearest, ties in (distance, index) order, like a k graph.
  NeighborGraph prefix(int k) const;
  /// Mean over points with neighbours of the distance to the nearest neighbour.
  double meanSpacing() const;
  /// Per point: distance to the farthest neighbour in the graph (0 if none).
  std::vector<float> neighborhoodRadius() const;
};

/// Builds the graph with FLANN (k-d tree, exact search), in parallel over points.
/// `threads` <= 0 uses OpenMP's default. The result does not depend on the thread count.
NeighborGraph buildNeighborGraph(const Eigen::Matrix3Xf& points, const NeighborhoodParams& params = {},
                                 int threads = 0);

/// Two kNN graphs from one search: `wide` nearest and the first `k` of them, exactly what
/// buildNeighborGraph(points, knn(wide)) and its prefix(k) give (computeCurvature's jets read
/// the wider one, every other stage the k one), without a second pass over the rows.
struct NestedKnnGraphs {
  NeighborGraph wide, narrow;
};
/// wide_distances false leaves wide.sq_dists empty (a graph whose indices only are read, e.g. the
/// jets' rows: on 1M points at 26 neighbours that saves 100 MB written and paged in).
NestedKnnGraphs buildNestedKnnGraphs(const Eigen::Matrix3Xf& points, int k, int wide, int threads = 0,
                                     bool wide_distances = true);

/// Neighbours of an organized cloud (width x height, row-major) from the pixel window;
/// NaN pixels are skipped, depth discontinuities cut. At most params.k nearest are kept
/// (all in the window if k <= 0).
NeighborGraph buildOrganizedNeighborGraph(const Eigen::Matrix3Xf& points, int width, int height,
                                          const OrganizedNeighborParams& params = {}, int k = 0);

/// Points reordered along a Morton (Z-order) curve: order[new] = old. Used internally to make
/// the per-point loops cache friendly on randomly ordered clouds.
std::vector<int> mortonOrder(const Eigen::Matrix3Xf& points);

}  // namespace crest
