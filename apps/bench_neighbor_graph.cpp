// Benchmark: crest::buildNeighborGraph (FLANN k-d tree used directly, Morton-ordered queries,
// CSR output) against pcl::search::KdTree<pcl::PointXYZ>::nearestKSearch over all points (the
// same exact k nearest, OpenMP over points), on a randomly ordered sampled torus.
// Every timing includes building the tree; the best of `reps` interleaved runs is reported (wall
// and process CPU time), and ratios are taken within this one run. Usage: bench_neighbor_graph [points=1000000] [k=20] [reps=2]
#include <crest/analytic_surface.h>
#include <crest/neighbor_graph.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <numeric>
#include <random>
#include <vector>

namespace {

// Wall and process CPU seconds of the fastest of `reps` runs. The CPU time is the fairer figure
// on a loaded machine (other processes stretch the wall time, not our CPU time).
struct Timing {
  double wall = 1e300, cpu = 1e300;
};

Timing timeIt(const std::function<void()>& f, int reps) {
  Timing best;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f();
    const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (wall < best.wall) best.wall = wall;
    if (cpu < best.cpu) best.cpu = cpu;
  }
  return best;
}

// All-points kNN through PCL's search class, results into flat arrays (k per point, self
// dropped) so the cost of storing is comparable to our CSR.
void pclAllKnn(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, int k, int threads, const std::vector<int>& order,
               std::vector<int>& out_idx, std::vector<float>& out_d2) {
  pcl::search::KdTree<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  const int n = static_cast<int>(cloud->size());
  out_idx.assign(std::size_t(n) * k, -1);
  out_d2.assign(std::size_t(n) * k, 0.0f);
#pragma omp parallel num_threads(threads)
  {
    std::vector<int> idx(k + 1);
    std::vector<float> d2(k + 1);
#pragma omp for schedule(dynamic, 256)
    for (int o = 0; o < n; ++o) {
      const int i = order.empty() ? o : order[o];
      const int got = tree.nearestKSearch(i, k + 1, idx, d2);
      int w = 0;
      for (int t = 0; t < got && w < k; ++t)
        if (idx[t] != i) {
          out_idx[std::size_t(i) * k + w] = idx[t];
          out_d2[std::size_t(i) * k + w] = d2[t];
          ++w;
        }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 1000000;
  const int k = argc > 2 ? std::atoi(argv[2]) : 20;
  const int reps = argc > 3 ? std::atoi(argv[3]) : 2;

  // A torus sample, shuffled: scan files rarely come in spatially coherent order.
  crest::SampleParams sp;
  sp.count = n;
  Eigen::Matrix3Xf pts = crest::sampleSurface(*crest::makeTorus(), sp).points;
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(99));
  Eigen::Matrix3Xf shuffled(3, n);
  for (int i = 0; i < n; ++i) shuffled.col(i) = pts.col(perm[i]);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->resize(n);
  for (int i = 0; i < n; ++i) (*cloud)[i].getVector3fMap() = shuffled.col(i);
  const std::vector<int> morton = crest::mortonOrder(shuffled);

  std::printf("bench_neighbor_graph: %d points (shuffled torus), k = %d, best of %d, %d hardware threads\n", n, k,
              reps, omp_get_num_procs());
  std::vector<int> pi;
  std::vector<float> pd;
  crest::NeighborGraph g;
  Timing ours[3], pcl_in[3], pcl_mo[3];
  for (int threads : {1, 2}) {
    // Interleaved repetitions, so that load from other processes hits all three alike.
    for (int r = 0; r < reps; ++r) {
      const Timing a = timeIt([&] { g = crest::buildNeighborGraph(shuffled, crest::NeighborhoodParams::knn(k), threads); }, 1);
      const Timing b = timeIt([&] { pclAllKnn(cloud, k, threads, {}, pi, pd); }, 1);
      const Timing c = timeIt([&] { pclAllKnn(cloud, k, threads, morton, pi, pd); }, 1);
      for (auto [dst, src] : {std::pair{&ours[threads], a}, {&pcl_in[threads], b}, {&pcl_mo[threads], c}}) {
        dst->wall = std::min(dst->wall, src.wall);
        dst->cpu = std::min(dst->cpu, src.cpu);
      }
    }
    std::printf("threads %d  wall: crest %.3f s | PCL KdTree input order %.3f s (%.2fx crest's time) | PCL KdTree Morton order %.3f s (%.2fx)\n",
                threads, ours[threads].wall, pcl_in[threads].wall, pcl_in[threads].wall / ours[threads].wall,
                pcl_mo[threads].wall, pcl_mo[threads].wall / ours[threads].wall);
    std::printf("threads %d  cpu : crest %.3f s | PCL KdTree input order %.3f s (%.2fx crest's time) | PCL KdTree Morton order %.3f s (%.2fx)\n",
                threads, ours[threads].cpu, pcl_in[threads].cpu, pcl_in[threads].cpu / ours[threads].cpu,
                pcl_mo[threads].cpu, pcl_mo[threads].cpu / ours[threads].cpu);
  }
  std::printf("wall speed-up 1 -> 2 threads: crest %.2fx, PCL input order %.2fx\n", ours[1].wall / ours[2].wall,
              pcl_in[1].wall / pcl_in[2].wall);

  // Same answer: the k-th neighbour distance of every point agrees (indices may differ on ties).
  long mismatch = 0;
  for (int i = 0; i < n; ++i)
    if (g.degree(i) != k || g.sqDistBegin(i)[k - 1] != pd[std::size_t(i) * k + k - 1]) ++mismatch;
  std::printf("k-th neighbour distance mismatches crest vs PCL: %ld of %d\n", mismatch, n);
  return mismatch == 0 ? 0 : 1;
}
