// PCD: files written by PCL's own writer (ascii, binary, binary_compressed), organized clouds
// with NaN holes, VIEWPOINT, our binary writer, and the malformed files of issue 2 item 7.
#include "test_io_util.h"

#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include <cmath>
#include <limits>
#include <sstream>

using namespace crest;
using namespace crest_test;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();

// A 4 x 3 organized depth image with two NaN holes and unit normals.
pcl::PointCloud<pcl::PointNormal> organizedCloud() {
  pcl::PointCloud<pcl::PointNormal> c(4, 3);
  for (std::uint32_t r = 0; r < 3; ++r)
    for (std::uint32_t col = 0; col < 4; ++col) {
      pcl::PointNormal& p = c.at(col, r);
      p.x = 0.25f * float(col) - 0.5f;
      p.y = 0.5f * float(r) - 1.0f / 3.0f;
      p.z = 2.0f + 0.01f * float(col * r);
      p.normal_x = 0;
      p.normal_y = 0;
      p.normal_z = -1;
      p.curvature = float(col);
    }
  c.at(1, 1).x = c.at(1, 1).y = c.at(1, 1).z = kNaN;
  c.at(3, 2).x = c.at(3, 2).y = c.at(3, 2).z = kNaN;
  c.is_dense = false;
  c.sensor_origin_ = Eigen::Vector4f(0.5f, -1, 3, 0);
  return c;
}

void expectMatches(const pcl::PointCloud<pcl::PointNormal>& c, const SurfaceData& s) {
  ASSERT_EQ(s.points.cols(), static_cast<Eigen::Index>(c.size()));
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (std::isnan(c[i].x)) {
      EXPECT_TRUE(std::isnan(s.points(0, i)) && std::isnan(s.points(1, i)) && std::isnan(s.points(2, i))) << i;
      continue;
    }
    EXPECT_EQ(s.points(0, i), c[i].x) << i;
    EXPECT_EQ(s.points(1, i), c[i].y) << i;
    EXPECT_EQ(s.points(2, i), c[i].z) << i;
    ASSERT_TRUE(s.hasNormals());
    EXPECT_EQ(s.normals(2, i), c[i].normal_z) << i;
  }
}

}  // namespace

TEST(IoPcd, PclWrittenAsciiBinaryCompressedOrganizedWithNaN) {
  const std::string dir = scratchDir();
  const auto cloud = organizedCloud();
  pcl::PCDWriter w;
  ASSERT_EQ(w.writeASCII(dir + "/a.pcd", cloud, 9), 0);
  ASSERT_EQ(w.writeBinary(dir + "/b.pcd", cloud), 0);
  ASSERT_EQ(w.writeBinaryCompressed(dir + "/c.pcd", cloud), 0);
  for (const char* name : {"a", "b", "c"}) {
    SCOPED_TRACE(name);
    const SurfaceData s = readSurface(dir + "/" + name + ".pcd");
    EXPECT_EQ(s.format, "pcd");
    EXPECT_EQ(s.width, 4);
    EXPECT_EQ(s.height, 3);
    EXPECT_TRUE(s.organized());
    EXPECT_EQ(s.non_finite, 2);
    expectMatches(cloud, s);
    EXPECT_TRUE(s.has_sensor_origin);
    EXPECT_EQ(s.sensor_origin, Eigen::Vector3f(0.5f, -1, 3));
    pcl::PointCloud<pcl::PointNormal> back;
    toPointCloud(s, back);
    EXPECT_EQ(back.width, 4u);
    EXPECT_EQ(back.height, 3u);
    EXPECT_FALSE(back.is_dense);
    EXPECT_TRUE(std::isnan(back.at(1, 1).z));
    EXPECT_EQ(back.at(2, 1).z, cloud.at(2, 1).z);
    EXPECT_EQ(back.sensor_origin_.head<3>(), Eigen::Vector3f(0.5f, -1, 3));
  }
}

TEST(IoPcd, DefaultViewpointOfAnUnorganizedCloudIsNoSensor) {
  const std::string dir = scratchDir();
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back({1, 2, 3});
  c.push_back({4, 5, 6});
  ASSERT_EQ(pcl::io::savePCDFileBinary(dir + "/u.pcd", c), 0);
  const SurfaceData s = readSurface(dir + "/u.pcd");
  EXPECT_FALSE(s.has_sensor_origin);
  EXPECT_FALSE(s.hasNormals());
  EXPECT_FALSE(s.organized());
  EXPECT_EQ(s.points(2, 1), 6.0f);
}

TEST(IoPcd, CompressedLargerCloudMatchesPclReader) {
  const std::string dir = scratchDir();
  pcl::PointCloud<pcl::PointXYZINormal> c;  // extra fields (intensity, curvature) and padding
  for (int i = 0; i < 5000; ++i) {
    pcl::PointXYZINormal p;
    p.x = std::sin(0.01f * float(i));
    p.y = std::cos(0.013f * float(i));
    p.z = 0.001f * float(i);
    p.intensity = float(i % 7);
    p.normal_x = p.x;
    p.normal_y = p.y;
    p.normal_z = 0;
    p.curvature = 0.5f;
    c.push_back(p);
  }
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(dir + "/c.pcd", c), 0);
  const SurfaceData s = readSurface(dir + "/c.pcd");
  ASSERT_EQ(s.points.cols(), 5000);
  for (int i = 0; i < 5000; i += 37) {
    EXPECT_EQ(s.points(0, i), c[i].x);
    EXPECT_EQ(s.points(2, i), c[i].z);
    EXPECT_EQ(s.normals(1, i), c[i].normal_y);
  }
}

TEST(IoPcd, HandWrittenAsciiWithCountsAndIntegerTypes) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/h.pcd",
                                     "# .PCD v.7 - hand made\nVERSION .7\nFIELDS rgb x y z hist\nSIZE 4 2 4 8 1\n"
                                     "TYPE F I U F U\nCOUNT 1 1 1 1 3\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                                     "POINTS 2\nDATA ascii\n0.5 -3 7 1e-3 1 2 3\n\n1 300 0 nan 4 5 6\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 2);
  EXPECT_EQ(s.points(0, 0), -3.0f);
  EXPECT_EQ(s.points(1, 0), 7.0f);
  EXPECT_EQ(s.points(2, 0), 1e-3f);
  EXPECT_EQ(s.non_finite, 1);
  EXPECT_FALSE(s.has_sensor_origin);
}

TEST(IoPcd, OurWriterRoundTripKeepsWidthHeight) {
  const std::string dir = scratchDir();
  Eigen::Matrix3Xf p(3, 6);
  p << 0, 1, 2, 0, 1, 2,  //
      0, 0, 0, 1, 1, 1,   //
      5, 5, kNaN, 5, 5, 6;
  writePointFields(dir + "/o.pcd", p, {Column::floats("k_max", {1, 2, 3, 4, 5, 6}), Column::uchars("q", {0, 1, 2, 3, 4, 5})},
                   PlyEncoding::BinaryLittleEndian, 3, 2);
  const SurfaceData s = readSurface(dir + "/o.pcd");
  EXPECT_EQ(s.width, 3);
  EXPECT_EQ(s.height, 2);
  EXPECT_EQ(s.non_finite, 1);
  EXPECT_EQ(s.points(2, 5), 6.0f);
  EXPECT_TRUE(std::isnan(s.points(0, 2)));
  // PCL reads our file too, fields included.
  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile(dir + "/o.pcd", blob), 0);
  EXPECT_EQ(blob.width, 3u);
  EXPECT_EQ(blob.height, 2u);
  ASSERT_EQ(blob.fields.size(), 5u);
  EXPECT_EQ(blob.fields[3].name, "k_max");
  EXPECT_EQ(blob.fields[4].datatype, pcl::PCLPointField::UINT8);
  // writeSurface keeps normals and the sensor origin.
  SurfaceData w = s;
  w.normals = Eigen::Matrix3Xf::Zero(3, 6);
  w.normals.row(1).setOnes();
  w.has_sensor_origin = true;
  w.sensor_origin = Eigen::Vector3f(1, 2, 3);
  writeSurface(dir + "/s.pcd", w);
  const SurfaceData r = readSurface(dir + "/s.pcd");
  EXPECT_EQ(r.height, 2);
  ASSERT_TRUE(r.hasNormals());
  EXPECT_EQ(r.normals(1, 4), 1.0f);
  EXPECT_TRUE(r.has_sensor_origin);
  EXPECT_EQ(r.sensor_origin, Eigen::Vector3f(1, 2, 3));
}

namespace {

// FIELDS of a PCD file, in order.
std::vector<std::string> pcdFieldNames(const std::string& path) {
  const std::string bytes = readFile(path);
  const auto at = bytes.find("\nFIELDS ");
  if (at == std::string::npos) return {};
  std::istringstream line(bytes.substr(at + 8, bytes.find('\n', at + 1) - at - 8));
  std::vector<std::string> names;
  for (std::string w; line >> w;) names.push_back(w);
  return names;
}

// 6 points (3 x 2 organized) with unit normals whose components are not round numbers.
Eigen::Matrix3Xf normalPoints() {
  Eigen::Matrix3Xf p(3, 6);
  p << 0, 1, 2, 0, 1, 2,  //
      0, 0, 0, 1, 1, 1,   //
      5, 5, 5.5f, 5, 5, 6;
  return p;
}
Eigen::Matrix3Xf unitNormals() {
  Eigen::Matrix3Xf n(3, 6);
  for (int i = 0; i < 6; ++i) n.col(i) = Eigen::Vector3f(0.1f * float(i) - 0.3f, 1.0f / float(i + 3), -1.0f).normalized();
  return n;
}
std::vector<float> rowOf(const Eigen::Matrix3Xf& m, int r) {
  std::vector<float> v(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) v[static_cast<std::size_t>(i)] = m(r, i);
  return v;
}

// PCL's reader into PointNormal: xyz and normals bit for bit. The file has no 'curvature'
// field (PCL warns about it; silenced), so only the fields crest writes are compared.
void expectPclPointNormals(const std::string& path, const Eigen::Matrix3Xf& p, const Eigen::Matrix3Xf& n, std::uint32_t width,
                           std::uint32_t height) {
  const auto level = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  pcl::PointCloud<pcl::PointNormal> c;
  const int rc = pcl::io::loadPCDFile(path, c);
  pcl::console::setVerbosityLevel(level);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(c.width, width);
  EXPECT_EQ(c.height, height);
  ASSERT_EQ(c.size(), static_cast<std::size_t>(p.cols()));
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Index j = static_cast<Eigen::Index>(i);
    EXPECT_EQ(Eigen::Vector3f(c[i].x, c[i].y, c[i].z), p.col(j)) << "point " << i;
    EXPECT_EQ(Eigen::Vector3f(c[i].normal_x, c[i].normal_y, c[i].normal_z), n.col(j)) << "normal " << i;
    EXPECT_EQ(c[i].curvature, 0.0f) << "no curvature field: PCL's default";
  }
}

}  // namespace

// Per-point fields nx ny nz go into a PCD under PCL's names (other names unchanged), and both
// readSurface and PCL's PointNormal reader get the normals back exactly; PLY keeps nx ny nz.
TEST(IoPcd, PointFieldNormalsUsePclNamesAndRoundTrip) {
  const std::string dir = scratchDir();
  const Eigen::Matrix3Xf p = normalPoints(), n = unitNormals();
  const std::vector<Column> fields = {Column::floats("nx", rowOf(n, 0)), Column::floats("ny", rowOf(n, 1)),
                                      Column::floats("nz", rowOf(n, 2)), Column::floats("k_max", {1, 2, 3, 4, 5, 6}),
                                      Column::uchars("quality", {0, 1, 2, 3, 4, 5})};
  writePointFields(dir + "/n.pcd", p, fields, PlyEncoding::BinaryLittleEndian, 3, 2);
  EXPECT_EQ(pcdFieldNames(dir + "/n.pcd"),
            (std::vector<std::string>{"x", "y", "z", "normal_x", "normal_y", "normal_z", "k_max", "quality"}));
  const SurfaceData s = readSurface(dir + "/n.pcd");
  EXPECT_EQ(s.width, 3);
  EXPECT_EQ(s.height, 2);
  EXPECT_EQ(s.points, p);
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals, n);
  expectPclPointNormals(dir + "/n.pcd", p, n, 3, 2);
  // readPointFields reports the names as written.
  const PointFields f = readPointFields(dir + "/n.pcd");
  ASSERT_NE(f.find("normal_y"), nullptr);
  EXPECT_EQ(f.find("normal_y")->get(4), static_cast<double>(n(1, 4)));
  EXPECT_EQ(f.find("ny"), nullptr);
  EXPECT_EQ(f.find("k_max")->get(5), 6.0);
  // PLY keeps its own convention.
  writePointFields(dir + "/n.ply", p, fields, PlyEncoding::Ascii);
  const std::string ply = readFile(dir + "/n.ply");
  EXPECT_NE(ply.find("property float nx\nproperty float ny\nproperty float nz\n"), std::string::npos) << ply;
  EXPECT_EQ(ply.find("normal_x"), std::string::npos);
  // An incomplete triple is not a normal: names kept as given.
  writePointFields(dir + "/p.pcd", p, {Column::floats("nx", rowOf(n, 0)), Column::floats("ny", rowOf(n, 1))});
  EXPECT_EQ(pcdFieldNames(dir + "/p.pcd"), (std::vector<std::string>{"x", "y", "z", "nx", "ny"}));
  EXPECT_FALSE(readSurface(dir + "/p.pcd").hasNormals());
}

// writeSurface's PCD normals reach PCL's PointNormal reader too (unorganized here).
TEST(IoPcd, SurfaceNormalsRoundTripThroughPcl) {
  const std::string dir = scratchDir();
  SurfaceData s;
  s.points = normalPoints();
  s.normals = unitNormals();
  s.width = 6;
  writeSurface(dir + "/s.pcd", s);
  EXPECT_EQ(pcdFieldNames(dir + "/s.pcd"), (std::vector<std::string>{"x", "y", "z", "normal_x", "normal_y", "normal_z"}));
  const SurfaceData r = readSurface(dir + "/s.pcd");
  EXPECT_EQ(r.points, s.points);
  ASSERT_TRUE(r.hasNormals());
  EXPECT_EQ(r.normals, s.normals);
  expectPclPointNormals(dir + "/s.pcd", s.points, s.normals, 6, 1);
}

// PCD files with normals under the PLY names nx ny nz (other tools write those) are read as
// normals; PCL's names win when a file has both.
TEST(IoPcd, ReaderAcceptsPlyStyleNormalNames) {
  const std::string dir = scratchDir();
  const std::string head = "VERSION 0.7\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nWIDTH 2\nPOINTS 2\nDATA ascii\n";
  const SurfaceData a = readSurface(writeFile(dir + "/a.pcd", "FIELDS x y z nx ny nz\n" + head + "0 0 0 0.6 0 0.8\n1 0 0 0 -1 0\n"));
  ASSERT_TRUE(a.hasNormals());
  EXPECT_EQ(a.normals.col(0), Eigen::Vector3f(0.6f, 0, 0.8f));
  EXPECT_EQ(a.normals.col(1), Eigen::Vector3f(0, -1, 0));
  const std::string both = "VERSION 0.7\nFIELDS x y z nx ny nz normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4 4 4 4\n"
                           "TYPE F F F F F F F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n0 0 0 1 0 0 0 0 1\n";
  const SurfaceData b = readSurface(writeFile(dir + "/b.pcd", both));
  ASSERT_TRUE(b.hasNormals());
  EXPECT_EQ(b.normals.col(0), Eigen::Vector3f(0, 0, 1));
  // Binary with nx ny nz: our own binary layout, written as raw floats.
  const float rec[6] = {1, 2, 3, 0, 0.6f, -0.8f};
  std::string bin = "VERSION 0.7\nFIELDS x y z nx ny nz\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n";
  bin.append(reinterpret_cast<const char*>(rec), sizeof rec);
  const SurfaceData c = readSurface(writeFile(dir + "/c.pcd", bin));
  ASSERT_TRUE(c.hasNormals());
  EXPECT_EQ(c.normals.col(0), Eigen::Vector3f(0, 0.6f, -0.8f));
}

// ---- bad input ------------------------------------------------------------------------------

namespace {
std::string header(const std::string& width, const std::string& points, const std::string& data, const std::string& height = "1") {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + width + "\nHEIGHT " + height +
         "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + points + "\nDATA " + data + "\n";
}
}  // namespace

TEST(IoPcdBad, TruncatedBinary) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/t.pcd", header("3", "3", "binary") + std::string(30, '\0')), "truncated");
}

TEST(IoPcdBad, MorePointsDeclaredThanPresentAscii) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/m.pcd", header("4", "4", "ascii") + "0 0 0\n1 1 1\n2 2 2\n"), "the data ends after 3");
}

TEST(IoPcdBad, AbsurdSizes) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/a.pcd", header("1000000000000", "1000000000000", "binary") + std::string(12, '\0')), "limit");
  ReadOptions big;
  big.max_points = std::int64_t(1) << 50;
  expectInputError(dir + "/a.pcd", "truncated", big);
  // binary_compressed claiming a huge uncompressed size from a few bytes
  std::string c = header("100000000", "100000000", "binary_compressed") + bytesOf<std::uint32_t>(4) +
                  bytesOf<std::uint32_t>(1200000000u) + "abcd";
  expectInputError(writeFile(dir + "/c.pcd", c), "cannot come from 4 compressed bytes");
}

TEST(IoPcdBad, NegativeAndInconsistentCounts) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.pcd", header("-3", "3", "ascii")), "WIDTH is negative");
  expectInputError(writeFile(dir + "/w.pcd", header("2", "3", "ascii", "2")), "does not match POINTS");
  expectInputError(writeFile(dir + "/f.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                   "SIZE 2");
}

TEST(IoPcdBad, MissingDataLine) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/d.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\n"), "no DATA line");
}

TEST(IoPcdBad, UnparsableNumberAndTooFewColumns) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/u.pcd", header("2", "2", "ascii") + "0 0 0\n1 one 1\n"), "unparsable number 'one'");
  expectInputError(writeFile(dir + "/c.pcd", header("2", "2", "ascii") + "0 0 0\n1 1\n"), "too few values");
}

TEST(IoPcdBad, CorruptCompressedData) {
  const std::string dir = scratchDir();
  std::string c = header("2", "2", "binary_compressed") + bytesOf<std::uint32_t>(8) + bytesOf<std::uint32_t>(24) +
                  std::string("\xff\xff\xff\xff\xff\xff\xff\xff", 8);
  expectInputError(writeFile(dir + "/c.pcd", c), "corrupt");
}

TEST(IoPcdBad, GarbageAndNoXyz) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/g.pcd", std::string("\x01\x02garbage\xff\n\x00\x00", 13)), "not a PCD header");
  expectInputError(writeFile(dir + "/x.pcd", "VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                   "no 'x' field");
}

TEST(IoPcdBad, NoFinitePoint) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.pcd", header("2", "2", "ascii") + "nan nan nan\nnan nan nan\n"), "no finite point");
}
