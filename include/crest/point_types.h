// crest's PCL point type for per-point curvature, registered with PCL so clouds of it can be
// copied, filtered and saved with PCL's own tools (field names as in `crest curvature`).
#pragma once

#include <crest/curvature_field.h>

#include <pcl/memory.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include <cstdint>
#include <limits>

namespace crest {

/// Position, outward normal, principal curvatures k_max >= k_min with their unit directions,
/// extremalities e = dk/ds along the stored direction, fit residual, EstimateQuality
/// (0 = valid; invalid points hold NaN in every float field but x, y, z) and the predicted
/// standard deviations of k_max, k_min (CurvatureField::sigma_k_*: jets fill them, the tensor
/// and focal estimators leave NaN; the crest significance test reads them on noisy clouds).
///
/// Layout: 16-byte aligned, 96 bytes: x y z + pad, normal + pad, 11 floats, quality (one byte,
/// as `crest curvature` writes it: PCD type U size 1, PLY uchar, so its files load into this type
/// with the quality kept; PCL matches fields by name and type), the sigma_k floats, padding (all
/// padding named and zeroed, so copies and byte comparisons see no garbage; not PCD fields). The
/// offsets of the older fields did not move (the struct grew from 80 bytes). A default-constructed
/// point is "not estimated" (NaN fields, quality FitFailed), so a file without the sigma_k fields
/// loads with NaN sigma_k (consumers fall back), never with a silent zero.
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
  std::uint8_t quality;  ///< EstimateQuality
  std::uint8_t padding_quality_[3];
  float sigma_k_max;
  float sigma_k_min;
  float padding_[2];

  PointCurvature() {
    constexpr float nan = std::numeric_limits<float>::quiet_NaN();
    x = y = z = 0.0f;
    data[3] = 1.0f;
    normal_x = normal_y = normal_z = nan;
    data_n[3] = 0.0f;
    k_max = k_min = e_max = e_min = residual = sigma_k_max = sigma_k_min = nan;
    tmax_x = tmax_y = tmax_z = tmin_x = tmin_y = tmin_z = nan;
    quality = static_cast<std::uint8_t>(EstimateQuality::FitFailed);  // not estimated
    padding_quality_[0] = padding_quality_[1] = padding_quality_[2] = 0;
    padding_[0] = padding_[1] = 0.0f;
  }
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};
// The library and its users must agree on the layout (the estimators are compiled in the
// library, the clouds allocated by the user): no field may widen it or add padding unnoticed.
static_assert(sizeof(PointCurvature) == 96 && alignof(PointCurvature) == 16, "PointCurvature layout changed");

}  // namespace crest

POINT_CLOUD_REGISTER_POINT_STRUCT(crest::PointCurvature,
    (float, x, x)(float, y, y)(float, z, z)
    (float, normal_x, normal_x)(float, normal_y, normal_y)(float, normal_z, normal_z)
    (float, k_max, k_max)(float, k_min, k_min)
    (float, tmax_x, tmax_x)(float, tmax_y, tmax_y)(float, tmax_z, tmax_z)
    (float, tmin_x, tmin_x)(float, tmin_y, tmin_y)(float, tmin_z, tmin_z)
    (float, e_max, e_max)(float, e_min, e_min)
    (float, residual, residual)(std::uint8_t, quality, quality)
    (float, sigma_k_max, sigma_k_max)(float, sigma_k_min, sigma_k_min))
