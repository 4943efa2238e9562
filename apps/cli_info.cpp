// crest info: what is in a file, before running anything expensive on it.
#include "cli_common.h"

#include "crest/io.h"
#include "crest/neighbor_graph.h"

namespace crest {
namespace cli {
namespace {

int runInfo(const Args& args) {
  const std::string path = args.positional()[0];
  const bool json = args.flag("json");
  StageTimes times;
  const SurfaceData s = times.time("read", [&] { return readSurface(path); });
  const Eigen::Index n = s.points.cols();

  Eigen::Vector3f lo = Eigen::Vector3f::Constant(INFINITY), hi = -lo;
  for (Eigen::Index i = 0; i < n; ++i)
    if (s.points.col(i).allFinite()) {
      lo = lo.cwiseMin(s.points.col(i));
      hi = hi.cwiseMax(s.points.col(i));
    }
  const double spacing = times.time("spacing", [&] {
    return buildNeighborGraph(s.points, NeighborhoodParams::knn(1), args.threads()).meanSpacing();
  });
  const long long finite = static_cast<long long>(n) - s.non_finite;

  if (json) {
    Json j;
    j.beginObject().value("file", path).value("format", s.format).value("points", static_cast<long long>(n));
    j.value("finite_points", finite).value("non_finite_points", s.non_finite);
    j.value("organized", s.organized()).value("width", s.width).value("height", s.height);
    j.beginArray("bbox_min");
    for (int k = 0; k < 3; ++k) j.value("", static_cast<double>(lo[k]));
    j.endArray().beginArray("bbox_max");
    for (int k = 0; k < 3; ++k) j.value("", static_cast<double>(hi[k]));
    j.endArray().value("bbox_diagonal", static_cast<double>((hi - lo).norm()));
    j.value("mean_spacing", spacing).value("normals", s.hasNormals());
    j.value("triangles", static_cast<long long>(s.triangles.size())).value("welded_vertices", s.welded);
    j.value("has_sensor_origin", s.has_sensor_origin);
    if (s.has_sensor_origin) {
      j.beginArray("sensor_origin");
      for (int k = 0; k < 3; ++k) j.value("", static_cast<double>(s.sensor_origin[k]));
      j.endArray();
    }
    j.endObject();
    std::fputs(j.str().c_str(), stdout);
  } else {
    std::ostringstream o;
    auto vec = [](const Eigen::Vector3f& v) {
      std::ostringstream t;
      t << std::setprecision(6) << "(" << v[0] << ", " << v[1] << ", " << v[2] << ")";
      return t.str();
    };
    o << std::setprecision(6);
    o << "file:          " << path << "\n"
      << "format:        " << s.format << "\n"
      << "points:        " << n << " (" << finite << " finite, " << s.non_finite << " NaN/Inf)\n"
      << "layout:        ";
    if (s.organized())
      o << "organized " << s.width << " x " << s.height << " (depth image: pixel-grid neighbours)\n";
    else
      o << "unorganized\n";
    o << "bounding box:  min " << vec(lo) << "  max " << vec(hi) << "\n"
      << "               size " << vec(hi - lo) << "  diagonal " << (hi - lo).norm() << "\n"
      << "mean spacing:  " << spacing << " (mean distance to the nearest neighbour)\n"
      << "normals:       " << (s.hasNormals() ? "yes" : "no") << "\n"
      << "faces:         ";
    if (s.triangles.empty())
      o << "no\n";
    else
      o << s.triangles.size() << " triangles (" << s.welded << " duplicate vertices welded)\n";
    o << "sensor origin: " << (s.has_sensor_origin ? vec(s.sensor_origin) : std::string("none")) << "\n";
    std::fputs(o.str().c_str(), stdout);
  }
  if (args.verbose()) std::fputs(times.summary().c_str(), stderr);
  return kExitOk;
}

std::vector<Option> infoOptions() {
  std::vector<Option> o = {{"json", 0, "", "", "print the same facts as one JSON object"}};
  for (Option c : commonOptions(true)) o.push_back(c);
  return o;
}

const Register kInfo(Command{
    "info",
    "what is in a file: points, layout, bounding box, spacing, normals, faces, NaNs",
    "INPUT [options]",
    "INPUT: PLY, PCD, XYZ/PTS/CSV/TXT, OFF, OBJ or STL. Reads the file with the same reader as\n"
    "every other command, so a file 'crest info' accepts is one they accept.",
    infoOptions(),
    {"crest info data/depth_scene.pcd", "crest info data/ellipsoid_soup.stl --json"},
    1,
    1,
    runInfo});

}  // namespace
}  // namespace cli
}  // namespace crest
