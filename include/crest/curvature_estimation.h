// PCL-style curvature estimators, used the way pcl::NormalEstimationOMP is:
//
//   crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
//   est.setInputCloud(cloud);
//   est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
//   est.setKSearch(20);                 // or setRadiusSearch(r): exactly one of the two
//   pcl::PointCloud<crest::PointCurvature> out;
//   est.compute(out);                   // index-aligned with the input (or with setIndices)
//
// The shared machinery (inputs, indices, neighbour graph, normals, threads, output packing) is
// CurvatureEstimationBase; each estimator is a thin subclass that runs its functional core on
// the packed Matrix3Xf (JetCurvatureEstimation here; the tensor and focal estimators add theirs).
// Explicit instantiations for the common PCL point types live in the library.
#pragma once

#include <crest/curvature_field.h>
#include <crest/jet_fit.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>
#include <crest/point_types.h>

#include <pcl/pcl_base.h>
#include <pcl/point_cloud.h>
#include <pcl/search/search.h>

#include <Eigen/Core>

#include <memory>

namespace crest {

/// Inputs, neighbourhoods, normals and output packing shared by all estimators. Not virtual:
/// subclasses call prepare() and writeOutput() from their own compute().
template <typename PointInT, typename PointNT, typename PointOutT = PointCurvature>
class CurvatureEstimationBase {
 public:
  using PointCloudIn = pcl::PointCloud<PointInT>;
  using PointCloudInConstPtr = typename PointCloudIn::ConstPtr;
  using PointCloudN = pcl::PointCloud<PointNT>;
  using PointCloudNConstPtr = typename PointCloudN::ConstPtr;
  using PointCloudOut = pcl::PointCloud<PointOutT>;
  using SearchMethod = pcl::search::Search<PointInT>;
  using SearchMethodPtr = typename SearchMethod::Ptr;

  void setInputCloud(const PointCloudInConstPtr& cloud) { input_ = cloud; }
  /// Optional normals (one per input point): their signs orient the result and they seed
  /// the fits. Without them normals are estimated (PCA over the graph) and oriented outward
  /// (towards the viewpoint if one was set).
  void setInputNormals(const PointCloudNConstPtr& normals) { normals_ = normals; }
  /// Compute only these points; the output then has one point per index, in this order.
  void setIndices(const pcl::IndicesConstPtr& indices) { indices_ = indices; }
  /// Used to build the neighbour graph (k or radius queries for every input point). Without
  /// one, crest's own FLANN k-d tree is used (faster, same neighbourhoods).
  void setSearchMethod(const SearchMethodPtr& search) { search_ = search; }
  /// k nearest neighbours (self excluded). Mutually exclusive with setRadiusSearch.
  void setKSearch(int k) { k_ = k; }
  /// All neighbours within r. Mutually exclusive with setKSearch.
  void setRadiusSearch(double r) { radius_ = r; }
  /// Reuse a graph over the whole input cloud (k / radius / search method are then ignored).
  void setNeighborGraph(std::shared_ptr<const NeighborGraph> graph) { graph_ = std::move(graph); }
  /// Sensor origin for normal orientation when no input normals are given.
  void setViewPoint(float vx, float vy, float vz) {
    has_viewpoint_ = true;
    viewpoint_ = Eigen::Vector3f(vx, vy, vz);
  }
  /// <= 0: OpenMP default. Results do not depend on it.
  void setNumberOfThreads(int threads) { threads_ = threads; }

  int getKSearch() const { return k_; }
  double getRadiusSearch() const { return radius_; }
  /// The graph used by the last compute() (over the whole input cloud).
  std::shared_ptr<const NeighborGraph> getNeighborGraph() const { return graph_used_; }

 protected:
  struct Prepared {
    Eigen::Matrix3Xf points;   ///< the whole input cloud
    Eigen::Matrix3Xf normals;  ///< oriented normal guesses (NaN where none)
    std::shared_ptr<const NeighborGraph> graph;
  };
  /// Validates the inputs (throws std::invalid_argument like PCL's initCompute errors), packs
  /// the cloud, gets the graph and the normal guesses.
  Prepared prepare();
  /// Index-aligned output: one point per input point (or per index), header copied, NaN fields
  /// and a quality code where the field is invalid; is_dense iff every point is valid.
  void writeOutput(const CurvatureField& field, const Prepared& prep, PointCloudOut& output) const;

  PointCloudInConstPtr input_;
  PointCloudNConstPtr normals_;
  pcl::IndicesConstPtr indices_;
  SearchMethodPtr search_;
  std::shared_ptr<const NeighborGraph> graph_, graph_used_;
  int k_ = 0;
  double radius_ = 0.0;
  int threads_ = 0;
  bool has_viewpoint_ = false;
  Eigen::Vector3f viewpoint_{0, 0, 0};

 public:
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/// Robust jet fitting (see crest/jet_fit.h) behind the PCL-style interface.
template <typename PointInT, typename PointNT, typename PointOutT = PointCurvature>
class JetCurvatureEstimation : public CurvatureEstimationBase<PointInT, PointNT, PointOutT> {
 public:
  using Base = CurvatureEstimationBase<PointInT, PointNT, PointOutT>;
  using typename Base::PointCloudOut;

  void setParams(const JetParams& params) { params_ = params; }
  const JetParams& getParams() const { return params_; }
  /// Fills `output`; throws std::invalid_argument on missing or inconsistent inputs.
  void compute(PointCloudOut& output) {
    const typename Base::Prepared prep = this->prepare();
    const CurvatureField field = estimateJetCurvature(prep.points, *prep.graph, prep.normals, params_, this->threads_);
    this->writeOutput(field, prep, output);
  }

 private:
  JetParams params_;
};

}  // namespace crest

#include <crest/impl/curvature_estimation.hpp>

// The common point types are compiled once, in the library.
#define CREST_CURVATURE_ESTIMATION_TYPES(X)              \
  X(pcl::PointXYZ, pcl::Normal)                          \
  X(pcl::PointXYZI, pcl::Normal)                         \
  X(pcl::PointXYZRGB, pcl::Normal)                       \
  X(pcl::PointXYZRGBA, pcl::Normal)                      \
  X(pcl::PointNormal, pcl::Normal)                       \
  X(pcl::PointXYZ, pcl::PointNormal)                     \
  X(pcl::PointXYZI, pcl::PointNormal)                    \
  X(pcl::PointXYZRGB, pcl::PointNormal)                  \
  X(pcl::PointXYZRGBA, pcl::PointNormal)                 \
  X(pcl::PointNormal, pcl::PointNormal)

#ifndef CREST_CURVATURE_ESTIMATION_INSTANTIATE
#define CREST_EXTERN_CURVATURE_ESTIMATION(P, N)                                   \
  extern template class crest::CurvatureEstimationBase<P, N, crest::PointCurvature>; \
  extern template class crest::JetCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_EXTERN_CURVATURE_ESTIMATION)
#undef CREST_EXTERN_CURVATURE_ESTIMATION
#endif
