// Comparison of the three curvature estimators (jet, tensor, focal), like Figures 15 and 16 of
// the focal-surface paper, in one run:
//   1. accuracy: relative L2 and max-norm errors of k_max, k_min, |e_max|, |e_min| against the
//      exact values on the ellipsoid and a Monge patch, clean and with 0.2-spacing noise along
//      the normal (20,000 points, 20-NN graph, PCA normals oriented with the exact normal, the
//      same inputs for every estimator; open patch: points within 0.1 of the rim left out);
//   2. speed: points per second of each estimator on a 1,000,000-point ellipsoid next to a bare
//      kNN pass (buildNeighborGraph, k = 20), wall and process CPU time (the machine may be
//      shared: CPU time is the fairer figure), estimator alone and whole pipeline
//      (kNN + PCA normals + estimator).
// focal-asm is the focal estimator with FocalParams::matrix_free off (the Laplacian assembled as
// a sparse matrix on the symmetrised graph; same numbers as focal to round-off, slower).
// Errors: relative L2 = sqrt(sum (est - exact)^2 / sum exact^2); max = max |est - exact| /
// max |exact| (crest::detail::compareWithExact, the same metric the tests assert).
// Usage: bench_estimators [speed_points=1000000] [accuracy_points=20000] [threads=0] [methods]
//   methods: comma-separated subset of jet,tensor,focal,focal-asm (default all); accuracy_points
//   0 skips the accuracy table (for profiling one estimator).
#include <crest/analytic_surface.h>
#include <crest/focal_curvature.h>
#include <crest/jet_fit.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>
#include <crest/tensor_curvature.h>

#include "detail/focal_metrics.h"

#include <omp.h>

#include <chrono>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace {

struct Timing {
  double wall = 0, cpu = 0;
};

Timing timeIt(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  f();
  Timing t;
  t.cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

struct Input {
  crest::SurfaceSamples samples;
  crest::NeighborGraph graph;
  Eigen::Matrix3Xf guess;
};

Input makeInput(const crest::AnalyticSurface& s, int count, double noise, int threads) {
  Input in;
  crest::SampleParams sp;
  sp.count = count;
  sp.noise = noise;
  sp.seed = 1;
  in.samples = crest::sampleSurface(s, sp);
  in.graph = crest::buildNeighborGraph(in.samples.points, crest::NeighborhoodParams::knn(20), threads);
  in.guess = crest::estimatePcaNormals(in.samples.points, in.graph, 3, threads).normals;
  for (int i = 0; i < in.samples.size(); ++i)
    if (in.guess.col(i).dot(in.samples.normals.col(i)) < 0) in.guess.col(i) *= -1.0f;
  return in;
}

const char* kMethods[] = {"jet", "tensor", "focal", "focal-asm"};

crest::CurvatureField runMethod(int m, const Input& in, int threads) {
  switch (m) {
    case 0: return crest::estimateJetCurvature(in.samples.points, in.graph, in.guess, {}, threads);
    case 1: return crest::estimateTensorCurvature(in.samples.points, in.graph, in.guess, {}, threads);
    case 2: return crest::estimateFocalCurvature(in.samples.points, in.graph, in.guess, {}, threads);
    default: {
      crest::FocalParams p;
      p.matrix_free = false;
      return crest::estimateFocalCurvature(in.samples.points, in.graph, in.guess, p, threads);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int speed_n = argc > 1 ? std::atoi(argv[1]) : 1000000;
  const int acc_n = argc > 2 ? std::atoi(argv[2]) : 20000;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 0;
  const int nt = threads > 0 ? threads : omp_get_max_threads();
  const std::string only = argc > 4 ? argv[4] : "";
  auto selected = [&](int m) {
    if (only.empty()) return true;
    const std::string name = kMethods[m];
    std::size_t b = 0;
    while (b <= only.size()) {
      const std::size_t e = std::min(only.find(',', b), only.size());
      if (only.compare(b, e - b, name) == 0) return true;
      b = e + 1;
    }
    return false;
  };
  std::printf("bench_estimators: accuracy at %d points, speed at %d points, %d threads\n\n", acc_n, speed_n, nt);

  // ---- accuracy -------------------------------------------------------------------------
  std::printf("Accuracy (relative L2 / max-norm error; e compared as |e|)\n");
  std::printf("%-10s %-9s %-5s | %-15s | %-15s | %-15s | %-15s | %s\n", "surface", "estimator", "noise", "k_max L2 / max",
              "k_min L2 / max", "|e_max| L2/max", "|e_min| L2/max", "invalid");
  const auto ellipsoid = crest::makeEllipsoid();
  const auto monge = crest::makeSurface("monge_patch");
  struct Case {
    const char* name;
    const crest::AnalyticSurface* surface;
    double margin;
  } cases[] = {{"ellipsoid", ellipsoid.get(), 0.0}, {"monge", monge.get(), 0.1}};
  for (const Case& c : cases) {
    if (acc_n <= 0) break;
    for (double noise : {0.0, 0.2}) {
      const Input in = makeInput(*c.surface, acc_n, noise, nt);
      for (int m = 0; m < 4; ++m) {
        if (!selected(m)) continue;
        const crest::CurvatureField f = runMethod(m, in, nt);
        const crest::detail::FieldErrors e = crest::detail::compareWithExact(f, in.samples, c.margin);
        std::printf("%-10s %-9s %-5.1f | %6.4f / %6.4f | %6.4f / %6.4f | %6.4f / %6.4f | %6.4f / %6.4f | %d\n", c.name,
                    kMethods[m], noise, e.k_max_l2, e.k_max_inf, e.k_min_l2, e.k_min_inf, e.e_max_l2, e.e_max_inf,
                    e.e_min_l2, e.e_min_inf, e.invalid);
      }
    }
  }
  std::fflush(stdout);

  // ---- speed ----------------------------------------------------------------------------
  crest::SampleParams sp;
  sp.count = speed_n;
  sp.seed = 2;
  const crest::SurfaceSamples big = crest::sampleSurface(*ellipsoid, sp);
  Input in;
  in.samples = big;
  const Timing knn = timeIt([&] {
    in.graph = crest::buildNeighborGraph(big.points, crest::NeighborhoodParams::knn(20), nt);
  });
  const Timing pca = timeIt([&] { in.guess = crest::estimatePcaNormals(big.points, in.graph, 3, nt).normals; });
  for (int i = 0; i < big.size(); ++i)
    if (in.guess.col(i).dot(big.normals.col(i)) < 0) in.guess.col(i) *= -1.0f;
  std::printf("\nSpeed on %d ellipsoid points (points/s; ratio = time / bare kNN time)\n", speed_n);
  std::printf("%-22s | %9s %9s | %11s %11s | %8s %8s\n", "stage", "wall s", "cpu s", "pts/s wall", "pts/s cpu",
              "x kNN wl", "x kNN cpu");
  auto row = [&](const std::string& name, Timing t) {
    std::printf("%-22s | %9.2f %9.2f | %11.0f %11.0f | %8.2f %8.2f\n", name.c_str(), t.wall, t.cpu, speed_n / t.wall,
                speed_n / t.cpu, t.wall / knn.wall, t.cpu / knn.cpu);
    std::fflush(stdout);
  };
  row("bare kNN pass (k=20)", knn);
  row("PCA normals", pca);
  for (int m = 0; m < 4; ++m) {
    if (!selected(m)) continue;
    int valid = 0;
    const Timing t = timeIt([&] { valid = runMethod(m, in, nt).countValid(); });
    row(std::string(kMethods[m]) + " estimator", t);
    row(std::string(kMethods[m]) + " pipeline", Timing{knn.wall + pca.wall + t.wall, knn.cpu + pca.cpu + t.cpu});
    if (valid < speed_n * 99 / 100) std::printf("  (%s: only %d valid points)\n", kMethods[m], valid);
  }
  // Where the focal estimator spends its time (its progress marks: after the pointwise normals,
  // after building and applying the Laplacian, end of the Jacobian fits).
  if (selected(2)) {
    std::vector<std::pair<double, double>> marks;  // (wall, cpu) since the start
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    crest::estimateFocalCurvature(big.points, in.graph, in.guess, {}, nt, [&](const char*, double) {
      marks.emplace_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                         double(std::clock() - c0) / CLOCKS_PER_SEC);
    });
    std::printf("focal breakdown (wall s / cpu s):");
    const char* names[] = {"", "normals", "laplacian", "jacobian"};
    for (std::size_t k = 1; k < marks.size() && k < 4; ++k)
      std::printf(" %s %.2f / %.2f", names[k], marks[k].first - marks[k - 1].first, marks[k].second - marks[k - 1].second);
    std::printf("\n");
  }
  return 0;
}
