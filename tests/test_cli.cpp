// The `crest` command end to end: help, usage errors, exit codes.
#include "test_cli_util.h"

#include <gtest/gtest.h>

#include <unistd.h>

namespace {

using crest_test::runCrest;

TEST(CliMain, HelpListsEveryCommand) {
  const auto r = runCrest("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* c : {"extract", "curvature", "info", "render", "generate", "Exit codes"})
    EXPECT_NE(r.out.find(c), std::string::npos) << c;
}

TEST(CliMain, NoArgumentsIsUsageError) {
  const auto r = runCrest("");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("Usage"), std::string::npos);
}

TEST(CliMain, UnknownCommandIsUsageError) {
  const auto r = runCrest("frobnicate x.ply");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("expected extract"), std::string::npos) << r.err;
}

}  // namespace
