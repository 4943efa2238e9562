// What computeCurvature does with the PCL path's inputs (detail/pipeline_input.h): given normals
// as guesses with their holes filled, and the jets and the post-pass on a subset.
#include "detail/pipeline_input.h"
#include "detail/ring_radius.h"

#include "detail/threads.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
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

Eigen::Matrix3Xf normalGuessesFromGiven(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                        const Eigen::Matrix3Xf& given, const NormalParams& params) {
  return missingNormals(points, given) ? filledNormals(points, graph, given, params) : given;
}

CurvatureField estimateJetsOnSubset(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normals, const NeighborGraph* wide,
                                    const std::vector<int>& only, const CurvatureParams& params) {
  const int threads = params.threads;
  const ExtremalityParams& ep = params.extremality;
  CurvatureField f;
  if (params.extremality_mode != ExtremalityMode::On) {
    f = estimateJetCurvature(points, graph, normals, params.jet, threads, params.progress, wide, &only);
    // Auto decides on the subset's jets (the whole cloud's are not computed).
    if (params.extremality_mode == ExtremalityMode::Off || !isNoisyCloud(f, graph, ep.auto_noise_threshold)) return f;
  }
  // The post-pass reads the final k of every point of the subset's rings: fit those too (Auto:
  // only those not fitted yet, the subset's jets are final), then run it (the decision is taken).
  const std::vector<int> rings = extremalityRings(points, graph, only, ep, threads);
  if (params.extremality_mode == ExtremalityMode::On) {
    f = estimateJetCurvature(points, graph, normals, params.jet, threads, params.progress, wide, &rings);
  } else {
    std::vector<char> done(points.cols(), 0);
    for (const int i : only) done[i] = 1;
    std::vector<int> rest;
    for (const int i : rings)
      if (!done[i]) rest.push_back(i);
    CurvatureField g = estimateJetCurvature(points, graph, normals, params.jet, threads, {}, wide, &rest);
    for (const int i : only) copyPoint(f, i, g);
    f = std::move(g);
  }
  applyExtremalityPostPass(points, graph, f, ExtremalityMode::On, true, ep, threads);
  return f;
}

std::vector<int> extremalityRings(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                  const std::vector<int>& only, const ExtremalityParams& params, int threads) {
  const int n = static_cast<int>(points.cols());
  // estimateExtremalities' radius (detail::ringRadius) with a hair of margin: a superset costs
  // a few jets, never a bit of the result.
  const std::vector<float> nn = nearestDistances(graph);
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
      const double R = ringRadius(graph, nn, i, params.radius_factor) * (1.0 + 1e-6);
      if (!std::isfinite(R) || !points.col(i).allFinite()) continue;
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
