// Offline pictures of clouds and crest lines: software splatting with a z-buffer, written as
// PNG. No display, no GPU, no OpenGL: it must run on a headless build machine and in tests.
//
// Points are splatted as screen-space discs with a depth test and shaded from their normals
// (Lambert, two-sided so that a few flipped normals do not punch black holes) or coloured by a
// scalar field with a colour bar. Polylines are drawn on top with a depth test against the
// splats (a small offset towards the camera keeps lines lying on the surface visible): ridges
// red, valleys blue. The projection is orthographic (the sensor view of a depth image: a
// pinhole from the origin) and fitted to the bounding box of everything drawn, so no camera
// distance needs choosing.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace crest {

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3 bytes.

  std::array<std::uint8_t, 3> pixel(int x, int y) const {
    const std::size_t o = (static_cast<std::size_t>(y) * width + x) * 3;
    return {rgb[o], rgb[o + 1], rgb[o + 2]};
  }
};

/// Named viewing directions. World up is +z except for Sensor (image-like view of a scan).
enum class ViewPreset {
  Auto,    ///< three-quarter view: azimuth 30 deg from the front, elevation 25 deg
  Front,   ///< looking along +y (camera on the -y side), z up
  Side,    ///< looking along -x (camera on the +x side), z up
  Top,     ///< looking down -z, y up
  Iso,     ///< looking along (-1, 1, -1) (camera at +x, -y, +z), z up
  Sensor,  ///< pinhole view from the origin along +z with y down: how a depth camera sees its
           ///< image (the only perspective preset; points with z <= 0 are not drawn)
};
/// "auto", "front", "side", "top", "iso", "sensor"; throws std::invalid_argument otherwise.
ViewPreset parseViewPreset(const std::string& name);
const char* toString(ViewPreset v);

/// An explicit camera: orthographic, looking from `eye` towards `target`. The scale is still
/// fitted to the bounding box, so only the direction and the up vector matter.
struct Camera {
  Eigen::Vector3f eye{0.0f, -1.0f, 0.0f};
  Eigen::Vector3f target{0.0f, 0.0f, 0.0f};
  Eigen::Vector3f up{0.0f, 0.0f, 1.0f};  ///< need not be orthogonal to the view direction
};

/// Crest lines (or any polylines) to draw: line segments between vertices.
struct RenderLines {
  Eigen::Matrix3Xf vertices;                 ///< 3 x M positions
  std::vector<std::array<int, 2>> edges;     ///< vertex index pairs
  std::vector<std::uint8_t> vertex_type;     ///< per vertex: 0 ridge (red), 1 valley (blue),
                                             ///< anything else black; empty = all ridges
};

/// What to draw. Pointers may be null; all sizes must agree with `points`.
struct RenderInput {
  const Eigen::Matrix3Xf* points = nullptr;   ///< 3 x N, non-finite columns are skipped
  const Eigen::Matrix3Xf* normals = nullptr;  ///< 3 x N or null: shading from depth instead
  const Eigen::VectorXf* scalar = nullptr;    ///< N values or null: colour by this field
  const RenderLines* lines = nullptr;         ///< polylines drawn on top (may be null)
  double spacing = 0.0;  ///< mean point spacing; <= 0 estimates it (nearest neighbours)
};

/// How to draw it.
struct RenderParams {
  int width = 960;                 ///< pixels (16 .. 16384)
  int height = 720;                ///< pixels (16 .. 16384)
  ViewPreset view = ViewPreset::Auto;
  bool use_camera = false;         ///< true: `camera` overrides `view`
  Camera camera;
  float point_radius_px = 0.0f;    ///< splat radius in pixels; 0 = from the spacing (>= 1)
  float line_width_px = 0.0f;      ///< line width in pixels; 0 = max(2, size / 300)
  float margin = 0.05f;            ///< empty border, fraction of the image size
  std::array<std::uint8_t, 3> background{255, 255, 255};
  std::array<std::uint8_t, 3> surface_color{200, 200, 200};  ///< base colour when shaded
  std::array<std::uint8_t, 3> ridge_color{220, 20, 20};
  std::array<std::uint8_t, 3> valley_color{20, 60, 230};
  /// Scalar colouring range; NaN = from the data (2nd..98th percentile). A range spanning 0
  /// uses a blue-white-red map symmetric about 0 (signed curvature), otherwise viridis-like.
  float scalar_min = std::numeric_limits<float>::quiet_NaN();
  float scalar_max = std::numeric_limits<float>::quiet_NaN();
  bool color_bar = true;           ///< draw the colour bar (scalar colouring only)
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Renders the scene. Throws std::invalid_argument on inconsistent sizes or bad params, and
/// std::runtime_error if nothing finite is left to draw.
Image render(const RenderInput& input, const RenderParams& params = {});

/// Writes an 8-bit RGB PNG atomically (temporary file in the target folder, then rename).
/// Throws std::runtime_error("<path>: <problem>") on failure.
void writePng(const std::string& path, const Image& image);

/// Reads an 8-bit RGB or RGBA PNG (alpha dropped); for tests and for checking outputs.
/// Throws std::runtime_error("<path>: <problem>").
Image readPng(const std::string& path);

}  // namespace crest
