// Crest points and lines on EXACT fields: the zero-crossing logic on fine parameter grids of
// an ellipsoid and a Gaussian-ridge height field, against their analytic crest lines.
#include <crest/crest_lines.h>

#include "detail/crest_points.h"
#include "support/crest_exact_fields.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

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

namespace {

// ---------------------------------------------------------------------------------------------
// Regional re-extraction (issue 5, item 4) on exact fields.
//
// z = A1 g(x - x1) + A2 g(x - x2), g(s) = exp(-s^2 / (2 w^2)): two straight Gaussian ridges along
// y, a strong one (A1) and a weak one (A2). Cross-section curvature kappa(x) = -f'' / (1 + f'^2)^1.5;
// k_max = max(kappa, 0), k_min = min(kappa, 0). The ridges sit at the maxima of kappa (found by
// bisection on kappa', within 1e-12 of x1, x2 here since the tails barely overlap).
struct TwoRidges {
  double A1, x1, A2, x2, w;
  double f(double x) const { return A1 * g(x - x1) + A2 * g(x - x2); }
  double g(double s) const { return std::exp(-s * s / (2 * w * w)); }
  double f1(double x) const { return A1 * (-(x - x1) / (w * w)) * g(x - x1) + A2 * (-(x - x2) / (w * w)) * g(x - x2); }
  double f2(double x) const {
    auto d2 = [&](double s) { return (s * s / (w * w) - 1.0) / (w * w) * g(s); };
    return A1 * d2(x - x1) + A2 * d2(x - x2);
  }
  double kappa(double x) const { return -f2(x) / std::pow(1 + f1(x) * f1(x), 1.5); }
  crest_test::Implicit implicit() const {
    crest_test::Implicit s;
    const TwoRidges r = *this;
    s.F = [r](const Eigen::Vector3d& p) { return p.z() - r.f(p.x()); };
    s.grad = [r](const Eigen::Vector3d& p) { return Eigen::Vector3d(-r.f1(p.x()), 0.0, 1.0); };
    s.hess = [r](const Eigen::Vector3d& p) {
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      H(0, 0) = -r.f2(p.x());
      return H;
    };
    return s;
  }
  /// Extremum of kappa in [lo, hi] (a single sign change of kappa' there).
  double extremum(double lo, double hi) const {
    auto dk = [&](double x) { return (kappa(x + 1e-6) - kappa(x - 1e-6)) / 2e-6; };
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (dk(lo) * dk(mid) <= 0 ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  }
};

struct RidgeCase {
  TwoRidges r{0.5, -0.79, 0.008, 0.81, 0.25};
  double L = 2.0;
  int n = 201;
  Eigen::Matrix3Xf pts;
  crest::NeighborGraph graph;
  crest::CurvatureField field;
  RidgeCase() {
    const crest_test::Implicit s = r.implicit();
    pts = crest_test::heightGrid(s, L, n);
    graph = crest_test::gridGraph(pts, n, n, false);
    field = crest_test::exactField(s, pts);
  }
};

const RidgeCase& ridgeCase() {
  static const RidgeCase c;
  return c;
}

// Output vertex positions of a result, for set comparisons.
std::vector<std::array<float, 3>> vertexSet(const crest::CrestLines& cl) {
  std::vector<std::array<float, 3>> v;
  for (int i = 0; i < cl.vertices.cols(); ++i) v.push_back({cl.vertices(0, i), cl.vertices(1, i), cl.vertices(2, i)});
  std::sort(v.begin(), v.end());
  return v;
}

// Each line as its vertex positions in order, sorted: equal sets mean equal lines.
std::vector<std::vector<std::array<float, 3>>> lineSet(const crest::CrestLines& cl) {
  std::vector<std::vector<std::array<float, 3>>> out;
  for (const auto& l : cl.lines) {
    out.emplace_back();
    for (const int v : l.vertices) out.back().push_back({cl.vertices(0, v), cl.vertices(1, v), cl.vertices(2, v)});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Fraction of the straight crest line x = x0, z = z0, |y| <= y_max (sampled every `step`) within
// `tol` of a vertex or segment point of `cl`.
double lineRecall(const crest::CrestLines& cl, double x0, double z0, double y_max, double tol) {
  std::vector<Eigen::Vector3f> res;
  for (const auto& l : cl.lines)
    for (std::size_t i = 0; i + 1 < l.vertices.size(); ++i) {
      const Eigen::Vector3f a = cl.vertices.col(l.vertices[i]), b = cl.vertices.col(l.vertices[i + 1]);
      for (int k = 0; k <= 8; ++k) res.push_back(a + (b - a) * (k / 8.0f));
    }
  int n = 0, hit = 0;
  for (double y = -y_max; y <= y_max; y += tol / 4, ++n) {
    const Eigen::Vector3f q{float(x0), float(y), float(z0)};
    hit += std::any_of(res.begin(), res.end(), [&](const Eigen::Vector3f& r) { return (r - q).norm() <= tol; });
  }
  return n ? double(hit) / n : 0.0;
}

// (1 - f) quantile of |k| over the crest points inside the sphere, the way the issue defines the
// regional threshold (top fraction f by curvature), computed here from the crest points alone.
double regionQuantile(const crest::CrestPoints& cp, const Eigen::Vector3f& c, float r, double f) {
  std::vector<float> a;
  for (int i = 0; i < cp.size(); ++i)
    if ((cp.position.col(i) - c).norm() <= r) a.push_back(std::abs(cp.k[i]));
  std::sort(a.begin(), a.end());
  return a[static_cast<std::size_t>(std::floor((1.0 - f) * (a.size() - 1)))];
}

// The strong ridge (A1 = 0.5, kappa 8) and its two valleys pass the automatic threshold; the weak
// ridge (A2 = 0.008, kappa 0.128, its saliency within the global weak band [0.8 T, T)) does not.
// A region sphere of radius 0.6 around the weak ridge recovers exactly its part inside the
// sphere: outside the sphere the result is the global one, vertex for vertex.
TEST(CrestRegion, SphereRecoversTheWeakRidgeAndNothingElse) {
  const RidgeCase& c = ridgeCase();
  const double xw = c.r.extremum(0.6, 1.0), kw = c.r.kappa(xw), zw = c.r.f(xw);
  const double h = 2 * c.L / (c.n - 1);
  EXPECT_NEAR(kw, 0.008 / (0.25 * 0.25), 1e-6);  // a Gaussian top: kappa = A / w^2
  CrestLineParams none;
  none.threshold_mode = crest::CrestThresholdMode::None;
  const crest::CrestLines all = crest::extractCrestLines(c.pts, c.graph, c.field, none);
  const crest::CrestLines g = crest::extractCrestLines(c.pts, c.graph, c.field);
  printLines("two ridges none", all);
  printLines("two ridges auto", g);
  // The global threshold drops the weak ridge, which lies in the hysteresis band.
  ASSERT_EQ(g.size(), 3);
  EXPECT_LT(lineRecall(g, xw, zw, 1.5, h), 0.01);
  const crest::CrestLine* weak = nullptr;
  for (const auto& l : all.lines)
    if (std::abs(all.vertices(0, l.vertices[l.vertices.size() / 2]) - xw) < 1e-3) weak = &l;
  ASSERT_NE(weak, nullptr);
  EXPECT_LT(weak->saliency, g.report.saliency_threshold);
  EXPECT_GE(weak->saliency, 0.8 * g.report.saliency_threshold);

  CrestLineParams pr;
  const Eigen::Vector3f centre(float(xw), 0.0f, float(zw));
  pr.region_center = centre;
  pr.region_radius = 0.6f;
  const crest::CrestLines rg = crest::extractCrestLines(c.pts, c.graph, c.field, pr);
  printLines("two ridges region", rg);
  // Regional threshold: the 70 % quantile of |k| over the crest points inside. The weak ridge
  // holds more than 30 % of them (the rest: its outer valley, |k| 0.057), so it is the ridge's
  // k as interpolated between the grid nodes h/2 either side: kappa(x_w + h/2).
  const crest::CrestPoints cp = crest::findCrestPoints(c.pts, c.graph.symmetrized(), c.field);
  EXPECT_NEAR(rg.report.region_threshold, regionQuantile(cp, centre, 0.6f, 0.3), 1e-6);
  EXPECT_NEAR(rg.report.region_threshold, c.r.kappa(xw + h / 2), 1e-3 * kw);
  // One new line: the weak ridge inside the sphere (|y| <= 0.6, the sphere's chord), complete.
  ASSERT_EQ(rg.size(), g.size() + 1);
  EXPECT_GE(lineRecall(rg, xw, zw, 0.6 - h, 0.5 * h), 0.99);
  // Outside the sphere nothing changed; every global vertex is still there (no global line
  // was cut or duplicated) and every new vertex is on the weak ridge, inside the sphere.
  const auto vg = vertexSet(g), vr = vertexSet(rg);
  EXPECT_TRUE(std::includes(vr.begin(), vr.end(), vg.begin(), vg.end()));
  EXPECT_EQ(std::adjacent_find(vr.begin(), vr.end()), vr.end()) << "duplicate vertices";
  int fresh = 0;
  for (const auto& v : vr) {
    if (std::binary_search(vg.begin(), vg.end(), v)) continue;
    ++fresh;
    const Eigen::Vector3f x(v[0], v[1], v[2]);
    EXPECT_LE((x - centre).norm(), 0.6f) << "regional vertex outside the sphere at y " << v[1];
    EXPECT_LT(std::abs(x.x() - xw), 1e-4) << "regional vertex off the weak ridge";
  }
  EXPECT_GE(fresh, int(2 * (0.6 - h) / h));
  // The global lines are all there unchanged (same vertices in the same order).
  const auto lg = lineSet(g), lr = lineSet(rg);
  EXPECT_TRUE(std::includes(lr.begin(), lr.end(), lg.begin(), lg.end()));
}

// The top fraction is a rank among the crest points inside the sphere: 0.7 reaches past the
// ridge's share into the weak outer valley (exact kappa -0.057 at x = 1.243), which is then
// recovered too; a sphere on the strong ridge (whose top 30 % are its own points, kappa 8)
// changes nothing: lines kept both globally and regionally stay one line each.
TEST(CrestRegion, TopFractionIsARankAndKeptLinesStayWhole) {
  const RidgeCase& c = ridgeCase();
  const double xw = c.r.extremum(0.6, 1.0), zw = c.r.f(xw);
  const double xv = c.r.extremum(1.05, 1.6), kv = c.r.kappa(xv);
  const double h = 2 * c.L / (c.n - 1);
  const Eigen::Vector3f centre(float(xw), 0.0f, float(zw));
  const crest::CrestPoints cp = crest::findCrestPoints(c.pts, c.graph.symmetrized(), c.field);
  CrestLineParams pr;
  pr.region_center = centre;
  pr.region_radius = 0.6f;
  pr.region_top_fraction = 0.7f;
  const crest::CrestLines g = crest::extractCrestLines(c.pts, c.graph, c.field);
  const crest::CrestLines rg = crest::extractCrestLines(c.pts, c.graph, c.field, pr);
  printLines("two ridges region top 0.7", rg);
  std::printf("weak valley x %.6f kappa %.6f, region threshold %.6f\n", xv, kv, rg.report.region_threshold);
  EXPECT_NEAR(rg.report.region_threshold, regionQuantile(cp, centre, 0.6f, 0.7), 1e-6);
  EXPECT_NEAR(rg.report.region_threshold, std::abs(kv), 0.01 * std::abs(kv));
  ASSERT_EQ(rg.size(), g.size() + 2);
  const double yv = std::sqrt(0.36 - (xv - xw) * (xv - xw) - (c.r.f(xv) - zw) * (c.r.f(xv) - zw));
  EXPECT_GE(lineRecall(rg, xw, zw, 0.6 - h, 0.5 * h), 0.99);
  EXPECT_GE(lineRecall(rg, xv, c.r.f(xv), yv - h, 0.5 * h), 0.99);
  const auto vg = vertexSet(g), vr = vertexSet(rg);
  EXPECT_TRUE(std::includes(vr.begin(), vr.end(), vg.begin(), vg.end()));
  for (const auto& v : vr)
    if (!std::binary_search(vg.begin(), vg.end(), v)) {
      const Eigen::Vector3f x(v[0], v[1], v[2]);
      EXPECT_LE((x - centre).norm(), 0.6f);
      EXPECT_LT(std::min(std::abs(x.x() - xw), std::abs(x.x() - xv)), 1e-3);
    }

  // Sphere on the strong ridge: the result is the global one, line for line.
  const double xs = c.r.extremum(-1.0, -0.6);
  pr.region_center = Eigen::Vector3f(float(xs), 0.0f, float(c.r.f(xs)));
  pr.region_top_fraction = 0.3f;
  const crest::CrestLines rs = crest::extractCrestLines(c.pts, c.graph, c.field, pr);
  EXPECT_NEAR(rs.report.region_threshold, c.r.kappa(xs + h / 2), 1e-4 * c.r.kappa(xs));
  ASSERT_EQ(rs.size(), g.size());
  EXPECT_EQ(lineSet(rs), lineSet(g));
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// Gap jumping (linkCrestPoints) on synthetic crest points: unit spacing, two straight runs of
// ridge points along x, the crest direction along x.
crest::CrestPoints twoRuns(float gap, float bend_deg, float offset) {
  std::vector<Eigen::Vector3f> x, d;
  for (int i = 0; i <= 20; ++i) {
    x.emplace_back(float(i), 0.0f, 0.0f);
    d.emplace_back(1.0f, 0.0f, 0.0f);
  }
  const float c = std::cos(float(bend_deg * M_PI / 180)), s = std::sin(float(bend_deg * M_PI / 180));
  for (int i = 0; i <= 20; ++i) {
    x.emplace_back(20.0f + gap + c * i, offset + s * i, 0.0f);
    d.emplace_back(c, s, 0.0f);
  }
  crest::CrestPoints cp;
  const int m = static_cast<int>(x.size());
  cp.position.resize(3, m);
  cp.direction.resize(3, m);
  cp.spacing.setOnes(m);
  cp.type.assign(m, CrestType::Ridge);
  for (int i = 0; i < m; ++i) {
    cp.position.col(i) = x[i];
    cp.direction.col(i) = d[i];
  }
  return cp;
}

int piecesOf(const crest::CrestPoints& cp, const CrestLineParams& p = {}) {
  return static_cast<int>(crest::linkCrestPoints(cp, p).size());
}

// Up to max_gap (8 spacings) the paper's angles (alpha, beta < 60 deg, gamma < 90 deg); beyond,
// up to max_collinear_gap (12), only collinear ends: end and crest directions within 15 deg of
// the jump, end directions within 20 deg of each other; up to max_straight_gap (24), end and
// crest directions within atan(2 / length).
TEST(CrestGaps, CollinearEndsJumpFartherThanMaxGap) {
  EXPECT_EQ(piecesOf(twoRuns(7.5f, 40.0f, 0.0f)), 1);   // short jump: the paper's angles allow 40 deg
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 0.0f, 0.0f)), 1);   // collinear, 10 spacings
  EXPECT_EQ(piecesOf(twoRuns(11.9f, 0.0f, 0.0f)), 1);
  // 12 to 24 spacings (max_straight_gap): within atan(2 / length) of the jump.
  EXPECT_EQ(piecesOf(twoRuns(20.0f, 0.0f, 0.0f)), 1);
  EXPECT_EQ(piecesOf(twoRuns(20.0f, 0.0f, 1.0f)), 1);   // 2.9 deg < atan(2 / 20) = 5.7 deg
  EXPECT_EQ(piecesOf(twoRuns(20.0f, 0.0f, 3.0f)), 2);   // 8.5 deg
  EXPECT_EQ(piecesOf(twoRuns(20.0f, 8.0f, 0.0f)), 2);   // bent 8 deg
  EXPECT_EQ(piecesOf(twoRuns(25.0f, 0.0f, 0.0f)), 2);   // beyond max_straight_gap
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 25.0f, 0.0f)), 2);  // bent by 25 deg > 20 deg (gamma)
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 10.0f, 0.0f)), 1);  // bent by 10 deg: kept
  // Parallel but offset sideways: the jump leaves the crest direction by atan(3.5 / 10) = 19 deg.
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 0.0f, 3.5f)), 2);
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 0.0f, 1.0f)), 1);   // 5.7 deg
  CrestLineParams off;
  off.max_collinear_gap = off.max_straight_gap = 0.0f;  // the paper's rule alone
  EXPECT_EQ(piecesOf(twoRuns(10.0f, 0.0f, 0.0f), off), 2);
  EXPECT_EQ(piecesOf(twoRuns(7.5f, 0.0f, 0.0f), off), 1);
  CrestLineParams bad;
  bad.collinear_gap_deg = 70.0f;  // wider than alpha: not a stricter rule
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

}  // namespace
