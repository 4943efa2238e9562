// Picture options shared by `crest render` and `crest extract --render` (app-private).
#pragma once

#include "cli_common.h"

#include "crest/io.h"
#include "crest/neighbor_graph.h"
#include "crest/normals.h"
#include "crest/render.h"

namespace crest {
namespace cli {

/// The view options; `prefix` distinguishes them where a command has other size-like options.
inline std::vector<Option> viewOptions() {
  const RenderParams d;
  return {
      {"view", 0, "NAME", "auto (sensor for depth images)",
       "auto (three-quarter), front, side, top, iso, or sensor (as the\ndepth camera saw it)"},
      {"camera", 0, "EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]", "",
       "explicit camera: eye, target and optional up vector (default up\n+z); orthographic, "
       "fitted to the bounding box; overrides --view"},
      {"size", 0, "WxH", std::to_string(d.width) + "x" + std::to_string(d.height), "picture size in pixels"},
      {"point-size", 0, "PX", "0 (from the spacing)", "splat radius in pixels"},
      {"line-width", 0, "PX", "0 (max(2, size/300))", "line width in pixels"},
  };
}

inline RenderParams renderParams(const Args& a, bool organized) {
  RenderParams p;
  std::tie(p.width, p.height) = a.size("size", {p.width, p.height}, 16, 16384);
  p.view = organized ? ViewPreset::Sensor : ViewPreset::Auto;
  if (a.has("view")) {
    const std::string v = a.choice("view", "auto", {"auto", "front", "side", "top", "iso", "sensor"});
    p.view = parseViewPreset(v);
  }
  if (a.has("camera")) {
    const auto c = a.numbers("camera", 6, 9, "6 or 9 comma-separated numbers EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ]");
    if (c.size() != 6 && c.size() != 9)
      throw UsageError("--camera: expected 6 or 9 comma-separated numbers, got " + std::to_string(c.size()));
    p.use_camera = true;
    p.camera.eye = Eigen::Vector3d(c[0], c[1], c[2]).cast<float>();
    p.camera.target = Eigen::Vector3d(c[3], c[4], c[5]).cast<float>();
    if (c.size() == 9) p.camera.up = Eigen::Vector3d(c[6], c[7], c[8]).cast<float>();
    if ((p.camera.eye - p.camera.target).norm() == 0.0f)
      throw UsageError("--camera: the eye and the target must differ");
  }
  p.point_radius_px = static_cast<float>(a.number("point-size", 0.0, 0.0, 100.0));
  p.line_width_px = static_cast<float>(a.number("line-width", 0.0, 0.0, 100.0));
  return p;
}

/// Normals to shade with: the given ones, else unoriented PCA normals (shading is two-sided).
inline Eigen::Matrix3Xf shadingNormals(const SurfaceData& s, int threads) {
  if (s.hasNormals()) return s.normals;
  const NeighborGraph g = s.organized()
                              ? buildOrganizedNeighborGraph(s.points, s.width, s.height, {}, 12)
                              : buildNeighborGraph(s.points, NeighborhoodParams::knn(12), threads);
  return estimatePcaNormals(s.points, g, 3, threads).normals;
}

/// The vertex and edge elements of a PLY file, as crest's own outputs write them: every
/// scalar vertex property by name, and the edges (vertex1, vertex2) if there is an edge element.
struct PlyExtras {
  std::vector<std::string> vertex_names;
  std::vector<std::vector<float>> vertex_values;  ///< one vector per name
  std::vector<std::array<int, 2>> edges;
  bool has_edges = false;
  const std::vector<float>* find(const std::string& name) const {
    for (std::size_t i = 0; i < vertex_names.size(); ++i)
      if (vertex_names[i] == name) return &vertex_values[i];
    return nullptr;
  }
};

/// Reads the extras of a PLY file that readSurface() already accepted. Throws DataError naming
/// the file on a malformed or out-of-range edge element.
PlyExtras readPlyExtras(const std::string& path);

/// Crest-line PLY (vertex x y z [type], edge vertex1 vertex2) as render lines.
inline RenderLines linesFromPly(const SurfaceData& s, const PlyExtras& x) {
  RenderLines l;
  l.vertices = s.points;
  l.edges = x.edges;
  if (const auto* t = x.find("type"))
    for (float v : *t) l.vertex_type.push_back(static_cast<std::uint8_t>(v >= 0 && v < 255 ? v : 255));
  return l;
}

}  // namespace cli
}  // namespace crest
