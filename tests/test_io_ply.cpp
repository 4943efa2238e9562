// PLY: round trips through our writer in all three encodings, hand-written fixtures with
// faces and odd property types, and the malformed files of issue 2 item 7.
#include "test_io_util.h"

#include <cmath>
#include <limits>

using namespace crest;
using namespace crest_test;

namespace {

void expectSame(const Eigen::Matrix3Xf& a, const Eigen::Matrix3Xf& b) {
  ASSERT_EQ(a.cols(), b.cols());
  for (Eigen::Index i = 0; i < a.cols(); ++i)
    for (int c = 0; c < 3; ++c) {
      if (std::isnan(a(c, i))) EXPECT_TRUE(std::isnan(b(c, i)));
      else EXPECT_EQ(a(c, i), b(c, i)) << "point " << i << " coord " << c;
    }
}

class PlyEncodings : public ::testing::TestWithParam<PlyEncoding> {};

}  // namespace

TEST_P(PlyEncodings, PointFieldsRoundTrip) {
  const std::string dir = scratchDir();
  const Eigen::Matrix3Xf p = samplePoints();
  const std::vector<float> k = {1.5f, -2, 0.25f, std::numeric_limits<float>::quiet_NaN(), 3e-9f};
  std::vector<Column> fields = {Column::floats("k_max", k), Column::ints("label", {1, -2, 3, 2147483647, 0}),
                                Column::uchars("flag", {0, 1, 255, 7, 9}), Column::doubles("d", {1e300, -1, 0, 0.1, 2})};
  const std::string path = dir + "/f.ply";
  writePointFields(path, p, fields, GetParam());
  const SurfaceData s = readSurface(path);
  EXPECT_EQ(s.format, "ply");
  expectSame(p, s.points);
  EXPECT_FALSE(s.hasNormals());
  EXPECT_TRUE(s.triangles.empty());
  EXPECT_EQ(s.width, 5);
  EXPECT_EQ(s.height, 1);
  const std::string text = readFile(path);
  const char* enc = GetParam() == PlyEncoding::Ascii ? "format ascii 1.0" : GetParam() == PlyEncoding::BinaryBigEndian
                                                                               ? "format binary_big_endian 1.0"
                                                                               : "format binary_little_endian 1.0";
  EXPECT_NE(text.find(enc), std::string::npos);
  EXPECT_NE(text.find("property float k_max\nproperty int label\nproperty uchar flag\nproperty double d\n"), std::string::npos);
  EXPECT_TRUE(listDir(dir) == std::vector<std::string>{"f.ply"});
}

TEST_P(PlyEncodings, SurfaceWithNormalsAndFacesRoundTrip) {
  const std::string dir = scratchDir();
  SurfaceData s;
  s.points = samplePoints();
  s.normals = Eigen::Matrix3Xf::Zero(3, 5);
  s.normals.row(2).setOnes();
  s.normals(0, 3) = 0.6f;
  s.normals(2, 3) = 0.8f;
  s.triangles = {{0, 1, 2}, {2, 3, 4}};
  const std::string path = dir + "/s.ply";
  writeSurface(path, s, GetParam());
  ReadOptions no_weld;
  no_weld.weld = false;
  const SurfaceData r = readSurface(path, no_weld);
  expectSame(s.points, r.points);
  ASSERT_TRUE(r.hasNormals());
  expectSame(s.normals, r.normals);
  EXPECT_EQ(r.triangles, s.triangles);
}

INSTANTIATE_TEST_SUITE_P(Io, PlyEncodings,
                         ::testing::Values(PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian, PlyEncoding::Ascii));

TEST(IoPly, AsciiPolygonsAndOtherPropertiesSkipped) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/quad.ply",
                                     "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info x\r\n"
                                     "element vertex 5\r\nproperty double x\r\nproperty uchar red\r\nproperty float y\r\n"
                                     "property float z\r\nproperty list uchar float junk\r\n"
                                     "element face 2\r\nproperty uchar tag\r\nproperty list uchar uint vertex_index\r\n"
                                     "element camera 1\r\nproperty float view\r\nend_header\r\n"
                                     "0 9 0 0 2 1.5 2.5\r\n1 9 0 0 0\r\n1 9 1 0 1 7\r\n0 9 1 0 0\r\n0.5 9 0.5 1 0\r\n"
                                     "5 4 0 1 2 3\r\n6 3 0 1 4\r\n"
                                     "42\r\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 5);
  EXPECT_EQ(s.points(0, 1), 1.0f);
  EXPECT_EQ(s.points(1, 2), 1.0f);
  EXPECT_EQ(s.points(2, 4), 1.0f);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}};
  EXPECT_EQ(s.triangles, expected);
  EXPECT_EQ(s.welded, 0);
}

TEST(IoPly, BigEndianHandWritten) {
  const std::string dir = scratchDir();
  std::string data = "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty short x\nproperty float y\n"
                     "property double z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n";
  data += bytesOf<std::int16_t>(-3, true) + bytesOf<float>(2.5f, true) + bytesOf<double>(1e10, true) +
          bytesOf<float>(0, true) + bytesOf<float>(0, true) + bytesOf<float>(1, true);
  data += bytesOf<std::int16_t>(300, true) + bytesOf<float>(-0.125f, true) + bytesOf<double>(-7, true) +
          bytesOf<float>(1, true) + bytesOf<float>(0, true) + bytesOf<float>(0, true);
  const SurfaceData s = readSurface(writeFile(dir + "/be.ply", data));
  ASSERT_EQ(s.points.cols(), 2);
  EXPECT_EQ(s.points(0, 0), -3.0f);
  EXPECT_EQ(s.points(1, 0), 2.5f);
  EXPECT_EQ(s.points(2, 0), 1e10f);
  EXPECT_EQ(s.points(0, 1), 300.0f);
  EXPECT_EQ(s.points(1, 1), -0.125f);
  EXPECT_EQ(s.points(2, 1), -7.0f);
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals(2, 0), 1.0f);
  EXPECT_EQ(s.normals(0, 1), 1.0f);
}

TEST(IoPly, WeldsDuplicatedVerticesOfASoup) {
  const std::string dir = scratchDir();
  // Two triangles of a unit square written as a soup: 6 vertices, 2 of them repeated, one
  // repeat off by 1e-8 (within 1e-6 x diagonal).
  const std::string path = writeFile(dir + "/soup.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
                                     "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
                                     "0 0 0\n1 0 0\n1 1 0\n0 0 0\n1.00000001 1 0\n0 1 0\n3 0 1 2\n3 3 4 5\n");
  const SurfaceData s = readSurface(path);
  EXPECT_EQ(s.points.cols(), 4);
  EXPECT_EQ(s.welded, 2);
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(s.triangles, expected);
  ReadOptions exact;
  exact.weld_tolerance = 0;
  const SurfaceData e = readSurface(path, exact);
  EXPECT_EQ(e.welded, 1 + (1.00000001f == 1.0f ? 1 : 0));
  ReadOptions none;
  none.weld = false;
  EXPECT_EQ(readSurface(path, none).points.cols(), 6);
}

TEST(IoPly, NaNAndInfPointsAreKeptAsNaN) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/nan.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                     "property float z\nend_header\n0 0 0\nnan 1 2\n1 inf 0\n1 1 -1\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 4);
  EXPECT_EQ(s.non_finite, 2);
  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(std::isnan(s.points(c, 1)));
    EXPECT_TRUE(std::isnan(s.points(c, 2)));
  }
  pcl::PointCloud<pcl::PointNormal> cloud;
  toPointCloud(s, cloud);
  EXPECT_FALSE(cloud.is_dense);
  EXPECT_EQ(cloud.size(), 4u);
  EXPECT_TRUE(std::isnan(cloud[0].normal_x));
  EXPECT_EQ(cloud[3].z, -1.0f);
}

// ---- bad input ------------------------------------------------------------------------------

namespace {
const std::string kHead = "ply\nformat binary_little_endian 1.0\nelement vertex ";
const std::string kProps = "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
std::string floats(std::initializer_list<float> v) {
  std::string s;
  for (float f : v) s += bytesOf(f);
  return s;
}
}  // namespace

TEST(IoPlyBad, TruncatedBinary) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/t.ply", kHead + "3" + kProps + floats({0, 0, 0, 1, 1, 1, 2, 2})), "truncated");
}

TEST(IoPlyBad, MoreElementsDeclaredThanPresentAscii) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/t.ply", "ply\nformat ascii 1.0\nelement vertex 4" + kProps.substr(0) + "0 0 0\n1 1 1\n2 2 2\n"),
                   "vertex");
}

TEST(IoPlyBad, NegativeCount) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.ply", kHead + "-5" + kProps), "negative count");
}

TEST(IoPlyBad, MissingEndHeader) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/m.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n0\n"), "end_header");
}

TEST(IoPlyBad, AbsurdCountIsRefusedBeforeAllocating) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/a.ply", kHead + "1000000000000" + kProps + floats({0, 0, 0})), "limit");
  ReadOptions big;
  big.max_points = std::int64_t(1) << 50;
  expectInputError(dir + "/a.ply", "truncated", big);  // checked against the file size instead
}

TEST(IoPlyBad, UnparsableNumber) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/u.ply", "ply\nformat ascii 1.0\nelement vertex 2" + kProps + "0 0 0\n1 1.5x 1\n"),
                   "unparsable number '1.5x'");
}

TEST(IoPlyBad, TooFewColumns) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/c.ply", "ply\nformat ascii 1.0\nelement vertex 2" + kProps + "0 0 0\n1 1\n"),
                   "too few values");
}

TEST(IoPlyBad, FaceIndexPastTheVertexList) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/f.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                             "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                             "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
                   "references vertex 3");
}

TEST(IoPlyBad, NegativeFaceIndex) {
  const std::string dir = scratchDir();
  std::string data = kHead + "3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
                             "property list uchar int vertex_indices\nend_header\n" +
                     floats({0, 0, 0, 1, 0, 0, 0, 1, 0}) + std::string(1, '\3') + bytesOf<int>(0) + bytesOf<int>(-1) +
                     bytesOf<int>(2);
  expectInputError(writeFile(dir + "/f.ply", data), "references vertex -1");
}

TEST(IoPlyBad, NoVertexElementOrNoZ) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/v.ply", "ply\nformat ascii 1.0\nelement point 1\nproperty float x\nend_header\n0\n"),
                   "no 'vertex' element");
  expectInputError(writeFile(dir + "/z.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                             "end_header\n0 0\n"),
                   "no 'z' property");
}

TEST(IoPlyBad, GarbageAfterMagic) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/g.ply", std::string("ply\n\x01\x02\xff\xfe garbage\nend_header\n")), "unexpected '\\x01\\x02\\xff\\xfe'");
  expectInputError(writeFile(dir + "/g2.ply", std::string("\x7f" "ELF\x02\x01\x01\0\0\0", 10)), "not a PLY file");
}

TEST(IoPlyBad, NoFinitePoint) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.ply", "ply\nformat ascii 1.0\nelement vertex 2" + kProps + "nan 0 0\n0 inf 0\n"),
                   "no finite point");
}

TEST(IoPlyBad, ZeroVertices) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/z.ply", kHead + "0" + kProps), "no points");
}
