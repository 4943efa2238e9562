// Picture options shared by `crest render` and `crest extract --render` (app-private).
#pragma once

#include "cli_common.h"

#include "crest/io.h"
#include "crest/neighbor_graph.h"
#include "crest/normals.h"
#include "crest/render.h"

#include <fstream>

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

/// True for a lines file of 'crest extract': .vtk, a PLY with an edge element, an OBJ with `l`.
inline bool isLinesFile(const std::string& path) {
  const std::string e = extensionOf(path);
  if (e == "vtk") return true;
  if (e != "ply" && e != "obj") return false;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (e == "ply") {  // the header is short: read it up to end_header
    for (int n = 0; n < 10000 && std::getline(in, line); ++n) {
      if (line.rfind("element edge", 0) == 0) return true;
      if (line.rfind("end_header", 0) == 0) return false;
    }
    return false;
  }
  while (std::getline(in, line))
    if (line.rfind("l ", 0) == 0) return true;
  return false;
}

/// Polylines as render lines; the `type` vertex column (if any) picks red / blue.
inline RenderLines renderLines(const Polylines& p) {
  RenderLines l;
  l.vertices = p.vertices;
  l.edges = p.edges;
  for (const Column& c : p.vertex_columns)
    if (c.name == "type")
      for (std::size_t i = 0; i < c.size(); ++i) {
        const double v = c.get(i);
        l.vertex_type.push_back(static_cast<std::uint8_t>(v >= 0 && v < 255 ? v : 255));
      }
  return l;
}

}  // namespace cli
}  // namespace crest
