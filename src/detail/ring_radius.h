// The extremality post-pass's ring radius per point (crest/extremality.h, step 1): radius_factor
// x the local spacing, the mean nearest-neighbour distance over the point and its graph
// neighbours. One definition for estimateExtremalities and for the subset path's ring cover
// (detail::extremalityRings), which must reach every sample the post-pass reads.
#pragma once

#include <crest/neighbor_graph.h>

#include <cmath>
#include <limits>
#include <vector>

namespace crest::detail {

/// Nearest-neighbour distance of every point (NaN where the graph row is empty).
inline std::vector<float> nearestDistances(const NeighborGraph& graph) {
  const int n = graph.size();
  std::vector<float> nn(n, std::numeric_limits<float>::quiet_NaN());
  for (int i = 0; i < n; ++i)
    if (graph.degree(i) > 0) nn[i] = std::sqrt(graph.sqDistBegin(i)[0]);
  return nn;
}

/// radius_factor x the mean of nn over i and its graph neighbours; NaN where none is finite.
inline double ringRadius(const NeighborGraph& graph, const std::vector<float>& nn, int i, double radius_factor) {
  double sp = 0.0;
  int cnt = 0;
  if (std::isfinite(nn[i])) sp += nn[i], ++cnt;
  for (const int* j = graph.begin(i); j != graph.end(i); ++j)
    if (std::isfinite(nn[*j])) sp += nn[*j], ++cnt;
  return cnt == 0 ? std::numeric_limits<double>::quiet_NaN() : radius_factor * sp / cnt;
}

}  // namespace crest::detail
