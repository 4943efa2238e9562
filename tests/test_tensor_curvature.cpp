// Curvature-tensor estimator against the exact geometry of analytic surfaces.
#include <crest/analytic_surface.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>
#include <crest/tensor_curvature.h>

#include "detail/focal_metrics.h"

#include "support/test_clouds.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <limits>

namespace {

using crest_test::Cloud;
using crest_test::makeCloud;

crest::detail::FieldErrors run(const Cloud& c, const crest::TensorParams& params, double margin = 0, int threads = 1) {
  const crest::CurvatureField f = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, params, threads);
  return crest::detail::compareWithExact(f, c.samples, margin);
}

void print(const char* name, const crest::detail::FieldErrors& e) {
  std::printf("  %-28s k %.4f | kmax %.4f kmin %.4f |emax| %.4f |emin| %.4f | signed emax %.4f emin %.4f | "
              "sin(t) %.4f | inf kmax %.3f kmin %.3f emax %.3f emin %.3f | n=%d invalid=%d\n",
              name, e.k_l2, e.k_max_l2, e.k_min_l2, e.e_max_l2, e.e_min_l2, e.e_max_signed_l2, e.e_min_signed_l2,
              e.t_max_sin, e.k_max_inf, e.k_min_inf, e.e_max_inf, e.e_min_inf, e.compared, e.invalid);
}

}  // namespace

TEST(TensorCurvature, ParamsValidate) {
  crest::TensorParams p;
  p.normal_degree = 5;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.derivative_neighbors = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.weight_sigma = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

TEST(TensorCurvature, SphereIsConvexPositive) {
  const auto sphere = crest::makeSphere(2.0);
  const Cloud c = makeCloud(*sphere, 5000);
  const crest::CurvatureField f = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  double s = 0, e = 0;
  int n = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (!f.valid(i)) continue;
    ++n;
    s += std::abs(f.k_max[i] - 0.5) + std::abs(f.k_min[i] - 0.5);
    e += std::abs(f.e_max[i]) + std::abs(f.e_min[i]);
    ASSERT_GE(f.k_max[i], f.k_min[i]);
    ASSERT_GT(f.normal.col(i).dot(c.samples.normals.col(i)), 0.99f);
    ASSERT_NEAR(f.t_max.col(i).cross(f.t_min.col(i)).dot(f.normal.col(i)), 1.0f, 1e-4f);
  }
  EXPECT_EQ(n, f.size());
  print("sphere R=2", crest::detail::compareWithExact(f, c.samples));
  EXPECT_LT(s / (2 * n), 0.01 * 0.5);
  EXPECT_LT(e / (2 * n), 0.05 * 0.25);  // e = 0 exactly; scale k^2 = 0.25
}

TEST(TensorCurvature, CylinderIsParabolic) {
  const auto cyl = crest::makeCylinder(0.5, 2.0);
  const Cloud c = makeCloud(*cyl, 8000);
  const auto e = run(c, {}, 0.15);
  print("cylinder R=0.5", e);
  EXPECT_LT(e.k_max_l2, 0.01);
  // k_min = 0 exactly: compare with k_max's scale 2.
  const crest::CurvatureField f = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  double kmin = 0, along = 0;
  int n = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (!f.valid(i) || c.samples.boundary_distance[i] < 0.15) continue;
    kmin += std::abs(f.k_min[i]);
    along += std::abs(f.t_min(2, i));  // t_min along the axis
    ++n;
  }
  EXPECT_LT(kmin / n, 0.01 * 2.0);
  EXPECT_GT(along / n, 0.999);
}

TEST(TensorCurvature, DISABLED_Study) {
  const auto ell = crest::makeEllipsoid();
  const auto monge = crest::makeMongeBumps();
  for (double noise : {0.0, 0.2}) {
    const Cloud ce = makeCloud(*ell, 20000, noise);
    const Cloud cm = makeCloud(*monge, 20000, noise);
    std::printf("noise %.1f\n", noise);
    for (int deg : {2, 3}) {
      for (int dn : {0, 40, 60}) {
        for (double sig : {0.0, 1.0}) {
          crest::TensorParams p;
          p.normal_degree = deg;
          p.derivative_neighbors = dn;
          p.weight_sigma = sig;
          char name[64];
          std::snprintf(name, sizeof name, "deg %d dn %d sigma %.1f", deg, dn, sig);
          print((std::string("ellipsoid ") + name).c_str(), run(ce, p));
          print((std::string("monge ") + name).c_str(), run(cm, p, 0.1));
        }
      }
    }
  }
}

// Accuracy on the clean ellipsoid at 20,000 points against the exact k and e (measured: k rel
// L2 0.0173, |e_max| 0.127, |e_min| 0.089, mean sin(t) 0.007). The signed comparison fails
// if the sign of e (or the pairing of e with t) is wrong: a flipped e gives ~2.
TEST(TensorCurvature, EllipsoidAccuracy) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 20000);
  const auto e = run(c, {});
  print("ellipsoid 20k", e);
  EXPECT_EQ(e.invalid, 0);
  EXPECT_LT(e.k_l2, 0.02);
  EXPECT_LT(e.k_max_inf, 0.08);
  EXPECT_LT(e.e_max_l2, 0.15);
  EXPECT_LT(e.e_min_l2, 0.11);
  EXPECT_LT(e.e_max_signed_l2, 0.15);
  EXPECT_LT(e.e_min_signed_l2, 0.11);
  EXPECT_LT(e.t_max_sin, 0.01);
}

TEST(TensorCurvature, MongeBumpsAccuracy) {
  const auto monge = crest::makeMongeBumps();
  const Cloud c = makeCloud(*monge, 20000);
  const auto e = run(c, {}, 0.1);
  print("monge bumps 20k", e);
  EXPECT_LT(e.k_l2, 0.03);  // measured 0.0262
  EXPECT_LT(e.e_min_signed_l2, 0.1);  // measured 0.080
}

TEST(TensorCurvature, IndependentOfThreads) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 3000);
  const crest::CurvatureField a = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  const crest::CurvatureField b = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 2);
  ASSERT_EQ(a.quality, b.quality);
  for (int i = 0; i < a.size(); ++i) {
    if (!a.valid(i)) continue;
    ASSERT_EQ(a.k_max[i], b.k_max[i]);
    ASSERT_EQ(a.e_min[i], b.e_min[i]);
    ASSERT_EQ(a.t_max.col(i), b.t_max.col(i));
  }
}

TEST(TensorCurvature, NonFinitePointsAreMarked) {
  const auto sphere = crest::makeSphere(1.0);
  Cloud c = makeCloud(*sphere, 2000);
  c.samples.points.col(7).setConstant(std::numeric_limits<float>::quiet_NaN());
  c.graph = crest::buildNeighborGraph(c.samples.points, crest::NeighborhoodParams::knn(20), 1);
  const crest::CurvatureField f = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  EXPECT_EQ(f.quality[7], static_cast<std::uint8_t>(crest::EstimateQuality::NonFinitePoint));
  EXPECT_TRUE(std::isnan(f.k_max[7]));
  EXPECT_EQ(f.countValid(), 1999);
}

// Under noise the normal-difference stage is the weak point: wider graphs for everything.
TEST(TensorCurvature, DISABLED_NoiseStudy) {
  const auto ell = crest::makeEllipsoid();
  const auto monge = crest::makeSurface("monge_patch");
  for (double noise : {0.0, 0.2}) {
    for (int k : {20, 40, 60, 90}) {
      for (const auto* s : {ell.get(), monge.get()}) {
        Cloud c = makeCloud(*s, 20000, noise);
        c.graph = crest::buildNeighborGraph(c.samples.points, crest::NeighborhoodParams::knn(k), 1);
        for (int deg : {2, 3}) {
          crest::TensorParams p;
          p.normal_degree = deg;
          p.derivative_neighbors = std::max(60, k);
          char name[80];
          std::snprintf(name, sizeof name, "%s noise %.1f k %d deg %d", s == ell.get() ? "ell" : "monge", noise, k, deg);
          print(name, run(c, p, s == ell.get() ? 0.0 : 0.1));
        }
      }
    }
  }
}

// 0.2-spacing noise along the normal: the residual-based switch widens the neighbourhoods
// (measured k rel L2 0.66 without it, 0.063 with 90 neighbours; Monge patch 1.84 -> 0.12).
TEST(TensorCurvature, NoisyEllipsoidSwitchesToWideNeighborhoods) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 20000, 0.2);
  const auto e = run(c, {});
  print("noisy ellipsoid 20k", e);
  EXPECT_LT(e.k_l2, 0.07);
  crest::TensorParams off;
  off.noise_threshold = 0;
  const auto e0 = run(c, off);
  print("noisy ellipsoid, no switch", e0);
  EXPECT_GT(e0.k_l2, 0.3);
}

// The estimator relabels the problem in the graph's visit order (cache locality) and writes the
// output back at the caller's labels: the same numbers to the bit as visiting 0..N-1 without
// relabelling (an empty visit_order), on clean data (60-NN derivative graph built inside) and on
// the noisy path (90-NN graph for everything).
TEST(TensorCurvature, RelabellingIsBitIdentical) {
  const auto ell = crest::makeEllipsoid();
  for (double noise : {0.0, 0.2}) {
    const Cloud c = makeCloud(*ell, 3000, noise);
    ASSERT_FALSE(c.graph.visit_order.empty());
    crest::NeighborGraph plain = c.graph;
    plain.visit_order.clear();
    const crest::CurvatureField a = crest::estimateTensorCurvature(c.samples.points, c.graph, c.guess, {}, 2);
    const crest::CurvatureField b = crest::estimateTensorCurvature(c.samples.points, plain, c.guess, {}, 1);
    ASSERT_GT(a.countValid(), 2000) << "noise " << noise;
    crest_test::expectSameField(a, b);
  }
}
