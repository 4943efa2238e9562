// A downstream project: finds the installed package, builds a neighbour graph on a tiny
// grid and checks it, so the installed headers, library and dependencies all resolve.
#include <crest/neighbor_graph.h>

#include <cstdio>

int main() {
  Eigen::Matrix3Xf pts(3, 25);
  for (int i = 0; i < 25; ++i) pts.col(i) << float(i % 5), float(i / 5), 0.0f;
  const crest::NeighborGraph g = crest::buildNeighborGraph(pts, crest::NeighborhoodParams::knn(4));
  if (g.size() != 25 || g.degree(12) != 4 || g.sq_dists[g.offsets[12]] != 1.0f) {
    std::fprintf(stderr, "crest_consumer: unexpected neighbour graph\n");
    return 1;
  }
  std::printf("crest_consumer: ok (%lld edges)\n", static_cast<long long>(g.numEdges()));
  return 0;
}
