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

/// The robust second pass of the PCA normals (refitOutlierPlanes): scan spikes and mixed pixels
/// land in the 20 nearest neighbours and tilt PCA planes (5k ellipsoid, 5 % spikes in bursts of 8:
/// 300 normals off by > 10 degrees, 51 by > 30), and a jet started 85 degrees off does not come
/// back (tests/test_jet_robustness.cpp). A plane is suspicious when a point lies > `trigger`
/// robust sigmas off it, or its surface variation is high (a burst tilts the plane until no single
/// residual stands out). A suspicious plane is re-fitted as a least-quantile plane on a wider set
/// than the one-ring (`score_factor`: a burst of mixed pixels can hold half of the 20 nearest):
/// candidates are the point's own PCA normal, its neighbours' and those of every triangle of the
/// point and two neighbours (RANSAC's minimal samples, all of them: deterministic), each scored by
/// the `keep`-quantile of its absolute residuals over the set; `concentration_steps`
/// least-trimmed-squares steps refine the best; the new normal is the PCA of the set's points
/// within `inlier_cut` sigmas. It is
/// kept only if it drops a clear outlier, and not where the dropped points form a crease (the
/// PCA normal between two faces is the better frame for the jets at a sharp edge). Clean smooth
/// clouds never trigger: their PCA normals, and the pipeline's output, stay bit for bit.
struct RobustPlaneParams {
  bool enabled = true;           ///< false: plain PCA normals
  /// The pass runs only on clouds whose median surface variation reaches this (noise of ~0.05 x
  /// spacing and more at 20 neighbours; clean samples read 0 on planes, 0.0002-0.004 on curved
  /// surfaces, noise of 0.2 x spacing 0.012).
  double min_cloud_variation = 1e-3;
  double trigger = 4.0;          ///< max |residual - median| / robust sigma that triggers a re-fit
  /// The robust sigma of the trigger is at least trigger_floor x the rms distance of the
  /// neighbourhood from its mean: on a clean curved patch the plane residuals are curvature
  /// heights (k r^2 / 2, up to ~0.5 k R x the extent), which must not count as outliers, while a
  /// spike of one spacing is ~0.6 of the extent of 20 neighbours.
  double trigger_floor = 0.1;
  /// Also suspicious: surface variation above max(variation_trigger, variation_trigger_ratio x
  /// the cloud's median variation). A burst of outliers tilts the plane until no single residual
  /// stands out, but it leaves a variation of 0.015-0.25 (median ~0.08; 5k and 20k samples, 20
  /// neighbours); smooth clean samples stay below 0.005 at 20k, 0.015 at 5k (0.045 on the
  /// rounded box's corners), while noise of 0.2 x spacing gives a median of ~0.012 (p99 0.03).
  double variation_trigger = 0.02;
  double variation_trigger_ratio = 3.5;
  double keep = 0.6;              ///< fraction of the scoring set the candidate planes are scored on
  /// The set the plane is fitted on: the nearest score_factor x (degree + 1) points of the
  /// two-ring (the one-ring first); 1 keeps it to the one-ring (as at 7d6476a). Over the one-ring,
  /// 5 % mixed-pixel bursts of 8 cost the 20k ellipsoid's rim P / R 0.898 / 0.895, and on a noisy
  /// 90-degree roof the few points of the other face rarely formed the plane the crease guard
  /// looks for (38 of 91 ridge normals tilted); with 2: 0.908 / 0.930 and 3 of 91. 3 reads no better
  /// (5k normal error histograms, tests/test_normals.cpp) at ~15 % more time.
  double score_factor = 2.0;
  double inlier_cut = 2.5;       ///< final inliers: |residual| <= inlier_cut x the trimmed sigma
  /// A re-fit is kept only if some point lies more than outlier_sigmas x sigma off the re-fitted
  /// plane, sigma at least cloud_sigma_factor x sqrt(median variation x this trace) (the cloud's
  /// noise; the factor makes up for PCA's fitting of the noise): on pure noise a plane fitted to
  /// 60 % of ~20 points leans at random and its cut-off tail is no outlier.
  double outlier_sigmas = 5.0;
  double cloud_sigma_factor = 1.1;
  /// Clean-edge guard: when the kept points' sigma is below clean_sigma x the neighbourhood's rms
  /// extent (noise-free data), points are dropped only if the nearest of them lies at least
  /// clean_gap x the extent off the plane (a spike of one spacing is ~0.6 x the extent of 20
  /// neighbours; the other face of a clean sharp edge rises from 0 at the edge).
  double clean_sigma = 0.03;
  double clean_gap = 0.3;
  /// Crease guard: when >= crease_min_points points are left out and they lie on a plane of their own
  /// (variation below crease_variation) at more than acos(crease_cos) to the kept one, the point
  /// is on a sharp edge and keeps its first-pass normal.
  int crease_min_points = 5;
  double crease_variation = 0.02;
  double crease_cos = 0.5;
  /// Crease guard for any number of points left out: the median |cos| between their own
  /// first-pass normals and the re-fitted one below crease_normal_cos (~35 degrees).
  double crease_normal_cos = 0.82;
  int concentration_steps = 2;   ///< least-trimmed-squares steps after the best candidate
};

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
  RobustPlaneParams robust;              ///< re-fit of PCA planes that outliers pull (refitOutlierPlanes)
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

/// The robust second pass (RobustPlaneParams): re-fits the planes of `r` that outliers pull, in
/// place (normal, surface variation); points whose fit is not suspicious keep their PCA normal bit
/// for bit. Reads the neighbours' first-pass normals only, so the result does not depend on the
/// thread count. Returns the number of points re-fitted. Each re-fitted normal keeps the sign of
/// the one it replaces, so it can run after the orientation (estimateNormals does).
int refitOutlierPlanes(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, NormalResult& r,
                       const RobustPlaneParams& params = {}, int threads = 0);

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

/// The whole step: PCA normals, orientation chosen by params (on the PCA normals), then the robust
/// re-fit of suspicious planes (params.robust), which keeps the orientation.
NormalResult estimateNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const NormalParams& params = {},
                             const std::vector<std::array<int, 3>>* triangles = nullptr);

}  // namespace crest
