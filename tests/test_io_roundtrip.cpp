// Round trips of issue 2 item 8 that read back everything a writer wrote: per-point fields of
// every type through PLY (3 encodings), PCD and text via readPointFields; polylines through
// PLY, OBJ and VTK via readPolylines; welding against a brute-force reference; and the bad
// polyline files.
#include "test_io_util.h"

#include "detail/io_read.h"

#include <cmath>
#include <limits>
#include <random>
#include <set>

using namespace crest;
using namespace crest_test;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

std::vector<Column> fields5() {
  return {Column::floats("k_max", {1.5f, -2, 0.1f, kNaN, 3e-9f}), Column::ints("label", {1, -2, 3, 2147483647, 0}),
          Column::uchars("flag", {0, 1, 255, 7, 9}), Column::doubles("d", {1e300, -1, 0, 0.1, 2}),
          Column::uints("id", {0, 1, 4000000000u, 3, 4})};
}

// Same values: bitwise for equal types (NaN == NaN), by value otherwise.
void expectSameColumn(const Column& a, const Column& b, bool same_type = true) {
  ASSERT_EQ(a.name, b.name);
  ASSERT_EQ(a.size(), b.size()) << a.name;
  if (same_type) {
    EXPECT_EQ(a.type, b.type) << a.name;
    EXPECT_TRUE(a.bytes == b.bytes) << a.name;
    return;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::isnan(a.get(i))) EXPECT_TRUE(std::isnan(b.get(i))) << a.name << " " << i;
    else EXPECT_EQ(static_cast<float>(a.get(i)), static_cast<float>(b.get(i))) << a.name << " " << i;
  }
}

std::set<std::pair<int, int>> undirected(const std::vector<std::array<int, 2>>& edges) {
  std::set<std::pair<int, int>> s;
  for (const auto& e : edges) s.insert({std::min(e[0], e[1]), std::max(e[0], e[1])});
  return s;
}

}  // namespace

TEST(IoRoundTrip, PointFieldsPlyEveryEncodingKeepsTypesAndBits) {
  const std::string dir = scratchDir();
  const auto fields = fields5();
  for (PlyEncoding enc : {PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii, PlyEncoding::BinaryBigEndian}) {
    writePointFields(dir + "/f.ply", samplePoints(), fields, enc);
    const PointFields r = readPointFields(dir + "/f.ply");
    EXPECT_TRUE(r.xyz == samplePoints());
    ASSERT_EQ(r.columns.size(), fields.size());
    for (std::size_t k = 0; k < fields.size(); ++k) expectSameColumn(fields[k], r.columns[k]);
    ASSERT_NE(r.find("k_max"), nullptr);
    EXPECT_EQ(r.find("k_max")->get(2), static_cast<double>(0.1f));
    EXPECT_EQ(r.find("nope"), nullptr);
  }
  // Binary little endian is the default encoding.
  writePointFields(dir + "/d.ply", samplePoints(), fields);
  EXPECT_NE(readFile(dir + "/d.ply").find("format binary_little_endian 1.0\n"), std::string::npos);
}

TEST(IoRoundTrip, PointFieldsPcdKeepsTypesBitsAndOrganization) {
  const std::string dir = scratchDir();
  Eigen::Matrix3Xf p(3, 6);
  p << 0, 1, 2, 0, 1, 2,  //
      0, 0, 0, 1, 1, 1,   //
      5, 5, kNaN, 5, 5, 6;
  const std::vector<Column> f = {Column::floats("k_max", {1, 2, kNaN, 4, 5, 6}), Column::ints("label", {-1, 0, 1, 2, 3, 4}),
                                 Column::uchars("flag", {0, 1, 2, 3, 4, 255}), Column::doubles("d", {0.1, 0.2, 0.3, 0.4, 0.5, 1e-300})};
  writePointFields(dir + "/f.pcd", p, f, PlyEncoding::BinaryLittleEndian, 3, 2);
  const PointFields r = readPointFields(dir + "/f.pcd");
  EXPECT_EQ(r.width, 3);
  EXPECT_EQ(r.height, 2);
  ASSERT_EQ(r.xyz.cols(), 6);
  EXPECT_TRUE(r.xyz.col(2).array().isNaN().all());  // a NaN coordinate makes the whole point NaN
  EXPECT_EQ(r.xyz.col(5), p.col(5));
  ASSERT_EQ(r.columns.size(), f.size());
  for (std::size_t k = 0; k < f.size(); ++k) expectSameColumn(f[k], r.columns[k]);
}

TEST(IoRoundTrip, PointFieldsTextAsFloats) {
  const std::string dir = scratchDir();
  const auto fields = fields5();
  for (const char* ext : {".xyz", ".txt", ".csv"}) {
    SCOPED_TRACE(ext);
    // 4e9 (uint) is exact in float; the double 1e300 becomes inf in float (as documented).
    writePointFields(dir + "/f" + ext, samplePoints(), fields);
    const PointFields r = readPointFields(dir + "/f" + ext);
    EXPECT_TRUE(r.xyz == samplePoints());
    ASSERT_EQ(r.columns.size(), fields.size());
    for (std::size_t k = 0; k < fields.size(); ++k) {
      EXPECT_EQ(r.columns[k].type, ScalarType::Float32);
      if (fields[k].name == "d") {
        EXPECT_TRUE(std::isinf(r.columns[k].get(0)));
        EXPECT_EQ(r.columns[k].get(1), -1.0);
        continue;
      }
      expectSameColumn(fields[k], r.columns[k], false);
    }
  }
  // Without a header the columns get positional names.
  const PointFields h = readPointFields(writeFile(dir + "/plain.xyz", "0 0 0 7 8\n1 1 1 9 10\n"));
  ASSERT_EQ(h.columns.size(), 2u);
  EXPECT_EQ(h.columns[0].name, "column_3");
  EXPECT_EQ(h.columns[1].get(1), 10.0);
}

TEST(IoRoundTrip, PointFieldsBadInput) {
  const std::string dir = scratchDir();
  expectInputErrorOf([&](const std::string& p) { readPointFields(p); }, dir + "/none.ply", "no such file");
  expectInputErrorOf([&](const std::string& p) { readPointFields(p); }, writeFile(dir + "/c.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                     "no per-point fields");
  expectInputErrorOf([&](const std::string& p) { readPointFields(p); }, writeFile(dir + "/r.xyz", "# x y z k\n0 0 0 1\n1 1 1\n"),
                     "3 columns, the header names 4");
  expectInputErrorOf([&](const std::string& p) { readPointFields(p); }, writeFile(dir + "/n.xyz", "# x y z k\n0 0 0 one\n"),
                     "unparsable number");
  expectInputErrorOf([&](const std::string& p) { readPointFields(p); }, writeFile(dir + "/u.bin", "0 0 0\n"), "unknown format");
}

TEST(IoRoundTrip, PolylinesEveryFormat) {
  const std::string dir = scratchDir();
  // An open chain 0-1-2-3, a junction at 4 (4-5, 4-6, 4-7) and a closed loop 8-9-10.
  Polylines pl;
  pl.vertices.resize(3, 11);
  for (int i = 0; i < 11; ++i) pl.vertices.col(i) = Eigen::Vector3f(0.5f * float(i), float(i * i) / 3.0f, -float(i) * 1e-3f);
  pl.edges = {{0, 1}, {1, 2}, {2, 3}, {4, 5}, {6, 4}, {4, 7}, {8, 9}, {9, 10}, {10, 8}};
  std::vector<float> s(11);
  for (int i = 0; i < 11; ++i) s[static_cast<std::size_t>(i)] = i == 3 ? kNaN : 1.0f / float(i + 1);
  pl.vertex_columns = {Column::floats("strength", s), Column::uchars("type", {1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3}),
                       Column::ints("line_id", {0, 0, 0, 0, 1, 1, 2, 3, 4, 4, 4})};
  for (PlyEncoding enc : {PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii, PlyEncoding::BinaryBigEndian}) {
    writePolylines(dir + "/l.ply", pl, enc);
    const Polylines r = readPolylines(dir + "/l.ply");
    EXPECT_TRUE(r.vertices == pl.vertices);
    EXPECT_EQ(r.edges, pl.edges);  // PLY keeps the edge list as it is
    ASSERT_EQ(r.vertex_columns.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) expectSameColumn(pl.vertex_columns[k], r.vertex_columns[k]);
  }
  // OBJ and VTK store chains: the same undirected edges come back.
  for (const char* ext : {".obj", ".vtk"}) {
    SCOPED_TRACE(ext);
    writePolylines(dir + "/l" + ext, pl);
    const Polylines r = readPolylines(dir + "/l" + ext);
    EXPECT_TRUE(r.vertices == pl.vertices);
    EXPECT_EQ(undirected(r.edges), undirected(pl.edges));
    EXPECT_EQ(r.edges.size(), pl.edges.size());
    if (std::string(ext) == ".vtk") {
      ASSERT_EQ(r.vertex_columns.size(), 3u);
      for (std::size_t k = 0; k < 3; ++k) expectSameColumn(pl.vertex_columns[k], r.vertex_columns[k]);
    } else {
      EXPECT_TRUE(r.vertex_columns.empty());
    }
  }
  EXPECT_EQ(listDir(dir).size(), 3u);  // l.ply l.obj l.vtk, no temporary file left
}

TEST(IoRoundTrip, EmptyPolylinesAreValid) {
  const std::string dir = scratchDir();
  Polylines none;
  none.vertices.resize(3, 0);
  none.vertex_columns = {Column::floats("strength", {})};
  for (const char* ext : {".ply", ".obj", ".vtk"}) {
    SCOPED_TRACE(ext);
    writePolylines(dir + "/e" + ext, none);
    const Polylines r = readPolylines(dir + "/e" + ext);
    EXPECT_EQ(r.vertices.cols(), 0);
    EXPECT_TRUE(r.edges.empty());
  }
}

TEST(IoRoundTrip, BadPolylineFiles) {
  const std::string dir = scratchDir();
  auto bad = [&](const std::string& name, const std::string& bytes, const std::string& needle) {
    expectInputErrorOf([&](const std::string& p) { readPolylines(p); }, writeFile(dir + "/" + name, bytes), needle);
  };
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                          "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n0 0 0\n1 1 1\n";
  bad("past.ply", ply + "0 2\n", "edge 0 references vertex 2");
  bad("neg.ply", ply + "-1 1\n", "outside 0..1");
  bad("trunc.ply", ply, "truncated");
  bad("past.obj", "v 0 0 0\nv 1 1 1\nl 1 3\n", "references vertex 3");
  bad("below.obj", "v 0 0 0\nl 1 -2\n", "before the first vertex");
  bad("short.obj", "v 0 0 0\nl 1\n", "at least 2 vertices");
  const std::string vtk = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 2 float\n0 0 0 1 1 1\n";
  bad("past.vtk", vtk + "LINES 1 3\n2 0 2\n", "references vertex 2");
  bad("trunc.vtk", vtk.substr(0, vtk.size() - 4), "truncated");
  bad("absurd.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 1000000000000 float\n0 0 0\n", "truncated");
  bad("size.vtk", vtk + "LINES 1 4\n2 0 1\n", "LINES declares 4");
  bad("neg.vtk", vtk + "LINES -1 3\n", "negative");
  bad("bin.vtk", "# vtk DataFile Version 3.0\nx\nBINARY\n", "ASCII only");
  bad("grid.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_GRID\n", "not POLYDATA");
  bad("data.vtk", vtk + "POINT_DATA 3\n", "does not match");
  bad("num.vtk", vtk + "POINT_DATA 2\nSCALARS k float 1\nLOOKUP_TABLE default\n1 x\n", "unparsable number");
  bad("notvtk.vtk", "hello\n", "not a legacy VTK file");
  bad("lines.xyz", "0 0 0\n", "unknown polyline format");
  bad("empty.vtk", "", "empty file");
}

// weldVertices against the definition: vertex i joins the lowest-index kept vertex within the
// tolerance, else it is kept. Clusters straddle grid cells in every direction.
TEST(IoRoundTrip, WeldMatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f), dir(-1.0f, 1.0f);
  const double tol = 0.01;
  std::vector<float> xyz;
  for (int b = 0; b < 400; ++b) {
    const Eigen::Vector3f base(u(rng), u(rng), u(rng));
    for (float r : {0.0f, 0.0f, 0.3f, 0.6f, 0.95f, 1.05f, 1.5f, 3.0f}) {  // multiples of the tolerance
      Eigen::Vector3f d(dir(rng), dir(rng), dir(rng));
      d.normalize();
      const Eigen::Vector3f p = base + d * static_cast<float>(r * tol);
      xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
    }
  }
  std::shuffle(reinterpret_cast<std::array<float, 3>*>(xyz.data()),
               reinterpret_cast<std::array<float, 3>*>(xyz.data()) + xyz.size() / 3, rng);
  const int n = static_cast<int>(xyz.size() / 3);
  std::vector<std::array<int, 3>> tris;
  for (int i = 0; i + 2 < n; ++i) tris.push_back({i, i + 1, i + 2});

  // Reference.
  std::vector<int> kept, remap(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    int best = -1;
    for (std::size_t k = 0; k < kept.size() && best < 0; ++k) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = double(xyz[3 * std::size_t(i) + std::size_t(c)]) - xyz[3 * std::size_t(kept[k]) + std::size_t(c)];
        d2 += d * d;
      }
      if (d2 <= tol * tol) best = static_cast<int>(k);  // kept is in index order: first hit is lowest
    }
    if (best >= 0) {
      remap[std::size_t(i)] = best;
    } else {
      remap[std::size_t(i)] = static_cast<int>(kept.size());
      kept.push_back(i);
    }
  }
  std::vector<std::array<int, 3>> ref_tris;
  for (const auto& t : tris) {
    const std::array<int, 3> m{remap[std::size_t(t[0])], remap[std::size_t(t[1])], remap[std::size_t(t[2])]};
    if (m[0] != m[1] && m[1] != m[2] && m[0] != m[2]) ref_tris.push_back(m);
  }

  std::vector<float> w = xyz, normals;
  std::vector<std::array<int, 3>> wt = tris;
  const int removed = detail::weldVertices(w, normals, wt, tol);
  EXPECT_EQ(removed, n - static_cast<int>(kept.size()));
  ASSERT_EQ(w.size(), 3 * kept.size());
  for (std::size_t k = 0; k < kept.size(); ++k)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(w[3 * k + std::size_t(c)], xyz[3 * std::size_t(kept[k]) + std::size_t(c)]) << k;
  EXPECT_EQ(wt, ref_tris);
  EXPECT_GT(removed, 400);  // the exact copies alone
  EXPECT_LT(static_cast<int>(kept.size()), n);

  // Exact mode: only bitwise-equal points (and -0 == +0) merge.
  std::vector<float> e = {0, 0, 0, -0.0f, 0, 0, 1e-30f, 0, 0, 1, 2, 3, 1, 2, 3};
  std::vector<std::array<int, 3>> et = {{0, 2, 3}, {1, 2, 4}};
  EXPECT_EQ(detail::weldVertices(e, normals, et, 0.0), 2);
  EXPECT_EQ(e.size(), 9u);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 1, 2}};
  EXPECT_EQ(et, expected);
}
