#include <crest/curvature.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <omp.h>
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

// Columns (entries) picked by `from`: out[t] = m[from[t]]. Parallel, each output written once.
template <typename M>
M gathered(const M& m, const std::vector<int>& from, int threads) {
  M out(m.rows(), static_cast<Eigen::Index>(from.size()));
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int t = 0; t < static_cast<int>(from.size()); ++t) out.col(t) = m.col(from[t]);
  return out;
}
Eigen::VectorXf gathered(const Eigen::VectorXf& v, const std::vector<int>& from, int threads) {
  Eigen::VectorXf out(static_cast<Eigen::Index>(from.size()));
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int t = 0; t < static_cast<int>(from.size()); ++t) out[t] = v[from[t]];
  return out;
}
std::vector<std::uint8_t> gathered(const std::vector<std::uint8_t>& v, const std::vector<int>& from) {
  std::vector<std::uint8_t> out(from.size());
  for (std::size_t t = 0; t < from.size(); ++t) out[t] = v[from[t]];
  return out;
}

// The graph of the reordered cloud in input numbering: row i is row rank[i], its entries
// renamed through order (order[new] = old, rank[old] = new). Distances and their order are
// kept, so rows stay sorted by distance. visit_order becomes the Morton order itself.
NeighborGraph inInputOrder(const NeighborGraph& g, const std::vector<int>& order, const std::vector<int>& rank,
                           int threads) {
  const int n = g.size();
  NeighborGraph out;
  out.offsets.resize(n + 1);
  out.offsets[0] = 0;
  for (int i = 0; i < n; ++i) out.offsets[i + 1] = out.offsets[i] + g.degree(rank[i]);
  out.indices.resize(out.offsets.back());
  out.sq_dists.resize(out.offsets.back());
#pragma omp parallel for schedule(dynamic, 1024) num_threads(threads)
  for (int i = 0; i < n; ++i) {
    const int r = rank[i];
    std::int64_t o = out.offsets[i];
    for (std::int64_t e = g.offsets[r]; e < g.offsets[r + 1]; ++e, ++o) {
      out.indices[o] = order[g.indices[e]];
      out.sq_dists[o] = g.sq_dists[e];
    }
  }
  out.visit_order = order;
  return out;
}

// Restoring must move every field: a member added to CurvatureField or NormalResult has to be
// added to restored() too.
static_assert(sizeof(CurvatureField) == 3 * sizeof(Eigen::Matrix3Xf) + 7 * sizeof(Eigen::VectorXf) +
                                            sizeof(std::vector<std::uint8_t>),
              "computeCurvature's restore step does not know every CurvatureField member");
static_assert(sizeof(NormalResult) ==
                  sizeof(Eigen::Matrix3Xf) + sizeof(Eigen::VectorXf) + sizeof(std::vector<std::uint8_t>),
              "computeCurvature's restore step does not know every NormalResult member");

CurvatureField restored(const CurvatureField& f, const std::vector<int>& rank, int threads) {
  CurvatureField out;
  out.normal = gathered(f.normal, rank, threads);
  out.t_max = gathered(f.t_max, rank, threads);
  out.t_min = gathered(f.t_min, rank, threads);
  out.k_max = gathered(f.k_max, rank, threads);
  out.k_min = gathered(f.k_min, rank, threads);
  out.e_max = gathered(f.e_max, rank, threads);
  out.e_min = gathered(f.e_min, rank, threads);
  out.residual = gathered(f.residual, rank, threads);
  out.sigma_k_max = gathered(f.sigma_k_max, rank, threads);
  out.sigma_k_min = gathered(f.sigma_k_min, rank, threads);
  out.quality = gathered(f.quality, rank);
  return out;
}

NormalResult restored(const NormalResult& r, const std::vector<int>& rank, int threads) {
  NormalResult out;
  out.normals = gathered(r.normals, rank, threads);
  out.surface_variation = gathered(r.surface_variation, rank, threads);
  out.valid = gathered(r.valid, rank);
  return out;
}

// The stages on the cloud as given (computeCurvature has validated the input).
CurvatureResult runStages(const CurvatureInput& in, const CurvatureParams& params);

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
  if (in.triangles)
    for (const auto& t : *in.triangles)
      for (int v : t)
        if (v < 0 || v >= n) throw std::invalid_argument("computeCurvature: a triangle indexes a missing point");
  const bool organized = in.height > 1 && std::int64_t(in.width) * in.height == n;
  if (!params.reorder || organized) return runStages(in, params);

  // Morton order: on a randomly ordered cloud (scans merged, sampled, shuffled) the neighbours of
  // a point sit anywhere in memory and every stage waits on cache misses; sorted, they are near.
  auto t0 = std::chrono::steady_clock::now();
  const int threads = detail::resolveThreads(params.threads);
  std::vector<int> order = mortonOrder(pts);  // order[new] = old
  bool identity = true;
  for (int t = 0; t < n && identity; ++t) identity = order[t] == t;
  if (identity) return runStages(in, params);  // already in order: nothing to copy
  std::vector<int> rank(n);
  for (int t = 0; t < n; ++t) rank[order[t]] = t;
  const Eigen::Matrix3Xf sorted_points = gathered(pts, order, threads);
  Eigen::Matrix3Xf sorted_normals;
  std::vector<std::array<int, 3>> sorted_triangles;
  CurvatureInput sorted_in = in;
  sorted_in.points = &sorted_points;
  if (in.normals) {
    sorted_normals = gathered(*in.normals, order, threads);
    sorted_in.normals = &sorted_normals;
  }
  if (in.triangles) {
    sorted_triangles.reserve(in.triangles->size());
    for (const auto& t : *in.triangles) sorted_triangles.push_back({rank[t[0]], rank[t[1]], rank[t[2]]});
    sorted_in.triangles = &sorted_triangles;
  }
  const double reorder_seconds = secondsSince(t0);

  CurvatureResult sres = runStages(sorted_in, params);

  t0 = std::chrono::steady_clock::now();
  CurvatureResult res;
  res.field = restored(sres.field, rank, threads);
  res.normals = restored(sres.normals, rank, threads);
  res.graph = inInputOrder(sres.graph, order, rank, threads);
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
  if (organized) {
    const int k = params.neighborhood.mode == NeighborhoodParams::Mode::Knn ? params.neighborhood.k : params.neighborhood.max_k;
    res.graph = buildOrganizedNeighborGraph(pts, in.width, in.height, OrganizedNeighborParams{}, k);
  } else if (params.method == CurvatureMethod::Jet && params.neighborhood.mode == NeighborhoodParams::Mode::Knn &&
             params.jet.jet_neighbors > params.neighborhood.k) {
    // The first jets want jet_neighbors nearest: one kNN search that wide, cut to k for the
    // graph, costs less than finding the extra ones through the rings of the k graph.
    NestedKnnGraphs both = buildNestedKnnGraphs(pts, params.neighborhood.k, params.jet.jet_neighbors, params.threads);
    jet_graph = std::move(both.wide);
    res.graph = std::move(both.narrow);
  } else {
    res.graph = buildNeighborGraph(pts, params.neighborhood, params.threads);
  }
  if (params.progress) params.progress("neighbors", 1.0);
  res.stage_seconds.emplace_back("neighbors", secondsSince(t0));

  t0 = std::chrono::steady_clock::now();
  if (params.progress) params.progress("normals", 0.0);
  NormalParams np = params.normals;
  np.threads = params.threads;
  if (in.has_viewpoint) {
    np.has_viewpoint = true;
    np.viewpoint = in.viewpoint;
  }
  if (in.normals) {
    // File normals decide the sign; PCA keeps the geometry consistent with the graph.
    np.orientation = NormalParams::Orientation::None;
    res.normals = estimateNormals(pts, res.graph, np, in.triangles);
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
    res.normals = estimateNormals(pts, res.graph, np, in.triangles);
  }
  if (params.progress) params.progress("normals", 1.0);
  res.stage_seconds.emplace_back("normals", secondsSince(t0));

  t0 = std::chrono::steady_clock::now();
  switch (params.method) {
    case CurvatureMethod::Jet:
      res.field = estimateJetCurvature(pts, res.graph, res.normals.normals, params.jet, params.threads, params.progress,
                                       jet_graph.size() == n ? &jet_graph : nullptr);
      break;
    case CurvatureMethod::Tensor:
      res.field =
          estimateTensorCurvature(pts, res.graph, res.normals.normals, params.tensor, params.threads, params.progress);
      break;
    case CurvatureMethod::Focal:
      res.field = estimateFocalCurvature(pts, res.graph, res.normals.normals, params.focal, params.threads, params.progress);
      break;
  }
  res.stage_seconds.emplace_back("curvature", secondsSince(t0));
  return res;
}

}  // namespace

}  // namespace crest
