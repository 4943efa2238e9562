// CurvatureField storage allocated but not filled, for a pass that writes every entry of every
// point itself: its threads then touch the pages first, in parallel (CurvatureField::resize's
// NaN fill of ~64 MB at 1M points ran in one thread and took every page fault there).
#pragma once

#include <crest/curvature_field.h>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace crest::detail {

// allocateField must size every member: a member added to CurvatureField has to be added there.
static_assert(sizeof(CurvatureField) == 3 * sizeof(Eigen::Matrix3Xf) + 7 * sizeof(Eigen::VectorXf) +
                                            sizeof(std::vector<std::uint8_t>),
              "allocateField does not know every CurvatureField member");

/// Every member sized for n points; values unspecified (quality included).
inline void allocateField(CurvatureField& f, int n) {
  for (Eigen::Matrix3Xf* m : {&f.normal, &f.t_max, &f.t_min}) m->resize(3, n);
  for (Eigen::VectorXf* v : {&f.k_max, &f.k_min, &f.e_max, &f.e_min, &f.residual, &f.sigma_k_max, &f.sigma_k_min})
    v->resize(n);
  f.quality.resize(n);
}

}  // namespace crest::detail
