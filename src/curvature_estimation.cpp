// The non-template half of the PCL-style estimators (crest/curvature_estimation.h): graph,
// normals and the estimator core on a Morton-sorted copy of the cloud, the way computeCurvature
// runs them, and the result back in input order. The relabelling is detail/relabel.h's, shared
// with computeCurvature and the focal / tensor visit-order relabelling.
#include <crest/curvature_estimation.h>

#include "detail/relabel.h"
#include "detail/threads.h"

#include <stdexcept>
#include <utility>

namespace crest::detail {

namespace {

bool usable(const Eigen::Vector3f& normal) { return normal.allFinite() && normal.squaredNorm() > 0.0f; }

bool missingNormals(const Eigen::Matrix3Xf& points, const Eigen::Matrix3Xf& normals) {
  for (int i = 0; i < points.cols(); ++i)
    if (points.col(i).allFinite() && !usable(normals.col(i))) return true;
  return false;
}

// The given normals where they are usable; elsewhere (NaN or zero, e.g. where PCL's own normal
// estimation failed) the PCA normal, signed like the given normals of its graph neighbours (or, with
// none, like the majority of the cloud): the jet would otherwise pick the sign of that point's fit
// at random, and a crest line would see k flip sign there.
Eigen::Matrix3Xf filledNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                               const Eigen::Matrix3Xf& given, const NormalParams& params) {
  const Eigen::Matrix3Xf pca = estimateNormals(points, graph, params).normals;
  const int n = static_cast<int>(points.cols());
  long agree = 0;
  for (int i = 0; i < n; ++i)
    if (usable(given.col(i)) && pca.col(i).allFinite()) agree += pca.col(i).dot(given.col(i)) >= 0.0f ? 1 : -1;
  const float global = agree >= 0 ? 1.0f : -1.0f;
  Eigen::Matrix3Xf out = given;
  for (int i = 0; i < n; ++i) {
    if (usable(given.col(i)) || !pca.col(i).allFinite()) continue;
    Eigen::Vector3f around = Eigen::Vector3f::Zero();
    for (const int* j = graph.begin(i); j != graph.end(i); ++j)
      if (usable(given.col(*j))) around += given.col(*j).normalized();
    const float side = around.squaredNorm() > 0.0f ? pca.col(i).dot(around) : global;
    out.col(i) = side >= 0.0f ? pca.col(i) : Eigen::Vector3f(-pca.col(i));
  }
  return out;
}

}  // namespace

FacadeResult runFacade(const FacadeProblem& problem, const FacadeEstimator& estimator) {
  if (!problem.points) throw std::invalid_argument("runFacade: no points");
  const Eigen::Matrix3Xf& input = *problem.points;
  const int n = static_cast<int>(input.cols());
  const int threads = resolveThreads(problem.threads);
  // A user's graph keeps its numbering (the caller chose it); a graph built here, or from the
  // caller's search method, is walked in Morton order: on a randomly ordered cloud every stage
  // then reads its neighbours from nearby memory.
  const VisitOrder v =
      problem.reorder && !problem.users_graph
          ? relabelling(problem.morton_order.empty() ? mortonOrder(input) : problem.morton_order)
          : VisitOrder{};
  Eigen::Matrix3Xf sorted_points, sorted_normals;
  if (!v.identity) sorted_points = gatherColumns(input, v, threads);
  const Eigen::Matrix3Xf& points = v.identity ? input : sorted_points;

  NeighborGraph built, wide;
  const NeighborGraph* graph = problem.graph.get();
  if (graph && !v.identity) {
    built = relabelGraph(*graph, v, threads);
    graph = &built;
  } else if (!graph) {
    const NeighborhoodParams& np = problem.neighborhood;
    if (np.mode == NeighborhoodParams::Mode::Knn && problem.wide_k > np.k) {
      // As computeCurvature: the first jets read the wider rows (indices only) of the same search.
      NestedKnnGraphs both = buildNestedKnnGraphs(points, np.k, problem.wide_k, threads, false);
      built = std::move(both.narrow);
      wide = std::move(both.wide);
    } else {
      built = buildNeighborGraph(points, np, threads);
    }
    graph = &built;
  }

  NormalParams np = problem.normal_params;
  np.threads = problem.threads;
  Eigen::Matrix3Xf guesses;
  if (problem.normals) {
    if (problem.normals->cols() != n) throw std::invalid_argument("runFacade: normals do not match the points");
    if (!v.identity) sorted_normals = gatherColumns(*problem.normals, v, threads);
    const Eigen::Matrix3Xf& given = v.identity ? *problem.normals : sorted_normals;
    if (missingNormals(points, given)) guesses = filledNormals(points, *graph, given, np);
  } else {
    guesses = estimateNormals(points, *graph, np).normals;
  }
  const Eigen::Matrix3Xf& normals = guesses.cols() == n ? guesses : v.identity ? *problem.normals : sorted_normals;

  FacadeResult res;
  CurvatureField field = estimator(points, *graph, normals, wide.size() == n ? &wide : nullptr);
  res.field = v.identity ? std::move(field) : scatterField(field, v, threads);
  if (problem.graph) {
    res.graph = problem.graph;  // already in input order
  } else if (v.identity) {
    res.graph = std::make_shared<const NeighborGraph>(std::move(built));
  } else {
    res.graph = std::make_shared<const NeighborGraph>(graphInInputNumbering(built, v, threads));
  }
  return res;
}

}  // namespace crest::detail
