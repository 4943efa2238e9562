// NeighborGraph against brute force. Ties (duplicates) make the chosen index set ambiguous,
// so kNN rows are compared by their sorted distances, and exactly where no tie exists, by index.
#include <crest/analytic_surface.h>
#include <crest/neighbor_graph.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <vector>

using namespace crest;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

double uniform01(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

Eigen::Matrix3Xf randomCloud(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Eigen::Matrix3Xf p(3, n);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) p(c, i) = float(uniform01(rng));
  return p;
}

// The same float arithmetic as FLANN's L2_Simple: (dx^2 + dy^2) + dz^2.
float sqDist(const Eigen::Matrix3Xf& p, int i, int j) {
  const float dx = p(0, i) - p(0, j), dy = p(1, i) - p(1, j), dz = p(2, i) - p(2, j);
  return dx * dx + dy * dy + dz * dz;
}

// Brute-force rows: (sq distance, index) of every other finite point, sorted.
std::vector<std::pair<float, int>> bruteRow(const Eigen::Matrix3Xf& p, int i) {
  std::vector<std::pair<float, int>> row;
  if (!p.col(i).allFinite()) return row;
  for (int j = 0; j < p.cols(); ++j)
    if (j != i && p.col(j).allFinite()) row.emplace_back(sqDist(p, i, j), j);
  std::sort(row.begin(), row.end());
  return row;
}

void expectValidCsr(const NeighborGraph& g, int n) {
  ASSERT_EQ(g.size(), n);
  ASSERT_EQ(g.offsets.front(), 0);
  ASSERT_EQ(std::int64_t(g.indices.size()), g.numEdges());
  ASSERT_EQ(g.indices.size(), g.sq_dists.size());
  for (int i = 0; i < n; ++i) {
    ASSERT_LE(g.offsets[i], g.offsets[i + 1]);
    for (std::int64_t o = g.offsets[i]; o < g.offsets[i + 1]; ++o) {
      ASSERT_GE(g.indices[o], 0);
      ASSERT_LT(g.indices[o], n);
      ASSERT_NE(g.indices[o], i) << "self in row " << i;
      if (o > g.offsets[i]) {
        ASSERT_LE(g.sq_dists[o - 1], g.sq_dists[o]) << "row " << i << " not sorted";
      }
    }
  }
}

void expectKnnMatchesBruteForce(const Eigen::Matrix3Xf& p, int k, const NeighborGraph& g) {
  expectValidCsr(g, int(p.cols()));
  for (int i = 0; i < p.cols(); ++i) {
    const auto row = bruteRow(p, i);
    const int want = std::min<int>(k, int(row.size()));
    ASSERT_EQ(g.degree(i), want) << "point " << i;
    for (int t = 0; t < want; ++t) {
      const int j = g.begin(i)[t];
      ASSERT_EQ(g.sqDistBegin(i)[t], row[t].first) << "point " << i << " rank " << t;
      ASSERT_EQ(g.sqDistBegin(i)[t], sqDist(p, i, j)) << "stored distance is not that of the index";
      ASSERT_TRUE(p.col(j).allFinite());
      // Without a tie at this distance the index is determined.
      const bool tie = (t > 0 && row[t - 1].first == row[t].first) ||
                       (t + 1 < int(row.size()) && row[t + 1].first == row[t].first);
      if (!tie) {
        ASSERT_EQ(j, row[t].second) << "point " << i << " rank " << t;
      }
    }
    std::set<int> uniq(g.begin(i), g.end(i));
    ASSERT_EQ(int(uniq.size()), g.degree(i)) << "repeated neighbour in row " << i;
  }
}

}  // namespace

TEST(NeighborGraph, KnnMatchesBruteForceOnRandomClouds) {
  for (std::uint64_t seed : {1, 2, 3}) {
    const Eigen::Matrix3Xf p = randomCloud(1500, seed);
    for (int k : {1, 6, 20}) expectKnnMatchesBruteForce(p, k, buildNeighborGraph(p, NeighborhoodParams::knn(k)));
  }
}

TEST(NeighborGraph, KnnWithNaNPointsAndExactDuplicates) {
  Eigen::Matrix3Xf p = randomCloud(800, 11);
  std::mt19937_64 rng(5);
  for (int t = 0; t < 40; ++t) p.col(int(uniform01(rng) * 800)).setConstant(kNaN);
  p(1, 17) = std::numeric_limits<float>::infinity();
  for (int t = 0; t < 100; ++t) {  // duplicates, some of them several times
    const int a = int(uniform01(rng) * 800), b = int(uniform01(rng) * 800);
    if (p.col(a).allFinite()) p.col(b) = p.col(a);
  }
  // A cluster of 30 identical points: more duplicates than k + 1, so FLANN may not return self.
  for (int t = 0; t < 30; ++t) p.col(700 + t) = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  for (int k : {4, 12}) {
    const NeighborGraph g = buildNeighborGraph(p, NeighborhoodParams::knn(k));
    expectKnnMatchesBruteForce(p, k, g);
    for (int i = 0; i < p.cols(); ++i)
      if (!p.col(i).allFinite()) {
        EXPECT_EQ(g.degree(i), 0);
      }
    for (int t = 0; t < 30; ++t)
      for (const int* j = g.begin(700 + t); j != g.end(700 + t); ++j) EXPECT_EQ(g.sqDistBegin(700 + t)[j - g.begin(700 + t)], 0.0f);
  }
}

TEST(NeighborGraph, PrefixOfAWiderKnnGraphIsTheKnnGraph) {
  // computeCurvature searches jet_neighbors (26) nearest once and cuts its k graph from that.
  Eigen::Matrix3Xf p = randomCloud(1200, 21);
  p.col(3).setConstant(kNaN);
  const NeighborGraph wide = buildNeighborGraph(p, NeighborhoodParams::knn(26));
  for (int k : {1, 20, 26, 40}) {
    const NeighborGraph g = wide.prefix(k);
    expectKnnMatchesBruteForce(p, std::min(k, 26), g);
    for (int i = 0; i < p.cols(); ++i) {
      ASSERT_EQ(g.degree(i), std::min(k, wide.degree(i)));
      for (int t = 0; t < g.degree(i); ++t) ASSERT_EQ(g.begin(i)[t], wide.begin(i)[t]);
    }
  }
  EXPECT_EQ(wide.prefix(0).numEdges(), 0);
  EXPECT_EQ(wide.prefix(20).degree(3), 0);  // the NaN point
  // The same two graphs from one search, on 1 and 2 threads.
  for (int threads : {1, 2}) {
    const NestedKnnGraphs both = buildNestedKnnGraphs(p, 20, 26, threads);
    const NeighborGraph cut = wide.prefix(20);
    EXPECT_EQ(both.wide.offsets, wide.offsets);
    EXPECT_EQ(both.wide.indices, wide.indices);
    EXPECT_EQ(both.wide.sq_dists, wide.sq_dists);
    EXPECT_EQ(both.narrow.offsets, cut.offsets);
    EXPECT_EQ(both.narrow.indices, cut.indices);
    EXPECT_EQ(both.narrow.sq_dists, cut.sq_dists);
    EXPECT_EQ(both.narrow.visit_order, wide.visit_order);
  }
}

TEST(NeighborGraph, FewerPointsThanKAndDegenerateClouds) {
  const Eigen::Matrix3Xf p = randomCloud(7, 4);
  const NeighborGraph g = buildNeighborGraph(p, NeighborhoodParams::knn(20));
  expectKnnMatchesBruteForce(p, 20, g);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(g.degree(i), 6);

  // All points identical: every neighbour at distance 0, spacing 0 (not NaN, no crash).
  const Eigen::Matrix3Xf same = Eigen::Matrix3Xf::Constant(3, 50, 2.0f);
  const NeighborGraph gs = buildNeighborGraph(same, NeighborhoodParams::knn(10));
  expectValidCsr(gs, 50);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(gs.degree(i), 10);
  EXPECT_EQ(gs.meanSpacing(), 0.0);

  // One finite point, empty cloud, all NaN.
  Eigen::Matrix3Xf one = Eigen::Matrix3Xf::Constant(3, 5, kNaN);
  one.col(2).setZero();
  const NeighborGraph g1 = buildNeighborGraph(one, NeighborhoodParams::knn(3));
  expectValidCsr(g1, 5);
  EXPECT_EQ(g1.numEdges(), 0);
  EXPECT_EQ(buildNeighborGraph(Eigen::Matrix3Xf(3, 0)).size(), 0);
  EXPECT_EQ(buildNeighborGraph(Eigen::Matrix3Xf::Constant(3, 9, kNaN)).numEdges(), 0);

  // Collinear points are fine for the graph.
  Eigen::Matrix3Xf line(3, 30);
  for (int i = 0; i < 30; ++i) line.col(i) = Eigen::Vector3f(0.1f * i, 0, 0);
  expectKnnMatchesBruteForce(line, 4, buildNeighborGraph(line, NeighborhoodParams::knn(4)));

  EXPECT_THROW(buildNeighborGraph(p, NeighborhoodParams::knn(0)), std::invalid_argument);
  EXPECT_THROW(buildNeighborGraph(p, NeighborhoodParams::radiusSearch(-1)), std::invalid_argument);
}

TEST(NeighborGraph, RadiusMatchesBruteForce) {
  Eigen::Matrix3Xf p = randomCloud(1200, 21);
  for (int t = 0; t < 20; ++t) p.col(3 * t).setConstant(kNaN);
  p.col(1000) = p.col(1001);
  const float r = 0.09f;
  const float r2 = r * r;
  for (int max_k : {0, 5}) {
    const NeighborGraph g = buildNeighborGraph(p, NeighborhoodParams::radiusSearch(r, max_k));
    expectValidCsr(g, int(p.cols()));
    for (int i = 0; i < p.cols(); ++i) {
      auto row = bruteRow(p, i);
      // FLANN keeps d^2 < r^2; points within float rounding of the sphere may go either way.
      const auto in = std::count_if(row.begin(), row.end(), [&](const auto& e) { return e.first < r2 * (1 - 1e-5f); });
      const auto maybe = std::count_if(row.begin(), row.end(), [&](const auto& e) { return e.first < r2 * (1 + 1e-5f); });
      const long cap = max_k > 0 ? max_k : std::numeric_limits<long>::max();
      ASSERT_GE(g.degree(i), std::min<long>(in, cap)) << "point " << i;
      ASSERT_LE(g.degree(i), std::min<long>(maybe, cap)) << "point " << i;
      for (int t = 0; t < g.degree(i); ++t) {
        ASSERT_EQ(g.sqDistBegin(i)[t], row[t].first) << "point " << i << " rank " << t;
        ASSERT_EQ(g.sqDistBegin(i)[t], sqDist(p, i, g.begin(i)[t]));
      }
    }
  }
}

TEST(NeighborGraph, ResultDoesNotDependOnThreadCount) {
  // A sampled surface in random order, plus NaNs and duplicates: the hard cases for ordering.
  SampleParams sp;
  sp.count = 20000;
  Eigen::Matrix3Xf p = sampleSurface(*makeTorus(), sp).points;
  for (int i = 0; i < 200; ++i) p.col(97 * i) = p.col(97 * i + 1);
  for (int i = 0; i < 50; ++i) p.col(311 * i + 5).setConstant(kNaN);
  for (const NeighborhoodParams& np : {NeighborhoodParams::knn(16), NeighborhoodParams::radiusSearch(0.05f, 24)}) {
    const NeighborGraph a = buildNeighborGraph(p, np, 1), b = buildNeighborGraph(p, np, 2);
    EXPECT_EQ(a.offsets, b.offsets);
    EXPECT_EQ(a.indices, b.indices);
    EXPECT_EQ(a.sq_dists, b.sq_dists);
  }
}

TEST(NeighborGraph, SymmetrizedIsSymmetricSortedAndASuperset) {
  Eigen::Matrix3Xf p = randomCloud(3000, 8);
  p.col(10) = p.col(11);
  p.col(20).setConstant(kNaN);
  const NeighborGraph g = buildNeighborGraph(p, NeighborhoodParams::knn(8));
  const NeighborGraph s = g.symmetrized();
  expectValidCsr(s, int(p.cols()));
  std::vector<std::set<int>> rows(p.cols());
  for (int i = 0; i < p.cols(); ++i) {
    rows[i] = std::set<int>(s.begin(i), s.end(i));
    ASSERT_EQ(int(rows[i].size()), s.degree(i)) << "repeated neighbour in row " << i;
  }
  std::int64_t extra = 0;
  for (int i = 0; i < p.cols(); ++i) {
    for (const int* j = g.begin(i); j != g.end(i); ++j) ASSERT_TRUE(rows[i].count(*j)) << "not a superset";
    for (int t = 0; t < s.degree(i); ++t) {
      const int j = s.begin(i)[t];
      ASSERT_TRUE(rows[j].count(i)) << "not symmetric: " << i << " -> " << j;
      ASSERT_EQ(s.sqDistBegin(i)[t], sqDist(p, i, j));
    }
    extra += s.degree(i) - g.degree(i);
  }
  EXPECT_GT(extra, 0);  // kNN is not symmetric on a random cloud
  EXPECT_EQ(s.degree(20), 0);
}

TEST(NeighborGraph, MeanSpacingAndNeighborhoodRadius) {
  // A regular grid of pitch h: nearest neighbour at h for every point.
  const float h = 0.25f;
  Eigen::Matrix3Xf p(3, 100);
  for (int i = 0; i < 100; ++i) p.col(i) = Eigen::Vector3f(h * (i % 10), h * (i / 10), 0);
  Eigen::Matrix3Xf doubled(3, 200);
  doubled << p, p;  // exact duplicates must not pull the spacing to 0
  const NeighborGraph g = buildNeighborGraph(doubled, NeighborhoodParams::knn(6));
  EXPECT_NEAR(g.meanSpacing(), h, 1e-6);
  const auto r = g.neighborhoodRadius();
  for (int i = 0; i < 200; ++i) EXPECT_FLOAT_EQ(r[i], std::sqrt(g.sqDistBegin(i)[g.degree(i) - 1]));
}

TEST(NeighborGraph, MortonOrderIsAPermutationWithNaNsLast) {
  Eigen::Matrix3Xf p = randomCloud(500, 9);
  p.col(3).setConstant(kNaN);
  p.col(400).setConstant(kNaN);
  const std::vector<int> order = mortonOrder(p);
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 500; ++i) ASSERT_EQ(sorted[i], i);
  EXPECT_FALSE(p.col(order[497]).hasNaN());
  EXPECT_TRUE(p.col(order[498]).hasNaN() && p.col(order[499]).hasNaN());
  // Consecutive points along the curve are close on average (locality), unlike input order.
  double along = 0, input = 0;
  for (int i = 1; i < 498; ++i) {
    along += (p.col(order[i]) - p.col(order[i - 1])).norm();
    if (p.col(i).allFinite() && p.col(i - 1).allFinite()) input += (p.col(i) - p.col(i - 1)).norm();
  }
  EXPECT_LT(along, 0.35 * input);
}

namespace {

// A 48 x 36 depth image of two fronto-parallel planes, z = 2 on the left and z = 3 on the right
// of column 24 (a depth step), pinhole with focal length 100 px; NaN holes, including pixels
// whose only finite 4-neighbours lie across the step (sensors leave NaN fringes at edges).
struct DepthImage {
  int w = 48, h = 36;
  Eigen::Matrix3Xf points;
  std::vector<int> side;  // 0 left plane, 1 right plane, -1 NaN
};

DepthImage makeDepthImage() {
  DepthImage d;
  d.points.resize(3, d.w * d.h);
  d.side.assign(d.w * d.h, 0);
  std::mt19937_64 rng(13);
  for (int r = 0; r < d.h; ++r)
    for (int c = 0; c < d.w; ++c) {
      const int i = r * d.w + c;
      const float z = c < 24 ? 2.0f : 3.0f;
      d.points.col(i) = Eigen::Vector3f((c - 24) * z / 100.0f, (r - 18) * z / 100.0f, z);
      d.side[i] = c < 24 ? 0 : 1;
      if (uniform01(rng) < 0.08) {
        d.points.col(i).setConstant(kNaN);
        d.side[i] = -1;
      }
    }
  // Pixel (10, 23) keeps only its right neighbour (10, 24), across the step, among its 4
  // neighbours; (20, 24) keeps only its left one, (20, 23).
  auto hole = [&](int r, int c) {
    d.points.col(r * d.w + c).setConstant(kNaN);
    d.side[r * d.w + c] = -1;
  };
  for (auto rc : {std::pair{9, 23}, {11, 23}, {10, 22}, {19, 24}, {21, 24}, {20, 25}}) hole(rc.first, rc.second);
  for (auto rc : {std::pair{10, 23}, {10, 24}, {20, 23}, {20, 24}}) {
    const int i = rc.first * d.w + rc.second;
    const float z = rc.second < 24 ? 2.0f : 3.0f;
    d.points.col(i) = Eigen::Vector3f((rc.second - 24) * z / 100.0f, (rc.first - 18) * z / 100.0f, z);
    d.side[i] = rc.second < 24 ? 0 : 1;
  }
  return d;
}

}  // namespace

TEST(OrganizedNeighborGraph, NoEdgesAcrossADepthStepOrToNaNPixels) {
  const DepthImage d = makeDepthImage();
  for (int k : {0, 8}) {
    const OrganizedNeighborParams op;  // 5 x 5 window, depth_jump 4
    const NeighborGraph g = buildOrganizedNeighborGraph(d.points, d.w, d.h, op, k);
    expectValidCsr(g, d.w * d.h);
    int connected = 0, finite = 0;
    for (int i = 0; i < d.w * d.h; ++i) {
      if (d.side[i] < 0) {
        EXPECT_EQ(g.degree(i), 0);
        continue;
      }
      ++finite;
      if (k > 0) {
        EXPECT_LE(g.degree(i), k);
      }
      for (int t = 0; t < g.degree(i); ++t) {
        const int j = g.begin(i)[t];
        EXPECT_GE(d.side[j], 0) << "edge to a NaN pixel";
        EXPECT_EQ(d.side[j], d.side[i]) << "edge across the depth step: " << i << " -> " << j;
        EXPECT_LE(std::abs(j / d.w - i / d.w), op.window);
        EXPECT_LE(std::abs(j % d.w - i % d.w), op.window);
        EXPECT_EQ(g.sqDistBegin(i)[t], (d.points.col(j) - d.points.col(i)).squaredNorm());
      }
      connected += g.degree(i) > 0;
    }
    // Same-plane neighbours are kept: with k = 0, every finite same-side pixel of the window.
    EXPECT_EQ(connected, finite);
    if (k == 0)
      for (int i = 0; i < d.w * d.h; ++i) {
        if (d.side[i] < 0) continue;
        int expected = 0;
        const int r = i / d.w, c = i % d.w;
        for (int rr = std::max(0, r - 2); rr <= std::min(d.h - 1, r + 2); ++rr)
          for (int cc = std::max(0, c - 2); cc <= std::min(d.w - 1, c + 2); ++cc) {
            const int j = rr * d.w + cc;
            expected += j != i && d.side[j] == d.side[i];
          }
        EXPECT_EQ(g.degree(i), expected) << "pixel " << r << "," << c;
      }
  }
  EXPECT_THROW(buildOrganizedNeighborGraph(d.points, d.w + 1, d.h), std::invalid_argument);
}

TEST(OrganizedNeighborGraph, SlantedPlaneKeepsTheWholeWindow) {
  // A plane tilted by 60 degrees stretches the pixel pitch 2x along x: far below depth_jump = 4,
  // so no edge of the 5 x 5 window may be cut.
  const int w = 40, h = 30;
  const Eigen::Vector3f n(std::sin(1.0472f), 0, std::cos(1.0472f));
  Eigen::Matrix3Xf p(3, w * h);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const Eigen::Vector3f ray((c - w / 2) / 200.0f, (r - h / 2) / 200.0f, 1);
      p.col(r * w + c) = ray * (2.0f / n.dot(ray));
    }
  const NeighborGraph g = buildOrganizedNeighborGraph(p, w, h);
  for (int i = 0; i < w * h; ++i) {
    const int r = i / w, c = i % w;
    const int rows = std::min(h - 1, r + 2) - std::max(0, r - 2) + 1, cols = std::min(w - 1, c + 2) - std::max(0, c - 2) + 1;
    ASSERT_EQ(g.degree(i), rows * cols - 1) << "pixel " << r << "," << c;
  }
}
