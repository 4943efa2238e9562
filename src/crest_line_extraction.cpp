// Explicit instantiations of CrestLineExtraction for the common point types, and the
// PointCurvature -> CurvatureField conversion.
#include <crest/crest_line_extraction.h>

#include <cmath>

namespace crest {

CurvatureField toCurvatureField(const pcl::PointCloud<PointCurvature>& cloud) {
  const int n = static_cast<int>(cloud.size());
  CurvatureField f;
  f.resize(n, EstimateQuality::Ok);
  for (int i = 0; i < n; ++i) {
    const PointCurvature& p = cloud[i];
    f.normal.col(i) << p.normal_x, p.normal_y, p.normal_z;
    f.t_max.col(i) << p.tmax_x, p.tmax_y, p.tmax_z;
    f.t_min.col(i) << p.tmin_x, p.tmin_y, p.tmin_z;
    f.k_max[i] = p.k_max;
    f.k_min[i] = p.k_min;
    f.e_max[i] = p.e_max;
    f.e_min[i] = p.e_min;
    f.residual[i] = p.residual;
    f.quality[i] = static_cast<std::uint8_t>(p.quality);
    const bool finite = f.normal.col(i).allFinite() && f.t_max.col(i).allFinite() && f.t_min.col(i).allFinite() &&
                        std::isfinite(p.k_max) && std::isfinite(p.k_min) && std::isfinite(p.e_max) &&
                        std::isfinite(p.e_min);
    if (p.quality != 0 || !finite)
      f.invalidate(i, p.quality != 0 ? static_cast<EstimateQuality>(p.quality) : EstimateQuality::FitFailed);
  }
  return f;
}

}  // namespace crest

#define CREST_INSTANTIATE_CrestLineExtraction(T) template class crest::CrestLineExtraction<T>;
CREST_CRESTLINE_POINT_TYPES(CREST_INSTANTIATE_CrestLineExtraction)
