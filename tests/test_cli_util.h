// Running the `crest` binary from tests: exit code and combined output of one command line.
#pragma once

#include <sys/stat.h>
#include <sys/wait.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace crest_test {

struct CliRun {
  int code = -1;       ///< exit code (-1: did not exit normally, e.g. crashed)
  std::string out;     ///< stdout
  std::string err;     ///< stderr
};

inline std::string tmpPath(const std::string& name) { return std::string(CREST_TEST_TMP_DIR) + "/" + name; }
inline std::string dataPath(const std::string& name) { return std::string(CREST_DATA_DIR) + "/" + name; }

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline bool exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

/// Runs `crest <args>` (args are passed through the shell as written).
inline CliRun runCrest(const std::string& args) {
  static int counter = 0;
  const std::string base = tmpPath("cli_run_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  const std::string cmd = std::string("'") + CREST_CLI_PATH + "' " + args + " >'" + base + ".out' 2>'" + base + ".err'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

inline void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream o(path, std::ios::binary | std::ios::trunc);
  o << bytes;
}

}  // namespace crest_test
