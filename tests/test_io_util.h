// Helpers shared by the tests/test_io_*.cpp files: a clean scratch folder per test and small
// file writers for hand-made fixtures.
#pragma once

#include <crest/io.h>

#include "test_fs_util.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace crest_test {

/// An empty folder for the running test: CREST_TEST_TMP_DIR/<suite>.<name>.
inline std::string scratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = std::string(CREST_TEST_TMP_DIR) + "/" + info->test_suite_name() + "." + info->name();
  std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "'").c_str());
  return dir;
}

inline std::string writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

inline std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Five points with awkward floats (tiny, large, negative) for exact round trips.
inline Eigen::Matrix3Xf samplePoints() {
  Eigen::Matrix3Xf p(3, 5);
  p << 0, 1, 2.5f, -3.25f, 1e-7f,  //
      0, 0, 1, 7, -1e6f,           //
      0, 0.1f, 0.2f, 0.3f, 123456.789f;
  return p;
}

template <typename T>
std::string bytesOf(T v, bool big_endian = false) {
  std::string s(sizeof(T), '\0');
  std::memcpy(&s[0], &v, sizeof(T));
  if (big_endian) std::reverse(s.begin(), s.end());
  return s;
}

/// expectInputError for any reader: `read(path)` must throw such an InputError.
template <typename F>
void expectInputErrorOf(F&& read, const std::string& path, const std::string& needle) {
  try {
    read(path);
    ADD_FAILURE() << path << ": no InputError (expected '" << needle << "')";
  } catch (const crest::InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.path(), path);
    EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(e.problem().find(needle), std::string::npos) << "message: " << what << "\nexpected to contain: " << needle;
  }
}

/// Expects readSurface(path) to throw an InputError naming the file, on one line, whose
/// problem contains `needle`.
inline void expectInputError(const std::string& path, const std::string& needle,
                             const crest::ReadOptions& opts = {}) {
  expectInputErrorOf([&](const std::string& p) { crest::readSurface(p, opts); }, path, needle);
}

}  // namespace crest_test
