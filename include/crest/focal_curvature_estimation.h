// PCL-style facade of the focal-surface estimator (crest/focal_curvature.h), used exactly like
// crest::JetCurvatureEstimation (crest/curvature_estimation.h):
//
//   crest::FocalCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
//   est.setInputCloud(cloud);
//   est.setKSearch(20);
//   pcl::PointCloud<crest::PointCurvature> out;
//   est.compute(out);
//
// The graph set here gives the focal Jacobian neighbourhoods and the normal fits; the Laplacian
// widens it to its kernel support by itself (laplacianGraph).
#pragma once

#include <crest/curvature_estimation.h>
#include <crest/focal_curvature.h>

namespace crest {

template <typename PointInT, typename PointNT, typename PointOutT = PointCurvature>
class FocalCurvatureEstimation : public CurvatureEstimationBase<PointInT, PointNT, PointOutT> {
 public:
  using Base = CurvatureEstimationBase<PointInT, PointNT, PointOutT>;
  using typename Base::PointCloudOut;

  void setParams(const FocalParams& params) { params_ = params; }
  const FocalParams& getParams() const { return params_; }
  /// Fills `output`; throws std::invalid_argument on missing or inconsistent inputs.
  void compute(PointCloudOut& output) {
    params_.validate();
    this->run(output, [this](CurvatureParams& p) {
      p.method = CurvatureMethod::Focal;
      p.focal = params_;
      p.extremality_mode = ExtremalityMode::Off;  // the estimator's own e
    });
  }

 private:
  FocalParams params_;

 public:
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace crest

#ifndef CREST_CURVATURE_ESTIMATION_INSTANTIATE
#define CREST_EXTERN_FOCAL_ESTIMATION(P, N) \
  extern template class crest::FocalCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_EXTERN_FOCAL_ESTIMATION)
#undef CREST_EXTERN_FOCAL_ESTIMATION
#endif
