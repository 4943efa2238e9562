// Benchmark: every stage of `crest extract` on a large sampled cloud, as wall seconds and as
// ratios to one bare kNN pass (buildNeighborGraph alone, the cheapest thing every stage needs).
// Stages: kNN, normals, jets (computeCurvature's own timings), then the crest-line stages
// (symmetrize, saliency, crest points, linking, filtering) of extractCrestLines' report.
// Usage: bench_crest_lines [points=1000000] [surface=ellipsoid] [threads=0]
// Environment (optional, to compare settings of the auto threshold's significance test):
// SIGMIN (significance_min, 0 = off), SIGR (significance_radius), SIGSC (significance_scales);
// CGAP (max_collinear_gap), SGAP (max_straight_gap); both 0: the paper's gap rule alone.
#include <crest/analytic_surface.h>
#include <crest/crest_lines.h>
#include <crest/curvature.h>
#include <crest/neighbor_graph.h>

#include <omp.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 1000000;
  const std::string surface = argc > 2 ? argv[2] : "ellipsoid";
  const int threads = argc > 3 ? std::atoi(argv[3]) : 0;
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  crest::SampleParams sp;
  sp.count = n;
  const crest::SurfaceSamples ss = crest::sampleSurface(*crest::makeSurface(surface), sp);
  std::printf("%s, %d points, %d threads\n", surface.c_str(), n, threads > 0 ? threads : omp_get_max_threads());

  crest::CurvatureParams cp;
  cp.threads = threads;
  auto t0 = Clock::now();
  const crest::NeighborGraph bare = crest::buildNeighborGraph(ss.points, cp.neighborhood, threads);
  const double knn = since(t0);

  crest::CurvatureInput in;
  in.points = &ss.points;
  t0 = Clock::now();
  const crest::CurvatureResult cr = crest::computeCurvature(in, cp);
  const double curvature_total = since(t0);

  crest::CrestLineParams lp;
  if (std::getenv("SIGMIN")) lp.significance_min = std::atof(std::getenv("SIGMIN"));
  if (std::getenv("SIGR")) lp.significance_radius = std::atof(std::getenv("SIGR"));
  if (std::getenv("SIGSC")) lp.significance_scales = std::atoi(std::getenv("SIGSC"));
  if (std::getenv("CGAP")) lp.max_collinear_gap = std::atof(std::getenv("CGAP"));
  if (std::getenv("SGAP")) lp.max_straight_gap = std::atof(std::getenv("SGAP"));
  lp.threads = threads;
  t0 = Clock::now();
  const crest::CrestLines cl = crest::extractCrestLines(ss.points, cr.graph, cr.field, lp);
  const double lines_total = since(t0);

  std::vector<std::pair<std::string, double>> stages = {{"kNN (bare pass)", knn}};
  for (const auto& s : cr.stage_seconds) stages.push_back({"curvature: " + s.first, s.second});
  for (const auto& s : cl.report.stage_seconds) stages.push_back({"crest lines: " + s.first, s.second});
  std::printf("%-28s %10s %10s\n", "stage", "seconds", "x kNN");
  for (const auto& [name, sec] : stages) std::printf("%-28s %10.3f %10.2f\n", name.c_str(), sec, sec / knn);
  std::printf("%-28s %10.3f %10.2f\n", "total curvature", curvature_total, curvature_total / knn);
  std::printf("%-28s %10.3f %10.2f\n", "total crest lines", lines_total, lines_total / knn);
  int closed = 0;
  for (const auto& l : cl.lines) closed += l.closed;
  std::printf("result: %d crest points, %d -> %d lines (%d closed), length %.3f -> %.3f\n", cl.report.crest_points,
              cl.report.lines_before, cl.report.lines_after, closed, cl.report.length_before, cl.report.length_after);
  // FNV-1a over the output's bytes (vertices, k, lines): equal hashes, bit-identical lines, so
  // speed changes can be checked for an unchanged result at sizes no test runs.
  std::uint64_t hash = 1469598103934665603ull;
  auto mix = [&](const void* data, std::size_t bytes) {
    const unsigned char* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) hash = (hash ^ b[i]) * 1099511628211ull;
  };
  mix(cl.vertices.data(), sizeof(float) * cl.vertices.size());
  mix(cl.k.data(), sizeof(float) * cl.k.size());
  mix(cl.e.data(), sizeof(float) * cl.e.size());
  for (const auto& l : cl.lines) mix(l.vertices.data(), sizeof(int) * l.vertices.size());
  std::printf("output hash %016llx\n", static_cast<unsigned long long>(hash));
  return 0;
}
