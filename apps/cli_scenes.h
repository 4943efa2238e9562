// Synthetic sample scenes for data/ (app-private): a CAD-like part sampled like a scan, a smooth
// free-form blob, and an organized depth image ray-cast from a pinhole camera. Generated, not downloaded, so every
// sample file can be rebuilt bit for bit by scripts/make_data.sh.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace crest {
namespace cli {

struct SceneParams {
  int count = 5000;              ///< part, blob: number of samples
  std::uint64_t seed = 1;        ///< same seed, same scene
  double noise = 0.0;            ///< part, blob: sigma along the normal, x mean spacing;
                                 ///< depth_scene: sigma of the depth noise at 1 m, in mm (grows as z^2)
  double outlier_fraction = 0.0; ///< part: uniform outliers in the grown bounding box;
                                 ///< depth_scene: fraction of valid pixels dropped to NaN
  int width = 200, height = 150; ///< depth_scene image size
};

struct Scene {
  Eigen::Matrix3Xf points;   ///< 3 x N (NaN columns for depth pixels without a return)
  Eigen::Matrix3Xf normals;  ///< exact outward normals (NaN where no point), or 3 x 0
  int width = 0, height = 0; ///< organized scenes: width x height == N; else 0
};

std::vector<std::string> sceneNames();  ///< "part", "blob", "depth_scene"
bool isScene(const std::string& name);
/// Throws std::invalid_argument for an unknown name.
Scene makeScene(const std::string& name, const SceneParams& p);

/// One crest line the part's geometry has, for scoring what `crest extract` finds on it: a dense
/// polyline (samples at most `step` apart) along a sharp edge, or along the middle of a rounded
/// edge, whose constant k_max leaves the crest anywhere across it: `half_width` is how far (in
/// space) a found line may sit from `points` and still be on the feature (0 on a sharp edge, the
/// half chord of the rounded arc otherwise).
struct SceneFeature {
  Eigen::Matrix3Xd points;
  bool ridge = true;  ///< convex (ridge) or concave (valley)
  double half_width = 0;
};
/// The part's features: its sharp top and bottom rims, the groove's sharp rims and floor edges,
/// the boss's concave base (valleys: the groove floor edges and the boss base), the middles of
/// the four rounded vertical edges and of the boss's top fillet. Same geometry as
/// makeScene("part", ...) whatever its count, seed or noise.
std::vector<SceneFeature> partFeatures(double step = 0.002);

}  // namespace cli
}  // namespace crest
