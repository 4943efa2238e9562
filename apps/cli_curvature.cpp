// crest curvature: per-point normals, principal curvatures, directions and extremalities.
// Also the curvature stage that `crest extract` shares (cli_estimate.h).
#include "cli_estimate.h"

namespace crest {
namespace cli {

std::vector<Option> estimateOptions() {
  const CurvatureParams d;
  return {
      {"knn", 'k', "N", std::to_string(d.neighborhood.k), "neighbours per point (kNN graph; depth images: at most N\nfrom the pixel window)"},
      {"radius", 0, "R", "", "radius graph instead of kNN: neighbours within R (input units)"},
      {"method", 0, "jet|tensor|focal", toString(d.method), "curvature estimator: jet (most accurate), tensor, focal\n(fastest); README: choosing an estimator"},
      {"degree", 0, "D", std::to_string(d.jet.degree), "jet degree 2, 3 or 4 (2 gives no extremalities; jet only)"},
      {"robust", 0, "none|huber|tukey|welsch", toString(d.jet.robust), "M-estimator of the robust jet fit (jet only)"},
      {"noisy-scale", 0, "noise|curvature|auto", toString(d.jet.noisy_scale),
       "refit of noisy points: K from the noise level, curvature-adapted K,\nor auto (curvature if the cloud is noisy; jet only)"},
      {"extremality", 0, "off|on|auto", toString(d.extremality_mode),
       "e from the gradient of k over a wider ring after the estimator:\nauto runs it for jets on noisy clouds (noise above ~0.05 x spacing)"},
  };
}

CurvatureParams curvatureParams(const Args& a) {
  CurvatureParams p;
  if (a.has("knn") && a.has("radius")) throw UsageError("-k and --radius exclude each other: choose one");
  if (a.has("radius")) {
    p.neighborhood = NeighborhoodParams::radiusSearch(static_cast<float>(a.number("radius", 0, 1e-30, 1e30)));
  } else {
    p.neighborhood = NeighborhoodParams::knn(static_cast<int>(a.integer("knn", p.neighborhood.k, 3, 10000)));
  }
  p.method = curvatureMethodFromString(a.choice("method", toString(p.method), {"jet", "tensor", "focal"}).c_str());
  for (const char* jet_only : {"degree", "robust", "noisy-scale"})
    if (a.has(jet_only) && p.method != CurvatureMethod::Jet)
      throw UsageError(std::string("--") + jet_only + " applies to --method jet only");
  p.jet.degree = static_cast<int>(a.integer("degree", p.jet.degree, 2, 4));
  p.jet.robust = robustLossFromString(
      a.choice("robust", toString(p.jet.robust), {"none", "huber", "tukey", "welsch"}).c_str());
  p.jet.noisy_scale = noisyScaleFromString(
      a.choice("noisy-scale", toString(p.jet.noisy_scale), {"noise", "curvature", "auto"}).c_str());
  p.extremality_mode = extremalityModeFromString(
      a.choice("extremality", toString(p.extremality_mode), {"off", "on", "auto"}).c_str());
  p.threads = a.threads();
  p.normals.threads = p.threads;
  try {
    p.neighborhood.validate();
    p.jet.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return p;
}

std::string describe(const CurvatureParams& p) {
  std::ostringstream s;
  if (p.neighborhood.mode == NeighborhoodParams::Mode::Knn)
    s << "knn k = " << p.neighborhood.k;
  else
    s << "radius r = " << p.neighborhood.radius;
  s << ", method " << toString(p.method);
  if (p.method == CurvatureMethod::Jet) s << " (degree " << p.jet.degree << ", robust " << toString(p.jet.robust)
                                           << ", noisy scale " << toString(p.jet.noisy_scale) << ")";
  s << ", extremality " << toString(p.extremality_mode);
  s << ", threads " << p.threads << (p.threads <= 0 ? " (all cores)" : "");
  return s.str();
}

void describe(const CurvatureParams& p, Json& j) {
  j.value("method", toString(p.method));
  j.value("neighborhood", p.neighborhood.mode == NeighborhoodParams::Mode::Knn ? "knn" : "radius");
  if (p.neighborhood.mode == NeighborhoodParams::Mode::Knn)
    j.value("k", p.neighborhood.k);
  else
    j.value("radius", static_cast<double>(p.neighborhood.radius));
  switch (p.method) {
    case CurvatureMethod::Jet:
      j.value("jet_degree", p.jet.degree).value("jet_robust", toString(p.jet.robust));
      j.value("jet_adaptive_scale", p.jet.adaptive_scale).value("jet_noisy_scale", toString(p.jet.noisy_scale));
      break;
    case CurvatureMethod::Tensor:
      j.value("tensor_refine_normals", p.tensor.refine_normals).value("tensor_normal_degree", p.tensor.normal_degree);
      j.value("tensor_neighbors", p.tensor.tensor_neighbors);
      j.value("tensor_derivative_neighbors", p.tensor.derivative_neighbors);
      j.value("tensor_weight_sigma", p.tensor.weight_sigma);
      break;
    case CurvatureMethod::Focal:
      j.value("focal_matrix_free", p.focal.matrix_free).value("focal_refine_normals", p.focal.refine_normals);
      break;
  }
  j.value("extremality", toString(p.extremality_mode));
  j.value("threads", p.threads);
}

CurvatureResult estimateCurvature(const std::string& path, const SurfaceData& s, CurvatureParams p,
                                  ProgressBar& bar, StageTimes& times, bool quiet) {
  const long long finite = static_cast<long long>(s.points.cols()) - s.non_finite;
  if (p.neighborhood.mode == NeighborhoodParams::Mode::Knn && finite <= p.neighborhood.k && !s.organized())
    throw DataError(path + ": only " + std::to_string(finite) + " finite points, but k = " +
                    std::to_string(p.neighborhood.k) + " neighbours per point need at least " +
                    std::to_string(p.neighborhood.k + 1) + " (lower -k)");
  CurvatureInput in;
  in.points = &s.points;
  if (s.organized()) {
    in.width = s.width;
    in.height = s.height;
  }
  in.has_viewpoint = s.has_sensor_origin;
  in.viewpoint = s.sensor_origin;
  if (!s.triangles.empty()) in.triangles = &s.triangles;
  if (s.hasNormals()) in.normals = &s.normals;
  p.progress = bar.callback();
  CurvatureResult r;
  try {
    r = computeCurvature(in, p);
  } catch (const std::invalid_argument& e) {
    if (p.method != CurvatureMethod::Jet && std::string(e.what()).find("not available") != std::string::npos)
      throw UsageError(std::string("--method ") + toString(p.method) +
                       ": this estimator is not available yet in this build (use --method jet)");
    throw DataError(path + ": cannot estimate curvature: " + e.what());
  }
  bar.finish();
  for (const auto& st : r.stage_seconds) times.add(st.first, st.second);
  // Too small a neighbourhood fails most fits silently (NaN rows): say so, with the main reason.
  const int valid = r.field.countValid();
  if (!quiet && valid < finite / 2) {
    int count[256] = {};
    for (std::uint8_t q : r.field.quality)
      if (q != 0 && q != static_cast<std::uint8_t>(EstimateQuality::NonFinitePoint)) ++count[q];
    const int worst = static_cast<int>(std::max_element(count, count + 256) - count);
    std::fprintf(stderr, "crest: warning: %s: only %d of %lld finite points estimated (mostly: %s); try a larger %s\n",
                 path.c_str(), valid, finite, toString(static_cast<EstimateQuality>(worst)),
                 p.neighborhood.mode == NeighborhoodParams::Mode::Knn ? "-k" : "--radius");
  }
  return r;
}

namespace {

std::vector<float> rowOf(const Eigen::Matrix3Xf& m, int r) {
  std::vector<float> v(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) v[static_cast<std::size_t>(i)] = m(r, i);
  return v;
}
std::vector<float> vec(const Eigen::VectorXf& v) { return std::vector<float>(v.data(), v.data() + v.size()); }

}  // namespace

std::vector<Column> normalColumns(const Eigen::Matrix3Xf& normals) {
  std::vector<Column> c;
  const char* n[] = {"nx", "ny", "nz"};
  for (int r = 0; r < 3; ++r) c.push_back(Column::floats(n[r], rowOf(normals, r)));
  return c;
}

std::vector<Column> curvatureColumns(const CurvatureField& f) {
  std::vector<Column> c = normalColumns(f.normal);
  const char* tmax[] = {"tmax_x", "tmax_y", "tmax_z"};
  const char* tmin[] = {"tmin_x", "tmin_y", "tmin_z"};
  c.push_back(Column::floats("k_max", vec(f.k_max)));
  c.push_back(Column::floats("k_min", vec(f.k_min)));
  for (int r = 0; r < 3; ++r) c.push_back(Column::floats(tmax[r], rowOf(f.t_max, r)));
  for (int r = 0; r < 3; ++r) c.push_back(Column::floats(tmin[r], rowOf(f.t_min, r)));
  c.push_back(Column::floats("e_max", vec(f.e_max)));
  c.push_back(Column::floats("e_min", vec(f.e_min)));
  c.push_back(Column::uchars("quality", f.quality));
  c.push_back(Column::floats("residual", vec(f.residual)));
  c.push_back(Column::floats("sigma_k_max", vec(f.sigma_k_max)));
  c.push_back(Column::floats("sigma_k_min", vec(f.sigma_k_min)));
  return c;
}

void writeCurvatureFile(const std::string& out, const SurfaceData& s, const CurvatureField& f, PlyEncoding enc) {
  writePointFields(out, s.points, curvatureColumns(f), enc, s.organized() ? s.width : 0,
                   s.organized() ? s.height : 0);
}

namespace {

int runCurvature(const Args& args) {
  const std::string path = args.positional()[0];
  if (!args.has("output")) throw UsageError("missing -o OUT (.ply, .pcd, .xyz, .txt or .csv)");
  const std::string out = args.str("output");
  requireExtension("-o", out, pointFileExtensions());
  CurvatureParams params = curvatureParams(args);
  params.keep_graph = false;  // only the field is written
  const PlyEncoding enc = args.flag("ascii") ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
  checkOutputPath(out, {path});

  StageTimes times;
  ProgressBar bar(args.quiet());
  const SurfaceData s = times.time("read", [&] { return readSurface(path); });
  if (args.verbose())
    std::fprintf(stderr, "crest curvature: %s: %ld points%s; %s\n", path.c_str(), static_cast<long>(s.points.cols()),
                 s.organized() ? (" (organized " + std::to_string(s.width) + " x " + std::to_string(s.height) + ")").c_str() : "",
                 describe(params).c_str());
  const CurvatureResult r = estimateCurvature(path, s, params, bar, times, args.quiet());
  times.time("write", [&] { writeCurvatureFile(out, s, r.field, enc); });
  if (!args.quiet())
    std::fprintf(stderr, "crest curvature: %d of %ld points estimated -> %s\n", r.field.countValid(),
                 static_cast<long>(s.points.cols()), out.c_str());
  if (args.verbose()) std::fputs(times.summary().c_str(), stderr);
  return kExitOk;
}

std::vector<Option> curvatureOptions() {
  std::vector<Option> o = {{"output", 'o', "OUT", "", "per-point output: .ply (binary), .pcd (keeps width x height of\n"
                                                      "depth images), .xyz, .txt or .csv (required)"}};
  for (Option e : estimateOptions()) o.push_back(e);
  o.push_back({"ascii", 0, "", "", "ascii PLY instead of binary little endian"});
  for (Option c : commonOptions(true)) o.push_back(c);
  return o;
}

const Register kCurvature(Command{
    "curvature",
    "per-point normals, principal curvatures, directions and extremalities",
    "INPUT -o OUT [options]",
    "Writes, per input point and in input order, the float properties\n"
    "  x y z nx ny nz k_max k_min tmax_x tmax_y tmax_z tmin_x tmin_y tmin_z e_max e_min\n"
    "then quality (uchar, 0 = ok), residual, and sigma_k_max sigma_k_min (the predicted\n"
    "standard deviation of k_max, k_min from the fit's covariance: jet only, NaN for tensor\n"
    "and focal); in .pcd the normals are normal_x normal_y normal_z (PCL's names).\n"
    "Points that cannot be estimated hold NaN.\n"
    "Outward normals, convex positive (a sphere of radius R has k = +1/R), k_max >= k_min,\n"
    "t_max x t_min = n, e_max = dk_max/ds along t_max (flips with t).",
    curvatureOptions(),
    {"crest curvature data/freeform.ply -o out/freeform_curvature.ply",
     "crest curvature data/depth_scene.pcd -o out/depth_curvature.pcd -k 24 --robust welsch"},
    1,
    1,
    runCurvature});

}  // namespace
}  // namespace cli
}  // namespace crest
