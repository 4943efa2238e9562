// Private pieces shared by the format readers (src/io_*.cpp): the mapped input file, number
// parsing that rejects what PCL's readers silently accept, line splitting, and the per-format
// entry points called by readSurface.
#pragma once

#include <crest/io.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

namespace crest::detail {

/// The whole input file, read-only mapped. Throws InputError for a missing file, a folder,
/// an unreadable or an empty file.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const char* data() const { return data_; }
  std::size_t size() const { return size_; }
  std::string_view view() const { return {data_, size_}; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Whole token as a number (from_chars: locale independent, "nan"/"inf" accepted, a leading
/// '+' accepted). False when any character is left over.
inline bool parseNumber(std::string_view t, double& out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

inline bool parseNumber(std::string_view t, float& out) {
  double d;
  if (!parseNumber(t, d)) return false;
  out = static_cast<float>(d);  // |d| > FLT_MAX becomes inf, counted as non-finite later
  return true;
}

inline bool parseInt(std::string_view t, std::int64_t& out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

/// Splits on any character of `seps`; consecutive separators make no empty tokens.
inline void splitTokens(std::string_view line, std::string_view seps, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && seps.find(line[i]) != std::string_view::npos) ++i;
    if (i >= n) break;
    std::size_t j = i;
    while (j < n && seps.find(line[j]) == std::string_view::npos) ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\f' || s.front() == '\v')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\f' || s.back() == '\v' || s.back() == '\0')) s.remove_suffix(1);
  return s;
}

/// Line-by-line walk over a buffer, 1-based line numbers, "\n" and "\r\n" endings.
class LineReader {
 public:
  LineReader(const char* begin, const char* end, std::size_t first_line = 1)
      : p_(begin), end_(end), line_(first_line - 1) {}
  bool next(std::string_view& line) {
    if (p_ >= end_) return false;
    const char* e = static_cast<const char*>(std::memchr(p_, '\n', static_cast<std::size_t>(end_ - p_)));
    const char* stop = e ? e : end_;
    line = std::string_view(p_, static_cast<std::size_t>(stop - p_));
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    p_ = e ? e + 1 : end_;
    ++line_;
    return true;
  }
  std::size_t lineNumber() const { return line_; }
  const char* position() const { return p_; }

 private:
  const char* p_;
  const char* end_;
  std::size_t line_;
};

/// One scalar of type t at p (file byte order swapped when `swap`), as double.
inline double loadScalar(const unsigned char* p, ScalarType t, bool swap) {
  unsigned char b[8];
  const std::size_t n = scalarSize(t);
  if (swap) {
    for (std::size_t k = 0; k < n; ++k) b[k] = p[n - 1 - k];
  } else {
    std::memcpy(b, p, n);
  }
  switch (t) {
    case ScalarType::Int8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case ScalarType::UInt8: return b[0];
    case ScalarType::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case ScalarType::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case ScalarType::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case ScalarType::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case ScalarType::Float32: { float v; std::memcpy(&v, b, 4); return v; }
    case ScalarType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
  }
  return 0;
}

inline bool isIntegerType(ScalarType t) { return t != ScalarType::Float32 && t != ScalarType::Float64; }

/// A short, printable quote of a token for error messages.
std::string quote(std::string_view token);

/// Appends polygon `idx[0..n)` as a triangle fan.
inline void addFan(std::vector<std::array<int, 3>>& tris, const int* idx, std::size_t n) {
  for (std::size_t k = 2; k < n; ++k) tris.push_back({idx[0], idx[k - 1], idx[k]});
}

/// What every reader hands back before the shared post-processing (finishSurface).
struct RawSurface {
  std::vector<float> xyz;      ///< 3N
  std::vector<float> normals;  ///< 3N or empty
  std::vector<std::array<int, 3>> triangles;  ///< already validated against N
  int width = 0, height = 1;
  bool has_sensor_origin = false;
  std::array<float, 3> sensor_origin{0, 0, 0};
};

RawSurface readPly(const MappedFile& f, const ReadOptions& opts);
/// readPly that also hands back every element with its scalar properties as columns, each in
/// its file type, in file order (list properties are not columns).
RawSurface readPlyElements(const MappedFile& f, const ReadOptions& opts, std::vector<Element>& elements);
/// `columns` (optional): every field with COUNT 1, in file order (8-byte integers as Float64).
RawSurface readPcd(const MappedFile& f, const ReadOptions& opts, std::vector<Column>* columns = nullptr);
/// `columns` (optional): every column as Float32, named by the header line (or the last
/// comment line before the data) when there is one, else x y z column_3 column_4 ...
RawSurface readXyz(const MappedFile& f, const ReadOptions& opts, bool is_pts, std::vector<Column>* columns = nullptr);

/// Appends v to c in c.type (integers clamped to the type's range, NaN as 0).
void appendScalar(Column& c, double v);
RawSurface readOff(const MappedFile& f, const ReadOptions& opts);
RawSurface readObj(const MappedFile& f, const ReadOptions& opts);
RawSurface readStl(const MappedFile& f, const ReadOptions& opts);

/// The PLY writer behind writePly / writePointFields / writeSurface; `faces` (optional) become
/// an element "face" with a list uchar int vertex_indices after `elements`.
void writePlyElements(const std::string& path, const std::vector<Element>& elements, PlyEncoding enc,
                      const std::vector<std::array<int, 3>>* faces, const std::vector<std::string>& inputs);

class AtomicFile;
/// Column value i as text (shortest round-trip form for floats, integers as integers).
void putColumnValue(AtomicFile& out, const Column& c, std::size_t i);

/// ".ply" for "a/b.PLY"; "" without an extension.
std::string lowerExtension(const std::string& path);

/// True when the buffer is a binary STL by size (84 + 50 * triangle count).
bool looksLikeBinaryStl(const MappedFile& f);

/// Welding of duplicate vertices (first occurrence wins, hash grid with cells of twice the tolerance, 8 cells searched),
/// remapping triangles and dropping those that became degenerate. Returns vertices removed.
/// Non-finite points are never merged. `normals` (3N or empty) follows the kept vertices.
int weldVertices(std::vector<float>& xyz, std::vector<float>& normals,
                 std::vector<std::array<int, 3>>& triangles, double tolerance);

}  // namespace crest::detail
