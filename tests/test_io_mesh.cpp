// OFF, OBJ and STL triangle soups: hand-written fixtures in every variant, round trips through
// writeSurface, welding, and the malformed files of issue 2 item 7.
#include "test_io_util.h"

#include <cmath>

using namespace crest;
using namespace crest_test;

namespace {

// A unit cube as 8 vertices and 12 outward triangles.
SurfaceData cube() {
  SurfaceData s;
  s.points.resize(3, 8);
  for (int i = 0; i < 8; ++i) s.points.col(i) = Eigen::Vector3f(float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1));
  s.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return s;
}

void expectCube(const SurfaceData& r) {
  const SurfaceData c = cube();
  ASSERT_EQ(r.points.cols(), 8);
  EXPECT_TRUE(r.points == c.points);
  EXPECT_EQ(r.triangles, c.triangles);
}

}  // namespace

TEST(IoMesh, RoundTripEveryMeshFormat) {
  const std::string dir = scratchDir();
  const SurfaceData c = cube();
  for (const char* ext : {".off", ".obj", ".ply"}) {
    SCOPED_TRACE(ext);
    writeSurface(dir + "/cube" + ext, c);
    const SurfaceData r = readSurface(dir + "/cube" + ext);
    expectCube(r);
    EXPECT_EQ(r.welded, 0);
  }
  // STL stores every triangle's corners separately: welding restores the 8 shared vertices.
  writeSurface(dir + "/cube.stl", c);
  ReadOptions raw;
  raw.weld = false;
  const SurfaceData soup = readSurface(dir + "/cube.stl", raw);
  EXPECT_EQ(soup.points.cols(), 36);
  EXPECT_EQ(soup.triangles.size(), 12u);
  const SurfaceData r = readSurface(dir + "/cube.stl");
  EXPECT_EQ(r.format, "stl");
  EXPECT_EQ(r.welded, 28);
  ASSERT_EQ(r.points.cols(), 8);
  ASSERT_EQ(r.triangles.size(), 12u);
  for (std::size_t t = 0; t < 12; ++t)  // same triangles, vertex numbering by first occurrence
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.points.col(r.triangles[t][k]), c.points.col(c.triangles[t][k]));
}

TEST(IoMesh, NormalsRoundTripOffObj) {
  const std::string dir = scratchDir();
  SurfaceData c = cube();
  c.normals = c.points.colwise() - Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  c.normals.colwise().normalize();
  for (const char* ext : {".off", ".obj"}) {
    writeSurface(dir + "/n" + ext, c);
    const SurfaceData r = readSurface(dir + "/n" + ext);
    ASSERT_TRUE(r.hasNormals()) << ext;
    EXPECT_TRUE(r.normals.isApprox(c.normals, 1e-7f)) << ext;
  }
}

TEST(IoMesh, OffVariantsAndComments) {
  const std::string dir = scratchDir();
  const SurfaceData a = readSurface(writeFile(dir + "/a.off",
                                              "# comment first\nOFF\n# counts next\n4 1 0\n0 0 0\n1 0 0 # trailing\n\n1 1 0\n0 1 0\n"
                                              "4 0 1 2 3 255 0 0\n"));
  EXPECT_EQ(a.format, "off");
  EXPECT_EQ(a.points.cols(), 4);
  const std::vector<std::array<int, 3>> quad = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(a.triangles, quad);
  const SurfaceData c = readSurface(writeFile(dir + "/c.off", "COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n"));
  EXPECT_EQ(c.points.cols(), 3);
  EXPECT_FALSE(c.hasNormals());
  EXPECT_EQ(c.triangles.size(), 1u);
  const SurfaceData n = readSurface(writeFile(dir + "/n.off", "NOFF\n3 1 3\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"));
  ASSERT_TRUE(n.hasNormals());
  EXPECT_EQ(n.normals(2, 1), 1.0f);
  EXPECT_EQ(readSurface(writeFile(dir + "/cn.off", "CNOFF\n1 0 0\n1 2 3 0 1 0 9 9 9\n")).normals(1, 0), 1.0f);
}

TEST(IoMesh, ObjMixedFaceFormsPolygonsAndNegativeIndices) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/m.obj",
                                     "# mixed\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\n"
                                     "vt 0 0\nvt 1 0\nvn 0 0 1\nvn 0 0 -1\ng part\nusemtl m\ns 1\n"
                                     "f 1 2 3\nf 1/1 3/2 4/1\nf 1//1 2//1 4//2\nf 2/1/1 3/2/1 4/1/1\n"
                                     "v 2 0 0\nv 2 1 0\nf -4 -2 -1 -3\nl 1 2\n");
  const SurfaceData s = readSurface(path);
  EXPECT_EQ(s.format, "obj");
  ASSERT_EQ(s.points.cols(), 6);
  EXPECT_EQ(s.points(0, 5), 2.0f);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 3}, {1, 2, 3}, {2, 4, 5}, {2, 5, 3}};  // -4 -2 -1 -3 = 3 5 6 4
  EXPECT_EQ(s.triangles, expected);
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals(2, 0), 1.0f);   // first corner of vertex 1 says vn 1
  EXPECT_EQ(s.normals(2, 3), -1.0f);  // vertex 4 first gets a normal from f 1//1 2//1 4//2
  EXPECT_TRUE(std::isnan(s.normals(0, 4)));  // never given one
}

TEST(IoMesh, ObjPointCloudWithVnPairs) {
  const std::string dir = scratchDir();
  const SurfaceData s = readSurface(writeFile(dir + "/p.obj", "v 1 2 3\nvn 0 1 0\nv 4 5 6\nvn 1 0 0\n"));
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals(1, 0), 1.0f);
  EXPECT_EQ(s.normals(0, 1), 1.0f);
  EXPECT_TRUE(s.triangles.empty());
}

TEST(IoMesh, StlAsciiWithDuplicatesWelded) {
  const std::string dir = scratchDir();
  const std::string facet = "  facet normal 0 0 1\n    outer loop\n      vertex %s\n      vertex %s\n      vertex %s\n    endloop\n  endfacet\n";
  auto f = [&](const char* a, const char* b, const char* c) {
    char buf[512];
    std::snprintf(buf, sizeof buf, facet.c_str(), a, b, c);
    return std::string(buf);
  };
  const std::string text = "solid square\n" + f("0 0 0", "1 0 0", "1 1 0") + f("0 0 0", "1.0000000001 1 0", "0 1 0") +
                           f("0 0 0", "1 0 0", "1 0 0") + "endsolid square\r\n";
  const SurfaceData s = readSurface(writeFile(dir + "/s.stl", text));
  EXPECT_EQ(s.format, "stl");
  EXPECT_EQ(s.points.cols(), 4);
  EXPECT_EQ(s.welded, 5);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}};  // the degenerate facet is dropped
  EXPECT_EQ(s.triangles, expected);
  // The same content under another name is still found by its "solid ... facet" magic.
  EXPECT_EQ(readSurface(writeFile(dir + "/s.dat", text)).format, "stl");
}

TEST(IoMesh, BinaryStlStartingWithSolid) {
  const std::string dir = scratchDir();
  std::string data = "solid but binary";
  data.resize(80, ' ');
  data += bytesOf<std::uint32_t>(1);
  for (float v : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 2.f, 0.f, 0.f, 0.f, 3.f, 0.f}) data += bytesOf(v);
  data += std::string(2, '\0');
  const SurfaceData s = readSurface(writeFile(dir + "/b.stl", data));
  ASSERT_EQ(s.points.cols(), 3);
  EXPECT_EQ(s.points(0, 1), 2.0f);
  EXPECT_EQ(s.points(1, 2), 3.0f);
}

// ---- bad input ------------------------------------------------------------------------------

TEST(IoMeshBad, TruncatedBinaryStl) {
  const std::string dir = scratchDir();
  std::string data(80, 'h');
  data += bytesOf<std::uint32_t>(2);
  data += std::string(60, '\0');
  expectInputError(writeFile(dir + "/t.stl", data), "declares 2 triangles (184 bytes) but the file has 144");
  expectInputError(writeFile(dir + "/s.stl", std::string(40, 'x')), "too short for a binary STL");
}

TEST(IoMeshBad, AbsurdBinaryStlCount) {
  const std::string dir = scratchDir();
  std::string data(80, 'h');
  data += bytesOf<std::uint32_t>(4000000000u);
  expectInputError(writeFile(dir + "/a.stl", data), "declares 4000000000 triangles");
}

TEST(IoMeshBad, TruncatedAsciiStl) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/t.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"),
                   "ends inside a facet");
  expectInputError(writeFile(dir + "/u.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n"), "unparsable number 'zero'");
}

TEST(IoMeshBad, OffHeaderLies) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/m.off", "OFF\n4 0 0\n0 0 0\n1 0 0\n1 1 0\n"), "the file ends after 3");
  expectInputError(writeFile(dir + "/n.off", "OFF\n-4 0 0\n"), "negative vertex or face count");
  expectInputError(writeFile(dir + "/a.off", "OFF\n1000000000000 1 0\n0 0 0\n"), "limit");
  expectInputError(writeFile(dir + "/b.off", "OFF\n100000 1 0\n0 0 0\n"), "truncated");
  expectInputError(writeFile(dir + "/f.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), "the file ends after 1");
}

TEST(IoMeshBad, OffBadValues) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/u.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n"), "line 5: unparsable number 'x'");
  expectInputError(writeFile(dir + "/c.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n"), "too few values");
  expectInputError(writeFile(dir + "/i.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"), "references vertex 3");
  expectInputError(writeFile(dir + "/j.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"), "references vertex -1");
  expectInputError(writeFile(dir + "/k.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n"), "declares 4 vertices");
  expectInputError(writeFile(dir + "/b.off", "OFF BINARY\n"), "binary OFF");
}

TEST(IoMeshBad, ObjBadIndices) {
  const std::string dir = scratchDir();
  const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  expectInputError(writeFile(dir + "/p.obj", v + "f 1 2 4\n"), "references vertex 4, the file has 3 vertices");
  expectInputError(writeFile(dir + "/n.obj", v + "f 1 2 -4\n"), "points before the first vertex");
  expectInputError(writeFile(dir + "/z.obj", v + "f 0 1 2\n"), "bad face vertex '0'");
  expectInputError(writeFile(dir + "/vn.obj", v + "vn 0 0 1\nf 1//1 2//2 3//1\n"), "references normal 2");
  expectInputError(writeFile(dir + "/u.obj", v + "v 1 2 three\n"), "line 4: unparsable number 'three'");
  expectInputError(writeFile(dir + "/c.obj", v + "v 1 2\n"), "'v' needs 3 coordinates, has 2");
  expectInputError(writeFile(dir + "/g.obj", std::string("\x00\x01\x02\x03", 4)), "not a text OBJ file");  // garbage is refused, not skipped
}

TEST(IoMeshBad, NoFinitePoint) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.obj", "v nan 0 0\nv 0 inf 0\nv 0 0 -inf\nf 1 2 3\n"), "no finite point");
}

TEST(IoMesh, NonFiniteVerticesDropTheirFaces) {
  const std::string dir = scratchDir();
  const SurfaceData s = readSurface(writeFile(dir + "/n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n"));
  EXPECT_EQ(s.non_finite, 1);
  EXPECT_EQ(s.points.cols(), 4);
  EXPECT_EQ(s.triangles.size(), 1u);
}
