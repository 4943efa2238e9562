// crest's PCL point type for per-point curvature, registered with PCL so clouds of it can be
// copied, filtered and saved with PCL's own tools (field names as in `crest curvature`).
#pragma once

#include <pcl/memory.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include <cstdint>

namespace crest {

/// Position, outward normal, principal curvatures k_max >= k_min with their unit directions,
/// extremalities e = dk/ds along the stored direction, fit residual and EstimateQuality
/// (0 = valid; invalid points hold NaN in every float field but x, y, z).
struct EIGEN_ALIGN16 PointCurvature {
  PCL_ADD_POINT4D;
  PCL_ADD_NORMAL4D;
  float k_max;
  float k_min;
  float tmax_x, tmax_y, tmax_z;
  float tmin_x, tmin_y, tmin_z;
  float e_max;
  float e_min;
  float residual;
  std::uint32_t quality;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace crest

POINT_CLOUD_REGISTER_POINT_STRUCT(crest::PointCurvature,
    (float, x, x)(float, y, y)(float, z, z)
    (float, normal_x, normal_x)(float, normal_y, normal_y)(float, normal_z, normal_z)
    (float, k_max, k_max)(float, k_min, k_min)
    (float, tmax_x, tmax_x)(float, tmax_y, tmax_y)(float, tmax_z, tmax_z)
    (float, tmin_x, tmin_x)(float, tmin_y, tmin_y)(float, tmin_z, tmin_z)
    (float, e_max, e_max)(float, e_min, e_min)
    (float, residual, residual)(std::uint32_t, quality, quality))
