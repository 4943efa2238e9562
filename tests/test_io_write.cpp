// Output safety (temporary file + rename, never over an input, missing folder), polylines in
// PLY / OBJ / VTK, and format detection by content.
#include "test_io_util.h"

#include "detail/atomic_file.h"

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

using namespace crest;
using namespace crest_test;

namespace {

void expectOutputError(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no OutputError (expected '" << needle << "')";
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

Eigen::Matrix3Xf line(int n) {
  Eigen::Matrix3Xf p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = Eigen::Vector3f(float(i), float(i * i), float(-i));
  return p;
}

}  // namespace

TEST(IoWrite, CheckOutputPathSameFileSymlinkHardlink) {
  const std::string dir = scratchDir();
  const std::string in = writeFile(dir + "/in.ply", "x");
  expectOutputError([&] { checkOutputPath(in, {in}); }, "refusing to write over an input");
  ASSERT_EQ(::symlink((dir + "/in.ply").c_str(), (dir + "/link.ply").c_str()), 0);
  expectOutputError([&] { checkOutputPath(dir + "/link.ply", {in}); }, "refusing");
  expectOutputError([&] { checkOutputPath(in, {dir + "/link.ply"}); }, "refusing");
  ASSERT_EQ(::link((dir + "/in.ply").c_str(), (dir + "/hard.ply").c_str()), 0);
  expectOutputError([&] { checkOutputPath(dir + "/hard.ply", {in}); }, "refusing");
  expectOutputError([&] { checkOutputPath(dir + "/./in.ply", {in}); }, "refusing");
  EXPECT_NO_THROW(checkOutputPath(dir + "/other.ply", {in}));
  writeFile(dir + "/other.ply", "y");
  EXPECT_NO_THROW(checkOutputPath(dir + "/other.ply", {in}));  // an existing non-input may be replaced
}

TEST(IoWrite, CheckOutputPathMissingFolderAndFolderTarget) {
  const std::string dir = scratchDir();
  expectOutputError([&] { checkOutputPath(dir + "/nope/out.ply"); }, "does not exist");
  expectOutputError([&] { checkOutputPath(dir); }, "is a folder");
  expectOutputError([&] { writePointFields(dir + "/nope/out.ply", line(3), {}); }, "does not exist");
  EXPECT_TRUE(listDir(dir).empty());
}

TEST(IoWrite, WriterRefusesToWriteOverItsInput) {
  const std::string dir = scratchDir();
  const std::string in = dir + "/cloud.ply";
  writePointFields(in, line(4), {});
  const std::string before = readFile(in);
  const SurfaceData s = readSurface(in);
  expectOutputError([&] { detail::AtomicFile f(in, {in}); }, "refusing");
  EXPECT_EQ(readFile(in), before);
  EXPECT_EQ(s.points.cols(), 4);
}

TEST(IoWrite, FailedWriteKeepsTheOldTargetAndLeavesNoTemporaryFile) {
  const std::string dir = scratchDir();
  const std::string target = writeFile(dir + "/out.ply", "old contents");
  {  // a writer that throws half way: the temporary file goes, the target stays
    detail::AtomicFile f(target);
    f.put("partial");
    EXPECT_EQ(listDir(dir).size(), 2u);
  }
  EXPECT_EQ(readFile(target), "old contents");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"out.ply"});
  // A real writer hitting a write error (file size limit) mid-file.
  std::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  ::getrlimit(RLIMIT_FSIZE, &old);
  rlimit small = old;
  small.rlim_cur = 1 << 16;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  bool threw = false;
  try {
    writePointFields(target, line(100000), {Column::floats("k", std::vector<float>(100000, 1.0f))});
  } catch (const OutputError& e) {
    threw = true;
    EXPECT_NE(std::string(e.what()).find("write failed"), std::string::npos) << e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  EXPECT_TRUE(threw);
  EXPECT_EQ(readFile(target), "old contents");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"out.ply"});
  // And a successful write replaces it.
  writePointFields(target, line(3), {});
  EXPECT_EQ(readSurface(target).points.cols(), 3);
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"out.ply"});
}

TEST(IoWrite, BadWriterArguments) {
  const std::string dir = scratchDir();
  expectOutputError([&] { writePointFields(dir + "/a.ply", line(3), {Column::floats("k", {1, 2})}); }, "has 2 values, expected 3");
  expectOutputError([&] { writePointFields(dir + "/a.ply", line(3), {Column::floats("bad name", {1, 2, 3})}); }, "whitespace");
  expectOutputError([&] { writePointFields(dir + "/a.pcd", line(3), {}, PlyEncoding::BinaryLittleEndian, 2, 2); }, "does not match");
  expectOutputError([&] { writePointFields(dir + "/a.foo", line(3), {}); }, "unknown output format");
  expectOutputError([&] { writePolylines(dir + "/l.obj", Polylines{line(2), {}, {{0, 2}}}); }, "edge index 2");
  EXPECT_TRUE(listDir(dir).empty());
}

TEST(IoWrite, PolylineChains) {
  // 0-1-2-3 open chain, 4-5-6-4 loop, 7-8 and 7-9 and 7-10 (a junction), isolated 11.
  const std::vector<std::array<int, 2>> edges = {{1, 2}, {0, 1}, {2, 3}, {4, 5}, {5, 6}, {6, 4}, {7, 8}, {9, 7}, {7, 10}};
  const auto chains = polylineChains(12, edges);
  const std::vector<std::vector<int>> expected = {{0, 1, 2, 3}, {7, 8}, {7, 9}, {7, 10}, {4, 5, 6, 4}};
  EXPECT_EQ(chains, expected);
}

TEST(IoWrite, PolylinesPly) {
  const std::string dir = scratchDir();
  Polylines pl{line(4), {Column::floats("strength", {0.5f, 1, 2, 4}), Column::uchars("type", {1, 1, 2, 2})}, {{0, 1}, {1, 2}, {2, 3}}};
  for (PlyEncoding enc : {PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian}) {
    writePolylines(dir + "/l.ply", pl, enc);
    const std::string text = readFile(dir + "/l.ply");
    EXPECT_NE(text.find("element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float strength\n"
                        "property uchar type\nelement edge 3\nproperty int vertex1\nproperty int vertex2\nend_header\n"),
              std::string::npos);
    const SurfaceData s = readSurface(dir + "/l.ply");  // the edge element is skipped by the reader
    EXPECT_TRUE(s.points == pl.vertices);
  }
  writePolylines(dir + "/a.ply", pl, PlyEncoding::Ascii);
  const std::string text = readFile(dir + "/a.ply");
  EXPECT_NE(text.find("end_header\n0 0 0 0.5 1\n1 1 -1 1 1\n2 4 -2 2 2\n3 9 -3 4 2\n0 1\n1 2\n2 3\n"), std::string::npos) << text;
}

TEST(IoWrite, PolylinesObjAndVtk) {
  const std::string dir = scratchDir();
  Polylines pl{line(5), {Column::floats("k", {1, 2, 3, 4, 5.5f})}, {{0, 1}, {1, 2}, {3, 4}}};
  writePolylines(dir + "/l.obj", pl);
  EXPECT_EQ(readFile(dir + "/l.obj"),
            "# crest polylines: 2 chains\nv 0 0 0\nv 1 1 -1\nv 2 4 -2\nv 3 9 -3\nv 4 16 -4\nl 1 2 3\nl 4 5\n");
  writePolylines(dir + "/l.vtk", pl);
  EXPECT_EQ(readFile(dir + "/l.vtk"),
            "# vtk DataFile Version 3.0\ncrest polylines\nASCII\nDATASET POLYDATA\nPOINTS 5 float\n"
            "0 0 0\n1 1 -1\n2 4 -2\n3 9 -3\n4 16 -4\nLINES 2 7\n3 0 1 2\n2 3 4\n"
            "POINT_DATA 5\nSCALARS k float 1\nLOOKUP_TABLE default\n1\n2\n3\n4\n5.5\n");
  // The OBJ polyline file reads back as its vertices ('l' records carry no faces).
  const SurfaceData s = readSurface(dir + "/l.obj");
  EXPECT_TRUE(s.points == pl.vertices);
  EXPECT_TRUE(s.triangles.empty());
}

// ---- format detection (the problems shared by every reader: test_io_bad_input.cpp) ---------

TEST(IoReadBad, ContentWinsOverExtension) {
  const std::string dir = scratchDir();
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                          "end_header\n1 2 3\n";
  const SurfaceData s = readSurface(writeFile(dir + "/really_ply.xyz", ply));
  EXPECT_EQ(s.format, "ply");
  EXPECT_EQ(readSurface(writeFile(dir + "/noext", ply)).points(2, 0), 3.0f);
}

TEST(IoRead, ReadPointCloud) {
  const std::string dir = scratchDir();
  writePointFields(dir + "/c.ply", line(6), {Column::floats("nx", std::vector<float>(6, 0.0f)),
                                             Column::floats("ny", std::vector<float>(6, 1.0f)),
                                             Column::floats("nz", std::vector<float>(6, 0.0f))});
  const auto cloud = readPointCloud(dir + "/c.ply");
  ASSERT_EQ(cloud->size(), 6u);
  EXPECT_EQ(cloud->width, 6u);
  EXPECT_EQ(cloud->height, 1u);
  EXPECT_TRUE(cloud->is_dense);
  EXPECT_EQ((*cloud)[5].y, 25.0f);
  EXPECT_EQ((*cloud)[5].normal_y, 1.0f);
}
