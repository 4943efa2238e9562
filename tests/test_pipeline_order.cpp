// computeCurvature runs its stages on a Morton-sorted copy of the cloud (CurvatureParams::reorder)
// and scatters the results back. That must change the speed only: the same field as the run in
// input order, point for point, except where the order of exactly tied neighbour distances
// (which follows the point numbering) reaches the result, and 1 vs 2 threads bit-identical.
#include <crest/analytic_surface.h>
#include <crest/curvature.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <vector>

using namespace crest;

namespace {

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Points whose output differs in any bit of any field (and of the normal guesses, if asked).
int differingPoints(const CurvatureResult& a, const CurvatureResult& b, bool guesses = true) {
  const int n = a.field.size();
  int diff = 0;
  for (int i = 0; i < n; ++i) {
    bool same = a.field.quality[i] == b.field.quality[i] && (!guesses || a.normals.valid[i] == b.normals.valid[i]);
    for (int c = 0; c < 3 && same; ++c)
      same = sameBits(a.field.normal(c, i), b.field.normal(c, i)) && sameBits(a.field.t_max(c, i), b.field.t_max(c, i)) &&
             sameBits(a.field.t_min(c, i), b.field.t_min(c, i)) &&
             (!guesses || sameBits(a.normals.normals(c, i), b.normals.normals(c, i)));
    same = same && sameBits(a.field.k_max[i], b.field.k_max[i]) && sameBits(a.field.k_min[i], b.field.k_min[i]) &&
           sameBits(a.field.e_max[i], b.field.e_max[i]) && sameBits(a.field.e_min[i], b.field.e_min[i]) &&
           sameBits(a.field.residual[i], b.field.residual[i]) &&
           sameBits(a.field.sigma_k_max[i], b.field.sigma_k_max[i]) &&
           sameBits(a.field.sigma_k_min[i], b.field.sigma_k_min[i]);
    diff += !same;
  }
  return diff;
}

// Rows (in input numbering) that differ: same length, same indices and distances in order.
int differingRows(const NeighborGraph& a, const NeighborGraph& b) {
  int diff = 0;
  for (int i = 0; i < a.size(); ++i) {
    bool same = a.degree(i) == b.degree(i);
    for (int t = 0; t < a.degree(i) && same; ++t)
      same = a.begin(i)[t] == b.begin(i)[t] && sameBits(a.sqDistBegin(i)[t], b.sqDistBegin(i)[t]);
    diff += !same;
  }
  return diff;
}

// Do rows i of a and b differ only in the order of exactly tied distances? The distance
// sequences must match bit for bit and each run of equal distances hold the same indices, except
// a run that reaches the end of the row (the kNN cut fell inside a tie: either is a k nearest).
bool onlyTiesDiffer(const NeighborGraph& a, const NeighborGraph& b, int i) {
  if (a.degree(i) != b.degree(i)) return false;
  const int m = a.degree(i);
  for (int t = 0; t < m; ++t)
    if (!sameBits(a.sqDistBegin(i)[t], b.sqDistBegin(i)[t])) return false;
  for (int t0 = 0; t0 < m;) {
    int t1 = t0 + 1;
    while (t1 < m && a.sqDistBegin(i)[t1] == a.sqDistBegin(i)[t0]) ++t1;
    std::vector<int> x(a.begin(i) + t0, a.begin(i) + t1), y(b.begin(i) + t0, b.begin(i) + t1);
    std::sort(x.begin(), x.end());
    std::sort(y.begin(), y.end());
    if (t1 < m && x != y) return false;
    t0 = t1;
  }
  return true;
}

CurvatureResult run(const Eigen::Matrix3Xf& pts, bool reorder, int threads, bool keep_graph = true) {
  CurvatureParams p;
  p.reorder = reorder;
  p.threads = threads;
  p.keep_graph = keep_graph;
  CurvatureInput in;
  in.points = &pts;
  return computeCurvature(in, p);
}

}  // namespace

TEST(PipelineOrder, ReorderedRunMatchesTheInputOrderRun) {
  SampleParams sp;
  sp.count = 100000;
  sp.seed = 3;
  const SurfaceSamples s = sampleSurface(*makeSurface("ellipsoid"), sp);  // random order
  const CurvatureResult plain = run(s.points, false, 2);
  const CurvatureResult sorted2 = run(s.points, true, 2);
  const CurvatureResult sorted1 = run(s.points, true, 1);
  const int rows = differingRows(plain.graph, sorted2.graph);
  const int points = differingPoints(plain, sorted2);
  int tie_rows = 0;
  for (int i = 0; i < plain.graph.size(); ++i) tie_rows += onlyTiesDiffer(plain.graph, sorted2.graph, i);
  std::printf("100k ellipsoid, reordered vs input order: %d graph rows differ (%d of them only in tie order), "
              "%d points differ in any bit of any field\n",
              rows, tie_rows - (plain.graph.size() - rows), points);
  // Threads: bit-identical, graph included.
  EXPECT_EQ(differingPoints(sorted1, sorted2), 0);
  EXPECT_EQ(differingRows(sorted1.graph, sorted2.graph), 0);
  // Input order vs reordered: every row the same up to tie order (measured: 1 of 100k rows
  // differs, a tie), every field bit-identical (measured: 0 points differ; a tie could move a
  // point's fit by rounding, which the first assertion would then catch to be looked at).
  EXPECT_EQ(tie_rows, plain.graph.size());
  EXPECT_LE(rows, 10);
  EXPECT_EQ(points, 0);
  // The restored graph visits in Morton order, numbered as the input.
  ASSERT_EQ(sorted2.graph.visit_order.size(), 100000u);
  EXPECT_EQ(sorted2.graph.visit_order, mortonOrder(s.points));
  // keep_graph off (as crest curvature runs it): the same field bit for bit, reordered or not,
  // and neither graph nor normal guesses.
  for (bool reorder : {true, false}) {
    const CurvatureResult lean = run(s.points, reorder, 2, false);
    EXPECT_EQ(differingPoints(lean, sorted2, false), 0) << "reorder " << reorder;
    EXPECT_EQ(lean.graph.size(), 0);
    EXPECT_EQ(lean.normals.normals.cols(), 0);
  }
}

TEST(PipelineOrder, TrianglesAndFileNormalsFollowThePoints) {
  // A shuffled, jittered 60 x 60 height-field grid z = 0.1 sin(x) cos(y) whose triangles wind downwards
  // (-z): orientation by faces must give -z normals on every point, and file normals pointing
  // down must do the same, reordered or not, with identical fields.
  const int w = 60, m = w * w;
  std::vector<int> perm(m);
  for (int i = 0; i < m; ++i) perm[i] = int((std::int64_t(i) * 1237) % m);  // 1237 is prime to 3600
  Eigen::Matrix3Xf pts(3, m), down(3, m);
  for (int r = 0; r < w; ++r)
    for (int c = 0; c < w; ++c) {
      // Jittered (a fixed hash), so no two neighbour distances tie exactly as on a pure grid.
      const unsigned h = unsigned(r * 7919 + c * 104729) * 2654435761u;
      const float x = c * 0.05f + 0.01f * float(h % 1000) / 1000.0f, y = r * 0.05f + 0.01f * float(h / 1000 % 1000) / 1000.0f;
      pts.col(perm[r * w + c]) << x, y, 0.1f * std::sin(x) * std::cos(y);
      down.col(perm[r * w + c]) << 0, 0, -1;
    }
  std::vector<std::array<int, 3>> tris;
  for (int r = 0; r + 1 < w; ++r)
    for (int c = 0; c + 1 < w; ++c) {
      const int a = perm[r * w + c], b = perm[r * w + c + 1], d = perm[(r + 1) * w + c], e = perm[(r + 1) * w + c + 1];
      tris.push_back({a, d, b});  // clockwise seen from +z: normal -z
      tris.push_back({b, d, e});
    }
  for (int mode = 0; mode < 2; ++mode) {
    CurvatureResult res[2];
    for (int reorder = 0; reorder < 2; ++reorder) {
      CurvatureParams p;
      p.reorder = reorder == 1;
      CurvatureInput in;
      in.points = &pts;
      if (mode == 0) in.triangles = &tris;
      if (mode == 1) in.normals = &down;
      res[reorder] = computeCurvature(in, p);
      int down_count = 0;
      for (int i = 0; i < m; ++i) down_count += res[reorder].normals.normals(2, i) < 0.0f;
      EXPECT_EQ(down_count, m) << (mode == 0 ? "faces" : "file normals") << ", reorder " << reorder;
    }
    EXPECT_EQ(differingPoints(res[0], res[1]), 0) << (mode == 0 ? "faces" : "file normals");
  }
}
