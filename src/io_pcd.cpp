// PCD reader: ascii, binary and binary_compressed; organized clouds keep WIDTH x HEIGHT and
// their NaN holes; VIEWPOINT gives the sensor origin; normals from normal_x normal_y normal_z
// (PCL's names) or nx ny nz.
//
// Own header parser and row decoder instead of pcl::PCDReader: PCL 1.13's reader segfaults on
// empty or garbage PCD files and trusts WIDTH/HEIGHT/POINTS before looking at the file size.
// Only the LZF decompression of binary_compressed data is PCL's (pcl::lzfDecompress, which
// checks its output bounds), called after every size in the header has been validated.
#include "detail/io_read.h"

#include <pcl/io/lzf.h>

#include <algorithm>

namespace crest {
namespace detail {
namespace {

struct Field {
  std::string name;
  char type = 'F';
  int size = 4;
  int count = 1;
  std::size_t offset = 0;  // byte offset in an interleaved row
};

double loadField(const unsigned char* p, const Field& f) {
  if (f.type == 'F') return loadScalar(p, f.size == 8 ? ScalarType::Float64 : ScalarType::Float32, false);
  if (f.size == 8) {
    if (f.type == 'I') {
      std::int64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<double>(v);
    }
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    return static_cast<double>(v);
  }
  static const ScalarType si[] = {ScalarType::Int8, ScalarType::Int16, ScalarType::Int32, ScalarType::Int32};
  static const ScalarType su[] = {ScalarType::UInt8, ScalarType::UInt16, ScalarType::UInt32, ScalarType::UInt32};
  const int k = f.size == 1 ? 0 : f.size == 2 ? 1 : 2;
  return loadScalar(p, f.type == 'I' ? si[k] : su[k], false);
}

}  // namespace

RawSurface readPcd(const MappedFile& f, const ReadOptions& opts, std::vector<Column>* columns) {
  auto fail = [&](const std::string& what) -> void { throw InputError(f.path(), what); };
  const char* end = f.data() + f.size();
  LineReader lines(f.data(), end);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<Field> fields;
  std::vector<int> sizes, counts;
  std::string types, data_kind;
  std::int64_t width = -1, height = 1, points = -1;
  bool have_viewpoint = false, have_fields = false, have_size = false, have_type = false;
  double vp[7] = {0, 0, 0, 1, 0, 0, 0};
  auto integer = [&](std::string_view t, const char* key) {
    std::int64_t v;
    if (!parseInt(t, v)) fail(std::string(key) + " " + quote(t) + " is not an integer");
    if (v < 0) fail(std::string(key) + " is negative (" + std::to_string(v) + ")");
    return v;
  };
  while (data_kind.empty()) {
    if (!lines.next(line)) fail(fields.empty() && !have_fields ? "not a PCD file (no FIELDS / DATA header)" : "the header has no DATA line");
    const std::string_view tl = trim(line);
    if (tl.empty() || tl.front() == '#') continue;
    splitTokens(tl, " \t\r", tok);
    const std::string_view key = tok[0];
    const std::size_t nv = tok.size() - 1;
    const std::string ln = "header line " + std::to_string(lines.lineNumber()) + ": ";
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      have_fields = true;
      for (std::size_t k = 1; k < tok.size(); ++k) fields.push_back(Field{std::string(tok[k])});
    } else if (key == "SIZE") {
      have_size = true;
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::int64_t s = integer(tok[k], "SIZE");
        if (s != 1 && s != 2 && s != 4 && s != 8) fail(ln + "SIZE " + std::to_string(s) + " is not 1, 2, 4 or 8");
        sizes.push_back(static_cast<int>(s));
      }
    } else if (key == "TYPE") {
      have_type = true;
      for (std::size_t k = 1; k < tok.size(); ++k) {
        if (tok[k].size() != 1 || std::string_view("FIU").find(tok[k][0]) == std::string_view::npos)
          fail(ln + "TYPE " + quote(tok[k]) + " is not F, I or U");
        types += tok[k][0];
      }
    } else if (key == "COUNT") {
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::int64_t c = integer(tok[k], "COUNT");
        if (c < 1 || c > 1 << 20) fail(ln + "COUNT " + std::to_string(c) + " is out of range");
        counts.push_back(static_cast<int>(c));
      }
    } else if (key == "WIDTH" && nv == 1) {
      width = integer(tok[1], "WIDTH");
    } else if (key == "HEIGHT" && nv == 1) {
      height = integer(tok[1], "HEIGHT");
    } else if (key == "POINTS" && nv == 1) {
      points = integer(tok[1], "POINTS");
    } else if (key == "VIEWPOINT") {
      if (nv != 7) fail(ln + "VIEWPOINT needs 7 numbers, has " + std::to_string(nv));
      for (int k = 0; k < 7; ++k)
        if (!parseNumber(tok[static_cast<std::size_t>(k) + 1], vp[k])) fail(ln + "unparsable number " + quote(tok[static_cast<std::size_t>(k) + 1]));
      have_viewpoint = true;
    } else if (key == "DATA" && nv == 1) {
      data_kind = std::string(tok[1]);
      if (data_kind != "ascii" && data_kind != "binary" && data_kind != "binary_compressed")
        fail(ln + "unknown DATA encoding " + quote(tok[1]));
    } else {
      fail(ln + "unexpected " + quote(key) + (fields.empty() ? " (not a PCD header)" : ""));
    }
  }
  if (fields.empty()) fail("the header has no FIELDS");
  if (!have_size || !have_type) fail("the header needs SIZE and TYPE for every field");
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (sizes.size() != fields.size() || types.size() != fields.size() || counts.size() != fields.size())
    fail("FIELDS has " + std::to_string(fields.size()) + " entries but SIZE " + std::to_string(sizes.size()) + ", TYPE " +
         std::to_string(types.size()) + ", COUNT " + std::to_string(counts.size()));
  std::size_t row = 0;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    Field& fd = fields[k];
    fd.type = types[k];
    fd.size = sizes[k];
    fd.count = counts[k];
    if (fd.type == 'F' && fd.size != 4 && fd.size != 8) fail("field '" + fd.name + "': float of size " + std::to_string(fd.size));
    fd.offset = row;
    row += static_cast<std::size_t>(fd.size) * static_cast<std::size_t>(fd.count);
  }
  if (width > opts.max_points || height > opts.max_points || points > opts.max_points)
    fail("the header claims " + std::to_string(std::max({points, width, height})) + " points, more than the limit of " +
         std::to_string(opts.max_points));
  if (points < 0 && width >= 0) {
    // Both factors are within the limit but their product may not be (nor fit in 64 bits).
    if (height > 0 && width > opts.max_points / height)
      fail("WIDTH x HEIGHT = " + std::to_string(width) + " x " + std::to_string(height) + " is more than the limit of " +
           std::to_string(opts.max_points) + " points");
    points = width * height;
  }
  if (points < 0) fail("the header has neither POINTS nor WIDTH");
  if (width < 0) width = points;
  // Compared by division: width * height can overflow when the limit is raised.
  if (height == 0 ? points != 0 : (points % height != 0 || points / height != width))
    fail("WIDTH x HEIGHT = " + std::to_string(width) + " x " + std::to_string(height) + " does not match POINTS " + std::to_string(points));
  auto find = [&](const char* name) {
    for (std::size_t k = 0; k < fields.size(); ++k)
      if (fields[k].name == name) return static_cast<int>(k);
    return -1;
  };
  const int ix[3] = {find("x"), find("y"), find("z")};
  for (int c = 0; c < 3; ++c)
    if (ix[c] < 0) fail(std::string("no '") + "xyz"[c] + "' field");
  // Normals under PCL's names, else under the PLY names nx ny nz (some tools write those
  // into PCD files too).
  int in[3] = {find("normal_x"), find("normal_y"), find("normal_z")};
  if (in[0] < 0 || in[1] < 0 || in[2] < 0) in[0] = find("nx"), in[1] = find("ny"), in[2] = find("nz");
  const bool has_normals = in[0] >= 0 && in[1] >= 0 && in[2] >= 0;

  // Fields collected as columns (COUNT 1 only: a multi-valued field has no single column).
  std::vector<int> collect;
  if (columns) {
    columns->clear();
    for (std::size_t k = 0; k < fields.size(); ++k) {
      const Field& fd = fields[k];
      if (fd.count != 1) continue;
      Column c;
      c.name = fd.name;
      if (fd.type == 'F') c.type = fd.size == 8 ? ScalarType::Float64 : ScalarType::Float32;
      else if (fd.size == 8) c.type = ScalarType::Float64;
      else {
        static const ScalarType si[] = {ScalarType::Int8, ScalarType::Int16, ScalarType::Int32};
        static const ScalarType su[] = {ScalarType::UInt8, ScalarType::UInt16, ScalarType::UInt32};
        const int b = fd.size == 1 ? 0 : fd.size == 2 ? 1 : 2;
        c.type = fd.type == 'I' ? si[b] : su[b];
      }
      columns->push_back(std::move(c));
      collect.push_back(static_cast<int>(k));
    }
  }
  RawSurface out;
  const std::size_t n = static_cast<std::size_t>(points);
  const char* p = lines.position();
  const std::uint64_t left = static_cast<std::uint64_t>(end - p);
  if (data_kind == "ascii") {
    std::size_t ntok = 0;
    for (const Field& fd : fields) ntok += static_cast<std::size_t>(fd.count);
    // Every point takes at least one character and one separator per value.
    if (n > left / (2 * ntok) + 1)
      fail("truncated: POINTS " + std::to_string(n) + " but only " + std::to_string(left) + " bytes of data follow");
    // Token index of each wanted value.
    std::vector<std::size_t> first(fields.size(), 0);
    for (std::size_t k = 1; k < fields.size(); ++k) first[k] = first[k - 1] + static_cast<std::size_t>(fields[k - 1].count);
    out.xyz.resize(3 * n);
    if (has_normals) out.normals.resize(3 * n);
    std::vector<double> vals;
    for (std::size_t i = 0; i < n; ++i) {
      do {
        if (!lines.next(line)) fail("truncated: POINTS " + std::to_string(n) + " but the data ends after " + std::to_string(i));
        splitTokens(line, " \t\r", tok);
      } while (tok.empty());
      const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
      if (tok.size() != ntok) fail(where + std::string(tok.size() < ntok ? "too few" : "too many") + " values (" + std::to_string(tok.size()) + ", FIELDS/COUNT declare " + std::to_string(ntok) + ")");
      vals.resize(tok.size());
      for (std::size_t t = 0; t < tok.size(); ++t)
        if (!parseNumber(tok[t], vals[t])) fail(where + "unparsable number " + quote(tok[t]));
      for (std::size_t c = 0; c < collect.size(); ++c)
        appendScalar((*columns)[c], vals[first[static_cast<std::size_t>(collect[c])]]);
      for (int c = 0; c < 3; ++c) {
        parseNumber(tok[first[static_cast<std::size_t>(ix[c])]], out.xyz[3 * i + static_cast<std::size_t>(c)]);
        if (has_normals) parseNumber(tok[first[static_cast<std::size_t>(in[c])]], out.normals[3 * i + static_cast<std::size_t>(c)]);
      }
    }
  } else {
    const unsigned char* base = reinterpret_cast<const unsigned char*>(p);
    std::vector<unsigned char> unpacked;
    bool interleaved = true;
    if (data_kind == "binary") {
      if (row > 0 && n > left / row)
        fail("truncated: " + std::to_string(n) + " points of " + std::to_string(row) + " bytes need " + std::to_string(std::uint64_t(n) * row) +
             " bytes, only " + std::to_string(left) + " are left");
    } else {
      if (left < 8) fail("truncated: binary_compressed data has no size header");
      std::uint32_t csize, usize;
      std::memcpy(&csize, p, 4);
      std::memcpy(&usize, p + 4, 4);
      if (static_cast<std::uint64_t>(usize) != static_cast<std::uint64_t>(n) * row)
        fail("binary_compressed: uncompressed size " + std::to_string(usize) + " does not match " + std::to_string(n) + " points x " +
             std::to_string(row) + " bytes");
      if (csize > left - 8) fail("truncated: " + std::to_string(csize) + " compressed bytes declared, only " + std::to_string(left - 8) + " left");
      // LZF expands at most ~88x (a 3-byte back reference yields 264 bytes): refuse larger
      // claims before allocating the output.
      if (static_cast<std::uint64_t>(usize) > 100 * static_cast<std::uint64_t>(csize) + 1024)
        fail("binary_compressed: " + std::to_string(usize) + " bytes cannot come from " + std::to_string(csize) + " compressed bytes");
      unpacked.resize(usize);
      if (usize > 0) {
        const unsigned got = pcl::lzfDecompress(p + 8, csize, unpacked.data(), usize);
        if (got != usize) fail("binary_compressed: corrupt compressed data");
      }
      base = unpacked.data();
      interleaved = false;  // PCL stores compressed data field by field
    }
    // Byte position of field k, value 0, of point i.
    std::vector<std::size_t> block(fields.size(), 0);
    for (std::size_t k = 1; k < fields.size(); ++k)
      block[k] = block[k - 1] + n * static_cast<std::size_t>(fields[k - 1].size) * static_cast<std::size_t>(fields[k - 1].count);
    auto at = [&](int k, std::size_t i) {
      const Field& fd = fields[static_cast<std::size_t>(k)];
      return interleaved ? base + i * row + fd.offset
                         : base + block[static_cast<std::size_t>(k)] + i * static_cast<std::size_t>(fd.size) * static_cast<std::size_t>(fd.count);
    };
    out.xyz.resize(3 * n);
    if (has_normals) out.normals.resize(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        out.xyz[3 * i + static_cast<std::size_t>(c)] = static_cast<float>(loadField(at(ix[c], i), fields[static_cast<std::size_t>(ix[c])]));
        if (has_normals)
          out.normals[3 * i + static_cast<std::size_t>(c)] = static_cast<float>(loadField(at(in[c], i), fields[static_cast<std::size_t>(in[c])]));
      }
      for (std::size_t c = 0; c < collect.size(); ++c)
        appendScalar((*columns)[c], loadField(at(collect[c], i), fields[static_cast<std::size_t>(collect[c])]));
    }
  }
  if (height > 1) {
    out.width = static_cast<int>(width);
    out.height = static_cast<int>(height);
  }
  if (have_viewpoint) {
    const bool identity = vp[0] == 0 && vp[1] == 0 && vp[2] == 0 && vp[3] == 1 && vp[4] == 0 && vp[5] == 0 && vp[6] == 0;
    out.has_sensor_origin = !identity || height > 1;
    for (int c = 0; c < 3; ++c) out.sensor_origin[static_cast<std::size_t>(c)] = static_cast<float>(vp[c]);
  }
  return out;
}

}  // namespace detail
}  // namespace crest
