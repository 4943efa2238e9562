// Folder listing shared by the I/O and CLI tests (no temporary file may be left behind).
#pragma once

#include <dirent.h>

#include <algorithm>
#include <string>
#include <vector>

namespace crest_test {

/// Names in a folder (without . and ..), sorted.
inline std::vector<std::string> listDir(const std::string& dir) {
  std::vector<std::string> out;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      const std::string n = e->d_name;
      if (n != "." && n != "..") out.push_back(n);
    }
    ::closedir(d);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace crest_test
