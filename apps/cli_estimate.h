// The curvature stage shared by `crest curvature` and `crest extract` (app-private): options,
// the run with its degenerate-input checks, and the per-point output file.
#pragma once

#include "cli_common.h"

#include "crest/curvature.h"
#include "crest/io.h"

namespace crest {
namespace cli {

/// -k/--knn, --radius, --method, --degree, --robust, --noisy-scale, --extremality.
std::vector<Option> estimateOptions();

/// CurvatureParams from the options above plus --threads (validated: bad values are UsageError).
CurvatureParams curvatureParams(const Args& args);

/// One line for --verbose: "knn k = 20, method jet (degree 4, robust tukey), threads 0".
std::string describe(const CurvatureParams& p);

/// Adds the parameters to a JSON object under construction.
void describe(const CurvatureParams& p, Json& j);

/// Runs computeCurvature on what was read from `path`. Inputs it cannot work on (fewer finite
/// points than the neighbourhood needs; a library refusal of the data) become DataError naming
/// the file. Stage times are added to `times`. Unless `quiet`, warns on stderr when fewer than
/// half of the finite points could be estimated (usually a neighbourhood too small for the fit).
CurvatureResult estimateCurvature(const std::string& path, const SurfaceData& s, CurvatureParams p,
                                  ProgressBar& bar, StageTimes& times, bool quiet);

/// The per-point columns after x y z, in this order: nx ny nz k_max k_min tmax_x tmax_y tmax_z
/// tmin_x tmin_y tmin_z e_max e_min (float), quality (uchar, 0 = ok), residual, sigma_k_max,
/// sigma_k_min (float; NaN where the estimator has no fit covariance).
std::vector<Column> curvatureColumns(const CurvatureField& f);

/// nx ny nz columns of a 3 x N normal matrix.
std::vector<Column> normalColumns(const Eigen::Matrix3Xf& normals);

/// Writes the per-point file (.ply, .pcd, .xyz/.txt/.csv) index-aligned with the input; an
/// organized input keeps its width x height.
void writeCurvatureFile(const std::string& out, const SurfaceData& s, const CurvatureField& f,
                        PlyEncoding enc);

/// Output extensions of the per-point file.
inline const std::vector<std::string>& pointFileExtensions() {
  static const std::vector<std::string> e{"ply", "pcd", "xyz", "txt", "csv"};
  return e;
}

}  // namespace cli
}  // namespace crest
