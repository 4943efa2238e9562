// Output safety: temporary file + rename, and the never-write-over-an-input check.
#include "detail/atomic_file.h"

#include <crest/io.h>

#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace crest {

namespace {

std::string parentFolder(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string baseName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The process umask without changing it (umask() would, racing with other threads).
mode_t currentUmask() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Umask:", 0) == 0) return static_cast<mode_t>(std::strtoul(line.c_str() + 6, nullptr, 8));
  }
  return 022;
}

}  // namespace

void checkOutputPath(const std::string& out, const std::vector<std::string>& inputs) {
  if (out.empty()) throw OutputError(out, "empty output path");
  struct stat so {};
  const bool exists = ::stat(out.c_str(), &so) == 0;
  if (exists && S_ISDIR(so.st_mode)) throw OutputError(out, "is a folder, not a file");
  if (!out.empty() && out.back() == '/') throw OutputError(out, "is a folder, not a file");
  const std::string folder = parentFolder(out);
  struct stat sf {};
  if (::stat(folder.c_str(), &sf) != 0) throw OutputError(out, "folder '" + folder + "' does not exist");
  if (!S_ISDIR(sf.st_mode)) throw OutputError(out, "'" + folder + "' is not a folder");
  if (!exists) return;
  for (const std::string& in : inputs) {
    struct stat si {};
    // stat follows symlinks, and a hard link shares the inode: both count as the same file.
    if (::stat(in.c_str(), &si) == 0 && si.st_dev == so.st_dev && si.st_ino == so.st_ino) {
      throw OutputError(out, "is the input file '" + in + "'; refusing to write over an input");
    }
  }
}

namespace detail {

AtomicFile::AtomicFile(const std::string& target, const std::vector<std::string>& inputs)
    : target_(target) {
  checkOutputPath(target, inputs);
  std::string folder = parentFolder(target);
  std::string templ = (folder == "/" ? std::string("/") : folder + "/") + "." + baseName(target) + ".tmp-XXXXXX";
  std::vector<char> name(templ.begin(), templ.end());
  name.push_back('\0');
  fd_ = ::mkstemp(name.data());
  if (fd_ < 0) throw OutputError(target, std::string("cannot create a temporary file: ") + std::strerror(errno));
  temp_ = name.data();
  // mkstemp makes 0600 files; give the output the permissions a plain open() would.
  ::fchmod(fd_, 0666 & ~currentUmask());
  buf_.reserve(1 << 20);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicFile::fail(const std::string& what) {
  const int err = errno;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(temp_.c_str());
  temp_.clear();
  throw OutputError(target_, what + (err ? std::string(": ") + std::strerror(err) : std::string()));
}

void AtomicFile::flushBuffer() {
  const char* p = buf_.data();
  std::size_t left = buf_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  buf_.clear();
}

void AtomicFile::write(const void* data, std::size_t n) {
  if (fd_ < 0) throw OutputError(target_, "write after the file was closed");
  if (buf_.size() + n > (1u << 20)) flushBuffer();
  if (n > (1u << 20)) {
    buf_.assign(static_cast<const char*>(data), n);
    flushBuffer();
    return;
  }
  buf_.append(static_cast<const char*>(data), n);
}

void AtomicFile::putNumber(float v) {
  char s[32];
  const auto r = std::to_chars(s, s + sizeof s, v);
  write(s, static_cast<std::size_t>(r.ptr - s));
}

void AtomicFile::putNumber(double v) {
  char s[32];
  const auto r = std::to_chars(s, s + sizeof s, v);
  write(s, static_cast<std::size_t>(r.ptr - s));
}

void AtomicFile::putNumber(std::int64_t v) {
  char s[24];
  const auto r = std::to_chars(s, s + sizeof s, v);
  write(s, static_cast<std::size_t>(r.ptr - s));
}

void AtomicFile::commit() {
  if (fd_ < 0) throw OutputError(target_, "commit after the file was closed");
  errno = 0;
  flushBuffer();
  if (::close(fd_) != 0) {
    fd_ = -1;
    fail("closing the temporary file failed");
  }
  fd_ = -1;
  if (::rename(temp_.c_str(), target_.c_str()) != 0) fail("renaming the temporary file into place failed");
  committed_ = true;
}

}  // namespace detail
}  // namespace crest
