// crest render: a PNG of any input or output file. Everything is read with the library readers
// (crest/io.h): readSurface for the points, readPointFields for --color, readPolylines for lines
// files of 'crest extract' (ridges drawn red, valleys blue).
#include "cli_view.h"


namespace crest {
namespace cli {

namespace {

int runRender(const Args& args) {
  const std::string path = args.positional()[0];
  if (!args.has("output")) throw UsageError("missing -o OUT.png");
  const std::string out = args.str("output");
  requireExtension("-o", out, {"png"});
  const std::string lines_path = args.str("lines");
  std::vector<std::string> inputs{path};
  if (!lines_path.empty()) inputs.push_back(lines_path);
  checkOutputPath(out, inputs);
  StageTimes times;

  // A lines file of 'crest extract' is drawn as lines; anything else as shaded points.
  const bool lines_input = isLinesFile(path);
  SurfaceData s;
  Polylines input_lines;
  if (lines_input)
    input_lines = times.time("read", [&] { return readPolylines(path); });
  else
    s = times.time("read", [&] { return readSurface(path); });
  RenderParams rp = renderParams(args, s.organized());

  RenderInput in;
  RenderLines lines;
  Eigen::Matrix3Xf normals;
  Eigen::VectorXf scalar;
  if (lines_input) {
    if (input_lines.edges.empty()) throw DataError(path + ": no lines to draw (0 edges)");
    lines = renderLines(input_lines);
  } else {
    in.points = &s.points;
    normals = times.time("normals", [&] { return shadingNormals(s, args.threads()); });
    in.normals = &normals;
  }
  if (!lines_path.empty()) {
    if (lines_input) throw UsageError("--lines: INPUT is a lines file already");
    if (!isLinesFile(lines_path))
      throw DataError(lines_path + ": not a lines file (expected .ply with an edge element, .obj with l, or .vtk "
                      "from 'crest extract')");
    lines = renderLines(readPolylines(lines_path));
  }
  if (lines_input || !lines_path.empty()) in.lines = &lines;

  if (args.has("color")) {
    const std::string field = args.str("color");
    if (lines_input) throw UsageError("--color: INPUT is a lines file; colour a cloud instead");
    if (field == "x" || field == "y" || field == "z") {
      scalar = s.points.row(field[0] - 'x').transpose();
    } else {
      const bool has_fields = s.format == "ply" || s.format == "pcd" || s.format == "xyz";
      const PointFields pf = has_fields ? readPointFields(path) : PointFields{};
      const Column* c = pf.find(field);
      if (!c) {
        std::string avail = "x, y, z";
        for (const Column& k : pf.columns) avail += ", " + k.name;
        throw UsageError("--color: no field '" + field + "' in " + path + " (available: " + avail + ")");
      }
      if (static_cast<Eigen::Index>(c->size()) != s.points.cols())
        throw DataError(path + ": field '" + field + "' has a different length than the points");
      scalar.resize(s.points.cols());
      for (Eigen::Index i = 0; i < s.points.cols(); ++i) scalar[i] = static_cast<float>(c->get(static_cast<std::size_t>(i)));
    }
    in.scalar = &scalar;
    if (args.has("range")) {
      const auto r = args.numbers("range", 2, 2, "MIN,MAX with MIN < MAX");
      if (!(r[0] < r[1])) throw UsageError("--range: expected MIN < MAX");
      rp.scalar_min = static_cast<float>(r[0]);
      rp.scalar_max = static_cast<float>(r[1]);
    }
  } else if (args.has("range")) {
    throw UsageError("--range needs --color FIELD");
  }
  rp.color_bar = !args.flag("no-bar");

  const Image img = times.time("render", [&] { return render(in, rp); });
  times.time("write", [&] { writePng(out, img); });
  if (!args.quiet()) std::fprintf(stderr, "crest render: wrote %s (%dx%d)\n", out.c_str(), img.width, img.height);
  if (args.verbose()) std::fputs(times.summary().c_str(), stderr);
  return kExitOk;
}

std::vector<Option> renderOptions() {
  std::vector<Option> o = {
      {"output", 'o', "OUT.png", "", "the picture (required)"},
      {"lines", 0, "FILE", "", "also draw the crest lines of this lines file (.ply, .obj, .vtk from\n'crest extract')"},
      {"color", 0, "FIELD", "", "colour the points by a per-point field of a PLY, PCD or text input\n(e.g. k_max, "
                                "k_min, e_max from 'crest curvature') or by x, y or z;\nwith a colour bar"},
      {"range", 0, "MIN,MAX", "2nd..98th percentile", "colour range of --color (a range spanning 0 is\nsymmetric: blue < 0 < red)"},
      {"no-bar", 0, "", "", "no colour bar"},
  };
  for (Option v : viewOptions()) o.push_back(v);
  for (Option c : commonOptions(true)) o.push_back(c);
  return o;
}

const Register kRender(Command{
    "render",
    "PNG picture of any input or output file (points, curvature fields, lines)",
    "INPUT -o OUT.png [options]",
    "INPUT: any file crest reads (drawn as shaded points; PCA normals if it has none) or a\n"
    "lines file from 'crest extract' (.ply, .obj, .vtk; ridges red, valleys blue). No display\n"
    "or GPU needed.",
    renderOptions(),
    {"crest render data/part_scan.ply --lines out/part_lines.ply -o out/part.png",
     "crest render out/curvature.ply --color k_max --view top -o out/k_max.png"},
    1,
    1,
    runRender});

}  // namespace
}  // namespace cli
}  // namespace crest
