// XYZ / PTS / CSV / TXT text clouds: separators, comments, headers, normals, and bad input.
#include "test_io_util.h"

#include <cmath>

using namespace crest;
using namespace crest_test;

TEST(IoXyz, SpacesTabsCommentsAndNormals) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/a.xyz",
                                     "# a comment\n// another\n\n1 2 3 0 0 1\n4\t5\t6\t1 0 0\n  -7.5 8e-3 +9   0 1 0  \r\n");
  const SurfaceData s = readSurface(path);
  EXPECT_EQ(s.format, "xyz");
  ASSERT_EQ(s.points.cols(), 3);
  EXPECT_EQ(s.points(0, 0), 1.0f);
  EXPECT_EQ(s.points(2, 1), 6.0f);
  EXPECT_EQ(s.points(0, 2), -7.5f);
  EXPECT_EQ(s.points(1, 2), 8e-3f);
  EXPECT_EQ(s.points(2, 2), 9.0f);
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals(2, 0), 1.0f);
  EXPECT_EQ(s.normals(0, 1), 1.0f);
  EXPECT_EQ(s.normals(1, 2), 1.0f);
}

TEST(IoXyz, CsvWithHeaderLine) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/a.csv", "id,Z,Y,X,intensity\n0,3,2,1,0.5\n1,6,5,4,0.7\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 2);
  EXPECT_EQ(s.points(0, 0), 1.0f);
  EXPECT_EQ(s.points(1, 0), 2.0f);
  EXPECT_EQ(s.points(2, 1), 6.0f);
  EXPECT_FALSE(s.hasNormals());
}

TEST(IoXyz, CloudCompareCommentHeader) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/a.txt", "//X,Y,Z,Nx,Ny,Nz\n1,2,3,0,0,-1\n4,5,6,0,-1,0\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 2);
  ASSERT_TRUE(s.hasNormals());
  EXPECT_EQ(s.normals(2, 0), -1.0f);
}

TEST(IoXyz, PtsCountLineAndColoursAreNotNormals) {
  const std::string dir = scratchDir();
  const std::string path = writeFile(dir + "/a.pts", "2\n1 2 3 -1200 255 0 0\n4 5 6 -800 0 255 0\n");
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), 2);
  EXPECT_FALSE(s.hasNormals());
  EXPECT_EQ(s.points(2, 1), 6.0f);
  // Same columns in a .xyz: r g b are not unit vectors, so they are not taken as normals.
  EXPECT_FALSE(readSurface(writeFile(dir + "/b.xyz", "1 2 3 255 0 0\n4 5 6 0 255 0\n")).hasNormals());
}

TEST(IoXyz, FlatPlaneAndExactDuplicatesAreValid) {
  const std::string dir = scratchDir();
  std::string text;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) text += std::to_string(i) + " " + std::to_string(j) + " 0\n";
  text += "0 0 0\n0 0 0\n";
  const SurfaceData s = readSurface(writeFile(dir + "/plane.xyz", text));
  EXPECT_EQ(s.points.cols(), 102);
  EXPECT_EQ(s.welded, 0);  // clouds without faces are never welded
  EXPECT_EQ(s.points.row(2).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(IoXyz, NaNPointsCounted) {
  const std::string dir = scratchDir();
  const SurfaceData s = readSurface(writeFile(dir + "/n.xyz", "0 0 0\nnan nan nan\n1 -inf 0\n1 1 1\n"));
  EXPECT_EQ(s.points.cols(), 4);
  EXPECT_EQ(s.non_finite, 2);
  EXPECT_TRUE(std::isnan(s.points(0, 2)));
}

TEST(IoXyz, WriterRoundTrip) {
  const std::string dir = scratchDir();
  Eigen::Matrix3Xf p(3, 3);
  p << 0.1f, 2, -3, 1e-30f, 5, 6, 7, 8.125f, 9e20f;
  for (const char* ext : {".xyz", ".csv", ".txt"}) {
    const std::string path = dir + "/w" + ext;
    writePointFields(path, p, {Column::floats("nx", {0, 1, 0}), Column::floats("ny", {0, 0, 1}), Column::floats("nz", {1, 0, 0}),
                               Column::ints("id", {4, 5, 6})});
    const SurfaceData s = readSurface(path);
    ASSERT_EQ(s.points.cols(), 3) << ext;
    EXPECT_TRUE(s.points == p) << ext;
    ASSERT_TRUE(s.hasNormals()) << ext;
    EXPECT_EQ(s.normals(2, 0), 1.0f);
    EXPECT_EQ(s.normals(1, 2), 1.0f);
  }
}

TEST(IoXyzBad, UnparsableNumber) {
  const std::string dir = scratchDir();
  EXPECT_EQ(readSurface(writeFile(dir + "/u.xyz", "0 0 0\n1 2,5 3\n")).points(1, 1), 2.0f);  // comma separates
  expectInputError(writeFile(dir + "/v.xyz", "0 0 0\n1 2.5.1 3\n"), "line 2: unparsable number '2.5.1'");
  expectInputError(writeFile(dir + "/w.xyz", "0 0 0\n1 0x10 3\n"), "unparsable number '0x10'");
}

TEST(IoXyzBad, TooFewColumns) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/c.xyz", "0 0 0\n1 1\n"), "line 2: too few columns (2, need 3)");
}

TEST(IoXyzBad, GarbageBytes) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/g.xyz", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16)), "unparsable number");
}

TEST(IoXyzBad, OnlyComments) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/c.xyz", "# nothing\n// here\n\n"), "no points");
}

TEST(IoXyzBad, NoFinitePoint) {
  const std::string dir = scratchDir();
  expectInputError(writeFile(dir + "/n.xyz", "nan 0 0\n0 inf 0\n"), "no finite point");
}
