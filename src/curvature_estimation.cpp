// The non-template half of the PCL-style estimators (crest/curvature_estimation.h): graph,
// normals and the estimator core on a Morton-sorted copy of the cloud, the way computeCurvature
// runs them, and the result back in input order. The relabelling is detail/relabel.h's, shared
// with computeCurvature and the focal / tensor visit-order relabelling.
#include <crest/curvature_estimation.h>

#include "detail/relabel.h"
#include "detail/threads.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include <omp.h>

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

// copyPoint must move every field: a member added to CurvatureField has to be added there.
static_assert(sizeof(CurvatureField) == 3 * sizeof(Eigen::Matrix3Xf) + 7 * sizeof(Eigen::VectorXf) +
                                            sizeof(std::vector<std::uint8_t>),
              "copyPoint does not know every CurvatureField member");

// Point i of `from` written into `to` (same size).
void copyPoint(const CurvatureField& from, int i, CurvatureField& to) {
  to.normal.col(i) = from.normal.col(i);
  to.t_max.col(i) = from.t_max.col(i);
  to.t_min.col(i) = from.t_min.col(i);
  for (auto m : {&CurvatureField::k_max, &CurvatureField::k_min, &CurvatureField::e_max, &CurvatureField::e_min,
                 &CurvatureField::residual, &CurvatureField::sigma_k_max, &CurvatureField::sigma_k_min})
    (to.*m)[i] = (from.*m)[i];
  to.quality[i] = from.quality[i];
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

  // setIndices: the subset in the labels the stages run in.
  std::vector<int> only;
  if (problem.subset) {
    only.reserve(problem.subset->size());
    for (const int i : *problem.subset) only.push_back(v.identity ? i : v.inverse[i]);
  }
  FacadeResult res;
  CurvatureField field =
      estimator(points, *graph, normals, wide.size() == n ? &wide : nullptr, problem.subset ? &only : nullptr);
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

CurvatureField estimateJetsWithPostPass(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                        const Eigen::Matrix3Xf& normals, const NeighborGraph* wide,
                                        const std::vector<int>* only, const JetParams& params, ExtremalityMode mode,
                                        int threads) {
  const ExtremalityParams ep;  // the pipeline's (CurvatureParams::extremality defaults)
  if (!only) {
    CurvatureField f = estimateJetCurvature(points, graph, normals, params, threads, {}, wide);
    applyExtremalityPostPass(points, graph, f, mode, true, ep, threads);
    return f;
  }
  CurvatureField f;
  if (mode != ExtremalityMode::On) {
    f = estimateJetCurvature(points, graph, normals, params, threads, {}, wide, only);
    // Auto decides on the subset's jets (the whole cloud's are not computed).
    if (mode == ExtremalityMode::Off || !isNoisyCloud(f, graph, ep.auto_noise_threshold)) return f;
  }
  // The post-pass reads the final k of every point of the subset's rings: fit those too (Auto:
  // only those not fitted yet, the subset's jets are final), then run it (the decision is taken).
  const std::vector<int> rings = extremalityRings(points, graph, *only, ep, threads);
  if (mode == ExtremalityMode::On) {
    f = estimateJetCurvature(points, graph, normals, params, threads, {}, wide, &rings);
  } else {
    std::vector<char> done(points.cols(), 0);
    for (const int i : *only) done[i] = 1;
    std::vector<int> rest;
    for (const int i : rings)
      if (!done[i]) rest.push_back(i);
    CurvatureField g = estimateJetCurvature(points, graph, normals, params, threads, {}, wide, &rest);
    for (const int i : *only) copyPoint(f, i, g);
    f = std::move(g);
  }
  applyExtremalityPostPass(points, graph, f, ExtremalityMode::On, true, ep, threads);
  return f;
}

std::vector<int> extremalityRings(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                  const std::vector<int>& only, const ExtremalityParams& params, int threads) {
  const int n = static_cast<int>(points.cols());
  // estimateExtremalities' local spacing: the mean nearest-neighbour distance over a point and
  // its graph neighbours, in the same float / double steps; the radius gets a hair of margin
  // (a superset costs a few jets, never a bit of the result).
  std::vector<float> nn(n, std::numeric_limits<float>::quiet_NaN());
  for (int i = 0; i < n; ++i)
    if (graph.degree(i) > 0) nn[i] = std::sqrt(graph.sqDistBegin(i)[0]);
  const int nt = resolveThreads(threads);
  const int m = static_cast<int>(only.size());
  std::vector<std::vector<char>> found(nt);  // per thread: in some ring
#pragma omp parallel num_threads(nt)
  {
    std::vector<unsigned> stamp(n, 0);
    unsigned gen = 0;
    std::vector<int> frontier, next;
    std::vector<char>& mine = found[omp_get_thread_num()];
    mine.assign(n, 0);
#pragma omp for schedule(dynamic, 256)
    for (int t = 0; t < m; ++t) {
      const int i = only[t];
      double sp = 0.0;
      int cnt = 0;
      if (std::isfinite(nn[i])) sp += nn[i], ++cnt;
      for (const int* j = graph.begin(i); j != graph.end(i); ++j)
        if (std::isfinite(nn[*j])) sp += nn[*j], ++cnt;
      if (cnt == 0 || !points.col(i).allFinite()) continue;
      const double R = params.radius_factor * sp / cnt * (1.0 + 1e-6);
      const Eigen::Vector3d p = points.col(i).cast<double>();
      if (++gen == 0) {
        std::fill(stamp.begin(), stamp.end(), 0u);
        gen = 1;
      }
      stamp[i] = gen;
      frontier.assign(1, i);
      while (!frontier.empty()) {
        next.clear();
        for (const int u : frontier)
          for (const int* jp = graph.begin(u); jp != graph.end(u); ++jp) {
            const int j = *jp;
            if (stamp[j] == gen) continue;
            stamp[j] = gen;
            if (!((points.col(j).cast<double>() - p).squaredNorm() <= R * R)) continue;
            next.push_back(j);
            mine[j] = 1;
          }
        frontier.swap(next);
      }
    }
  }
  std::vector<char> in(n, 0);
  for (const int i : only) in[i] = 1;
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    for (const auto& mine : found) in[i] |= mine.empty() ? 0 : mine[i];
    if (in[i]) out.push_back(i);
  }
  return out;
}

}  // namespace crest::detail
