#include <crest/curvature.h>

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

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
    jet_graph = buildNeighborGraph(pts, NeighborhoodParams::knn(params.jet.jet_neighbors), params.threads);
    res.graph = jet_graph.prefix(params.neighborhood.k);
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

}  // namespace crest
