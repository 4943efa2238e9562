// readSurface: format detection, the checks every format shares (no points, no finite point,
// NaN/Inf handling), welding of triangle soups, and the conversion to a PCL cloud.
#include "detail/io_read.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace crest {

InputError::InputError(const std::string& path, const std::string& problem)
    : std::runtime_error(path + ": " + problem), path_(path), problem_(problem) {}

OutputError::OutputError(const std::string& path, const std::string& problem)
    : std::runtime_error(path + ": " + problem), path_(path), problem_(problem) {}

namespace detail {

MappedFile::MappedFile(const std::string& path) : path_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) throw InputError(path, "no such file");
    throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) throw InputError(path, "is a folder, not a file");
  if (!S_ISREG(st.st_mode)) throw InputError(path, "is not a regular file");
  if (st.st_size == 0) throw InputError(path, "empty file");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  size_ = static_cast<std::size_t>(st.st_size);
  void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
  const int err = errno;
  ::close(fd);
  if (m == MAP_FAILED) throw InputError(path, std::string("cannot read: ") + std::strerror(err));
  ::madvise(m, size_, MADV_SEQUENTIAL);
  data_ = static_cast<const char*>(m);
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<char*>(data_), size_);
}

std::string quote(std::string_view token) {
  std::string out = "'";
  std::size_t n = 0;
  for (unsigned char c : token) {
    if (++n > 24) {
      out += "...";
      break;
    }
    if (c >= 32 && c < 127) {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out + "'";
}

namespace {

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

std::int64_t floatKey(float v) {
  if (v == 0.0f) v = 0.0f;  // -0 and +0 are the same point
  std::uint32_t b;
  std::memcpy(&b, &v, 4);
  return b;
}

}  // namespace

int weldVertices(std::vector<float>& xyz, std::vector<float>& normals,
                 std::vector<std::array<int, 3>>& triangles, double tolerance) {
  const std::size_t n = xyz.size() / 3;
  const bool exact = !(tolerance > 0.0) || !std::isfinite(tolerance);
  // Cells of twice the tolerance: a point's neighbours within the tolerance lie in its own
  // cell or in the one next to it on the nearer side of each axis, 8 cells in all.
  const double inv = exact ? 0.0 : 0.5 / tolerance;
  const double tol2 = tolerance * tolerance;
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(xyz[3 * i])) continue;
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], xyz[3 * i + c]);
  }
  // Representatives are pairwise farther apart than the tolerance, so a point equal to an
  // earlier point has the same (lowest-index) representative: exact repeats, the bulk of a
  // soup, take one hash lookup. The rest search the grid; the result never depends on hashing.
  std::unordered_map<CellKey, int, CellHash> same, head;
  same.reserve(n);
  if (!exact) head.reserve(n);
  std::vector<int> next(exact ? 0 : n, -1), remap(n, -1);
  std::vector<int> kept;
  kept.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &xyz[3 * i];
    if (!std::isfinite(p[0])) {  // non-finite points (all-NaN columns) stay as they are
      remap[i] = static_cast<int>(kept.size());
      kept.push_back(static_cast<int>(i));
      continue;
    }
    const auto ins = same.emplace(CellKey{floatKey(p[0]), floatKey(p[1]), floatKey(p[2])}, static_cast<int>(i));
    if (!ins.second) {
      remap[i] = remap[static_cast<std::size_t>(ins.first->second)];
      continue;
    }
    int best = -1;
    CellKey cell{0, 0, 0};
    if (!exact) {
      std::int64_t c[3], side[3];
      for (int k = 0; k < 3; ++k) {
        const double f = (p[k] - lo[k]) * inv;
        c[k] = static_cast<std::int64_t>(std::floor(f));
        side[k] = f - static_cast<double>(c[k]) < 0.5 ? -1 : 1;
      }
      cell = CellKey{c[0], c[1], c[2]};
      for (int corner = 0; corner < 8; ++corner) {
        const CellKey key{c[0] + ((corner & 1) ? side[0] : 0), c[1] + ((corner & 2) ? side[1] : 0),
                          c[2] + ((corner & 4) ? side[2] : 0)};
        const auto it = head.find(key);
        if (it == head.end()) continue;
        for (int j = it->second; j >= 0; j = next[static_cast<std::size_t>(j)]) {
          if (best >= 0 && j > best) continue;
          double d2 = 0;
          for (int k = 0; k < 3; ++k) {
            const double d = static_cast<double>(p[k]) - xyz[3 * static_cast<std::size_t>(j) + static_cast<std::size_t>(k)];
            d2 += d * d;
          }
          if (d2 <= tol2) best = j;
        }
      }
    }
    if (best >= 0) {
      remap[i] = remap[static_cast<std::size_t>(best)];
      continue;
    }
    remap[i] = static_cast<int>(kept.size());
    kept.push_back(static_cast<int>(i));
    if (!exact) {
      auto h = head.emplace(cell, -1).first;
      next[i] = h->second;
      h->second = static_cast<int>(i);
    }
  }
  const int removed = static_cast<int>(n - kept.size());
  if (removed == 0) return 0;
  const bool has_normals = normals.size() == xyz.size();
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const std::size_t src = static_cast<std::size_t>(kept[k]);
    for (int c = 0; c < 3; ++c) {
      xyz[3 * k + c] = xyz[3 * src + c];
      if (has_normals) normals[3 * k + c] = normals[3 * src + c];
    }
  }
  xyz.resize(3 * kept.size());
  if (has_normals) normals.resize(3 * kept.size());
  std::size_t out = 0;
  for (const auto& t : triangles) {
    const std::array<int, 3> m{remap[t[0]], remap[t[1]], remap[t[2]]};
    if (m[0] == m[1] || m[1] == m[2] || m[0] == m[2]) continue;
    triangles[out++] = m;
  }
  triangles.resize(out);
  return removed;
}

bool looksLikeBinaryStl(const MappedFile& f) {
  if (f.size() < 84) return false;
  std::uint32_t n;
  std::memcpy(&n, f.data() + 80, 4);  // little endian on every machine we build for
  return f.size() == 84 + 50 * static_cast<std::uint64_t>(n);
}

}  // namespace detail

namespace {

using detail::MappedFile;

using detail::lowerExtension;

bool startsWith(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

// First token of the first line that is not a '#' comment (OFF and PCD allow leading comments).
std::string_view firstToken(const MappedFile& f) {
  const std::size_t limit = std::min<std::size_t>(f.size(), 1 << 16);
  detail::LineReader lines(f.data(), f.data() + limit);
  std::string_view line;
  while (lines.next(line)) {
    line = detail::trim(line);
    if (line.empty() || line.front() == '#') continue;
    const auto end = line.find_first_of(" \t");
    return line.substr(0, end);
  }
  return {};
}

bool isOffKeyword(std::string_view t) {
  // [ST][C][N][4][n]OFF (Geomview); we read the 3-D ones.
  if (t.size() < 3 || t.substr(t.size() - 3) != "OFF") return false;
  for (char c : t.substr(0, t.size() - 3))
    if (std::string_view("STCN4n").find(c) == std::string_view::npos) return false;
  return true;
}

std::string detectFormat(const MappedFile& f, const std::string& ext) {
  const std::string_view v = f.view();
  if (startsWith(v, "ply") && v.size() > 3 && (v[3] == '\n' || v[3] == '\r')) return "ply";
  if (startsWith(v, "# .PCD")) return "pcd";
  const std::string_view tok = firstToken(f);
  if (tok == "VERSION" && ext != ".xyz" && ext != ".txt") return "pcd";
  if (isOffKeyword(tok)) return "off";
  if (ext == ".stl") return "stl";
  if (startsWith(v, "solid") && (detail::looksLikeBinaryStl(f) ||
                                 v.substr(0, 4096).find("facet") != std::string_view::npos))
    return "stl";
  if (ext == ".pcd") return "pcd";
  if (ext == ".ply") return "ply";
  if (ext == ".off") return "off";
  if (ext == ".obj") return "obj";
  if (ext == ".pts") return "pts";
  if (ext == ".xyz" || ext == ".csv" || ext == ".txt" || ext == ".asc") return "xyz";
  return "";
}

SurfaceData finish(detail::RawSurface&& raw, const std::string& path, const ReadOptions& opts,
                   const std::string& format) {
  const std::size_t n = raw.xyz.size() / 3;
  if (n == 0) throw InputError(path, "contains no points");
  if (static_cast<std::int64_t>(n) > opts.max_points)
    throw InputError(path, "has " + std::to_string(n) + " points, more than the limit of " +
                               std::to_string(opts.max_points));
  const bool has_normals = raw.normals.size() == raw.xyz.size();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  SurfaceData s;
  s.format = format;
  std::vector<std::uint8_t> bad(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    float* p = &raw.xyz[3 * i];
    if (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) continue;
    p[0] = p[1] = p[2] = nan;
    if (has_normals) raw.normals[3 * i] = raw.normals[3 * i + 1] = raw.normals[3 * i + 2] = nan;
    bad[i] = 1;
    ++s.non_finite;
  }
  if (static_cast<std::size_t>(s.non_finite) == n)
    throw InputError(path, "no finite point (all " + std::to_string(n) + " points have NaN or Inf coordinates)");
  if (s.non_finite > 0) {
    auto& t = raw.triangles;
    t.erase(std::remove_if(t.begin(), t.end(), [&](const std::array<int, 3>& f) {
              return bad[f[0]] || bad[f[1]] || bad[f[2]];
            }),
            t.end());
  }
  if (opts.weld && !raw.triangles.empty() && raw.height <= 1) {
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (std::size_t i = 0; i < n; ++i) {
      if (bad[i]) continue;
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], raw.xyz[3 * i + c]);
        hi[c] = std::max(hi[c], raw.xyz[3 * i + c]);
      }
    }
    double diag2 = 0;
    for (int c = 0; c < 3; ++c) diag2 += double(hi[c] - lo[c]) * double(hi[c] - lo[c]);
    s.welded = detail::weldVertices(raw.xyz, raw.normals, raw.triangles,
                                    opts.weld_tolerance * std::sqrt(diag2));
  } else {
    auto& t = raw.triangles;  // degenerate faces carry no area and no winding
    t.erase(std::remove_if(t.begin(), t.end(), [](const std::array<int, 3>& f) {
              return f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
            }),
            t.end());
  }
  const Eigen::Index m = static_cast<Eigen::Index>(raw.xyz.size() / 3);
  s.points = Eigen::Map<const Eigen::Matrix3Xf>(raw.xyz.data(), 3, m);
  if (has_normals) s.normals = Eigen::Map<const Eigen::Matrix3Xf>(raw.normals.data(), 3, m);
  else s.normals.resize(3, 0);
  s.triangles = std::move(raw.triangles);
  if (raw.height > 1 && static_cast<std::int64_t>(raw.width) * raw.height == m) {
    s.width = raw.width;
    s.height = raw.height;
  } else {
    s.width = static_cast<int>(m);
    s.height = 1;
  }
  s.has_sensor_origin = raw.has_sensor_origin;
  s.sensor_origin = Eigen::Vector3f(raw.sensor_origin[0], raw.sensor_origin[1], raw.sensor_origin[2]);
  return s;
}

}  // namespace

SurfaceData readSurface(const std::string& path, const ReadOptions& opts) {
  const MappedFile f(path);
  const std::string ext = lowerExtension(path);
  const std::string format = detectFormat(f, ext);
  detail::RawSurface raw;
  if (format == "ply") raw = detail::readPly(f, opts);
  else if (format == "pcd") raw = detail::readPcd(f, opts);
  else if (format == "xyz" || format == "pts") raw = detail::readXyz(f, opts, format == "pts");
  else if (format == "off") raw = detail::readOff(f, opts);
  else if (format == "obj") raw = detail::readObj(f, opts);
  else if (format == "stl") raw = detail::readStl(f, opts);
  else
    throw InputError(path, "unknown format" + (ext.empty() ? std::string(" (no extension") : " (extension '" + ext + "'") +
                               ", no known magic bytes; expected .pcd .ply .xyz .pts .csv .txt .off .obj .stl)");
  return finish(std::move(raw), path, opts, format == "pts" ? "xyz" : format);
}

const Column* PointFields::find(const std::string& name) const {
  for (const Column& c : columns)
    if (c.name == name) return &c;
  return nullptr;
}

PointFields readPointFields(const std::string& path, const ReadOptions& opts) {
  const MappedFile f(path);
  const std::string ext = lowerExtension(path);
  const std::string format = detectFormat(f, ext);
  detail::RawSurface raw;
  std::vector<Column> cols;
  if (format == "ply") {
    std::vector<Element> elements;
    raw = detail::readPlyElements(f, opts, elements);
    for (Element& e : elements)
      if (e.name == "vertex") cols = std::move(e.columns);
  } else if (format == "pcd") {
    raw = detail::readPcd(f, opts, &cols);
  } else if (format == "xyz" || format == "pts") {
    raw = detail::readXyz(f, opts, format == "pts", &cols);
  } else if (format.empty()) {
    throw InputError(path, "unknown format" + (ext.empty() ? std::string(" (no extension)") : " (extension '" + ext + "')") +
                               "; per-point fields are read from .ply .pcd .xyz .pts .csv .txt");
  } else {
    throw InputError(path, "a " + format + " file has no per-point fields (use .ply .pcd .xyz .pts .csv .txt)");
  }
  ReadOptions no_weld = opts;
  no_weld.weld = false;  // index-aligned columns: the points must stay as they are
  const SurfaceData s = finish(std::move(raw), path, no_weld, format);
  PointFields out;
  out.xyz = s.points;
  out.width = s.width;
  out.height = s.height;
  const std::size_t n = static_cast<std::size_t>(s.points.cols());
  for (Column& c : cols) {
    std::string lower = c.name;
    for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower == "x" || lower == "y" || lower == "z") continue;
    if (c.size() != n) throw InputError(path, "column '" + c.name + "' has " + std::to_string(c.size()) + " values for " + std::to_string(n) + " points");
    out.columns.push_back(std::move(c));
  }
  return out;
}

void toPointCloud(const SurfaceData& s, pcl::PointCloud<pcl::PointNormal>& out) {
  const Eigen::Index n = s.points.cols();
  out.resize(static_cast<std::size_t>(n));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool hn = s.hasNormals();
  for (Eigen::Index i = 0; i < n; ++i) {
    pcl::PointNormal& p = out[static_cast<std::size_t>(i)];
    p.x = s.points(0, i);
    p.y = s.points(1, i);
    p.z = s.points(2, i);
    p.normal_x = hn ? s.normals(0, i) : nan;
    p.normal_y = hn ? s.normals(1, i) : nan;
    p.normal_z = hn ? s.normals(2, i) : nan;
    p.curvature = 0.0f;
  }
  if (s.organized() && static_cast<Eigen::Index>(s.width) * s.height == n) {
    out.width = static_cast<std::uint32_t>(s.width);
    out.height = static_cast<std::uint32_t>(s.height);
  } else {
    out.width = static_cast<std::uint32_t>(n);
    out.height = 1;
  }
  out.is_dense = s.non_finite == 0;
  out.sensor_origin_ = Eigen::Vector4f(s.sensor_origin.x(), s.sensor_origin.y(), s.sensor_origin.z(), 0.0f);
  out.sensor_orientation_ = Eigen::Quaternionf::Identity();
}

pcl::PointCloud<pcl::PointNormal>::Ptr readPointCloud(const std::string& path, const ReadOptions& opts) {
  const SurfaceData s = readSurface(path, opts);
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  toPointCloud(s, *cloud);
  return cloud;
}

}  // namespace crest
