// Explicit instantiations of the PCL-style estimators for the common point types, so users
// including crest/curvature_estimation.h do not compile the template bodies themselves.
#define CREST_CURVATURE_ESTIMATION_INSTANTIATE
#include <crest/curvature_estimation.h>

#define CREST_INSTANTIATE_CURVATURE_ESTIMATION(P, N)                       \
  template class crest::CurvatureEstimationBase<P, N, crest::PointCurvature>; \
  template class crest::JetCurvatureEstimation<P, N, crest::PointCurvature>;
CREST_CURVATURE_ESTIMATION_TYPES(CREST_INSTANTIATE_CURVATURE_ESTIMATION)
