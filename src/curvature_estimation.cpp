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

FacadeResult runFacade(const FacadeProblem& problem, const FacadeEstimator& estimator) {
  if (!problem.points) throw std::invalid_argument("runFacade: no points");
  const Eigen::Matrix3Xf& input = *problem.points;
  const int n = static_cast<int>(input.cols());
  const int threads = resolveThreads(problem.threads);
  // A user's graph keeps its numbering (the caller chose it); a graph built here, or from the
  // caller's search method, is walked in Morton order: on a randomly ordered cloud every stage
  // then reads its neighbours from nearby memory.
  const VisitOrder v =
      problem.reorder && !problem.users_graph ? relabelling(mortonOrder(input)) : VisitOrder{};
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
      // As computeCurvature: the first jets read the wider rows of the same search.
      NestedKnnGraphs both = buildNestedKnnGraphs(points, np.k, problem.wide_k, threads);
      built = std::move(both.narrow);
      wide = std::move(both.wide);
    } else {
      built = buildNeighborGraph(points, np, threads);
    }
    graph = &built;
  }

  Eigen::Matrix3Xf guesses;
  if (problem.normals) {
    if (problem.normals->cols() != n) throw std::invalid_argument("runFacade: normals do not match the points");
    if (!v.identity) sorted_normals = gatherColumns(*problem.normals, v, threads);
  } else {
    NormalParams np = problem.normal_params;
    np.threads = problem.threads;
    guesses = estimateNormals(points, *graph, np).normals;
  }
  const Eigen::Matrix3Xf& normals = !problem.normals ? guesses : v.identity ? *problem.normals : sorted_normals;

  FacadeResult res;
  CurvatureField field = estimator(points, *graph, normals, wide.size() == n ? &wide : nullptr);
  res.field = v.identity ? std::move(field) : scatterField(field, v, threads);
  if (problem.graph) {
    res.graph = problem.graph;  // already in input order
  } else if (v.identity) {
    res.graph = std::make_shared<const NeighborGraph>(std::move(built));
  } else {
    // Rows and distances kept; the Morton order becomes the graph's visit order (as computeCurvature).
    NeighborGraph g = relabelGraph(built, inverted(v), threads);
    g.visit_order = v.order;
    res.graph = std::make_shared<const NeighborGraph>(std::move(g));
  }
  return res;
}

}  // namespace crest::detail
