// The matrix-free heat-kernel Laplacian with the symmetric-closure edges supplied by the caller
// (applyPointLaplacian computes them with graph.missingReverse(); the focal estimator passes
// those of its relabelled graph, see relabel.h).
#pragma once

#include <crest/laplacian.h>

#include <Eigen/Core>

namespace crest {
namespace detail {

/// applyPointLaplacian() for Weights::HeatKernel on `graph` plus the edges `extra` (its
/// missingReverse(), rows in the order the sums should run).
Eigen::MatrixXd applyHeatKernelLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                         const NeighborGraph& extra, const Eigen::Matrix3Xf& normals,
                                         const Eigen::MatrixXd& f, const LaplacianParams& params,
                                         Eigen::VectorXd* area_out);

/// The focal estimator's use of it without the m x N input and output: s_i = -(Delta r)_i . n_i
/// and q_i = -(Delta n)_i . n_i, the same numbers as from applyHeatKernelLaplacian applied to
/// f = [points; normals] (columns of non-finite entries zeroed). `area` receives A_i.
void heatKernelNormalSums(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, const NeighborGraph& extra,
                          const Eigen::Matrix3Xf& normals, const LaplacianParams& params, Eigen::VectorXd& area,
                          Eigen::VectorXd& s, Eigen::VectorXd& q);

}  // namespace detail
}  // namespace crest
