// Crest points and lines on EXACT fields: the zero-crossing logic on fine parameter grids of
// an ellipsoid and a Gaussian-ridge height field, against their analytic crest lines.
#include <crest/crest_lines.h>

#include "detail/crest_points.h"
#include "support/crest_exact_fields.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace {

using crest::CrestLineParams;
using crest::CrestType;

crest::detail::CrestEnd end(Eigen::Vector3f x, Eigen::Vector3f t, float k, float ko, float e) {
  crest::detail::CrestEnd c;
  c.x = x;
  c.t = t;
  c.k = k;
  c.k_other = ko;
  c.e = e;
  return c;
}

TEST(CrestCrossing, RidgeMaximumAndAlignment) {
  const Eigen::Vector3f tx = Eigen::Vector3f::UnitX();
  // k rises towards +x then falls: e_p > 0 at x = 0, e_q < 0 at x = 1: zero at x = 0.25.
  auto p = end({0, 0, 0}, tx, 2.0f, 0.5f, 1.0f);
  auto q = end({1, 0, 0}, tx, 2.0f, 0.5f, -3.0f);
  EXPECT_FLOAT_EQ(crest::detail::crestCrossing(p, q, true, 1.0f, 0.2f), 0.25f);
  // The same crossing seen with q's direction flipped (so its e flipped too).
  auto qf = end({1, 0, 0}, -tx, 2.0f, 0.5f, 3.0f);
  EXPECT_FLOAT_EQ(crest::detail::crestCrossing(p, qf, true, 1.0f, 0.2f), 0.25f);
  // A minimum of k (e from - to +) is not a ridge, but with negative k it is a valley.
  auto pm = end({0, 0, 0}, tx, 2.0f, 0.5f, -1.0f), qm = end({1, 0, 0}, tx, 2.0f, 0.5f, 3.0f);
  EXPECT_LT(crest::detail::crestCrossing(pm, qm, true, 1.0f, 0.2f), 0.0f);
  auto pv = end({0, 0, 0}, tx, -2.0f, 0.5f, -1.0f), qv = end({1, 0, 0}, tx, -2.0f, 0.5f, 3.0f);
  EXPECT_FLOAT_EQ(crest::detail::crestCrossing(pv, qv, false, 1.0f, 0.2f), 0.25f);
  // Curvature condition: the other curvature dominates at one end.
  auto qd = end({1, 0, 0}, tx, 2.0f, -2.5f, -3.0f);
  EXPECT_LT(crest::detail::crestCrossing(p, qd, true, 1.0f, 0.2f), 0.0f);
  // Edge nearly orthogonal to t.
  auto qo = end({0.05f, 1, 0}, tx, 2.0f, 0.5f, -3.0f);
  EXPECT_LT(crest::detail::crestCrossing(p, qo, true, 1.0f, 0.2f), 0.0f);
}

struct GridCase {
  Eigen::Matrix3Xf pts;
  crest::NeighborGraph graph;
  crest::CurvatureField field;
};

GridCase ellipsoidCase(int rows, int cols, float scale = 1.0f) {
  GridCase g;
  g.pts = crest_test::ellipsoidGrid(1.5 * scale, 1.0 * scale, 0.6 * scale, rows, cols);
  g.graph = crest_test::gridGraph(g.pts, rows, cols, true);
  g.field = crest_test::exactField(crest_test::ellipsoid(1.5 * scale, 1.0 * scale, 0.6 * scale), g.pts);
  return g;
}

// Ellipsoid (1.5, 1, 0.6): the only crest line is the rim z = 0 (a ridge along t_min).
TEST(CrestPointsExact, EllipsoidRidgeIsTheRim) {
  const GridCase g = ellipsoidCase(240, 480);
  const crest::CrestPoints cp = crest::findCrestPoints(g.pts, g.graph, g.field);
  int ridge = 0, valley = 0, on_rim = 0;
  double max_z_rim = 0.0;
  std::vector<int> bins(72, 0);
  for (int i = 0; i < cp.size(); ++i) {
    const Eigen::Vector3f x = cp.position.col(i);
    if (cp.type[i] == CrestType::Valley) {
      ++valley;
      continue;
    }
    ++ridge;
    if (std::abs(x.z()) < 0.01f) {
      ++on_rim;
      max_z_rim = std::max(max_z_rim, double(std::abs(x.z())));
      const double ph = std::atan2(x.y() / 1.0, x.x() / 1.5);
      bins[std::min(71, int((ph + M_PI) / (2 * M_PI) * 72))]++;
    }
  }
  std::printf("ellipsoid exact: crossings %d, crest points %d (ridge %d valley %d), on rim %d, max |z| %.2e\n",
              cp.crossings, cp.size(), ridge, valley, on_rim, max_z_rim);
  EXPECT_EQ(valley, 0);
  EXPECT_GE(on_rim, 0.95 * ridge);
  for (int b = 0; b < 72; ++b) EXPECT_GT(bins[b], 0) << "rim bin " << b << " has no crest point";
}

void printLines(const char* name, const crest::CrestLines& cl) {
  const auto& r = cl.report;
  std::printf("%s: crest points %d, lines %d -> %d, length %.3f -> %.3f, knee T %.3f, median |k| %.3f\n", name,
              r.crest_points, r.lines_before, r.lines_after, r.length_before, r.length_after, r.saliency_threshold,
              r.saliency_curvature_scale);
  for (int i = 0; i < cl.size() && i < 12; ++i) {
    const auto& l = cl.lines[i];
    std::printf("  line %d %s closed %d verts %zu length %.3f T1 %.4g T2 %.4g int|k| %.4g S %.3f\n", i,
                crest::toString(l.type), int(l.closed), l.vertices.size(), l.length, l.T1, l.T2, l.integral_k,
                l.saliency);
  }
}

TEST(CrestLinesExact, EllipsoidAutoKeepsOneClosedRim) {
  const GridCase g = ellipsoidCase(240, 480);
  const crest::CrestLines cl = crest::extractCrestLines(g.pts, g.graph, g.field);
  printLines("ellipsoid exact auto", cl);
  ASSERT_EQ(cl.size(), 1);
  const crest::CrestLine& l = cl.lines[0];
  EXPECT_EQ(l.type, CrestType::Ridge);
  EXPECT_TRUE(l.closed);
  // Perimeter of the ellipse (1.5, 1), Ramanujan: pi (3(a+b) - sqrt((3a+b)(a+3b))).
  const double perim = M_PI * (3 * 2.5 - std::sqrt((4.5 + 1) * (1.5 + 3)));
  EXPECT_NEAR(l.length, perim, 0.01 * perim);
  for (int v = 0; v < cl.vertices.cols(); ++v) EXPECT_LT(std::abs(cl.vertices(2, v)), 1e-3f);
}

TEST(CrestLinesExact, StrengthsAreScaleIndependent) {
  const GridCase g1 = ellipsoidCase(120, 240, 1.0f);
  const GridCase g10 = ellipsoidCase(120, 240, 10.0f);
  CrestLineParams prm;
  prm.threshold_mode = crest::CrestThresholdMode::None;
  const crest::CrestLines a = crest::extractCrestLines(g1.pts, g1.graph, g1.field, prm);
  const crest::CrestLines b = crest::extractCrestLines(g10.pts, g10.graph, g10.field, prm);
  printLines("ellipsoid x1", a);
  printLines("ellipsoid x10", b);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 1);
  for (int i = 0; i < a.size(); ++i) {
    const auto &la = a.lines[i], &lb = b.lines[i];
    EXPECT_NEAR(lb.length, 10.0 * la.length, 1e-4 * lb.length);
    EXPECT_NEAR(lb.T1, la.T1, 1e-3 * la.T1);
    EXPECT_NEAR(lb.T2, la.T2, 1e-3 * la.T2);
    EXPECT_NEAR(lb.integral_k, la.integral_k, 1e-3 * la.integral_k);
    EXPECT_NEAR(lb.saliency, la.saliency, 1e-3 * la.saliency);
  }
}

TEST(CrestLinesExact, ThreadCountDoesNotChangeTheResult) {
  const GridCase g = ellipsoidCase(120, 240);
  CrestLineParams p1, p2;
  p1.threads = 1;
  p2.threads = 2;
  p1.threshold_mode = p2.threshold_mode = crest::CrestThresholdMode::None;
  const crest::CrestLines a = crest::extractCrestLines(g.pts, g.graph, g.field, p1);
  const crest::CrestLines b = crest::extractCrestLines(g.pts, g.graph, g.field, p2);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.vertices.cols(), b.vertices.cols());
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all());
  EXPECT_TRUE((a.saliency.array() == b.saliency.array()).all());
  for (int i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.lines[i].vertices, b.lines[i].vertices);
    EXPECT_EQ(a.lines[i].T1, b.lines[i].T1);
  }
}

// z = A exp(-x^2 / (2 w^2)): ridge at x = 0; valleys where the (negative) curvature across,
// kappa(x) = -f'' / (1 + f'^2)^1.5, is minimal: found here by bisection on kappa'.
double gaussianValleyX(double A, double w) {
  auto kappa = [&](double x) {
    const double f = A * std::exp(-x * x / (2 * w * w));
    const double f1 = -x / (w * w) * f, f2 = (x * x / (w * w) - 1) / (w * w) * f;
    return -f2 / std::pow(1 + f1 * f1, 1.5);
  };
  auto dk = [&](double x) { return (kappa(x + 1e-6) - kappa(x - 1e-6)) / 2e-6; };
  double lo = w * 1.05, hi = 4 * w;  // kappa < 0 beyond the inflection x = w, minimal near sqrt(3) w
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (dk(lo) * dk(mid) <= 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(CrestPointsExact, GaussianRidgeAndItsTwoValleys) {
  const double A = 0.5, w = 0.5, L = 2.0;
  const int n = 301;
  const auto surf = crest_test::gaussianRidge(A, w);
  const Eigen::Matrix3Xf pts = crest_test::heightGrid(surf, L, n);
  const crest::NeighborGraph graph = crest_test::gridGraph(pts, n, n, false);
  const crest::CurvatureField field = crest_test::exactField(surf, pts);
  const crest::CrestPoints cp = crest::findCrestPoints(pts, graph, field);
  const double xv = gaussianValleyX(A, w);
  int ridge = 0, valley = 0;
  double err_r = 0, err_v = 0;
  for (int i = 0; i < cp.size(); ++i) {
    const double x = cp.position(0, i);
    if (cp.type[i] == CrestType::Ridge) {
      ++ridge;
      err_r = std::max(err_r, std::abs(x));
    } else {
      ++valley;
      err_v = std::max(err_v, std::abs(std::abs(x) - xv));
    }
  }
  const double h = 2 * L / (n - 1);
  std::printf("gaussian ridge exact: ridge %d (max |x| %.2e), valley %d (x_v %.4f, max err %.2e), h %.3f\n", ridge,
              err_r, valley, xv, err_v, h);
  EXPECT_GT(ridge, n / 2);
  EXPECT_GT(valley, n);
  EXPECT_LT(err_r, 1e-4);
  EXPECT_LT(err_v, 0.05 * h);  // linear interpolation of a smooth zero: O(h^2)

  const crest::CrestLines cl = crest::extractCrestLines(pts, graph, field);
  printLines("gaussian ridge auto", cl);
  int rl = 0, vl = 0;
  for (const auto& l : cl.lines) {
    EXPECT_GT(l.length, 0.9 * 2 * L);
    (l.type == CrestType::Ridge ? rl : vl)++;
  }
  EXPECT_EQ(rl, 1);
  EXPECT_EQ(vl, 2);
}

}  // namespace
