// `crest extract` end to end: help, usage errors, bad files, the exact lines formats (PLY, OBJ,
// VTK), the JSON report, --points-out (organized inputs keep width x height with NaN), the
// threshold modes, determinism over thread counts, and the README main job (scripts/demo.sh)
// whose PNG must show red ridges and blue valleys.
#include "test_cli_util.h"

#include "cli_scenes.h"

#include "crest/io.h"
#include "crest/render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>

namespace {

using crest_test::exists;
using crest_test::runCrest;
using crest_test::slurp;
using crest_test::tmpPath;
using crest_test::writeFile;

// The ascii lines PLY as written: header names per element and the rows.
struct LinesPly {
  std::vector<std::string> vertex_props, edge_props;  // "type name"
  std::vector<std::vector<double>> vertices, edges;
};
LinesPly readLinesPly(const std::string& path) {
  LinesPly p;
  std::istringstream in(slurp(path));
  std::string line, current;
  long long nv = 0, ne = 0;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream t(line);
    std::string kw, a, b;
    t >> kw >> a >> b;
    if (kw == "element") {
      current = a;
      (a == "vertex" ? nv : ne) = std::stoll(b);
    } else if (kw == "property") {
      (current == "vertex" ? p.vertex_props : p.edge_props).push_back(a + " " + b);
    }
  }
  auto rows = [&](long long n, std::vector<std::vector<double>>& out) {
    for (long long i = 0; i < n && std::getline(in, line); ++i) {
      std::istringstream t(line);
      std::vector<double> r;
      double v;
      while (t >> v) r.push_back(v);
      out.push_back(r);
    }
  };
  rows(nv, p.vertices);
  rows(ne, p.edges);
  return p;
}

// A value of a flat JSON key ("key": number) in the report; NaN if absent.
double jsonNumber(const std::string& json, const std::string& key) {
  const auto k = json.find("\"" + key + "\": ");
  if (k == std::string::npos) return NAN;
  return std::strtod(json.c_str() + k + key.size() + 4, nullptr);
}

const std::string& ellipsoid() {
  static const std::string path = [] {
    const std::string p = tmpPath("extract_ellipsoid.ply");
    const auto r = runCrest("generate --surface ellipsoid --count 3000 --seed 2 --fields points -q -o " + p);
    EXPECT_EQ(r.code, 0) << r.err;
    return p;
  }();
  return path;
}

TEST(CliExtract, HelpListsEveryOptionWithDefaultsAndAnExample) {
  const auto r = runCrest("extract --help");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("Usage: crest extract INPUT"), std::string::npos);
  for (const char* o : {"--output", "--knn", "--radius", "--method", "--degree", "--robust", "--threshold",
                        "--region", "--points-out", "--report", "--render", "--view", "--size", "--threads",
                        "--quiet", "--verbose", "--help", "(default: auto)", "(default: 20)", "(default: jet)",
                        "uchar type (0 = ridge, 1 = valley), int line, float strength", "int vertex1 vertex2",
                        "Example", "crest extract data/part_scan.ply"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
  // Also every other subcommand, and the main help names extract first.
  for (const char* c : {"curvature", "info", "render", "generate"}) {
    const auto h = runCrest(std::string(c) + " --help");
    EXPECT_EQ(h.code, 0) << c;
    EXPECT_NE(h.out.find("(default: "), std::string::npos) << c;
    EXPECT_NE(h.out.find("Example"), std::string::npos) << c;
  }
  const auto m = runCrest("--help");
  EXPECT_EQ(m.code, 0);
  EXPECT_LT(m.out.find("  extract"), m.out.find("  curvature"));
}

TEST(CliExtract, BadOptionsAndValuesAreUsageErrorsSayingWhatWasExpected) {
  const std::string in = ellipsoid(), out = tmpPath("extract_usage.ply");
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"--bogus", "unknown option '--bogus' for 'crest extract'"},
      {"--threshold T3=1", "--threshold: expected auto, none, T1=V, T2=V or length=V"},
      {"--threshold T1=abc", "--threshold: expected auto, none, T1=V"},
      {"--threshold length=-2", "--threshold: expected auto, none"},
      {"--region 1,2,3", "--region: expected X,Y,Z,R"},
      {"--region 0,0,0,0", "--region: expected a radius R > 0"},
      {"--region-top 2", "--region-top: expected a number in ["},
      {"--method magic", "--method: expected jet, tensor or focal, got 'magic'"},
      {"-k 2", "--knn: expected an integer in [3,"},
      {"--method focal --degree 3", "--degree applies to --method jet only"},
      {"--report r.txt", "--report: expected a file ending in .json"},
      {"--render r.jpg", "--render: expected a file ending in .png"},
      {"--points-out p.stl", "--points-out: expected a file ending in .ply, .pcd"},
      {"--render p.png --size 5x5", "--size: expected WxH"},
      {"--threads x", "--threads: expected an integer"},
  };
  for (const Case& c : cases) {
    const auto r = runCrest("extract " + in + " -o " + out + " " + c.args);
    EXPECT_EQ(r.code, 1) << c.args << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("crest: error: ", 0), 0u) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_FALSE(exists(out)) << c.args;
  }
  auto r = runCrest("extract " + in + " -o " + tmpPath("x.xyz"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("-o: expected a file ending in .ply, .obj, .vtk"), std::string::npos) << r.err;
  r = runCrest("extract");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing INPUT"), std::string::npos) << r.err;
}

// A bad input file: exit 2, one line naming the file, and none of the outputs appear.
TEST(CliExtract, BadFileIsExitTwoNamingTheFileWithNoOutput) {
  const std::string garbage = tmpPath("extract_garbage.ply"), trunc = tmpPath("extract_trunc.pcd");
  writeFile(garbage, std::string("\x01\x02garbage\xff\xfe not a point cloud", 28));
  writeFile(trunc, "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                   "WIDTH 100\nHEIGHT 1\nPOINTS 100\nDATA binary\n\x01\x02\x03");
  const std::string missing = tmpPath("extract_no_such_file.ply");
  for (const std::string& in : {missing, garbage, trunc, std::string(CREST_TEST_TMP_DIR)}) {
    const std::string out = tmpPath("extract_bad_out.ply"), rep = tmpPath("extract_bad.json"),
                      png = tmpPath("extract_bad.png"), pts = tmpPath("extract_bad_pts.ply");
    const auto r = runCrest("extract " + in + " -o " + out + " --report " + rep + " --render " + png +
                            " --points-out " + pts);
    EXPECT_EQ(r.code, 2) << in << ": " << r.err;
    EXPECT_NE(r.err.find(in + ": "), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    for (const std::string& o : {out, rep, png, pts}) EXPECT_FALSE(exists(o)) << in << " left " << o;
  }
  // Too few points for k neighbours is bad data too.
  const std::string tiny = tmpPath("extract_tiny.xyz");
  writeFile(tiny, "0 0 0\n1 0 0\n0 1 0\n1 1 0.1\n");
  const auto r = runCrest("extract " + tiny + " -o " + tmpPath("extract_tiny.ply"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(tiny + ": only 4 finite points"), std::string::npos) << r.err;
  EXPECT_FALSE(exists(tmpPath("extract_tiny.ply")));
}

// The ellipsoid (semi-axes 1.5, 1, 0.6): its only crest line is the rim z = 0, a ridge of length
// pi (3 (a + b) - sqrt((3a + b)(a + 3b))) = 7.9327 (Ramanujan; exact to 1e-5 here).
TEST(CliExtract, EllipsoidRimIsTheOnlyLineExactFieldsAndReport) {
  const std::string out = tmpPath("extract_ell.ply"), rep = tmpPath("extract_ell.json");
  const auto r = runCrest("extract " + ellipsoid() + " -o " + out + " --ascii --report " + rep);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no progress bar when stderr is not a terminal";
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one summary line: " << r.err;
  const LinesPly p = readLinesPly(out);
  EXPECT_EQ(p.vertex_props, (std::vector<std::string>{"float x", "float y", "float z", "uchar type", "int line",
                                                      "float strength"}));
  EXPECT_EQ(p.edge_props, (std::vector<std::string>{"int vertex1", "int vertex2"}));
  ASSERT_GE(p.vertices.size(), 100u);
  ASSERT_GE(p.edges.size(), 99u);
  // 3000 samples: spacing about 0.033; 1% of the bounding-box diagonal is 0.039.
  std::size_t near_rim = 0;
  for (const auto& v : p.vertices) {
    ASSERT_EQ(v.size(), 6u);
    EXPECT_LT(std::abs(v[2]), 0.1) << "off the rim";
    near_rim += std::abs(v[2]) < 0.039;
    const double rim = (v[0] / 1.5) * (v[0] / 1.5) + v[1] * v[1];
    EXPECT_NEAR(rim, 1.0, 0.05);
    EXPECT_EQ(v[3], 0.0) << "the rim is a ridge";
    EXPECT_GT(v[5], 0.0) << "strength";
  }
  EXPECT_GE(near_rim, p.vertices.size() * 9 / 10);
  for (const auto& e : p.edges) {
    ASSERT_EQ(e.size(), 2u);
    EXPECT_GE(e[0], 0);
    EXPECT_GE(e[1], 0);
    EXPECT_LT(e[0], static_cast<double>(p.vertices.size()));
    EXPECT_LT(e[1], static_cast<double>(p.vertices.size()));
    EXPECT_EQ(p.vertices[static_cast<std::size_t>(e[0])][4], p.vertices[static_cast<std::size_t>(e[1])][4])
        << "an edge joins vertices of one line";
  }
  const std::string j = slurp(rep);
  EXPECT_EQ(jsonNumber(j, "vertices"), static_cast<double>(p.vertices.size()));
  EXPECT_EQ(jsonNumber(j, "edges"), static_cast<double>(p.edges.size()));
  EXPECT_EQ(jsonNumber(j, "valley_lines"), 0.0);
  EXPECT_NEAR(jsonNumber(j, "ridge_length"), 7.9327, 0.08);
  EXPECT_GT(jsonNumber(j, "saliency_threshold"), 0.0);  // auto reports what it chose
  EXPECT_EQ(jsonNumber(j, "points"), 3000.0);
  EXPECT_EQ(jsonNumber(j, "k"), 20.0);
  for (const char* k : {"\"mode\": \"auto\"", "\"method\": \"jet\"", "\"stage_seconds\"", "\"neighbors\"",
                        "\"curvature\"", "\"linking\"", "\"total\"", "\"crest_lines\"", "\"link_radius\""})
    EXPECT_NE(j.find(k), std::string::npos) << k;
}

TEST(CliExtract, ObjAndVtkHoldTheSameLines) {
  const std::string obj = tmpPath("extract_ell.obj"), vtk = tmpPath("extract_ell.vtk");
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + obj + " -q").code, 0);
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + vtk + " -q").code, 0);
  std::istringstream o(slurp(obj));
  std::string line;
  int v = 0, l = 0;
  while (std::getline(o, line)) {
    v += line.rfind("v ", 0) == 0;
    l += line.rfind("l ", 0) == 0;
  }
  EXPECT_GE(v, 100);
  EXPECT_GE(l, 1);
  const std::string t = slurp(vtk);
  EXPECT_NE(t.find("DATASET POLYDATA"), std::string::npos);
  EXPECT_NE(t.find("POINTS " + std::to_string(v) + " float"), std::string::npos);
  EXPECT_NE(t.find("LINES "), std::string::npos);
}

TEST(CliExtract, ThresholdModesRegionAndThreadsDeterminism) {
  const std::string a = tmpPath("extract_t1.ply"), b = tmpPath("extract_t2.ply");
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + a + " --threads 1 -q").code, 0);
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + b + " --threads 2 -q").code, 0);
  EXPECT_EQ(slurp(a), slurp(b)) << "output depends on the thread count";

  const std::string rn = tmpPath("extract_none.json"), rl = tmpPath("extract_len.json"),
                    rr = tmpPath("extract_region.json");
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + a + " -q --threshold none --report " + rn).code, 0);
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + a + " -q --threshold length=100 --report " + rl).code, 0);
  const std::string jn = slurp(rn), jl = slurp(rl);
  EXPECT_NE(jn.find("\"threshold_mode\": \"none\""), std::string::npos);
  EXPECT_EQ(jsonNumber(jn, "lines"), jsonNumber(jn, "lines_before_filter")) << "none keeps every line";
  EXPECT_GE(jsonNumber(jn, "lines"), 1.0);
  EXPECT_EQ(jsonNumber(jl, "lines"), 0.0) << "no line is 100 long";
  EXPECT_EQ(jsonNumber(jl, "threshold_value"), 100.0);
  const LinesPly empty = readLinesPly(a);
  EXPECT_TRUE(empty.vertices.empty());
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + a + " -q --region 1.5,0,0,0.5 --report " + rr).code, 0);
  const std::string jr = slurp(rr);
  EXPECT_EQ(jsonNumber(jr, "region_radius"), 0.5);
  EXPECT_GE(jsonNumber(jr, "lines"), 1.0);
}

// --region through the CLI, on estimated (jet) fields: z = 0.5 g(x + 0.79) + 0.008 g(x - 0.81),
// g(s) = exp(-s^2 / (2 0.25^2)), on a 161 x 161 grid over [-2, 2]^2 (spacing 0.025). The weak
// ridge x = 0.81 (exact k = 0.008 / 0.25^2 = 0.128) is below the automatic threshold; the sphere
// (0.81, 0, 0.008), radius 0.6, recovers its chord |y| <= 0.6 and nothing else changes.
TEST(CliExtract, RegionRecoversTheWeakRidgeInsideTheSphereOnly) {
  const double A1 = 0.5, x1 = -0.79, A2 = 0.008, x2 = 0.81, w = 0.25, L = 2.0, zw = A2;
  const int n = 161;
  const double h = 2 * L / (n - 1);
  std::ostringstream xyz;
  xyz.precision(9);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double x = -L + 2 * L * c / (n - 1), y = -L + 2 * L * r / (n - 1);
      const double z = A1 * std::exp(-(x - x1) * (x - x1) / (2 * w * w)) + A2 * std::exp(-(x - x2) * (x - x2) / (2 * w * w));
      xyz << x << ' ' << y << ' ' << z << '\n';
    }
  const std::string in = tmpPath("extract_two_ridges.xyz"), g = tmpPath("extract_two_ridges_global.ply"),
                    rg = tmpPath("extract_two_ridges_region.ply"), rep = tmpPath("extract_two_ridges_region.json");
  writeFile(in, xyz.str());
  ASSERT_EQ(runCrest("extract " + in + " -o " + g + " --ascii -q").code, 0);
  const auto r = runCrest("extract " + in + " -o " + rg + " --ascii -q --region 0.81,0,0.008,0.6 --report " + rep);
  ASSERT_EQ(r.code, 0) << r.err;
  const LinesPly pg = readLinesPly(g), pr = readLinesPly(rg);
  // Vertices without their line index (the new line shifts the numbering of the others).
  auto rows = [](const LinesPly& p) {
    std::vector<std::vector<double>> v;
    for (auto row : p.vertices) {
      row.erase(row.begin() + 4);
      v.push_back(row);
    }
    std::sort(v.begin(), v.end());
    return v;
  };
  const auto vg = rows(pg), vr = rows(pr);
  ASSERT_FALSE(vg.empty());
  for (const auto& v : vg) EXPECT_GT(std::abs(v[0] - x2), 0.1) << "the weak ridge passes the global threshold";
  EXPECT_TRUE(std::includes(vr.begin(), vr.end(), vg.begin(), vg.end())) << "a global vertex is gone";
  std::vector<double> ys;
  for (const auto& v : vr) {
    if (std::binary_search(vg.begin(), vg.end(), v)) continue;
    EXPECT_LE(std::sqrt((v[0] - x2) * (v[0] - x2) + v[1] * v[1] + (v[2] - zw) * (v[2] - zw)), 0.6) << "outside the sphere";
    EXPECT_LT(std::abs(v[0] - x2), 0.1 * h) << "off the weak ridge";
    EXPECT_EQ(v[3], 0.0) << "a ridge";
    ys.push_back(v[1]);
  }
  // Recall of the ridge's chord inside the sphere at half a spacing.
  std::sort(ys.begin(), ys.end());
  int hit = 0, total = 0;
  for (double y = -0.6 + h; y <= 0.6 - h; y += h / 4, ++total) {
    const auto it = std::lower_bound(ys.begin(), ys.end(), y - 0.5 * h);
    hit += it != ys.end() && *it <= y + 0.5 * h;
  }
  EXPECT_GE(double(hit) / std::max(1, total), 0.99);
  // One line more, and the regional threshold is the weak ridge's |k| (the top 30 % of the crest
  // points inside are its points).
  auto lineCount = [](const LinesPly& p) {
    double m = -1;
    for (const auto& v : p.vertices) m = std::max(m, v[4]);
    return m + 1;
  };
  EXPECT_EQ(lineCount(pr), lineCount(pg) + 1);
  const std::string j = slurp(rep);
  EXPECT_NEAR(jsonNumber(j, "region_threshold"), 0.128, 0.03 * 0.128);
  EXPECT_NEAR(jsonNumber(j, "region_radius"), 0.6, 1e-6);
  EXPECT_NEAR(jsonNumber(j, "region_top_fraction"), 0.3, 1e-6);
}

// A neighbourhood too small for the fit leaves most points NaN: exit 0, but a warning says why.
TEST(CliExtract, WarnsWhenMostPointsCannotBeEstimated) {
  const std::string out = tmpPath("extract_small_k.ply");
  // Spacing about 0.033: a radius of 0.05 holds about 5 neighbours, too few for most fits.
  auto r = runCrest("extract " + ellipsoid() + " -o " + out + " --radius 0.05");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("crest: warning: " + ellipsoid() + ": only "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("too few neighbours); try a larger --radius"), std::string::npos) << r.err;
  r = runCrest("extract " + ellipsoid() + " -o " + out + " --radius 0.05 -q");
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(r.err.empty()) << "--quiet: " << r.err;
  r = runCrest("extract " + ellipsoid() + " -o " + out);
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << "defaults estimate every point: " << r.err;
}

// `crest render` draws every lines format red (ridges) and colours per-point outputs by a field.
TEST(CliExtract, RenderDrawsLinesFilesAndColoursPointOutputs) {
  const std::string ply = tmpPath("render_lines.ply"), obj = tmpPath("render_lines.obj"),
                    vtk = tmpPath("render_lines.vtk"), pts = tmpPath("render_pts.pcd");
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + ply + " -q --points-out " + pts).code, 0);
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + obj + " -q").code, 0);
  ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + vtk + " -q").code, 0);
  for (const std::string& in : {ply, vtk}) {
    const std::string png = in + ".png";
    const auto r = runCrest("render " + in + " -o " + png + " --size 200x150 -q");
    ASSERT_EQ(r.code, 0) << in << ": " << r.err;
    const crest::Image img = crest::readPng(png);
    int red = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const auto c = img.pixel(x, y);
        red += c[0] > 180 && c[1] < 80 && c[2] < 80;
      }
    EXPECT_GT(red, 100) << in << ": the rim is a ridge, drawn red";
  }
  // OBJ carries no type: drawn, but not as a ridge.
  EXPECT_EQ(runCrest("render " + obj + " -o " + obj + ".png --size 200x150 -q").code, 0);
  auto r = runCrest("render " + ellipsoid() + " --lines " + ply + " -o " + tmpPath("render_both.png") + " -q");
  EXPECT_EQ(r.code, 0) << r.err;
  r = runCrest("render " + pts + " --color k_max -o " + tmpPath("render_kmax.png") + " --size 200x150 -q");
  EXPECT_EQ(r.code, 0) << r.err;
  const crest::Image k = crest::readPng(tmpPath("render_kmax.png"));
  int coloured = 0;
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const auto c = k.pixel(x, y);
      coloured += !(c[0] == c[1] && c[1] == c[2]);
    }
  EXPECT_GT(coloured, 2000) << "k_max > 0 everywhere on the ellipsoid: coloured, not grey";
  r = runCrest("render " + pts + " --color nosuch -o " + tmpPath("render_no.png") + " -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("available: x, y, z, normal_x, normal_y, normal_z, k_max"), std::string::npos)
      << "PCD: normals under PCL's names: " << r.err;
  EXPECT_FALSE(exists(tmpPath("render_no.png")));
}

// The other estimators either run and write the same fields, or are refused as usage (exit 1).
TEST(CliExtract, OtherMethodsRunOrAreRefusedClearly) {
  for (const char* m : {"tensor", "focal"}) {
    const std::string out = tmpPath(std::string("extract_") + m + ".ply");
    const auto r = runCrest("extract " + ellipsoid() + " -o " + out + " --ascii -q --method " + m);
    if (r.code == 0) {
      EXPECT_EQ(readLinesPly(out).vertex_props.size(), 6u) << m;
      const std::string rep = tmpPath(std::string("extract_") + m + ".json");
      ASSERT_EQ(runCrest("extract " + ellipsoid() + " -o " + out + " -q --method " + m + " --report " + rep).code, 0);
      const std::string j = slurp(rep);
      EXPECT_NE(j.find(std::string("\"method\": \"") + m + "\""), std::string::npos) << j;
      EXPECT_NE(j.find(std::string("\"") + m + "_refine_normals\""), std::string::npos) << j;
      EXPECT_EQ(j.find("jet_degree"), std::string::npos) << "jet parameters reported for " << m;
      // The rim is found by every estimator: ridges only, about the exact length 7.933.
      EXPECT_EQ(jsonNumber(j, "valley_lines"), 0.0) << m;
      EXPECT_NEAR(jsonNumber(j, "ridge_length"), 7.9327, 0.25) << m;
    } else {
      EXPECT_EQ(r.code, 1) << m << ": " << r.err;
      EXPECT_NE(r.err.find(std::string("--method ") + m + ": this estimator is not available"), std::string::npos)
          << r.err;
      EXPECT_FALSE(exists(out));
    }
  }
}

// An organized depth image end to end: pixel-grid neighbours, NaN holes skipped, the per-point
// file keeps width x height with NaN where the input was NaN.
TEST(CliExtract, OrganizedDepthImageKeepsItsLayout) {
  const std::string in = crest_test::dataPath("depth_scene.pcd");
  const std::string lines = tmpPath("extract_depth.ply"), pts = tmpPath("extract_depth_pts.pcd"),
                    rep = tmpPath("extract_depth.json");
  const auto r = runCrest("extract " + in + " -o " + lines + " --points-out " + pts + " --report " + rep + " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const crest::SurfaceData s = crest::readSurface(in), o = crest::readSurface(pts);
  ASSERT_TRUE(s.organized());
  EXPECT_EQ(o.width, s.width);
  EXPECT_EQ(o.height, s.height);
  ASSERT_EQ(o.points.cols(), s.points.cols());
  int nan_in = 0;
  for (Eigen::Index i = 0; i < s.points.cols(); ++i) {
    const bool finite = s.points.col(i).allFinite();
    nan_in += !finite;
    EXPECT_EQ(o.points.col(i).allFinite(), finite) << "pixel " << i;
    if (finite) {
      EXPECT_EQ(o.points.col(i), s.points.col(i)) << "pixel " << i << " moved";
    }
  }
  // k_max of every pixel straight from the binary PCD: NaN wherever the input pixel was NaN.
  const std::string pcd = slurp(pts);
  const auto data = pcd.find("DATA binary\n");
  ASSERT_NE(data, std::string::npos);
  std::istringstream hdr(pcd.substr(0, data));
  std::string line;
  std::vector<std::string> fields;
  std::vector<int> sizes;
  while (std::getline(hdr, line)) {
    std::istringstream t(line);
    std::string kw, w;
    t >> kw;
    if (kw == "FIELDS")
      while (t >> w) fields.push_back(w);
    if (kw == "SIZE")
      while (t >> w) sizes.push_back(std::stoi(w));
  }
  ASSERT_EQ(fields.size(), sizes.size());
  std::size_t offset = 0, record = 0;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    if (fields[f] == "k_max") offset = record;
    record += static_cast<std::size_t>(sizes[f]);
  }
  ASSERT_EQ(fields[6], "k_max");
  const std::size_t body = data + std::string("DATA binary\n").size();
  ASSERT_EQ(pcd.size() - body, record * static_cast<std::size_t>(s.points.cols()));
  int estimated = 0;
  for (Eigen::Index i = 0; i < s.points.cols(); ++i) {
    float k;
    std::memcpy(&k, pcd.data() + body + static_cast<std::size_t>(i) * record + offset, sizeof k);
    if (!s.points.col(i).allFinite()) {
      EXPECT_TRUE(std::isnan(k)) << "NaN pixel " << i << " got k_max " << k;
    }
    estimated += std::isfinite(k);
  }
  EXPECT_GT(estimated, 0.9 * (s.points.cols() - nan_in));
  EXPECT_GT(nan_in, 1000);
  const std::string j = slurp(rep);
  EXPECT_NE(j.find("\"organized\": true"), std::string::npos);
  EXPECT_EQ(jsonNumber(j, "width"), 200.0);
  EXPECT_GT(jsonNumber(j, "points_estimated"), 0.9 * (s.points.cols() - nan_in));
  EXPECT_GT(jsonNumber(j, "vertices"), 0.0);
  EXPECT_GT(jsonNumber(j, "edges"), 0.0);
}

// The README main job: scripts/demo.sh runs exactly this command; its lines lie on the sample
// part's sharp and rounded edges and cover them, its PNG shows the part with red ridges and blue
// valleys.
TEST(CliExtract, ReadmeMainJobFindsThePartsEdgesAndDrawsThemRedAndBlue) {
  const std::string demo = slurp(std::string(CREST_DATA_DIR) + "/../scripts/demo.sh");
  const std::string cmd = "extract data/part_scan.ply -o out/part_lines.ply --render out/part_lines.png";
  ASSERT_NE(demo.find(cmd), std::string::npos) << "scripts/demo.sh no longer runs: crest " << cmd;
  const std::string lines = tmpPath("demo_part_lines.ply"), png = tmpPath("demo_part_lines.png");
  const auto r = runCrest("extract " + crest_test::dataPath("part_scan.ply") + " -o " + lines + " --render " + png +
                          " --ascii -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const LinesPly p = readLinesPly(lines);
  EXPECT_GE(p.vertices.size(), 200u);
  EXPECT_GE(p.edges.size(), 100u);
  int ridge_v = 0, valley_v = 0;
  for (const auto& v : p.vertices) (v[3] == 0 ? ridge_v : valley_v) += 1;
  EXPECT_GT(ridge_v, 50);
  EXPECT_GT(valley_v, 50);
  const crest::Image img = crest::readPng(png);
  ASSERT_EQ(img.width, 960);
  ASSERT_EQ(img.height, 720);
  int red = 0, blue = 0, background = 0, grey = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const auto c = img.pixel(x, y);
      if (c[0] > 180 && c[1] < 80 && c[2] < 80) ++red;
      else if (c[2] > 180 && c[0] < 80 && c[1] < 120) ++blue;
      else if (c[0] == 255 && c[1] == 255 && c[2] == 255) ++background;
      else if (c[0] == c[1] && c[1] == c[2]) ++grey;
    }
  const int n = img.width * img.height;
  EXPECT_GT(red, 500) << "ridges drawn red";
  EXPECT_GT(blue, 200) << "valleys drawn blue";
  EXPECT_GT(grey, n / 5) << "the shaded part";
  EXPECT_GT(background, n / 5);

  // The lines are the part's features (cli::partFeatures: its sharp edges and the middles of its
  // rounded ones). Precision: line vertices within `tol` of a feature of their own type; recall:
  // feature samples with a line vertex of their type within `tol` (past the feature's half_width).
  // The sample's spacing is 0.0119 (area 8.45, 60k points), so 0.02 is 1.7 spacings. Measured at
  // c973a34: ridges P 1.000 R 0.954, valleys P 1.000 R 0.974 (0.01: 0.987 / 0.894, 0.979 / 0.927).
  const auto features = crest::cli::partFeatures();
  std::vector<Eigen::Vector3d> line_pts;
  std::vector<bool> line_ridge;
  std::set<int> line_ids;
  for (const auto& v : p.vertices) {
    line_pts.push_back({v[0], v[1], v[2]}), line_ridge.push_back(v[3] == 0);
    line_ids.insert(static_cast<int>(v[4]));
  }
  for (const double tol : {0.01, 0.02, 0.05}) {
    int precise[2] = {0, 0}, count[2] = {0, 0}, found[2] = {0, 0}, total[2] = {0, 0};
    for (std::size_t i = 0; i < line_pts.size(); ++i) {
      double best = INFINITY;
      for (const auto& f : features)
        if (f.ridge == line_ridge[i])
          for (Eigen::Index j = 0; j < f.points.cols(); ++j)
            best = std::min(best, (f.points.col(j) - line_pts[i]).norm() - f.half_width);
      ++count[line_ridge[i]];
      precise[line_ridge[i]] += best <= tol;
    }
    for (const auto& f : features)
      for (Eigen::Index j = 0; j < f.points.cols(); ++j) {
        bool hit = false;
        for (std::size_t i = 0; i < line_pts.size() && !hit; ++i)
          hit = line_ridge[i] == f.ridge && (line_pts[i] - f.points.col(j)).norm() <= tol + f.half_width;
        ++total[f.ridge];
        found[f.ridge] += hit;
      }
    const double rp = double(precise[1]) / count[1], rr = double(found[1]) / total[1];
    const double vp = double(precise[0]) / count[0], vr = double(found[0]) / total[0];
    std::printf("part_scan within %.2f of its features: ridges P %.3f R %.3f, valleys P %.3f R %.3f (%d / %d vertices)\n",
                tol, rp, rr, vp, vr, count[1], count[0]);
    if (tol == 0.02) {
      EXPECT_GE(rp, 0.97) << "ridge vertices off the part's ridges";
      EXPECT_GE(rr, 0.90) << "the part's ridges missed";
      EXPECT_GE(vp, 0.97) << "valley vertices off the part's valleys";
      EXPECT_GE(vr, 0.90) << "the part's valleys missed";
    }
  }
  // The README caption quotes the line count (15 at c9ceb00); the robust normal starts once took it
  // to 27 fragments of the same features unnoticed. A change that moves it out of this band must
  // look at the picture and update the caption.
  std::printf("part_scan: %zu lines\n", line_ids.size());
  EXPECT_GE(line_ids.size(), 10u);
  EXPECT_LE(line_ids.size(), 20u) << "the README demo's lines fragment: check data/example.png and the caption";
}

}  // namespace
