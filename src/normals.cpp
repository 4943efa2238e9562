#include <crest/normals.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

int NormalResult::countValid() const {
  return static_cast<int>(std::count(valid.begin(), valid.end(), std::uint8_t(1)));
}

namespace {

// The PCA plane of m points from their moments (sum of the offsets d from a centre, sum of
// d d^T): unit normal (sign unfixed) and surface variation lambda0 / (l0 + l1 + l2); false when
// the points are all identical or collinear.
bool planeOfMoments(const Eigen::Vector3d& sum, const Eigen::Matrix3d& sum_outer, int m, Eigen::Vector3d& normal,
                    double& variation) {
  const Eigen::Vector3d mean = sum / m;
  const Eigen::Matrix3d cov = sum_outer / m - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d ev = es.eigenvalues();
  const double tr = ev.sum();
  if (!(tr > 0.0) || !(ev(1) > 1e-12 * tr)) return false;
  normal = es.eigenvectors().col(0).normalized();
  variation = std::max(0.0, ev(0)) / tr;
  return true;
}

}  // namespace

NormalResult estimatePcaNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                int min_neighbors, int threads) {
  const int n = static_cast<int>(points.cols());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Allocated, not filled: the loop below visits every point once and writes all three entries
  // (NaN / 0 where there is no normal), so the pages are first touched by the loop's threads in
  // parallel instead of by a serial fill.
  NormalResult r;
  r.normals.resize(3, n);
  r.surface_variation.resize(n);
  r.valid.resize(n);
  // The graph's visit order (Morton order of a kNN build): neighbours of consecutive points share
  // cache lines on a randomly ordered cloud; each point's result depends on that point only, so
  // no bit changes.
#pragma omp parallel for schedule(dynamic, 256) num_threads(detail::resolveThreads(threads))
  for (int pos = 0; pos < n; ++pos) {
    const int i = graph.visit(pos);
    r.normals.col(i).setConstant(nan);
    r.surface_variation[i] = nan;
    r.valid[i] = 0;
    if (graph.degree(i) < min_neighbors || !points.col(i).allFinite()) continue;
    // Centred in double around p itself: float covariances of far-from-origin scans lose digits.
    const Eigen::Vector3d p = points.col(i).cast<double>();
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
    const int m = graph.degree(i) + 1;
    for (const int* j = graph.begin(i); j != graph.end(i); ++j) {
      const Eigen::Vector3d d = points.col(*j).cast<double>() - p;
      sum += d;
      sum_outer.noalias() += d * d.transpose();
    }
    Eigen::Vector3d normal;
    double variation;
    if (!planeOfMoments(sum, sum_outer, m, normal, variation)) continue;  // all identical or collinear
    r.normals.col(i) = normal.cast<float>();
    r.surface_variation[i] = static_cast<float>(variation);
    r.valid[i] = 1;
  }
  return r;
}

namespace {

// Scratch of one robust plane fit (per thread): the neighbourhood centred on the point, its
// residuals and their order.
struct PlaneScratch {
  std::vector<Eigen::Vector3d> q;
  std::vector<int> id;   // the point of each q
  std::vector<int> one;  // the one-ring's points, sorted
  std::vector<double> d, a;
  std::vector<std::pair<double, int>> order;
  std::vector<std::pair<double, int>> ring;  // two-ring gather: (squared distance, point)
};

// The element of rank `rank` of v (v is reordered).
double rankOf(std::vector<double>& v, std::size_t rank) {
  const auto it = v.begin() + std::min(rank, v.size() - 1);
  std::nth_element(v.begin(), it, v.end());
  return *it;
}

// The rank-th smallest |d - offset| for the residuals d = c . q over the neighbourhood; `offset`
// is the median of d. With rank = m / 2 the least-median-of-squares score of the plane with
// normal c, with a higher rank the least-quantile one. Over the first m points of w.q (all of
// them by default).
// w.d = c . q over the first m points of w.q, w.a = |w.d - median|; returns the median.
double residualsAboutMedian(const Eigen::Vector3d& c, PlaneScratch& w, std::size_t m) {
  w.d.resize(m);
  for (std::size_t j = 0; j < m; ++j) w.d[j] = c.dot(w.q[j]);
  w.a = w.d;
  const double offset = rankOf(w.a, m / 2);
  for (std::size_t j = 0; j < m; ++j) w.a[j] = std::abs(w.d[j] - offset);
  return offset;
}

double rankAbsResidual(const Eigen::Vector3d& c, PlaneScratch& w, std::size_t rank, double& offset,
                       std::size_t m = std::size_t(-1)) {
  offset = residualsAboutMedian(c, w, std::min(m, w.q.size()));
  return rankOf(w.a, rank);
}

// Whether the plane with normal c scores below `best` (its rank-th smallest |d - median| is <
// best), and then its score and offset. The same test as rankAbsResidual(...) < best, but a
// plane that loses (most of them) is told by counting the residuals below `best`, without the
// second selection.
bool scoresBelow(const Eigen::Vector3d& c, PlaneScratch& w, std::size_t rank, double best, double& score,
                 double& offset) {
  const std::size_t m = w.q.size();
  offset = residualsAboutMedian(c, w, m);
  const std::size_t below = static_cast<std::size_t>(std::count_if(w.a.begin(), w.a.end(), [&](double a) { return a < best; }));
  if (below <= std::min(rank, m - 1)) return false;  // the rank-th smallest is >= best
  score = rankOf(w.a, rank);
  return true;
}

// PCA of the points of the neighbourhood selected by `order[0, h)`: normal (sign unfixed),
// surface variation; false if degenerate.
bool pcaOf(const PlaneScratch& w, std::size_t h, Eigen::Vector3d& normal, double& variation) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
  for (std::size_t t = 0; t < h; ++t) {
    const Eigen::Vector3d& d = w.q[w.order[t].second];
    sum += d;
    sum_outer.noalias() += d * d.transpose();
  }
  return planeOfMoments(sum, sum_outer, static_cast<int>(h), normal, variation);
}

// Sorts the neighbourhood by |c . q - offset| (ties by position: deterministic) into w.order.
void orderByResidual(const Eigen::Vector3d& c, double offset, PlaneScratch& w) {
  const std::size_t m = w.q.size();
  w.order.resize(m);
  for (std::size_t j = 0; j < m; ++j) w.order[j] = {std::abs(c.dot(w.q[j]) - offset), int(j)};
  std::sort(w.order.begin(), w.order.end());
}

}  // namespace

int refitOutlierPlanes(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, NormalResult& r,
                       const RobustPlaneParams& params, int threads) {
  if (!params.enabled) return 0;
  const int n = static_cast<int>(points.cols());
  // Candidates are the neighbours' first-pass normals: read from a copy so that no point sees a
  // neighbour's re-fitted normal (the result must not depend on the visit order or threads).
  const Eigen::Matrix3Xf first = r.normals;
  const std::vector<std::uint8_t> first_valid = r.valid;
  int refitted = 0;
  constexpr double kMadToSigma = 1.4826;
  // The variation trigger scales with the cloud's own noise: its median surface variation.
  std::vector<float> sv;
  sv.reserve(n);
  for (int i = 0; i < n; ++i)
    if (first_valid[i]) sv.push_back(r.surface_variation[i]);
  double sv_median = 0.0;
  if (!sv.empty()) {
    std::nth_element(sv.begin(), sv.begin() + sv.size() / 2, sv.end());
    sv_median = sv[sv.size() / 2];
  }
  // Noise-free clouds keep their PCA normals: there a suspicious plane is mostly a sharp feature
  // (20k sharp box: 95 re-fits near its edges took its crest recall from 0.913 to 0.898), and
  // scans, whose outliers this pass is for, always carry noise.
  if (!(sv_median >= params.min_cloud_variation)) return 0;
  const double variation_trigger = std::max(params.variation_trigger, params.variation_trigger_ratio * sv_median);
#pragma omp parallel num_threads(detail::resolveThreads(threads)) reduction(+ : refitted)
  {
    PlaneScratch w;
#pragma omp for schedule(dynamic, 256)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      if (!first_valid[i]) continue;
      const Eigen::Vector3d p = points.col(i).cast<double>();
      w.q.clear();
      w.id.clear();
      w.q.push_back(Eigen::Vector3d::Zero());
      w.id.push_back(i);
      for (const int* j = graph.begin(i); j != graph.end(i); ++j) {
        w.q.push_back(points.col(*j).cast<double>() - p);
        w.id.push_back(*j);
      }
      const std::size_t m1 = w.q.size();  // the one-ring: the point and its neighbours
      // The trigger: residuals to the first-pass plane (through the neighbourhood's mean).
      const Eigen::Vector3d n0 = first.col(i).cast<double>();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& q : w.q) mean += q;
      mean /= double(m1);
      double spread = 0.0;
      for (const auto& q : w.q) spread += (q - mean).squaredNorm();
      const double extent = std::sqrt(spread / double(m1));  // rms distance from the mean
      const double floor = 1e-4 * extent;
      double offset0;
      const double mad0 = rankAbsResidual(n0, w, m1 / 2, offset0);
      double worst = 0.0;
      for (std::size_t j = 0; j < m1; ++j) worst = std::max(worst, std::abs(w.d[j] - offset0));
      if (!(worst > params.trigger * std::max(kMadToSigma * mad0, params.trigger_floor * extent)) &&
          !(r.surface_variation[i] > variation_trigger))
        continue;
      // The plane is fitted on a wider set than the one-ring: the nearest score_factor x m1 of the
      // two-ring (the one-ring first, then the rows of its points by distance; ties by index, so
      // deterministic). A burst of 8 mixed pixels, or two of them, can hold half of the 20
      // nearest, and no score over those 20 tells the surface from the burst; over ~40 a burst is
      // a minority again.
      const std::size_t want = std::size_t(std::llround(params.score_factor * double(m1)));
      if (want > m1) {
        w.ring.clear();
        for (const int* j = graph.begin(i); j != graph.end(i); ++j)
          for (const int* k = graph.begin(*j); k != graph.end(*j); ++k) w.ring.push_back({0.0, *k});
        std::sort(w.ring.begin(), w.ring.end(), [](const auto& x, const auto& y) { return x.second < y.second; });
        w.ring.erase(std::unique(w.ring.begin(), w.ring.end(),
                                 [](const auto& x, const auto& y) { return x.second == y.second; }),
                     w.ring.end());
        w.one.assign(w.id.begin(), w.id.end());  // the one-ring, sorted, for the membership test
        std::sort(w.one.begin(), w.one.end());
        std::size_t kept = 0;
        for (const auto& e : w.ring) {
          if (std::binary_search(w.one.begin(), w.one.end(), e.second)) continue;
          const Eigen::Vector3d d = points.col(e.second).cast<double>() - p;
          if (!d.allFinite()) continue;
          w.ring[kept++] = {d.squaredNorm(), e.second};
        }
        w.ring.resize(kept);
        const std::size_t extra = std::min(kept, want - m1);
        std::partial_sort(w.ring.begin(), w.ring.begin() + extra, w.ring.end());
        for (std::size_t t = 0; t < extra; ++t) {
          w.q.push_back(points.col(w.ring[t].second).cast<double>() - p);
          w.id.push_back(w.ring[t].second);
        }
      }
      const std::size_t m = w.q.size();
      // Least-quantile plane over the candidate normals (own first, then the rows' order, then
      // the triangles: the first of equal scores wins). The score is the h-th smallest absolute
      // residual, h = keep x m: with the median (least median of squares) a plane through a strip
      // of surface samples and a burst could win on a neighbourhood of ~20.
      const std::size_t h = std::max<std::size_t>(3, std::size_t(std::ceil(params.keep * double(m))));
      Eigen::Vector3d c = n0;
      double offset = offset0, best = rankAbsResidual(n0, w, h - 1, offset);
      auto consider = [&](const Eigen::Vector3d& cj) {
        double sj, oj;
        if (scoresBelow(cj, w, h - 1, best, sj, oj)) best = sj, offset = oj, c = cj;
      };
      for (const int* j = graph.begin(i); j != graph.end(i); ++j)
        if (first_valid[*j]) consider(first.col(*j).cast<double>());
      // And the planes through the point and two of its neighbours (RANSAC's minimal samples, all
      // of them: deterministic): where outliers crowd one side, every neighbour's PCA plane may
      // lean the same way, but some triangle of surface samples does not.
      const double tiny = 1e-6 * spread / double(m1);
      for (std::size_t a = 1; a < m1; ++a)
        for (std::size_t b = a + 1; b < m1; ++b) {
          const Eigen::Vector3d t = w.q[a].cross(w.q[b]);
          const double t2 = t.squaredNorm();
          if (t2 > tiny * tiny) consider(t / std::sqrt(t2));
        }
      // Least-trimmed-squares concentration: PCA of the h nearest the plane, again.
      double variation = r.surface_variation[i];
      bool ok = true;
      for (int step = 0; step < params.concentration_steps && ok; ++step) {
        orderByResidual(c, offset, w);
        Eigen::Vector3d cn;
        if (!(ok = pcaOf(w, h, cn, variation))) break;
        Eigen::Vector3d hm = Eigen::Vector3d::Zero();
        for (std::size_t t = 0; t < h; ++t) hm += w.q[w.order[t].second];
        c = cn;
        offset = c.dot(hm / double(h));
      }
      if (!ok) continue;  // degenerate half: keep the first-pass normal
      // Final inliers within inlier_cut trimmed sigmas of the plane; their PCA is the normal.
      double off;
      // Sigma: the fit's own, but never below the cloud's noise seen at the one-ring's size
      // (the median variation x its trace): a plane chosen for the 60 % of points nearest to
      // it reads a smaller scale than the noise has, and would cut the noise's tail off.
      const double cloud_sigma = params.cloud_sigma_factor * std::sqrt(sv_median * spread / double(m1));
      const double sigma = std::max({kMadToSigma * rankAbsResidual(c, w, m / 2, off), floor, cloud_sigma});
      orderByResidual(c, off, w);
      std::size_t inliers = 0;
      while (inliers < m && w.order[inliers].first <= params.inlier_cut * sigma) ++inliers;
      if (inliers == m) continue;  // nothing to drop: the first-pass fit stands
      // Only clear outliers count: on pure noise a least-quantile plane over 60 % of ~20 points
      // leans at random, and the points it leaves out are merely the noise's tail. A spike or a
      // burst stands >= `outlier_sigmas` sigmas off the re-fitted plane.
      if (!(w.order[m - 1].first > params.outlier_sigmas * sigma)) continue;
      // Noise-free kept points: then the cut is tiny and the other face of a clean sharp edge
      // (residuals rising from 0 at the edge) would be cut off as well. Outliers stand off the
      // surface: a clean neighbourhood drops points only across a gap.
      if (sigma < params.clean_sigma * extent && w.order[inliers].first < params.clean_gap * extent) continue;
      Eigen::Vector3d nf = c;
      double vf = variation;
      if (inliers >= 3) pcaOf(w, inliers, nf, vf);  // degenerate: nf, vf stay the trimmed fit's
      // A crease, not outliers: the points left out lie on a plane of their own at a large
      // angle to the kept one (the other face of a sharp edge). There the first-pass normal, the
      // bisector, is the better frame for the jets (the wedge is a height function in it), so
      // it stays. Spikes and bursts sit off the surface along its normal: a few scattered points
      // or a sheet roughly parallel to the kept plane.
      if (m - inliers >= std::size_t(params.crease_min_points)) {
        std::rotate(w.order.begin(), w.order.begin() + inliers, w.order.end());
        Eigen::Vector3d ne;
        double ve;
        const bool crease = pcaOf(w, m - inliers, ne, ve) && ve < params.crease_variation &&
                            std::abs(ne.dot(nf)) < params.crease_cos;
        if (crease) continue;
        std::rotate(w.order.begin(), w.order.begin() + (m - inliers), w.order.end());  // inliers first again
      }
      // On clean data, the same from the points' own first-pass normals: a spike takes its normal
      // from the surface around it, a point of another face keeps its face's. (Not on noisy
      // data: the members of a burst lean the same way as the planes they spoil.)
      if (sigma < params.clean_sigma * extent) {
        std::vector<double>& cosines = w.a;
        cosines.clear();
        for (std::size_t t = inliers; t < m; ++t) {
          const int j = w.id[w.order[t].second];
          if (first_valid[j]) cosines.push_back(std::abs(first.col(j).cast<double>().dot(nf)));
        }
        if (!cosines.empty() && rankOf(cosines, cosines.size() / 2) < params.crease_normal_cos) continue;
      }
      if (nf.dot(n0) < 0.0) nf = -nf;
      r.normals.col(i) = nf.cast<float>();
      r.surface_variation[i] = static_cast<float>(vf);
      ++refitted;
    }
  }
  return refitted;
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

// Orientation propagates over a minimum spanning forest of the neighbour graph with edge weight
// 1 - |n_i . n_j| (Hoppe et al.): across nearly parallel normals first, so a flip decision is
// never taken across a sharp edge when a smooth path exists; each point takes the sign of its
// tree parent. The forest comes from Boruvka rounds instead of Prim's heap: every round each
// component picks its lightest outgoing edge in parallel and the components merge along them.
// Edges are read from the kNN rows as they are (an edge i -> j with no mirror is seen from i
// only, which is enough: it is incident to both components), so no symmetrized graph is built.
// Ties are broken by the edge's position in the rows, a total order: the forest, hence the
// result, does not depend on the thread count.
class SpanningForest {
 public:
  // Points with usable[i] take part; if `merged` is given, the points marked in it start as one
  // component (the already oriented ones: the forest then grows from them, like Prim's from
  // many seeds, and never holds an edge between two of them).
  SpanningForest(const NeighborGraph& graph, const Eigen::Matrix3Xf& normals, const std::vector<char>& usable,
                 const std::vector<char>* merged, int threads)
      : g_(graph), normals_(normals), n_(graph.size()), threads_(threads) {
    comp_.assign(n_, -1);
    int first_merged = -1;
    for (int i = 0; i < n_; ++i) {
      if (!usable[i]) continue;
      if (merged && (*merged)[i]) {
        if (first_merged < 0) first_merged = i;
        comp_[i] = first_merged;
      } else {
        comp_[i] = i;
      }
    }
    for (int i = 0; i < n_; ++i)
      if (comp_[i] == i) roots_.push_back(i);
    for (int i = 0; i < n_; ++i)
      if (comp_[i] >= 0) active_.push_back(i);
    grow();
  }

  // Tree edges, each as (source, target) of its kNN row entry, in the order they were found.
  const std::vector<std::pair<int, int>>& edges() const { return edges_; }

 private:
  static constexpr std::uint64_t kNone = ~std::uint64_t(0);
  static constexpr int kEdgeBits = 34;  // weight bits above (a float in [0, 1] has < 2^30)

  std::uint64_t key(float w, std::int64_t o) const {
    std::uint32_t bits;
    std::memcpy(&bits, &w, sizeof bits);
    return (std::uint64_t(bits) << kEdgeBits) | std::uint64_t(o);
  }
  float weight(int i, int j) const {
    return std::max(0.0f, 1.0f - std::abs(normals_.col(i).dot(normals_.col(j))));
  }
  int source(std::int64_t o) const {
    return int(std::upper_bound(g_.offsets.begin(), g_.offsets.end(), o) - g_.offsets.begin()) - 1;
  }
  static void atomicMin(std::atomic<std::uint64_t>& a, std::uint64_t v) {
    std::uint64_t cur = a.load(std::memory_order_relaxed);
    while (v < cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
    }
  }

  void grow() {
    if (g_.numEdges() >= (std::int64_t(1) << kEdgeBits))
      throw std::invalid_argument("orientation: more than 2^34 graph edges");
    std::vector<std::atomic<std::uint64_t>> best(n_);
    std::vector<int> hook(n_, -1);
    src_.assign(n_, -1);
    std::vector<char> keep(active_.size());
    while (roots_.size() > 1 && !active_.empty()) {
      for (int c : roots_) best[c].store(kNone, std::memory_order_relaxed);
      keep.assign(active_.size(), 0);
      // Lightest outgoing edge per component. A point none of whose own edges leaves its
      // component is dropped for good (components only grow): any edge into it from outside
      // is in the row of a point that stays.
#pragma omp parallel for schedule(dynamic, 512) num_threads(threads_)
      for (std::int64_t a = 0; a < std::int64_t(active_.size()); ++a) {
        const int i = active_[a];
        const int ci = comp_[i];
        std::uint64_t mine = kNone;
        for (std::int64_t o = g_.offsets[i]; o < g_.offsets[i + 1]; ++o) {
          const int j = g_.indices[o];
          const int cj = comp_[j];
          if (cj < 0 || cj == ci) continue;
          const std::uint64_t k = key(weight(i, j), o);
          mine = std::min(mine, k);
          atomicMin(best[cj], k);
        }
        if (mine != kNone) {
          atomicMin(best[ci], mine);
          keep[a] = 1;
        }
      }
      // Merge along the chosen edges. Two components that chose each other chose the same edge
      // (the lightest between them): the smaller one stays the root and the edge is kept once.
#pragma omp parallel for schedule(static) num_threads(threads_)
      for (std::int64_t r = 0; r < std::int64_t(roots_.size()); ++r) {
        const int c = roots_[r];
        const std::uint64_t k = best[c].load(std::memory_order_relaxed);
        if (k == kNone) {
          hook[c] = c;
          continue;
        }
        const std::int64_t o = std::int64_t(k & ((std::uint64_t(1) << kEdgeBits) - 1));
        const int a = source(o), b = g_.indices[o];
        src_[c] = a;
        hook[c] = comp_[a] == c ? comp_[b] : comp_[a];
      }
      bool merged_any = false;
      for (int c : roots_) {
        const int d = hook[c];
        if (d == c) continue;
        if (hook[d] == c && c < d) continue;  // d hooks onto c and records the edge
        const std::int64_t o = std::int64_t(best[c].load(std::memory_order_relaxed) & ((std::uint64_t(1) << kEdgeBits) - 1));
        edges_.emplace_back(src_[c], g_.indices[o]);
        merged_any = true;
      }
      if (!merged_any) break;
      for (int c : roots_)
        if (hook[c] != c && hook[hook[c]] == c && c < hook[c]) hook[c] = c;
      // Pointer jumping to the new roots.
      for (bool changed = true; changed;) {
        changed = false;
        for (int c : roots_)
          if (hook[hook[c]] != hook[c]) {
            hook[c] = hook[hook[c]];
            changed = true;
          }
      }
#pragma omp parallel for schedule(static) num_threads(threads_)
      for (int i = 0; i < n_; ++i)
        if (comp_[i] >= 0) comp_[i] = hook[comp_[i]];
      std::vector<int> next_roots;
      for (int c : roots_)
        if (hook[c] == c) next_roots.push_back(c);
      roots_.swap(next_roots);
      std::size_t w = 0;
      for (std::size_t a = 0; a < active_.size(); ++a)
        if (keep[a]) active_[w++] = active_[a];
      active_.resize(w);
    }
  }

  const NeighborGraph& g_;
  const Eigen::Matrix3Xf& normals_;
  const int n_;
  const int threads_;
  std::vector<int> comp_;   // component representative per point, -1: not taking part
  std::vector<int> roots_;  // current representatives
  std::vector<int> active_; // points whose rows may still hold an outgoing edge
  std::vector<int> src_;    // per root: source point of its chosen edge
  std::vector<std::pair<int, int>> edges_;
};

// The forest as adjacency lists (CSR).
struct Tree {
  std::vector<int> start, next;
  Tree(int n, const std::vector<std::pair<int, int>>& edges) : start(n + 1, 0), next(2 * edges.size()) {
    for (const auto& [a, b] : edges) ++start[a + 1], ++start[b + 1];
    for (int i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (const auto& [a, b] : edges) next[fill[a]++] = b, next[fill[b]++] = a;
  }
};

// Breadth-first over the tree from `sources` (already oriented, marked in `done`): each reached
// point takes the sign of the point it is reached from. Reached points are appended to `reached`.
void orientAlongTree(const Tree& tree, std::vector<int>& queue, std::vector<char>& done, Eigen::Matrix3Xf& normals) {
  for (std::size_t h = 0; h < queue.size(); ++h) {
    const int v = queue[h];
    for (int t = tree.start[v]; t < tree.start[v + 1]; ++t) {
      const int u = tree.next[t];
      if (done[u]) continue;
      done[u] = 1;
      if (normals.col(u).dot(normals.col(v)) < 0.0f) normals.col(u) *= -1.0f;
      queue.push_back(u);
    }
  }
}

std::vector<char> hasNormal(const Eigen::Matrix3Xf& normals) {
  std::vector<char> u(normals.cols());
  for (int i = 0; i < normals.cols(); ++i) u[i] = normals.col(i).allFinite();
  return u;
}

// Points not marked `oriented` (and with a normal) take their sign by propagation from the
// oriented ones; those in components without an oriented point keep theirs.
void propagateFromOriented(const NeighborGraph& graph, const std::vector<char>& oriented, Eigen::Matrix3Xf& normals,
                           int threads) {
  const int n = graph.size();
  const std::vector<char> usable = hasNormal(normals);
  std::vector<char> seed(n);
  for (int i = 0; i < n; ++i) seed[i] = usable[i] && oriented[i];
  const Tree tree(n, SpanningForest(graph, normals, usable, &seed, threads).edges());
  std::vector<char> done(n, 0);
  std::vector<int> queue;
  for (int i = 0; i < n; ++i)
    if (seed[i]) {
      done[i] = 1;
      queue.push_back(i);
    }
  orientAlongTree(tree, queue, done, normals);
}

// The viewpoint rule of estimateNormals. Near the silhouette the line of sight grazes the
// surface and the sign of n . (v - p) is decided by the noise of the normal; there the
// orientation comes by propagation from confident points (line of sight within ~72 degrees of
// the normal) instead.
void orientTowardsViewpointOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Vector3f& viewpoint, Eigen::Matrix3Xf& normals, int threads) {
  constexpr float kConfidentCos = 0.3f;
  orientTowardsViewpoint(points, viewpoint, normals);
  std::vector<char> confident(points.cols(), 0);
  for (int i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3f to_eye = viewpoint - points.col(i);
    confident[i] = normals.col(i).dot(to_eye) >= kConfidentCos * to_eye.norm();
  }
  propagateFromOriented(graph, confident, normals, threads);
}

// The face rule of estimateNormals: points that no triangle touches (stray vertices of a
// soup) take their sign from the face-oriented points through the graph.
void orientByFacesOnGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                          const std::vector<std::array<int, 3>>& triangles, Eigen::Matrix3Xf& normals, int threads) {
  orientByFaces(points, triangles, normals);
  std::vector<char> in_face(points.cols(), 0);
  for (const auto& t : triangles)
    for (int v : t) in_face[v] = 1;
  propagateFromOriented(graph, in_face, normals, threads);
}

}  // namespace

void orientByPropagation(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, Eigen::Matrix3Xf& normals,
                         int threads) {
  const int n = graph.size();
  const std::vector<char> usable = hasNormal(normals);
  const Tree tree(n, SpanningForest(graph, normals, usable, nullptr, detail::resolveThreads(threads)).edges());
  std::vector<char> done(n, 0);
  std::vector<int> component;
  for (int seed = 0; seed < n; ++seed) {
    if (done[seed] || !usable[seed]) continue;
    component.assign(1, seed);
    done[seed] = 1;
    orientAlongTree(tree, component, done, normals);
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
  const int threads = detail::resolveThreads(params.threads);
  using O = NormalParams::Orientation;
  O mode = params.orientation;
  if (mode == O::Auto)
    mode = params.has_viewpoint ? O::Viewpoint : (triangles && !triangles->empty()) ? O::Faces : O::Mst;
  switch (mode) {
    case O::Viewpoint: orientTowardsViewpointOnGraph(points, graph, params.viewpoint, r.normals, threads); break;
    case O::Faces:
      if (triangles) orientByFacesOnGraph(points, graph, *triangles, r.normals, threads);
      break;
    case O::Mst: orientByPropagation(points, graph, r.normals, threads); break;
    case O::None:
    case O::Auto: break;
  }
  // After the orientation, which therefore reads the PCA normals as before: each re-fitted
  // normal takes the sign of the oriented PCA normal it replaces (it is within 90 degrees of it).
  refitOutlierPlanes(points, graph, r, params.robust, params.threads);
  return r;
}

}  // namespace crest
