// Explicit instantiations of the focal and tensor PCL-style estimators for the common point types
// (the jet estimator and the shared base are instantiated in curvature_estimation_instantiate.cpp).
#define CREST_CURVATURE_ESTIMATION_INSTANTIATE
#include <crest/focal_curvature_estimation.h>
#include <crest/tensor_curvature_estimation.h>

#define CREST_INSTANTIATE_FAST_ESTIMATION(P, N)                            \
  template class crest::FocalCurvatureEstimation<P, N, crest::PointCurvature>; \
  template class crest::TensorCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_INSTANTIATE_FAST_ESTIMATION)
