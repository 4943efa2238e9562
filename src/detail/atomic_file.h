// Write-to-temporary-then-rename output files: a target is either the complete new file or
// untouched, and a failed write leaves no temporary file behind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace crest::detail {

class AtomicFile {
 public:
  /// Checks the target with checkOutputPath(target, inputs), then creates a hidden temporary
  /// file ".<name>.tmp-XXXXXX" in the target's folder (same file system, so rename is atomic).
  explicit AtomicFile(const std::string& target, const std::vector<std::string>& inputs = {});
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t n);
  void put(std::string_view s) { write(s.data(), s.size()); }
  void put(char c) { write(&c, 1); }
  /// Shortest text that reads back to the same value (std::to_chars: locale independent);
  /// NaN / Inf as "nan" / "inf" / "-inf".
  void putNumber(float v);
  void putNumber(double v);
  void putNumber(std::int64_t v);
  void putNumber(int v) { putNumber(static_cast<std::int64_t>(v)); }

  /// Flushes, closes and renames into place; throws OutputError on any failure (the temporary
  /// file is removed and the old target, if any, is left as it was).
  void commit();

  const std::string& target() const { return target_; }
  const std::string& tempPath() const { return temp_; }

 private:
  void flushBuffer();
  [[noreturn]] void fail(const std::string& what);

  std::string target_, temp_;
  int fd_ = -1;
  bool committed_ = false;
  std::string buf_;
};

}  // namespace crest::detail
