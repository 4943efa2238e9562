// PCL-style curvature estimators, used the way pcl::NormalEstimationOMP is:
//
//   crest::JetCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
//   est.setInputCloud(cloud);
//   est.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
//                                       // optional: without it crest's own k-d tree (faster)
//   est.setKSearch(20);                 // or setRadiusSearch(r): exactly one of the two
//   pcl::PointCloud<crest::PointCurvature> out;
//   est.compute(out);                   // index-aligned with the input (or with setIndices:
//                                       // one output point per index, as pcl::Feature)
//
// The shared machinery (inputs, indices, PCL search method, output packing) is
// CurvatureEstimationBase; each estimator is a thin subclass that says which method and
// parameters computeCurvature runs (JetCurvatureEstimation here; the tensor and focal estimators
// add theirs). The stages are computeCurvature's (crest/curvature.h): the same graph, normals,
// Morton reorder (setReorder) and estimator, on the packed Matrix3Xf.
// Explicit instantiations for the common PCL point types live in the library.
#pragma once

#include <crest/curvature.h>
#include <crest/curvature_field.h>
#include <crest/extremality.h>
#include <crest/indices.h>
#include <crest/jet_fit.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>
#include <crest/point_types.h>

#include <pcl/pcl_base.h>
#include <pcl/point_cloud.h>
#include <pcl/search/search.h>

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <type_traits>
#include <vector>

namespace crest {

static_assert(std::is_same_v<pcl::Indices, std::vector<int>>, "crest reads pcl::Indices as std::vector<int>");

/// Inputs, neighbourhoods, normals and output packing shared by all estimators. Not virtual:
/// subclasses call run() from their own compute() with the method and parameters they run.
///
/// Neighbourhoods are always k-d tree (or search method) ones, also on organized clouds: for a
/// depth image pass buildOrganizedNeighborGraph() through setNeighborGraph (what
/// computeCurvature does for organized input).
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
  /// (towards the viewpoint if one was set). Where a given normal is NaN or zero (at a finite
  /// point), the PCA normal is used, signed like the given normals of its neighbours.
  void setInputNormals(const PointCloudNConstPtr& normals) { normals_ = normals; }
  /// Estimate only these points, as pcl::Feature does: output.size() == indices->size(), output
  /// point r belongs to input point (*indices)[r] (each index once: a repeated or out-of-range
  /// index throws; empty indices give an empty output). The whole input cloud stays the search
  /// surface: the neighbour graph and the normal guesses (PCA + orientation, which propagates
  /// over the whole cloud) cover every point; the jets are fitted only at the indexed points and
  /// at what their refits and, where it runs, the extremality post-pass read
  /// (CurvatureInput::indices), so an indexed point gets the same numbers, bit for bit,
  /// as in a whole-cloud compute() - except that the cloud-level noise switches (JetParams::
  /// noisy_scale Auto, ExtremalityMode::Auto) read the subset's jets instead of the whole
  /// cloud's: a subset much cleaner or noisier than the rest (a clean region of a noisy scan) may
  /// switch differently; set both explicitly to pin them. The tensor and focal estimators still
  /// estimate every point (their second stages read every neighbour's first-stage result) and
  /// output the subset. Points that cannot be estimated: NaN fields and a quality code.
  /// There is no setSearchSurface: the input cloud is the surface.
  /// Cost: a compact subset saves most of the jets (300k ellipsoid, a 10 % cap: 1.6x faster
  /// than the whole cloud clean, 3.8x noisy); a sparse one little, since each refit reads its
  /// 20 neighbours' first jets (a random 10 % needs them at ~88 % of the cloud: 1.06x clean) and
  /// the post-pass rings of a random subset cover the cloud (noisy: ~ the whole cloud's cost).
  void setIndices(const pcl::IndicesConstPtr& indices) { indices_ = indices; }
  /// Used to build the neighbour graph (k or radius queries for every input point). Without
  /// one, crest's own FLANN k-d tree is used (faster, same neighbourhoods).
  void setSearchMethod(const SearchMethodPtr& search) { search_ = search; }
  /// k nearest neighbours (self excluded; 0 = not used). Mutually exclusive with setRadiusSearch.
  void setKSearch(int k) { k_ = k; }
  /// All neighbours within r (0 = not used). Mutually exclusive with setKSearch.
  void setRadiusSearch(double r) { radius_ = r; }
  /// Reuse a graph over the whole input cloud (k / radius / search method are then ignored;
  /// the stages run in its numbering: no reordering).
  void setNeighborGraph(std::shared_ptr<const NeighborGraph> graph) { graph_ = std::move(graph); }
  /// Sensor origin for normal orientation when no input normals are given.
  void setViewPoint(float vx, float vy, float vz) {
    has_viewpoint_ = true;
    viewpoint_ = Eigen::Vector3f(vx, vy, vz);
  }
  /// <= 0: OpenMP default. Results do not depend on it.
  void setNumberOfThreads(int threads) { threads_ = threads; }
  /// Run the stages on a Morton-sorted copy of the cloud when the graph is built here (default
  /// on, as CurvatureParams::reorder): speed only, the output is the same (up to the order of
  /// exactly tied neighbour distances) and index-aligned with the input either way.
  void setReorder(bool reorder) { reorder_ = reorder; }

  int getKSearch() const { return k_; }
  double getRadiusSearch() const { return radius_; }
  bool getReorder() const { return reorder_; }
  /// The graph used by the last compute() (over the whole input cloud, in input numbering).
  std::shared_ptr<const NeighborGraph> getNeighborGraph() const { return graph_used_; }

 protected:
  /// Validates the inputs (throws std::invalid_argument naming the problem, where PCL's
  /// initCompute logs), packs the cloud, runs computeCurvature with the parameters `configure`
  /// sets (method, its parameters, extremality mode) and writes
  /// the index-aligned output: one point per input point (or per index, the cloud organized only
  /// without indices), header copied, NaN fields and a quality code where the estimate is
  /// invalid; is_dense iff every output point is valid.
  void run(PointCloudOut& output, const std::function<void(CurvatureParams&)>& configure);

  PointCloudInConstPtr input_;
  PointCloudNConstPtr normals_;
  pcl::IndicesConstPtr indices_;
  SearchMethodPtr search_;
  std::shared_ptr<const NeighborGraph> graph_, graph_used_;
  int k_ = 0;
  double radius_ = 0.0;
  int threads_ = 0;
  bool reorder_ = true;
  bool has_viewpoint_ = false;
  Eigen::Vector3f viewpoint_{0, 0, 0};

 private:
  std::shared_ptr<const NeighborGraph> searchGraph(const Eigen::Matrix3Xf& points, const std::vector<int>& visit);

 public:
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/// Robust jet fitting (see crest/jet_fit.h) behind the PCL-style interface. With its own graph
/// (no setNeighborGraph / setSearchMethod) it runs exactly what computeCurvature runs (one
/// kNN search jet_neighbors wide for the first jets, Morton reorder): without input normals the
/// same output, bit for bit, as computeCurvature with the same k (or radius), JetParams and
/// viewpoint, so the same crest lines as `crest extract`.
template <typename PointInT, typename PointNT, typename PointOutT = PointCurvature>
class JetCurvatureEstimation : public CurvatureEstimationBase<PointInT, PointNT, PointOutT> {
 public:
  using Base = CurvatureEstimationBase<PointInT, PointNT, PointOutT>;
  using typename Base::PointCloudOut;

  void setParams(const JetParams& params) { params_ = params; }
  const JetParams& getParams() const { return params_; }
  /// The extremality post-pass after the jets (crest/extremality.h), as
  /// CurvatureParams::extremality_mode: Auto (default) on noisy clouds only, On always, Off the
  /// jets' own e. Any mode gives what computeCurvature gives with the same mode.
  void setExtremalityMode(ExtremalityMode mode) { extremality_mode_ = mode; }
  ExtremalityMode getExtremalityMode() const { return extremality_mode_; }
  /// Fills `output`; throws std::invalid_argument on missing or inconsistent inputs.
  void compute(PointCloudOut& output) {
    params_.validate();
    this->run(output, [this](CurvatureParams& p) {
      p.method = CurvatureMethod::Jet;
      p.jet = params_;
      p.extremality_mode = extremality_mode_;
    });
  }

 private:
  JetParams params_;
  ExtremalityMode extremality_mode_ = ExtremalityMode::Auto;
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
  X(pcl::PointNormal, pcl::PointNormal)                 \
  X(pcl::PointXYZINormal, pcl::Normal)                   \
  X(pcl::PointXYZINormal, pcl::PointXYZINormal)          \
  X(pcl::PointXYZRGBNormal, pcl::Normal)                 \
  X(pcl::PointXYZRGBNormal, pcl::PointXYZRGBNormal)

#ifndef CREST_CURVATURE_ESTIMATION_INSTANTIATE
#define CREST_EXTERN_CURVATURE_ESTIMATION(P, N)                                   \
  extern template class crest::CurvatureEstimationBase<P, N, crest::PointCurvature>; \
  extern template class crest::JetCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_EXTERN_CURVATURE_ESTIMATION)
#undef CREST_EXTERN_CURVATURE_ESTIMATION
#endif
