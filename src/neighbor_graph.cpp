// FLANN is used directly (single k-d tree, exact search) rather than through
// pcl::search::KdTree: the PCL wrapper goes through FLANN's Matrix interface, which opens an
// OpenMP region and allocates a result set per query, and copies the results into
// std::vector per call. apps/bench_neighbor_graph measures both (kNN: ours ~2.6x faster on a
// shuffled torus; the Matrix interface per query, as this file first did, was not faster
// than PCL).
#include <crest/neighbor_graph.h>

#include <flann/flann.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

void NeighborhoodParams::validate() const {
  if (mode == Mode::Knn && k < 1)
    throw std::invalid_argument("NeighborhoodParams.k must be >= 1 (got " + std::to_string(k) + ")");
  if (mode == Mode::Radius && !(radius > 0.0f && std::isfinite(radius)))
    throw std::invalid_argument("NeighborhoodParams.radius must be a positive finite number");
  if (mode == Mode::Radius && max_k < 0)
    throw std::invalid_argument("NeighborhoodParams.max_k must be >= 0");
}

void OrganizedNeighborParams::validate() const {
  if (window < 1) throw std::invalid_argument("OrganizedNeighborParams.window must be >= 1");
  if (!(depth_jump > 1.0f)) throw std::invalid_argument("OrganizedNeighborParams.depth_jump must be > 1");
}

namespace {

bool finitePoint(const Eigen::Matrix3Xf& p, int i) { return p.col(i).allFinite(); }

using detail::resolveThreads;

// Per-point neighbour lists -> CSR.
NeighborGraph fromLists(const std::vector<std::vector<std::pair<float, int>>>& lists) {
  NeighborGraph g;
  g.offsets.assign(lists.size() + 1, 0);
  for (std::size_t i = 0; i < lists.size(); ++i) g.offsets[i + 1] = g.offsets[i] + lists[i].size();
  g.indices.resize(g.offsets.back());
  g.sq_dists.resize(g.offsets.back());
  for (std::size_t i = 0; i < lists.size(); ++i) {
    std::int64_t o = g.offsets[i];
    for (const auto& [d, j] : lists[i]) {
      g.indices[o] = j;
      g.sq_dists[o] = d;
      ++o;
    }
  }
  return g;
}

}  // namespace

std::vector<int> mortonOrder(const Eigen::Matrix3Xf& points) {
  const int n = static_cast<int>(points.cols());
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(INFINITY), hi = Eigen::Vector3f::Constant(-INFINITY);
  for (int i = 0; i < n; ++i)
    if (finitePoint(points, i)) {
      lo = lo.cwiseMin(points.col(i));
      hi = hi.cwiseMax(points.col(i));
    }
  const Eigen::Vector3f ext = (hi - lo).cwiseMax(1e-30f);
  auto spread = [](std::uint64_t v) {  // 21 bits -> every third bit
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
  };
  // (code, index) pairs: sorting them directly (the keys are unique, so any sort gives the order
  // a stable sort of the codes would) reads contiguous memory instead of code[] at random.
  std::vector<std::pair<std::uint64_t, int>> key(n);
  bool sorted = true;
  for (int i = 0; i < n; ++i) {
    std::uint64_t c = ~0ULL;
    if (finitePoint(points, i)) {
      const Eigen::Vector3f q = ((points.col(i) - lo).cwiseQuotient(ext) * 2097151.0f);
      c = spread(std::uint64_t(q.x())) | spread(std::uint64_t(q.y())) << 1 | spread(std::uint64_t(q.z())) << 2;
    }
    key[i] = {c, i};
    sorted = sorted && (i == 0 || key[i - 1].first <= c);
  }
  std::vector<int> order(n);
  // A cloud already in Morton order (computeCurvature hands the stages one) needs no sort.
  if (!sorted) std::sort(key.begin(), key.end());
  for (int t = 0; t < n; ++t) order[t] = key[t].second;
  return order;
}

namespace {

// The k-d tree over the finite points, queried in Morton order.
struct KnnIndex {
  std::vector<int> finite;  // tree position -> point
  Eigen::Matrix<float, 3, Eigen::Dynamic> data;
  std::unique_ptr<flann::KDTreeSingleIndex<flann::L2_Simple<float>>> index;
  explicit KnnIndex(const Eigen::Matrix3Xf& points) {
    const int n = static_cast<int>(points.cols());
    finite.reserve(n);
    for (int i = 0; i < n; ++i)
      if (finitePoint(points, i)) finite.push_back(i);
    if (finite.size() < 2) return;
    data.resize(3, static_cast<Eigen::Index>(finite.size()));
    for (std::size_t j = 0; j < finite.size(); ++j) data.col(j) = points.col(finite[j]);
    flann::Matrix<float> dataset(data.data(), finite.size(), 3);
    index = std::make_unique<flann::KDTreeSingleIndex<flann::L2_Simple<float>>>(dataset,
                                                                                flann::KDTreeSingleIndexParams(12));
    index->buildIndex();
  }
  int size() const { return static_cast<int>(finite.size()); }
};

// CSR layout of a kNN graph with `per` neighbours for every finite point.
NeighborGraph knnLayout(const Eigen::Matrix3Xf& points, int per, bool distances = true) {
  const int n = static_cast<int>(points.cols());
  NeighborGraph g;
  g.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) g.offsets[i + 1] = g.offsets[i] + (finitePoint(points, i) ? per : 0);
  g.indices.resize(g.offsets.back());
  if (distances) g.sq_dists.resize(g.offsets.back());
  return g;
}

// kNN rows at k (into `wide`) and, if `narrow` is given, their first narrow_k (into `narrow`),
// from one search per point. Every finite point gets exactly want - 1 neighbours (self dropped,
// or the farthest when duplicates crowd self out), so the CSR layout is known up front and each
// query writes its row in place. The tree is searched through findNeighbors with a reused result
// set: the Matrix interface would open an OpenMP region and allocate a result set per query.
// wide_distances false: wide.sq_dists stays empty.
void searchKnn(const Eigen::Matrix3Xf& points, int k, int threads, NeighborGraph& wide, int narrow_k,
               NeighborGraph* narrow, bool wide_distances = true) {
  const int n = static_cast<int>(points.cols());
  const KnnIndex tree(points);
  const int nf = tree.size();
  if (nf < 2) {
    wide = knnLayout(points, 0);
    if (narrow) *narrow = knnLayout(points, 0);
    return;
  }
  const int want = std::min(k + 1, nf);
  const int cut = std::min(narrow_k, want - 1);
  wide = knnLayout(points, want - 1, wide_distances);
  if (narrow) *narrow = knnLayout(points, cut);
  // Query in Morton order: consecutive queries touch the same tree nodes.
  const std::vector<int> order = mortonOrder(points);
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED, 0.0f, true);
#pragma omp parallel num_threads(resolveThreads(threads))
  {
    flann::KNNSimpleResultSet<float> rs(want);
    std::vector<std::size_t> idx(want);
    std::vector<float> dst(want);
    std::vector<std::pair<float, int>> row;
    row.reserve(want);
#pragma omp for schedule(dynamic, 256)
    for (int o = 0; o < n; ++o) {
      const int i = order[o];
      if (!finitePoint(points, i)) continue;
      const Eigen::Vector3f q = points.col(i);
      rs.clear();
      tree.index->findNeighbors(rs, q.data(), sp);
      rs.copy(idx.data(), dst.data(), want);
      row.clear();
      for (int t = 0; t < want; ++t) {
        const int j = tree.finite[idx[t]];
        if (j != i) row.emplace_back(dst[t], j);
      }
      row.resize(want - 1);
      // Ties (duplicates, grids) in a fixed order whatever the tree did: distance, then index.
      std::sort(row.begin(), row.end());
      std::int64_t out = wide.offsets[i];
      if (wide_distances)
        for (const auto& [d, j] : row) {
          wide.indices[out] = j;
          wide.sq_dists[out++] = d;
        }
      else
        for (const auto& dj : row) wide.indices[out++] = dj.second;
      if (narrow) {
        std::int64_t out2 = narrow->offsets[i];
        for (int t = 0; t < cut; ++t) {
          narrow->indices[out2] = row[t].second;
          narrow->sq_dists[out2++] = row[t].first;
        }
      }
    }
  }
  wide.visit_order = order;
  if (narrow) narrow->visit_order = order;
}

}  // namespace

NeighborGraph buildNeighborGraph(const Eigen::Matrix3Xf& points, const NeighborhoodParams& params,
                                 int threads) {
  params.validate();
  if (params.mode == NeighborhoodParams::Mode::Knn) {
    NeighborGraph g;
    searchKnn(points, params.k, threads, g, 0, nullptr);
    return g;
  }
  const int n = static_cast<int>(points.cols());
  const KnnIndex tree(points);
  if (tree.size() < 2) return fromLists(std::vector<std::vector<std::pair<float, int>>>(n));
  const std::vector<int> order = mortonOrder(points);
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED, 0.0f, true);
  const int nthreads = resolveThreads(threads);
  const float r2 = params.radius * params.radius;
  std::vector<std::vector<std::pair<float, int>>> lists(n);
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<std::vector<int>> ridx(1);
    std::vector<std::vector<float>> rdst(1);
#pragma omp for schedule(dynamic, 256)
    for (int o = 0; o < n; ++o) {
      const int i = order[o];
      if (!finitePoint(points, i)) continue;
      Eigen::Vector3f q = points.col(i);
      flann::Matrix<float> query(q.data(), 1, 3);
      auto& out = lists[i];
      tree.index->radiusSearch(query, ridx, rdst, r2, sp);
      for (std::size_t t = 0; t < ridx[0].size(); ++t) {
        const int j = tree.finite[ridx[0][t]];
        if (j != i) out.emplace_back(rdst[0][t], j);
      }
      // Ties in a fixed order (distance, then index) before the max_k cut.
      std::sort(out.begin(), out.end());
      if (params.max_k > 0 && static_cast<int>(out.size()) > params.max_k) out.resize(params.max_k);
    }
  }
  NeighborGraph g = fromLists(lists);
  g.visit_order = order;
  return g;
}

NestedKnnGraphs buildNestedKnnGraphs(const Eigen::Matrix3Xf& points, int k, int wide, int threads,
                                     bool wide_distances) {
  NeighborhoodParams::knn(k).validate();
  NeighborhoodParams::knn(wide).validate();
  NestedKnnGraphs g;
  searchKnn(points, std::max(k, wide), threads, g.wide, k, &g.narrow, wide_distances);
  return g;
}

NeighborGraph buildOrganizedNeighborGraph(const Eigen::Matrix3Xf& points, int width, int height,
                                          const OrganizedNeighborParams& params, int k) {
  params.validate();
  if (width <= 0 || height <= 0 || static_cast<long long>(width) * height != points.cols())
    throw std::invalid_argument("buildOrganizedNeighborGraph: width x height does not match the point count");
  const int n = static_cast<int>(points.cols());
  const int w = params.window;
  std::vector<std::vector<std::pair<float, int>>> lists(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (int i = 0; i < n; ++i) {
    if (!finitePoint(points, i)) continue;
    const int r = i / width, c = i % width;
    // Local pixel pitch: the lower quartile over the window of (3D distance / pixel distance).
    // Not the median of the 4-connected neighbours: next to a depth step with NaN fringes (as
    // sensors leave them) a pixel may keep only its neighbour across the step, and that
    // distance would then be taken as the pitch and let every edge across the step through.
    // The quartile needs only a quarter of the window on the pixel's own surface; zero
    // distances (duplicated pixels) are left out.
    thread_local std::vector<float> ratio;
    ratio.resize(std::size_t(2 * w + 1) * (2 * w + 1));
    int m = 0;
    for (int rr = std::max(0, r - w); rr <= std::min(height - 1, r + w); ++rr)
      for (int cc = std::max(0, c - w); cc <= std::min(width - 1, c + w); ++cc) {
        const int j = rr * width + cc;
        if (j == i || !finitePoint(points, j)) continue;
        const float d = (points.col(j) - points.col(i)).norm();
        if (d > 0.0f) ratio[m++] = d / std::sqrt(float((rr - r) * (rr - r) + (cc - c) * (cc - c)));
      }
    if (m == 0) continue;
    std::nth_element(ratio.begin(), ratio.begin() + (m - 1) / 4, ratio.begin() + m);
    const float pitch = ratio[(m - 1) / 4];
    auto& out = lists[i];
    for (int rr = std::max(0, r - w); rr <= std::min(height - 1, r + w); ++rr)
      for (int cc = std::max(0, c - w); cc <= std::min(width - 1, c + w); ++cc) {
        const int j = rr * width + cc;
        if (j == i || !finitePoint(points, j)) continue;
        const float d2 = (points.col(j) - points.col(i)).squaredNorm();
        const float pix = std::sqrt(float((rr - r) * (rr - r) + (cc - c) * (cc - c)));
        const float lim = params.depth_jump * pitch * pix;
        if (d2 <= lim * lim) out.emplace_back(d2, j);
      }
    std::sort(out.begin(), out.end());
    if (k > 0 && static_cast<int>(out.size()) > k) out.resize(k);
  }
  return fromLists(lists);
}

NeighborGraph NeighborGraph::symmetrized() const {
  // Row i of the closure is row i plus row i of missingReverse() (disjoint by construction), so
  // its length is known before anything is written and every row is filled by one thread, in
  // place: no scatter of every edge into a shared buffer, no de-duplication. Each row is sorted
  // on (distance, index), a total order, so the result does not depend on how it was filled.
  const int n = size();
  const NeighborGraph extra = missingReverse();
  NeighborGraph g;
  g.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) g.offsets[i + 1] = g.offsets[i] + degree(i) + extra.degree(i);
  g.indices.resize(g.offsets.back());
  g.sq_dists.resize(g.offsets.back());
#pragma omp parallel
  {
    std::vector<std::pair<float, int>> row;
#pragma omp for schedule(dynamic, 1024)
    for (int pos = 0; pos < n; ++pos) {
      const int i = visit(pos);
      row.clear();
      for (std::int64_t o = offsets[i]; o < offsets[i + 1]; ++o) row.emplace_back(sq_dists[o], indices[o]);
      for (std::int64_t o = extra.offsets[i]; o < extra.offsets[i + 1]; ++o)
        row.emplace_back(extra.sq_dists[o], extra.indices[o]);
      std::sort(row.begin(), row.end());
      std::int64_t out = g.offsets[i];
      for (const auto& [d, j] : row) {
        g.indices[out] = j;
        g.sq_dists[out++] = d;
      }
    }
  }
  g.visit_order = visit_order;
  return g;
}

NeighborGraph NeighborGraph::missingReverse() const {
  const int n = size();
  const std::int64_t edges = numEdges();
  // Is the mirror of edge o (i -> j) in row j? Rows are sorted by distance and the squared
  // distance of a pair is the same float both ways, so look only among equal distances.
  std::vector<char> missing(edges, 0);
#pragma omp parallel for schedule(dynamic, 1024)
  for (int pos = 0; pos < n; ++pos) {
    const int i = visit(pos);
    for (std::int64_t o = offsets[i]; o < offsets[i + 1]; ++o) {
      const int j = indices[o];
      const float* b = sq_dists.data() + offsets[j];
      const float* e = sq_dists.data() + offsets[j + 1];
      if (b == e || sq_dists[o] > e[-1]) {  // beyond j's farthest neighbour: certainly missing
        missing[o] = 1;
        continue;
      }
      const auto [lo, hi] = std::equal_range(b, e, sq_dists[o]);
      bool found = false;
      for (const float* q = lo; q != hi && !found; ++q) found = indices[offsets[j] + (q - b)] == i;
      missing[o] = !found;
    }
  }
  NeighborGraph g;
  g.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i)
    for (std::int64_t o = offsets[i]; o < offsets[i + 1]; ++o)
      if (missing[o]) ++g.offsets[indices[o] + 1];
  for (int i = 0; i < n; ++i) g.offsets[i + 1] += g.offsets[i];
  g.indices.resize(g.offsets.back());
  g.sq_dists.resize(g.offsets.back());
  std::vector<std::int64_t> fill(g.offsets.begin(), g.offsets.end() - 1);
  for (int i = 0; i < n; ++i)
    for (std::int64_t o = offsets[i]; o < offsets[i + 1]; ++o)
      if (missing[o]) {
        const std::int64_t f = fill[indices[o]]++;
        g.indices[f] = i;
        g.sq_dists[f] = sq_dists[o];
      }
  g.visit_order = visit_order;
  return g;
}

NeighborGraph NeighborGraph::prefix(int k) const {
  const int n = size();
  NeighborGraph g;
  g.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) g.offsets[i + 1] = g.offsets[i] + std::min(degree(i), std::max(k, 0));
  g.indices.resize(g.offsets.back());
  g.sq_dists.resize(g.offsets.back());
  for (int i = 0; i < n; ++i) {
    const std::int64_t len = g.offsets[i + 1] - g.offsets[i];
    std::copy_n(indices.begin() + offsets[i], len, g.indices.begin() + g.offsets[i]);
    std::copy_n(sq_dists.begin() + offsets[i], len, g.sq_dists.begin() + g.offsets[i]);
  }
  g.visit_order = visit_order;  // same points: same cache-friendly order
  return g;
}

double NeighborGraph::meanSpacing() const {
  double sum = 0.0;
  std::int64_t cnt = 0;
  for (int i = 0; i < size(); ++i)
    if (degree(i) > 0) {
      // Nearest non-duplicate: exact duplicates would make the spacing of a doubled cloud 0.
      for (std::int64_t o = offsets[i]; o < offsets[i + 1]; ++o)
        if (sq_dists[o] > 0.0f) {
          sum += std::sqrt(double(sq_dists[o]));
          ++cnt;
          break;
        }
    }
  return cnt ? sum / cnt : 0.0;
}

std::vector<float> NeighborGraph::neighborhoodRadius() const {
  std::vector<float> r(size(), 0.0f);
  for (int i = 0; i < size(); ++i)
    if (degree(i) > 0) r[i] = std::sqrt(sq_dists[offsets[i + 1] - 1]);
  return r;
}

}  // namespace crest
