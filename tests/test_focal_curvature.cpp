// Focal-surface estimator against the exact geometry of analytic surfaces.
#include <crest/analytic_surface.h>
#include <crest/focal_curvature.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>

#include "detail/focal_metrics.h"

#include "support/test_clouds.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace {

using crest_test::Cloud;
using crest_test::makeCloud;

crest::detail::FieldErrors run(const Cloud& c, const crest::FocalParams& params, double margin = 0) {
  const crest::CurvatureField f = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, params, 1);
  return crest::detail::compareWithExact(f, c.samples, margin);
}

void print(const char* name, const crest::detail::FieldErrors& e) {
  std::printf("  %-28s k %.4f | kmax %.4f kmin %.4f |emax| %.4f |emin| %.4f | signed emax %.4f emin %.4f | "
              "sin(t) %.4f | inf kmax %.3f kmin %.3f emax %.3f emin %.3f | n=%d invalid=%d\n",
              name, e.k_l2, e.k_max_l2, e.k_min_l2, e.e_max_l2, e.e_min_l2, e.e_max_signed_l2, e.e_min_signed_l2,
              e.t_max_sin, e.k_max_inf, e.k_min_inf, e.e_max_inf, e.e_min_inf, e.compared, e.invalid);
}

}  // namespace

TEST(FocalCurvature, ParamsValidate) {
  crest::FocalParams p;
  p.lowpass_modes = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = {};
  p.laplacian.kernel_width = -1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

TEST(FocalCurvature, SphereIsConvexPositive) {
  const auto sphere = crest::makeSphere(2.0);
  const Cloud c = makeCloud(*sphere, 5000);
  const crest::CurvatureField f = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  double s = 0;
  int n = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (!f.valid(i)) continue;
    ++n;
    s += std::abs(f.k_max[i] - 0.5) + std::abs(f.k_min[i] - 0.5);
    ASSERT_GE(f.k_max[i], f.k_min[i]);
    ASSERT_GT(f.normal.col(i).dot(c.samples.normals.col(i)), 0.99f);
    ASSERT_NEAR(f.t_max.col(i).cross(f.t_min.col(i)).dot(f.normal.col(i)), 1.0f, 1e-4f);
  }
  EXPECT_GT(n, f.size() * 99 / 100);
  EXPECT_LT(s / (2 * n), 0.02 * 0.5);
}

TEST(FocalCurvature, DISABLED_NormalStudy) {
  const auto ell = crest::makeEllipsoid();
  Cloud ce = makeCloud(*ell, 20000, 0.0);
  crest::FocalParams p;
  print("jet2 normals", run(ce, p));
  for (double w : {0.6, 0.7}) {
    p.laplacian.kernel_width = w;
    print("jet2 normals narrower", run(ce, p));
  }
  p.laplacian.kernel_width = 0.8;
  if (std::getenv("CREST_FOCAL_NORMAL_DEGREE")) {
    p.normal_degree = std::atoi(std::getenv("CREST_FOCAL_NORMAL_DEGREE"));
    print("jet normals degree", run(ce, p));
  }
  p.refine_normals = false;
  print("pca normals", run(ce, p));
  ce.guess = ce.samples.normals;
  print("exact normals", run(ce, p));
  for (double w : {1.0, 1.4}) {
    p.laplacian.kernel_width = w;
    print("exact normals wider", run(ce, p));
  }
}

TEST(FocalCurvature, DISABLED_Study) {
  const auto ell = crest::makeEllipsoid();
  const auto monge = crest::makeMongeBumps();
  for (double noise : {0.0, 0.2}) {
    const Cloud ce = makeCloud(*ell, 20000, noise);
    const Cloud cm = makeCloud(*monge, 20000, noise);
    std::printf("noise %.1f\n", noise);
    for (int mode = 0; mode < 4; ++mode) {
      crest::FocalParams p;
      p.derivative = mode & 1 ? crest::FocalParams::Derivative::AreaElement : crest::FocalParams::Derivative::NormalComponent;
      p.presmooth = mode & 2;
      const char* names[] = {"normal-comp", "area-elem", "normal-comp+smooth", "area-elem+smooth"};
      print((std::string("ellipsoid ") + names[mode]).c_str(), run(ce, p));
      print((std::string("monge ") + names[mode]).c_str(), run(cm, p, 0.1));
    }
  }
}

// The bar: focal k relative L2 <= 0.03 on the clean ellipsoid at 20,000 points
// (measured 0.0254 with the default pointwise jet normals and kernel support 3.5; 0.0272 with
// support 5; 0.0159 with exact normals at support 5). e from the normal component of the focal
// Jacobian: |e_max| 0.142, |e_min| 0.331. The signed comparison checks the sign of e against
// the exact ellipsoid (a flipped sign would give ~2).
TEST(FocalCurvature, EllipsoidAccuracy) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 20000);
  const auto e = run(c, {});
  print("ellipsoid 20k", e);
  EXPECT_EQ(e.invalid, 0);
  EXPECT_LT(e.k_l2, 0.03);
  EXPECT_LT(e.k_max_inf, 0.1);
  EXPECT_LT(e.e_max_l2, 0.17);
  EXPECT_LT(e.e_min_l2, 0.35);
  EXPECT_LT(e.e_max_signed_l2, 0.16);
  EXPECT_LT(e.e_min_signed_l2, 0.38);
  EXPECT_LT(e.t_max_sin, 0.01);
}

// The focal area element D_max = -e_max (k_max - k_min) / k_max^3 t_max (DESIGN.md) gives
// the same e with the same sign (measured signed e_max 0.134, e_min 0.435).
TEST(FocalCurvature, AreaElementSignOnEllipsoid) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 20000);
  crest::FocalParams p;
  p.derivative = crest::FocalParams::Derivative::AreaElement;
  const auto e = run(c, p);
  print("ellipsoid 20k area element", e);
  EXPECT_LT(e.e_max_signed_l2, 0.15);
  EXPECT_LT(e.e_min_signed_l2, 0.46);
}

// The matrix-free rows (default) and the assembled sparse operator are the same operator: the
// estimates agree to float rounding.
TEST(FocalCurvature, MatrixFreeEqualsAssembled) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 5000);
  crest::FocalParams asm_params;
  asm_params.matrix_free = false;
  const crest::CurvatureField a = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  const crest::CurvatureField b = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, asm_params, 1);
  ASSERT_EQ(a.quality, b.quality);
  double dk = 0, de = 0;
  for (int i = 0; i < a.size(); ++i) {
    if (!a.valid(i)) continue;
    dk = std::max({dk, double(std::abs(a.k_max[i] - b.k_max[i])), double(std::abs(a.k_min[i] - b.k_min[i]))});
    de = std::max(de, double(std::abs(a.e_max[i] - b.e_max[i])));
  }
  std::printf("  matrix-free vs assembled: max |dk| %.2e max |de_max| %.2e\n", dk, de);
  EXPECT_LT(dk, 1e-4);
  EXPECT_LT(de, 1e-2);
}

// Heat kernel (default) against the Sharp-Crane style Delaunay-fan Laplacian
// (LaplacianParams::Weights::DelaunayFan) as the focal estimator's operator, on the 20k ellipsoid
// clean and with 0.2-spacing noise (the noise switch presmooths either way), 20-NN graph. The
// fans' pointwise operator is not consistent on irregular samples (tests/test_laplacian.cpp), so
// the heat kernel must win on k; the table is printed for the README.
TEST(FocalCurvature, HeatKernelBeatsDelaunayFan) {
  const auto ell = crest::makeEllipsoid();
  std::printf("  operator      noise | k rel L2 | k_max L2 / max  | k_min L2 / max  | |e_max| L2 | |e_min| L2 | invalid | s\n");
  for (double noise : {0.0, 0.2}) {
    const Cloud c = makeCloud(*ell, 20000, noise);
    double k[2];
    for (int m = 0; m < 2; ++m) {
      crest::FocalParams p;
      if (m == 1) p.laplacian.weights = crest::LaplacianParams::Weights::DelaunayFan;
      const auto t0 = std::chrono::steady_clock::now();
      const auto e = run(c, p);
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      k[m] = e.k_l2;
      std::printf("  %-13s %.1f   | %8.4f | %6.4f / %6.3f | %6.4f / %6.3f | %10.4f | %10.4f | %7d | %.2f\n",
                  m ? "delaunay-fan" : "heat-kernel", noise, e.k_l2, e.k_max_l2, e.k_max_inf, e.k_min_l2, e.k_min_inf,
                  e.e_max_l2, e.e_min_l2, e.invalid, sec);
    }
    EXPECT_LT(k[0], k[1]) << "noise " << noise;
  }
}

TEST(FocalCurvature, IndependentOfThreads) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 3000);
  const crest::CurvatureField a = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, {}, 1);
  const crest::CurvatureField b = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, {}, 2);
  ASSERT_EQ(a.quality, b.quality);
  for (int i = 0; i < a.size(); ++i) {
    if (!a.valid(i)) continue;
    ASSERT_EQ(a.k_max[i], b.k_max[i]);
    ASSERT_EQ(a.e_max[i], b.e_max[i]);
    ASSERT_EQ(a.t_max.col(i), b.t_max.col(i));
  }
}

// The estimator relabels the problem in the graph's visit order (cache locality) and writes the
// output back at the caller's labels: the same numbers to the bit as visiting 0..N-1 without
// relabelling (an empty visit_order), on clean data and on the presmoothed noisy path.
TEST(FocalCurvature, RelabellingIsBitIdentical) {
  const auto ell = crest::makeEllipsoid();
  for (double noise : {0.0, 0.2}) {
    const Cloud c = makeCloud(*ell, 3000, noise);
    ASSERT_FALSE(c.graph.visit_order.empty());
    crest::NeighborGraph plain = c.graph;
    plain.visit_order.clear();
    const crest::CurvatureField a = crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, {}, 2);
    const crest::CurvatureField b = crest::estimateFocalCurvature(c.samples.points, plain, c.guess, {}, 1);
    ASSERT_GT(a.countValid(), 2000) << "noise " << noise;
    crest_test::expectSameField(a, b);
  }
}

// Kernel support / width trade-off on the 20-NN graph (self-normalised kernel): which settings
// keep k accurate without widening the graph. Prints k error and wall time.
TEST(FocalCurvature, DISABLED_SupportStudy) {
  const auto ell = crest::makeEllipsoid();
  const Cloud ce = makeCloud(*ell, 20000, 0.0);
  for (double support : {2.5, 3.0, 3.5, 4.0, 5.0}) {
    for (double w : {0.6, 0.7, 0.8, 1.0}) {
      crest::FocalParams p;
      p.laplacian.support = support;
      p.laplacian.kernel_width = w;
      const auto t0 = std::chrono::steady_clock::now();
      const auto e = run(ce, p);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      char name[64];
      std::snprintf(name, sizeof name, "support %.1f width %.1f %.2fs", support, w, s);
      print(name, e);
    }
  }
}

TEST(FocalCurvature, DISABLED_SpeedStudy) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c20 = makeCloud(*ell, 20000, 0.0);
  const Cloud c = makeCloud(*ell, 200000, 0.0);
  auto now = [] { return std::chrono::steady_clock::now(); };
  auto sec = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  for (auto [support, w] : {std::pair{5.0, 0.8}, {4.0, 0.8}, {3.5, 0.8}, {2.8, 0.8}, {2.5, 0.9}, {2.6, 0.85}}) {
    crest::FocalParams p;
    p.laplacian.support = support;
    p.laplacian.kernel_width = w;
    char name[64];
    std::snprintf(name, sizeof name, "support %.1f width %.2f", support, w);
    print(name, run(c20, p));
    const auto t0 = now();
    const Eigen::Matrix3Xf nrm = crest::pointwiseNormals(c.samples.points, c.graph, c.guess, 2, 1);
    const auto t1 = now();
    bool widened = false;
    const crest::NeighborGraph g = crest::laplacianGraph(c.samples.points, c.graph, p.laplacian, &widened);
    const auto t2 = now();
    const crest::PointLaplacian L = crest::buildPointLaplacian(c.samples.points, g, nrm, p.laplacian);
    const auto t3 = now();
    Eigen::MatrixXd f(c.samples.size(), 6);
    f.leftCols(3) = c.samples.points.cast<double>().transpose();
    f.rightCols(3) = nrm.cast<double>().transpose();
    const Eigen::MatrixXd lf = L.apply(f);
    const auto t4 = now();
    std::printf("    200k 1 thread: normals %.2f graph %.2f (widened %d) build %.2f apply %.2f; whole %.2f\n",
                sec(t0, t1), sec(t1, t2), int(widened), sec(t2, t3), sec(t3, t4), sec(t0, t4));
    const auto t5 = now();
    crest::estimateFocalCurvature(c.samples.points, c.graph, c.guess, p, 1);
    std::printf("    whole estimator %.2f\n", sec(t5, now()));
  }
}

TEST(FocalCurvature, DISABLED_NoiseStudy) {
  const auto ell = crest::makeEllipsoid();
  for (double noise : {0.0, 0.2}) {
    for (int k : {20, 40, 80}) {
      Cloud c = makeCloud(*ell, 20000, noise);
      c.graph = crest::buildNeighborGraph(c.samples.points, crest::NeighborhoodParams::knn(k), 1);
      for (double w : {0.8, 1.5, 2.5}) {
        crest::FocalParams p;
        p.laplacian.kernel_width = w;
        char name[80];
        std::snprintf(name, sizeof name, "noise %.1f k %d width %.1f", noise, k, w);
        print(name, run(c, p));
      }
    }
  }
}

TEST(FocalCurvature, DISABLED_PresmoothNoiseStudy) {
  const auto ell = crest::makeEllipsoid();
  for (double noise : {0.0, 0.2}) {
    const Cloud c = makeCloud(*ell, 20000, noise);
    for (bool smooth : {false, true}) {
      for (double w : {0.8, 1.5, 2.5}) {
        for (double support : {3.5, 5.0}) {
          crest::FocalParams p;
          p.presmooth = smooth;
          p.laplacian.kernel_width = w;
          p.laplacian.support = support;
          char name[80];
          std::snprintf(name, sizeof name, "noise %.1f smooth %d width %.1f support %.1f", noise, int(smooth), w, support);
          print(name, run(c, p));
        }
      }
    }
  }
}

// 0.2-spacing noise: the residual-based switch turns on pre-smoothing and a 1.5x wider kernel
// (measured k rel L2 5.62 without it; about 0.40 with it). Still an order of magnitude worse
// than the tensor or jet estimators on the same cloud (bench_estimators).
TEST(FocalCurvature, NoisyEllipsoidSwitchesToSmoothing) {
  const auto ell = crest::makeEllipsoid();
  const Cloud c = makeCloud(*ell, 20000, 0.2);
  const auto e = run(c, {});
  print("noisy ellipsoid 20k", e);
  EXPECT_LT(e.k_l2, 0.45);
  crest::FocalParams off;
  off.noise_threshold = 0;
  const auto e0 = run(c, off);
  print("noisy ellipsoid, no switch", e0);
  EXPECT_GT(e0.k_l2, 3.0);
}
