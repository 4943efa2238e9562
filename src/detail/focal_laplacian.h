// The matrix-free heat-kernel Laplacian with the symmetric-closure edges supplied by the caller
// (applyPointLaplacian computes them with graph.missingReverse(); the focal estimator passes
// those of its relabelled graph, see focal_reorder.h).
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

}  // namespace detail
}  // namespace crest
