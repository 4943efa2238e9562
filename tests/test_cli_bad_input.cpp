// Issue 2 item 7 through the `crest` binary: `crest info FILE` and `crest curvature FILE -o OUT`
// on every malformed file of bad_input_cases.h exit 2 with one stderr line naming the file and
// leave no output file; the valid odd files exit 0 with an index-aligned output; degenerate
// clouds exit 0 or 2, never crash; the output may not be the input nor go into a missing folder.
#include "bad_input_cases.h"
#include "test_cli_util.h"
#include "test_fs_util.h"

#include <crest/io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace crest_test;

namespace {

/// An empty folder for the running test.
std::string cliScratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  std::replace(name.begin(), name.end(), '/', '_');
  const std::string dir = tmpPath("cli_bad." + name);
  std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "'").c_str());
  return dir;
}

/// Exit 2 and exactly one stderr line that names `path` followed by ": ".
void expectDataError(const CliRun& r, const std::string& path, const std::string& needle, const std::string& cmd) {
  EXPECT_EQ(r.code, 2) << cmd << "\nstderr: " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << cmd << "\nstderr: " << r.err;
  EXPECT_NE(r.err.find(path + ": "), std::string::npos) << cmd << "\nstderr: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << cmd << "\nstderr: " << r.err << "\nexpected: " << needle;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

class CliBadInput : public ::testing::TestWithParam<BadCase> {};
class CliGoodInput : public ::testing::TestWithParam<GoodCase> {};
class CliDegenerateInput : public ::testing::TestWithParam<GoodCase> {};

template <typename T>
std::string caseName(const ::testing::TestParamInfo<T>& info) {
  return info.param.name;
}

}  // namespace

TEST_P(CliBadInput, InfoExits2WithOneLine) {
  const BadCase& c = GetParam();
  const std::string dir = cliScratch();
  const std::string path = materialize(dir, c.file, c.bytes, c.kind);
  const std::string cmd = "info " + q(path);
  expectDataError(runCrest(cmd), path, c.needle, cmd);
}

TEST_P(CliBadInput, CurvatureExits2AndWritesNothing) {
  const BadCase& c = GetParam();
  const std::string dir = cliScratch();
  const std::string path = materialize(dir, c.file, c.bytes, c.kind);
  const auto before = listDir(dir);
  const std::string out = dir + "/out.ply";
  const std::string cmd = "curvature " + q(path) + " -o " + q(out);
  expectDataError(runCrest(cmd), path, c.needle, cmd);
  EXPECT_FALSE(exists(out));
  EXPECT_EQ(listDir(dir), before) << "a file (or a temporary file) was left behind";
}

INSTANTIATE_TEST_SUITE_P(Cli, CliBadInput, ::testing::ValuesIn(badInputCases()), caseName<BadCase>);

TEST_P(CliGoodInput, InfoAndCurvatureExit0WithIndexAlignedOutput) {
  const GoodCase& c = GetParam();
  const std::string dir = cliScratch();
  const std::string path = materialize(dir, c.file, c.bytes);
  const CliRun info = runCrest("info " + q(path));
  EXPECT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find(std::to_string(c.points)), std::string::npos) << info.out;
  const std::string out = dir + "/out.ply";
  const CliRun r = runCrest("curvature " + q(path) + " -o " + q(out));
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(exists(out));
  // One output row per input point, NaN exactly where the input point was not finite.
  const crest::SurfaceData in = crest::readSurface(path);
  crest::ReadOptions keep;
  keep.weld = false;
  const crest::SurfaceData o = crest::readSurface(out, keep);
  ASSERT_EQ(o.points.cols(), in.points.cols());
  const crest::PointFields f = crest::readPointFields(out);
  const crest::Column* k_max = f.find("k_max");
  const crest::Column* quality = f.find("quality");
  ASSERT_TRUE(k_max && quality) << "curvature output without k_max / quality";
  int valid = 0;
  for (Eigen::Index i = 0; i < in.points.cols(); ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    if (in.points.col(i).allFinite()) {
      EXPECT_EQ(o.points.col(i), in.points.col(i)) << i;
      if (quality->get(u) == 0) {
        ++valid;
        EXPECT_NEAR(k_max->get(u), 0.0, 1e-3) << i;  // every good case is a plane
      }
    } else {
      EXPECT_TRUE(o.points.col(i).array().isNaN().all()) << i;
      EXPECT_TRUE(std::isnan(k_max->get(u))) << i;
      EXPECT_NE(quality->get(u), 0.0) << i;
    }
  }
  EXPECT_GE(valid, c.min_valid < 0 ? c.points - c.non_finite : c.min_valid);
}

INSTANTIATE_TEST_SUITE_P(Cli, CliGoodInput, ::testing::ValuesIn(goodInputCases()), caseName<GoodCase>);

TEST_P(CliDegenerateInput, Exit0WithOutputOrExit2WithOneLine) {
  const GoodCase& c = GetParam();
  const std::string dir = cliScratch();
  const std::string path = materialize(dir, c.file, c.bytes);
  EXPECT_EQ(runCrest("info " + q(path)).code, 0);
  const std::string out = dir + "/out.ply";
  const std::string cmd = "curvature " + q(path) + " -o " + q(out);
  const CliRun r = runCrest(cmd);
  ASSERT_TRUE(r.code == 0 || r.code == 2) << "exit " << r.code << "\n" << r.err;
  if (r.code == 0) {
    EXPECT_TRUE(exists(out));
  } else {
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(exists(out));
  }
}

INSTANTIATE_TEST_SUITE_P(Cli, CliDegenerateInput, ::testing::ValuesIn(degenerateCases()), caseName<GoodCase>);

TEST(CliBadOutput, OutputEqualToTheInputIsRefused) {
  const std::string dir = cliScratch();
  const std::string in = materialize(dir, "plane.ply", cases::plyHead("ascii", "100") + cases::gridXyz(10));
  const std::string before = slurp(in);
  for (const std::string& out : {in, dir + "/./plane.ply"}) {
    const std::string cmd = "curvature " + q(in) + " -o " + q(out);
    const CliRun r = runCrest(cmd);
    EXPECT_EQ(r.code, 2) << cmd << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(out + ": "), std::string::npos) << r.err;
  }
  EXPECT_EQ(slurp(in), before);
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"plane.ply"});
}

TEST(CliBadOutput, OutputIntoAMissingFolderIsRefused) {
  const std::string dir = cliScratch();
  const std::string in = materialize(dir, "plane.xyz", cases::gridXyz(10));
  const std::string out = dir + "/missing/out.ply";
  const CliRun r = runCrest("curvature " + q(in) + " -o " + q(out));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(out + ": "), std::string::npos) << r.err;
  EXPECT_FALSE(exists(dir + "/missing"));
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"plane.xyz"});
}
