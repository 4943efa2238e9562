#include <crest/curvature.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <crest/indices.h>
#include <omp.h>
#include "detail/pipeline_input.h"
#include "detail/relabel.h"
#include "detail/threads.h"

namespace crest {

const char* toString(CurvatureMethod m) {
  switch (m) {
    case CurvatureMethod::Jet: return "jet";
    case CurvatureMethod::Tensor: return "tensor";
    case CurvatureMethod::Focal: return "focal";
  }
  return "unknown";
}

CurvatureMethod curvatureMethodFromString(const char* name) {
  const std::string s = name ? name : "";
  if (s == "jet") return CurvatureMethod::Jet;
  if (s == "tensor") return CurvatureMethod::Tensor;
  if (s == "focal") return CurvatureMethod::Focal;
  throw std::invalid_argument("unknown curvature method '" + s + "' (expected jet, tensor or focal)");
}

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Restoring must move every field: a member added to NormalResult has to be added to restored()
// too (scatterField in detail/relabel.h guards CurvatureField the same way).
static_assert(sizeof(NormalResult) ==
                  sizeof(Eigen::Matrix3Xf) + sizeof(Eigen::VectorXf) + sizeof(std::vector<std::uint8_t>),
              "computeCurvature's restore step does not know every NormalResult member");

NormalResult restored(const NormalResult& r, const detail::VisitOrder& v, int threads) {
  const detail::VisitOrder back = detail::inverted(v);
  NormalResult out;
  out.normals = detail::gatherColumns(r.normals, back, threads);
  out.surface_variation = detail::gatherEntries(r.surface_variation, back, threads);
  out.valid = detail::gatherEntries(r.valid, back, threads);
  return out;
}

// The stages on the cloud as given (computeCurvature has validated the input).
CurvatureResult runStages(const CurvatureInput& in, const CurvatureParams& params);

// CurvatureParams::keep_graph off: graph and normal guesses emptied (as the reordered path
// leaves them), so the result does not depend on whether the cloud was reordered.
CurvatureResult dropGraph(CurvatureResult r, const CurvatureParams& params) {
  if (!params.keep_graph) {
    r.graph = NeighborGraph{};
    r.normals = NormalResult{};
  }
  return r;
}

}  // namespace

CurvatureResult computeCurvature(const CurvatureInput& in, const CurvatureParams& params) {
  if (!in.points) throw std::invalid_argument("computeCurvature: no points");
  const Eigen::Matrix3Xf& pts = *in.points;
  const int n = static_cast<int>(pts.cols());
  if (in.normals && in.normals->cols() != n)
    throw std::invalid_argument("computeCurvature: input normals do not match the points");
  params.neighborhood.validate();
  switch (params.method) {
    case CurvatureMethod::Jet: params.jet.validate(); break;
    case CurvatureMethod::Tensor: params.tensor.validate(); break;
    case CurvatureMethod::Focal: params.focal.validate(); break;
  }
  params.extremality.validate();
  if (in.triangles)
    for (const auto& t : *in.triangles)
      for (int v : t)
        if (v < 0 || v >= n) throw std::invalid_argument("computeCurvature: a triangle indexes a missing point");
  if (in.graph && in.graph->size() != n)
    throw std::invalid_argument("computeCurvature: the input graph does not match the points");
  if (in.indices) detail::subsetLabels(*in.indices, n, "computeCurvature");  // range and repeats
  const bool organized = in.height > 1 && std::int64_t(in.width) * in.height == n;
  const bool own_graph = in.graph && !in.reorder_graph;  // the caller's numbering is kept
  if (!params.reorder || organized || own_graph) return dropGraph(runStages(in, params), params);

  // Morton order: on a randomly ordered cloud (scans merged, sampled, shuffled) the neighbours of
  // a point sit anywhere in memory and every stage waits on cache misses; sorted, they are near.
  auto t0 = std::chrono::steady_clock::now();
  const int threads = detail::resolveThreads(params.threads);
  const bool searched = in.graph && in.graph->visit_order.size() == std::size_t(n);  // its search order
  const detail::VisitOrder v = detail::relabelling(searched ? in.graph->visit_order : mortonOrder(pts));  // v.order[new] = old
  if (v.identity) return dropGraph(runStages(in, params), params);  // already in order: nothing to copy
  const Eigen::Matrix3Xf sorted_points = detail::gatherColumns(pts, v, threads);
  Eigen::Matrix3Xf sorted_normals;
  std::vector<std::array<int, 3>> sorted_triangles;
  CurvatureInput sorted_in = in;
  sorted_in.points = &sorted_points;
  if (in.normals) {
    sorted_normals = detail::gatherColumns(*in.normals, v, threads);
    sorted_in.normals = &sorted_normals;
  }
  if (in.triangles) {
    sorted_triangles.reserve(in.triangles->size());
    for (const auto& t : *in.triangles)
      sorted_triangles.push_back({v.inverse[t[0]], v.inverse[t[1]], v.inverse[t[2]]});
    sorted_in.triangles = &sorted_triangles;
  }
  NeighborGraph sorted_graph;
  if (in.graph) {
    sorted_graph = detail::relabelGraph(*in.graph, v, threads);
    sorted_in.graph = &sorted_graph;
  }
  std::vector<int> sorted_indices;
  if (in.indices) {
    sorted_indices.reserve(in.indices->size());
    for (const int i : *in.indices) sorted_indices.push_back(v.inverse[i]);
    sorted_in.indices = &sorted_indices;
  }
  const double reorder_seconds = secondsSince(t0);

  CurvatureResult sres = runStages(sorted_in, params);

  t0 = std::chrono::steady_clock::now();
  CurvatureResult res;
  res.field = detail::scatterField(sres.field, v, threads);
  if (params.keep_graph) {
    res.normals = restored(sres.normals, v, threads);
    res.graph = detail::graphInInputNumbering(sres.graph, v, threads);
  } else {
    res.graph = NeighborGraph{};
  }
  const double restore_seconds = secondsSince(t0);
  // Kept to the three stages callers know: reordering counts as neighbour search, restoring as
  // the estimator's output.
  res.stage_seconds = std::move(sres.stage_seconds);
  for (auto& st : res.stage_seconds) {
    if (st.first == "neighbors") st.second += reorder_seconds;
    if (st.first == "curvature") st.second += restore_seconds;
  }
  return res;
}

namespace {

CurvatureResult runStages(const CurvatureInput& in, const CurvatureParams& params) {
  const Eigen::Matrix3Xf& pts = *in.points;
  const int n = static_cast<int>(pts.cols());
  CurvatureResult res;
  auto t0 = std::chrono::steady_clock::now();
  if (params.progress) params.progress("neighbors", 0.0);
  NeighborGraph jet_graph;  // wider kNN graph for the first jets (empty if not built)
  const bool organized = in.height > 1 && std::int64_t(in.width) * in.height == n;
  if (in.graph) {
    // given: nothing to search (runStages reads it in place)
  } else if (organized) {
    const int k = params.neighborhood.mode == NeighborhoodParams::Mode::Knn ? params.neighborhood.k : params.neighborhood.max_k;
    res.graph = buildOrganizedNeighborGraph(pts, in.width, in.height, OrganizedNeighborParams{}, k);
  } else if (params.method == CurvatureMethod::Jet && params.neighborhood.mode == NeighborhoodParams::Mode::Knn &&
             params.jet.jet_neighbors > params.neighborhood.k) {
    // The first jets want jet_neighbors nearest: one kNN search that wide, cut to k for the
    // graph, costs less than finding the extra ones through the rings of the k graph.
    // The jets read the wide rows' indices only: no distances for them.
    NestedKnnGraphs both =
        buildNestedKnnGraphs(pts, params.neighborhood.k, params.jet.jet_neighbors, params.threads, false);
    jet_graph = std::move(both.wide);
    res.graph = std::move(both.narrow);
  } else {
    res.graph = buildNeighborGraph(pts, params.neighborhood, params.threads);
  }
  if (params.progress) params.progress("neighbors", 1.0);
  res.stage_seconds.emplace_back("neighbors", secondsSince(t0));
  const NeighborGraph& graph = in.graph ? *in.graph : res.graph;

  t0 = std::chrono::steady_clock::now();
  if (params.progress) params.progress("normals", 0.0);
  NormalParams np = params.normals;
  np.threads = params.threads;
  if (in.has_viewpoint) {
    np.has_viewpoint = true;
    np.viewpoint = in.viewpoint;
  }
  if (in.normals && in.normal_use == CurvatureInput::NormalUse::Guesses) {
    res.normals.normals = detail::normalGuessesFromGiven(pts, graph, *in.normals, np);
    res.normals.surface_variation = Eigen::VectorXf::Constant(n, std::numeric_limits<float>::quiet_NaN());
    res.normals.valid.assign(n, 0);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3f g = res.normals.normals.col(i);
      res.normals.valid[i] = g.allFinite() && g.squaredNorm() > 0.0f;
    }
  } else if (in.normals) {
    // File normals decide the sign; PCA keeps the geometry consistent with the graph.
    np.orientation = NormalParams::Orientation::None;
    res.normals = estimateNormals(pts, graph, np, in.triangles);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3f f = in.normals->col(i);
      if (!f.allFinite() || f.squaredNorm() == 0.0f) continue;
      if (res.normals.valid[i]) {
        if (res.normals.normals.col(i).dot(f) < 0.0f) res.normals.normals.col(i) *= -1.0f;
      } else if (pts.col(i).allFinite()) {
        res.normals.normals.col(i) = f.normalized();
        res.normals.valid[i] = 1;
      }
    }
  } else {
    res.normals = estimateNormals(pts, graph, np, in.triangles);
  }
  if (params.progress) params.progress("normals", 1.0);
  res.stage_seconds.emplace_back("normals", secondsSince(t0));

  t0 = std::chrono::steady_clock::now();
  const NeighborGraph* wide = jet_graph.size() == n ? &jet_graph : nullptr;
  const bool subset_jets = in.indices && params.method == CurvatureMethod::Jet;
  switch (params.method) {
    case CurvatureMethod::Jet:
      // A subset: the jets where it reads them, and the hook below on its rings.
      res.field = subset_jets ? detail::estimateJetsOnSubset(pts, graph, res.normals.normals, wide, *in.indices, params)
                              : estimateJetCurvature(pts, graph, res.normals.normals, params.jet, params.threads,
                                                     params.progress, wide);
      break;
    case CurvatureMethod::Tensor:
      res.field =
          estimateTensorCurvature(pts, graph, res.normals.normals, params.tensor, params.threads, params.progress);
      break;
    case CurvatureMethod::Focal:
      res.field = estimateFocalCurvature(pts, graph, res.normals.normals, params.focal, params.threads, params.progress);
      break;
  }
  // The one extremality hook: e re-estimated from the gradient of k (crest/extremality.h).
  if (!subset_jets)
    applyExtremalityPostPass(pts, graph, res.field, params.extremality_mode, params.method == CurvatureMethod::Jet,
                             params.extremality, params.threads);
  res.stage_seconds.emplace_back("curvature", secondsSince(t0));
  if (in.graph && params.keep_graph) res.graph = *in.graph;  // CurvatureResult::graph is a copy
  return res;
}

}  // namespace

}  // namespace crest
