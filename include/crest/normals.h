// Normal estimation with consistent outward orientation.
// PCA normals (Hoppe et al. 1992), oriented by the sensor viewpoint for scans, by face winding
// for triangle soups, or by minimum-spanning-tree propagation on the neighbour graph with edge
// weight 1 - |n_i . n_j| (Hoppe et al.; the tree by parallel Boruvka rounds), then flipped per
// connected component so they point outward.
#pragma once

#include <crest/neighbor_graph.h>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

namespace crest {

struct NormalParams {
  enum class Orientation {
    Auto,       ///< viewpoint if one is given, else faces if given, else MST propagation
    Viewpoint,  ///< towards `viewpoint`
    Faces,      ///< from the winding of the faces touching each point
    Mst,        ///< Hoppe-style propagation, then global outward flip
    None        ///< leave the PCA sign
  };
  Orientation orientation = Orientation::Auto;
  bool has_viewpoint = false;            ///< a sensor origin is known (scans)
  Eigen::Vector3f viewpoint{0, 0, 0};    ///< sensor origin, used when has_viewpoint
  int min_neighbors = 3;                 ///< fewer neighbours: the point gets no normal
  int threads = 0;                       ///< <= 0: OpenMP default
};

/// Per point: unit normal (NaN if none) and surface variation lambda0 / (l0 + l1 + l2).
struct NormalResult {
  Eigen::Matrix3Xf normals;
  Eigen::VectorXf surface_variation;
  std::vector<std::uint8_t> valid;
  int countValid() const;
};

/// PCA normals over each point's graph neighbourhood (the point included), unoriented.
NormalResult estimatePcaNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                int min_neighbors = 3, int threads = 0);

/// Flips normals towards the viewpoint: n . (viewpoint - p) >= 0.
void orientTowardsViewpoint(const Eigen::Matrix3Xf& points, const Eigen::Vector3f& viewpoint,
                            Eigen::Matrix3Xf& normals);

/// Orients by face winding: each point takes the sign of the area-weighted sum of the normals
/// of its incident triangles (triangles index `points`).
void orientByFaces(const Eigen::Matrix3Xf& points, const std::vector<std::array<int, 3>>& triangles,
                   Eigen::Matrix3Xf& normals);

/// Hoppe-style propagation along a minimum spanning forest of the graph (edges taken both ways,
/// weight 1 - |n_i . n_j|), one tree per connected component, each component flipped so that
/// its normals point outward (the sign of the sum of n . (p - centroid)). `threads` <= 0: OpenMP
/// default; the result does not depend on it.
void orientByPropagation(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, Eigen::Matrix3Xf& normals,
                         int threads = 0);

/// The whole step: PCA normals, then orientation chosen by params.
NormalResult estimateNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const NormalParams& params = {},
                             const std::vector<std::array<int, 3>>* triangles = nullptr);

}  // namespace crest
