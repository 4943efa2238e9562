// crest extract: the main job. Reads any input, runs the curvature pipeline (cli_estimate.h),
// extracts crest lines (crest/crest_lines.h) and writes them as a lines file, optionally with
// the per-point fields, a JSON report and a PNG. Only argument parsing and output plumbing
// live here; every computation is a library call.
#include "cli_estimate.h"
#include "cli_view.h"

#include "crest/crest_lines.h"

namespace crest {
namespace cli {

namespace {

/// --threshold auto|none|T1=v|T2=v|length=v into the crest-line parameters.
void parseThreshold(const Args& a, CrestLineParams& p) {
  if (!a.has("threshold")) return;
  const std::string v = a.str("threshold");
  const std::string expected = "expected auto, none, T1=V, T2=V or length=V (V a number >= 0), got '" + v + "'";
  if (v == "auto") {
    p.threshold_mode = CrestThresholdMode::Auto;
    return;
  }
  if (v == "none") {
    p.threshold_mode = CrestThresholdMode::None;
    return;
  }
  const auto eq = v.find('=');
  if (eq == std::string::npos) throw UsageError("--threshold: " + expected);
  const std::string key = v.substr(0, eq);
  double x = 0;
  if (!Args::parseDouble(v.substr(eq + 1), x) || x < 0) throw UsageError("--threshold: " + expected);
  if (key == "T1" || key == "t1")
    p.threshold_mode = CrestThresholdMode::T1;
  else if (key == "T2" || key == "t2")
    p.threshold_mode = CrestThresholdMode::T2;
  else if (key == "length")
    p.threshold_mode = CrestThresholdMode::Length;
  else
    throw UsageError("--threshold: " + expected);
  p.threshold_value = x;
}

CrestLineParams crestParams(const Args& a) {
  CrestLineParams p;
  parseThreshold(a, p);
  if (a.has("region")) {
    const auto r = a.numbers("region", 4, 4, "X,Y,Z,R (centre and radius > 0 of a sphere)");
    if (!(r[3] > 0)) throw UsageError("--region: expected a radius R > 0, got " + Args::fmt(r[3]));
    p.region_center = Eigen::Vector3d(r[0], r[1], r[2]).cast<float>();
    p.region_radius = static_cast<float>(r[3]);
  }
  p.region_top_fraction = static_cast<float>(a.number("region-top", p.region_top_fraction, 1e-6, 1.0));
  p.threads = a.threads();
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return p;
}

std::string defaultOutput(const std::string& input) {
  std::string base = input.substr(input.find_last_of('/') == std::string::npos ? 0 : input.find_last_of('/') + 1);
  const auto dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base = base.substr(0, dot);
  return base + "_lines.ply";
}

/// The lines in the writer's form: per vertex type / line / strength, edges along each line.
Polylines toPolylines(const CrestLines& cl) {
  Polylines pl;
  pl.vertices = cl.vertices;
  const auto nv = static_cast<std::size_t>(cl.vertices.cols());
  std::vector<std::uint8_t> type(nv);
  std::vector<std::int32_t> line(nv);
  std::vector<float> strength(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    type[i] = static_cast<std::uint8_t>(cl.vertex_type[i]);
    line[i] = cl.vertex_line[i];
    strength[i] = cl.strength(static_cast<Eigen::Index>(i));
  }
  pl.vertex_columns.push_back(Column::uchars("type", std::move(type)));
  pl.vertex_columns.push_back(Column::ints("line", std::move(line)));
  pl.vertex_columns.push_back(Column::floats("strength", std::move(strength)));
  for (const CrestLine& l : cl.lines)
    for (std::size_t j = 1; j < l.vertices.size(); ++j)
      if (l.vertices[j - 1] != l.vertices[j]) pl.edges.push_back({l.vertices[j - 1], l.vertices[j]});
  return pl;
}

void writeReport(const std::string& out_path, const std::string& input, const SurfaceData& s,
                 const CurvatureParams& cp, const CrestLineParams& lp, const CurvatureResult& r,
                 const CrestLines& cl, const Polylines& pl, const StageTimes& times,
                 const std::vector<std::pair<std::string, std::string>>& outputs) {
  Json j;
  j.beginObject();
  j.value("crest", "extract");
  j.beginObject("input");
  j.value("path", input).value("format", s.format);
  j.value("points", static_cast<long long>(s.points.cols())).value("non_finite", s.non_finite);
  j.value("organized", s.organized());
  if (s.organized()) j.value("width", s.width).value("height", s.height);
  j.value("normals_in_file", s.hasNormals()).value("triangles", static_cast<long long>(s.triangles.size()));
  j.endObject();

  j.beginObject("parameters");
  describe(cp, j);
  j.value("threshold_mode", toString(lp.threshold_mode));
  if (lp.threshold_mode == CrestThresholdMode::T1 || lp.threshold_mode == CrestThresholdMode::T2 ||
      lp.threshold_mode == CrestThresholdMode::Length)
    j.value("threshold_value", lp.threshold_value);
  if (lp.region_radius > 0) {
    j.beginArray("region_center");
    for (int d = 0; d < 3; ++d) j.value("", static_cast<double>(lp.region_center[d]));
    j.endArray();
    j.value("region_radius", static_cast<double>(lp.region_radius));
    j.value("region_top_fraction", static_cast<double>(lp.region_top_fraction));
  }
  j.beginObject("crest_lines");
  for (const auto& kv : cl.report.parameters) j.value(kv.first, kv.second);
  j.endObject();
  j.endObject();

  const auto& rep = cl.report;
  j.beginObject("thresholds");
  j.value("mode", rep.mode);
  j.value("saliency_threshold", rep.saliency_threshold);  // null: no knee, nothing salient
  j.value("saliency_curvature_scale", rep.saliency_curvature_scale);
  j.value("T1", rep.threshold_T1).value("T2", rep.threshold_T2).value("length", rep.threshold_length);
  j.value("region_threshold", rep.region_threshold);
  j.value("significance_min", rep.significance_min);  // Auto: lines must stand this many noise units out
  j.value("noise_k", rep.noise_k);
  j.value("lines_significant", rep.lines_significant);
  j.endObject();

  int ridges = 0, valleys = 0;
  double ridge_len = 0, valley_len = 0;
  for (const CrestLine& l : cl.lines) {
    (l.type == CrestType::Ridge ? ridges : valleys) += 1;
    (l.type == CrestType::Ridge ? ridge_len : valley_len) += l.length;
  }
  j.beginObject("counts");
  j.value("points_estimated", r.field.countValid());
  j.value("mean_spacing", rep.mean_spacing);
  j.value("crossings", rep.crossings).value("crest_points", rep.crest_points);
  j.value("ridge_points", rep.ridge_points).value("valley_points", rep.valley_points);
  j.value("lines_before_filter", rep.lines_before).value("lines", rep.lines_after);
  j.value("ridge_lines", ridges).value("valley_lines", valleys);
  j.value("length_before_filter", rep.length_before).value("length", rep.length_after);
  j.value("ridge_length", ridge_len).value("valley_length", valley_len);
  j.value("vertices", static_cast<long long>(pl.vertices.cols()));
  j.value("edges", static_cast<long long>(pl.edges.size()));
  j.endObject();

  j.beginArray("lines");
  for (const CrestLine& l : cl.lines) {
    j.beginObject();
    j.value("type", toString(l.type)).value("vertices", static_cast<long long>(l.vertices.size()));
    j.value("closed", l.closed).value("length", l.length).value("T1", l.T1).value("T2", l.T2);
    j.value("integral_k", l.integral_k).value("saliency", l.saliency);
    j.endObject();
  }
  j.endArray();

  j.beginObject("stage_seconds");
  for (const auto& st : times.stages()) j.value(st.first, st.second);
  j.value("total", times.total());
  j.endObject();
  j.beginObject("outputs");
  for (const auto& o : outputs) j.value(o.first, o.second);
  j.endObject();
  j.endObject();
  writeTextAtomic(out_path, j.str());
}

int runExtract(const Args& args) {
  const std::string path = args.positional()[0];
  const std::string out = args.has("output") ? args.str("output") : defaultOutput(path);
  requireExtension("-o", out, {"ply", "obj", "vtk"});
  const std::string points_out = args.str("points-out"), report = args.str("report"), png = args.str("render");
  if (args.has("points-out")) requireExtension("--points-out", points_out, pointFileExtensions());
  if (args.has("report")) requireExtension("--report", report, {"json"});
  if (args.has("render")) requireExtension("--render", png, {"png"});
  const CurvatureParams cparams = curvatureParams(args);
  const CrestLineParams lparams = crestParams(args);
  const PlyEncoding enc = args.flag("ascii") ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
  {
    std::vector<std::string> outs{out};
    for (const std::string* o : {&points_out, &report, &png})
      if (!o->empty()) {
        for (const std::string& prev : outs)
          if (prev == *o) throw UsageError("two outputs name the same file '" + *o + "'");
        outs.push_back(*o);
      }
    for (const std::string& o : outs) checkOutputPath(o, {path});
  }

  StageTimes times;
  ProgressBar bar(args.quiet());
  const SurfaceData s = times.time("read", [&] { return readSurface(path); });
  RenderParams rparams;
  if (args.has("render")) rparams = renderParams(args, s.organized());  // bad view options fail early
  if (args.verbose())
    std::fprintf(stderr, "crest extract: %s: %ld points%s; %s; threshold %s\n", path.c_str(),
                 static_cast<long>(s.points.cols()),
                 s.organized() ? (" (organized " + std::to_string(s.width) + " x " + std::to_string(s.height) + ")").c_str() : "",
                 describe(cparams).c_str(), toString(lparams.threshold_mode));

  const CurvatureResult r = estimateCurvature(path, s, cparams, bar, times, args.quiet());
  CrestLines cl;
  try {
    cl = extractCrestLines(s.points, r.graph, r.field, lparams, bar.callback());
  } catch (const std::invalid_argument& e) {
    throw DataError(path + ": cannot extract crest lines: " + e.what());
  }
  bar.finish();
  for (const auto& st : cl.report.stage_seconds) times.add(st.first, st.second);

  const Polylines pl = toPolylines(cl);
  std::vector<std::pair<std::string, std::string>> outputs{{"lines", out}};
  times.time("write", [&] {
    writePolylines(out, pl, enc);
    if (!points_out.empty()) writeCurvatureFile(points_out, s, r.field, enc);
  });
  if (!points_out.empty()) outputs.emplace_back("points", points_out);

  if (!png.empty()) {
    RenderLines lines;
    lines.vertices = cl.vertices;
    lines.edges = pl.edges;
    for (CrestType t : cl.vertex_type) lines.vertex_type.push_back(static_cast<std::uint8_t>(t));
    RenderInput in;
    in.points = &s.points;
    in.normals = &r.normals.normals;
    in.lines = &lines;
    in.spacing = cl.report.mean_spacing;
    const Image img = times.time("render", [&] { return render(in, rparams); });
    times.time("write", [&] { writePng(png, img); });
    outputs.emplace_back("render", png);
  }
  if (!report.empty()) {
    outputs.emplace_back("report", report);
    writeReport(report, path, s, cparams, lparams, r, cl, pl, times, outputs);
  }

  if (!args.quiet()) {
    int ridges = 0;
    for (const CrestLine& l : cl.lines) ridges += l.type == CrestType::Ridge;
    std::fprintf(stderr, "crest extract: %d lines (%d ridges, %d valleys, length %.4g) from %d of %ld points -> %s\n",
                 cl.size(), ridges, cl.size() - ridges, cl.totalLength(), r.field.countValid(),
                 static_cast<long>(s.points.cols()), out.c_str());
  }
  if (args.verbose()) {
    const auto& rep = cl.report;
    std::fprintf(stderr, "  threshold %s: saliency T = %.4g, %d crest points, %d -> %d lines, length %.4g -> %.4g\n",
                 rep.mode.c_str(), rep.saliency_threshold, rep.crest_points, rep.lines_before, rep.lines_after,
                 rep.length_before, rep.length_after);
    std::fputs(times.summary().c_str(), stderr);
  }
  return kExitOk;
}

std::vector<Option> extractOptions() {
  std::vector<Option> o = {
      {"output", 'o', "OUT", "INPUT name + _lines.ply", "crest lines: .ply (vertex x y z type line strength,\n"
                                                        "edge vertex1 vertex2), .obj (v + l) or .vtk (POLYDATA)"},
  };
  for (Option e : estimateOptions()) o.push_back(e);
  o.push_back({"threshold", 0, "MODE", "auto", "auto (lines standing >= 2.5 noise units out, in a window\n"
                                               "widened to 2 radii of curvature on rounded crests, then the\n"
                                               "saliency knee; both reported), none, T1=V, T2=V or length=V\n"
                                               "(keep lines whose strength or length is >= V)"});
  o.push_back({"region", 0, "X,Y,Z,R", "", "re-extract inside this sphere with a regional threshold and\n"
                                           "merge with the global lines"});
  o.push_back({"region-top", 0, "F", "0.3", "inside --region, the top fraction by curvature is strong"});
  o.push_back({"points-out", 0, "FILE", "", "also write the per-point fields of 'crest curvature' (.ply,\n"
                                             ".pcd keeps width x height of depth images and names the\n"
                                             "normals normal_x normal_y normal_z, .xyz, .txt, .csv)"});
  o.push_back({"report", 0, "FILE.json", "", "JSON report: counts, thresholds chosen, stage times, parameters"});
  o.push_back({"render", 0, "OUT.png", "", "also write a picture: shaded points, ridges red, valleys blue"});
  for (Option v : viewOptions()) o.push_back(v);
  o.push_back({"ascii", 0, "", "", "ascii PLY outputs instead of binary little endian"});
  for (Option c : commonOptions(true)) o.push_back(c);
  return o;
}

const Register kExtract(Command{
    "extract",
    "crest lines (ridges and valleys) of a cloud or soup -> lines file (+ PNG)",
    "INPUT [-o OUT] [options]",
    "Estimates curvature on every point (as 'crest curvature'), finds the zero crossings of\n"
    "the extremalities, links them into polylines and keeps the salient ones. Lines PLY:\n"
    "  element vertex: float x y z, uchar type (0 = ridge, 1 = valley), int line, float strength\n"
    "  element edge:   int vertex1 vertex2\n"
    "strength is the line's integral of |k| ds (dimensionless). Organized depth images (PCD)\n"
    "use the pixel grid as neighbours, skip NaNs and depth discontinuities.",
    extractOptions(),
    {"crest extract data/part_scan.ply -o out/part_lines.ply --render out/part_lines.png",
     "crest extract data/depth_scene.pcd -o out/depth_lines.obj --points-out out/depth_points.pcd",
     "crest extract scan.xyz --threshold T2=50 --report out/report.json --verbose"},
    1,
    1,
    runExtract});

}  // namespace
}  // namespace cli
}  // namespace crest
