// PCL-style facade of the curvature-tensor estimator (crest/tensor_curvature.h), used exactly like
// crest::JetCurvatureEstimation (crest/curvature_estimation.h):
//
//   crest::TensorCurvatureEstimation<pcl::PointXYZ, pcl::Normal> est;
//   est.setInputCloud(cloud);
//   est.setKSearch(20);
//   pcl::PointCloud<crest::PointCurvature> out;
//   est.compute(out);
//
// The graph set here gives the normal fits and both difference stages (TensorParams can widen the
// derivative stage).
#pragma once

#include <crest/curvature_estimation.h>
#include <crest/tensor_curvature.h>

namespace crest {

template <typename PointInT, typename PointNT, typename PointOutT = PointCurvature>
class TensorCurvatureEstimation : public CurvatureEstimationBase<PointInT, PointNT, PointOutT> {
 public:
  using Base = CurvatureEstimationBase<PointInT, PointNT, PointOutT>;
  using typename Base::PointCloudOut;

  void setParams(const TensorParams& params) { params_ = params; }
  const TensorParams& getParams() const { return params_; }
  /// Fills `output`; throws std::invalid_argument on missing or inconsistent inputs.
  void compute(PointCloudOut& output) {
    params_.validate();
    this->run(output, [this](CurvatureParams& p) {
      p.method = CurvatureMethod::Tensor;
      p.tensor = params_;
      p.extremality_mode = ExtremalityMode::Off;  // the estimator's own e
    });
  }

 private:
  TensorParams params_;

 public:
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace crest

#ifndef CREST_CURVATURE_ESTIMATION_INSTANTIATE
#define CREST_EXTERN_TENSOR_ESTIMATION(P, N) \
  extern template class crest::TensorCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_EXTERN_TENSOR_ESTIMATION)
#undef CREST_EXTERN_TENSOR_ESTIMATION
#endif
