// Issue 2 item 7 at the library level: every malformed file of bad_input_cases.h throws
// InputError "<path>: <problem>" on one line; claims larger than the file are refused before
// anything is allocated; the valid odd files (NaN/Inf points, duplicates, a flat plane) are read
// with NaN in every index-aligned output; degenerate clouds give a clear error or all-invalid
// output; no writer writes over its input or into a missing folder.
#include "bad_input_cases.h"
#include "test_io_util.h"

#include <crest/curvature.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

using namespace crest;
using namespace crest_test;

namespace {

class BadInput : public ::testing::TestWithParam<BadCase> {};
class GoodInput : public ::testing::TestWithParam<GoodCase> {};
class DegenerateInput : public ::testing::TestWithParam<GoodCase> {};

template <typename T>
std::string caseName(const ::testing::TestParamInfo<T>& info) {
  return info.param.name;
}

}  // namespace

TEST_P(BadInput, ThrowsOneLineInputErrorNamingTheFile) {
  const BadCase& c = GetParam();
  const std::string path = materialize(scratchDir(), c.file, c.bytes, c.kind);
  expectInputError(path, c.needle);
  EXPECT_THROW(readPointCloud(path), InputError);
}

INSTANTIATE_TEST_SUITE_P(Io, BadInput, ::testing::ValuesIn(badInputCases()), caseName<BadCase>);

// A header claim that is within the point limit but far beyond what the file holds must be
// refused from the file size: run in a child whose address space is capped at 1 GiB above what
// it already maps, so a reader that allocated the 4.8 GB the header claims would throw
// bad_alloc (or die) instead.
TEST(IoBadInput, ClaimsBeyondTheFileSizeDoNotAllocate) {
  using namespace crest_test::cases;
  const std::string dir = scratchDir();
  const std::string n = "400000000";  // under the default limit of 5e8 points
  const std::vector<std::pair<std::string, std::string>> files = {
      {"big_bin.ply", plyHead("binary_little_endian", n) + floatsLe({0, 0, 0})},
      {"big_be.ply", plyHead("binary_big_endian", n) + floatsLe({0, 0, 0})},
      {"big_asc.ply", plyHead("ascii", n) + "0 0 0\n1 1 1\n"},
      {"big_faces.ply", plyHead("ascii", "3", faceElem(n)) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"big_bin.pcd", pcdHead(n, "binary") + floatsLe({0, 0, 0})},
      {"big_asc.pcd", pcdHead(n, "ascii") + "0 0 0\n"},
      {"big_cmp.pcd", pcdHead(n, "binary_compressed") + le(std::uint32_t(20)) + le(std::uint32_t(0xfffffff0u)) +
                          std::string(20, '\0')},
      {"big.off", "OFF\n" + n + " 1 0\n0 0 0\n"},
      {"big.stl", stlHead(150000000u) + stlTriangle(0)},
  };
  for (const auto& f : files) {
    const std::string path = writeFile(dir + "/" + f.first, f.second);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      long pages = 0;
      if (FILE* f = std::fopen("/proc/self/statm", "r")) {
        if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
        std::fclose(f);
      }
      const rlim_t cap = static_cast<rlim_t>(pages) * static_cast<rlim_t>(::sysconf(_SC_PAGESIZE)) + (rlim_t(1) << 30);
      rlimit lim{cap, cap};
      ::setrlimit(RLIMIT_AS, &lim);
      int code = 1;
      try {
        readSurface(path);
      } catch (const InputError&) {
        code = 0;
      } catch (...) {
        code = 2;
      }
      ::_exit(code);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << f.first << ": status " << status << " (1: read succeeded, 2: not an InputError, signal: crashed)";
    expectInputError(path, "");
  }
}

// With the limit raised far above 10^12 the file size alone refuses the claim.
TEST(IoBadInput, AbsurdCountsWithTheLimitRaisedAreRefusedByFileSize) {
  using namespace crest_test::cases;
  const std::string dir = scratchDir();
  ReadOptions big;
  big.max_points = 10'000'000'000'000;
  const std::string t = "1000000000000";
  expectInputError(writeFile(dir + "/a.ply", plyHead("binary_little_endian", t) + floatsLe({0, 0, 0})), "truncated", big);
  expectInputError(writeFile(dir + "/b.ply", plyHead("ascii", t) + "0 0 0\n"), "bytes of data follow", big);
  expectInputError(writeFile(dir + "/c.pcd", pcdHead(t, "binary") + floatsLe({0, 0, 0})), "truncated", big);
  expectInputError(writeFile(dir + "/d.pcd", pcdHead(t, "ascii") + "0 0 0\n"), "truncated", big);
  expectInputError(writeFile(dir + "/e.off", "OFF\n" + t + " 0 0\n0 0 0\n"), "truncated", big);
  // WIDTH x HEIGHT without POINTS, each factor under the limit, the product beyond 64 bits.
  expectInputError(writeFile(dir + "/f.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 9000000000000\n"
                                             "HEIGHT 9000000000000\nDATA binary\n" + floatsLe({0, 0, 0})),
                   "more than the limit", big);
}

TEST_P(GoodInput, ReadWithNaNAtTheNonFiniteIndices) {
  const GoodCase& c = GetParam();
  const std::string path = materialize(scratchDir(), c.file, c.bytes);
  const SurfaceData s = readSurface(path);
  ASSERT_EQ(s.points.cols(), c.points);
  EXPECT_EQ(s.non_finite, c.non_finite);
  EXPECT_EQ(s.welded, 0);  // no faces: a point cloud is never welded
  int nan_columns = 0;
  for (Eigen::Index i = 0; i < s.points.cols(); ++i) {
    const bool finite = s.points.col(i).allFinite();
    const bool all_nan = s.points.col(i).array().isNaN().all();
    EXPECT_TRUE(finite || all_nan) << "point " << i << " is partly NaN";
    nan_columns += all_nan;
  }
  EXPECT_EQ(nan_columns, c.non_finite);
  pcl::PointCloud<pcl::PointNormal> cloud;
  toPointCloud(s, cloud);
  EXPECT_EQ(cloud.size(), static_cast<std::size_t>(c.points));
  EXPECT_EQ(cloud.is_dense, c.non_finite == 0);

  // The whole curvature pipeline: NaN (quality NonFinitePoint) exactly at the NaN points, and a
  // valid estimate for the finite ones of these regular grids.
  const CurvatureResult r = computeCurvature(CurvatureInput{&s.points});
  ASSERT_EQ(r.field.size(), c.points);
  const bool all_valid = c.min_valid < 0;
  EXPECT_GE(r.field.countValid(), all_valid ? c.points - c.non_finite : c.min_valid);
  for (int i = 0; i < c.points; ++i) {
    if (s.points.col(i).allFinite()) {
      if (all_valid) EXPECT_TRUE(r.field.valid(i)) << "point " << i << " quality " << int(r.field.quality[static_cast<std::size_t>(i)]);
      if (!r.field.valid(i)) continue;
      // A plane: both principal curvatures 0 (grid coordinates are exact, the fit is exact).
      EXPECT_NEAR(r.field.k_max[i], 0.0f, 1e-3f) << i;
      EXPECT_NEAR(r.field.k_min[i], 0.0f, 1e-3f) << i;
    } else {
      EXPECT_EQ(r.field.quality[static_cast<std::size_t>(i)], static_cast<std::uint8_t>(EstimateQuality::NonFinitePoint)) << i;
      EXPECT_TRUE(std::isnan(r.field.k_max[i]) && std::isnan(r.field.k_min[i]) && std::isnan(r.field.e_max[i])) << i;
      EXPECT_TRUE(r.field.normal.col(i).array().isNaN().all()) << i;
      EXPECT_TRUE(r.normals.normals.col(i).array().isNaN().all()) << i;
      EXPECT_EQ(r.graph.degree(i), 0) << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Io, GoodInput, ::testing::ValuesIn(goodInputCases()), caseName<GoodCase>);

TEST_P(DegenerateInput, ClearErrorOrAllInvalidNeverACrash) {
  const GoodCase& c = GetParam();
  const std::string path = materialize(scratchDir(), c.file, c.bytes);
  const SurfaceData s = readSurface(path);  // reading is fine: the geometry is the problem
  ASSERT_EQ(s.points.cols(), c.points);
  try {
    const CurvatureResult r = computeCurvature(CurvatureInput{&s.points});
    ASSERT_EQ(r.field.size(), c.points);
    EXPECT_EQ(r.field.countValid(), 0) << "a degenerate cloud got valid curvature estimates";
    for (int i = 0; i < c.points; ++i) EXPECT_TRUE(std::isnan(r.field.k_max[i])) << i;
  } catch (const std::exception& e) {
    const std::string what = e.what();
    EXPECT_FALSE(what.empty());
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(Io, DegenerateInput, ::testing::ValuesIn(degenerateCases()), caseName<GoodCase>);

TEST(IoBadInput, NeverWriteOverTheInput) {
  const std::string dir = scratchDir();
  const std::string in = materialize(dir, "plane.xyz", cases::gridXyz(3));
  const std::string before = readFile(in);
  EXPECT_THROW(checkOutputPath(in, {in}), OutputError);
  EXPECT_THROW(checkOutputPath(dir + "/./plane.xyz", {in}), OutputError);
  ASSERT_EQ(::symlink(in.c_str(), (dir + "/link.xyz").c_str()), 0);
  EXPECT_THROW(checkOutputPath(dir + "/link.xyz", {in}), OutputError);
  EXPECT_EQ(readFile(in), before);
  EXPECT_NO_THROW(checkOutputPath(dir + "/other.xyz", {in}));
}

TEST(IoBadInput, OutputIntoAMissingFolderIsAnError) {
  const std::string dir = scratchDir();
  const SurfaceData s = readSurface(materialize(dir, "plane.xyz", cases::gridXyz(3)));
  const std::string out = dir + "/no_such_folder/out.ply";
  try {
    writePointFields(out, s.points, {});
    ADD_FAILURE() << "no OutputError";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(out + ": ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  for (const char* ext : {".ply", ".pcd", ".xyz", ".off", ".obj", ".stl"})
    EXPECT_THROW(writeSurface(dir + "/no_such_folder/s" + ext, s), OutputError) << ext;
  EXPECT_THROW(writePolylines(dir + "/no_such_folder/l.vtk", Polylines{s.points, {}, {{0, 1}}}), OutputError);
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"plane.xyz"});
}
