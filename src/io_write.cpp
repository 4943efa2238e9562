// Writers: per-point fields (PLY / PCD / text), surfaces (PLY / PCD / XYZ / OFF / OBJ / STL) and
// polylines (PLY vertex + edge, OBJ l, legacy VTK POLYDATA). All go through AtomicFile.
#include "detail/atomic_file.h"
#include "detail/io_read.h"

#include <algorithm>
#include <cctype>
#include <cmath>

namespace crest {

std::size_t scalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::UInt8: return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16: return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32: return 4;
    case ScalarType::Float64: return 8;
  }
  return 4;
}

const char* plyTypeName(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return "char";
    case ScalarType::UInt8: return "uchar";
    case ScalarType::Int16: return "short";
    case ScalarType::UInt16: return "ushort";
    case ScalarType::Int32: return "int";
    case ScalarType::UInt32: return "uint";
    case ScalarType::Float32: return "float";
    case ScalarType::Float64: return "double";
  }
  return "float";
}

namespace {

template <typename T>
Column makeColumn(std::string name, ScalarType type, const std::vector<T>& v) {
  Column c;
  c.name = std::move(name);
  c.type = type;
  c.bytes.resize(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(c.bytes.data(), v.data(), c.bytes.size());
  return c;
}

}  // namespace

Column Column::floats(std::string name, std::vector<float> v) { return makeColumn(std::move(name), ScalarType::Float32, v); }
Column Column::doubles(std::string name, std::vector<double> v) { return makeColumn(std::move(name), ScalarType::Float64, v); }
Column Column::ints(std::string name, std::vector<std::int32_t> v) { return makeColumn(std::move(name), ScalarType::Int32, v); }
Column Column::uints(std::string name, std::vector<std::uint32_t> v) { return makeColumn(std::move(name), ScalarType::UInt32, v); }
Column Column::uchars(std::string name, std::vector<std::uint8_t> v) { return makeColumn(std::move(name), ScalarType::UInt8, v); }

double Column::get(std::size_t i) const { return detail::loadScalar(raw(i), type, false); }

namespace detail {

std::string lowerExtension(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot);
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

void putColumnValue(AtomicFile& out, const Column& c, std::size_t i) {
  switch (c.type) {
    case ScalarType::Float32: {
      float v;
      std::memcpy(&v, c.raw(i), 4);
      out.putNumber(v);
      return;
    }
    case ScalarType::Float64: out.putNumber(c.get(i)); return;
    default: out.putNumber(static_cast<std::int64_t>(c.get(i)));
  }
}

}  // namespace detail

namespace {

std::vector<float> row(const Eigen::Matrix3Xf& m, int r) {
  std::vector<float> v(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index i = 0; i < m.cols(); ++i) v[static_cast<std::size_t>(i)] = m(r, i);
  return v;
}

void checkColumns(const std::string& path, const std::vector<Column>& cols, std::size_t n, const char* what) {
  for (const Column& c : cols) {
    if (c.name.empty() || c.name.find_first_of(" \t\r\n,") != std::string::npos)
      throw OutputError(path, std::string(what) + " name " + detail::quote(c.name) + " is empty or contains whitespace or commas");
    if (c.size() != n)
      throw OutputError(path, std::string(what) + " '" + c.name + "' has " + std::to_string(c.size()) + " values, expected " +
                                  std::to_string(n));
  }
}

char pcdTypeChar(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::Int16:
    case ScalarType::Int32: return 'I';
    case ScalarType::UInt8:
    case ScalarType::UInt16:
    case ScalarType::UInt32: return 'U';
    default: return 'F';
  }
}

void writePcd(const std::string& path, const std::vector<Column>& cols, int width, int height,
              const Eigen::Vector3f* viewpoint) {
  const std::size_t n = cols.empty() ? 0 : cols.front().size();
  if (width <= 0 || height <= 0 || static_cast<std::size_t>(width) * static_cast<std::size_t>(height) != n) {
    width = static_cast<int>(n);
    height = 1;
  }
  detail::AtomicFile out(path);
  out.put("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS");
  for (const Column& c : cols) out.put(" " + c.name);
  out.put("\nSIZE");
  for (const Column& c : cols) out.put(" " + std::to_string(scalarSize(c.type)));
  out.put("\nTYPE");
  for (const Column& c : cols) out.put(std::string(" ") + pcdTypeChar(c.type));
  out.put("\nCOUNT");
  for (std::size_t k = 0; k < cols.size(); ++k) out.put(" 1");
  out.put("\nWIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) + "\nVIEWPOINT ");
  const Eigen::Vector3f vp = viewpoint ? *viewpoint : Eigen::Vector3f::Zero();
  for (int c = 0; c < 3; ++c) {
    out.putNumber(vp[c]);
    out.put(' ');
  }
  out.put("1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA binary\n");
  for (std::size_t i = 0; i < n; ++i)
    for (const Column& c : cols) out.write(c.raw(i), scalarSize(c.type));
  out.commit();
}

void writeText(const std::string& path, const std::vector<Column>& cols, char sep) {
  const std::size_t n = cols.empty() ? 0 : cols.front().size();
  detail::AtomicFile out(path);
  out.put('#');
  for (std::size_t k = 0; k < cols.size(); ++k) {
    out.put(k ? sep : ' ');
    out.put(cols[k].name);
  }
  out.put('\n');
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (k) out.put(sep);
      detail::putColumnValue(out, cols[k], i);
    }
    out.put('\n');
  }
  out.commit();
}

std::vector<Column> withXyz(const Eigen::Matrix3Xf& xyz, const std::vector<Column>& fields) {
  std::vector<Column> cols;
  cols.reserve(fields.size() + 3);
  cols.push_back(Column::floats("x", row(xyz, 0)));
  cols.push_back(Column::floats("y", row(xyz, 1)));
  cols.push_back(Column::floats("z", row(xyz, 2)));
  cols.insert(cols.end(), fields.begin(), fields.end());
  return cols;
}

// PCD columns: normals under PCL's names (normal_x normal_y normal_z, as in pcl::PointNormal) so
// pcl::io::loadPCDFile fills a PointNormal cloud's normals; PLY and text keep nx ny nz, the PLY
// convention. Only a complete nx ny nz triple is renamed; every other name is kept.
std::vector<Column> pcdNames(std::vector<Column> cols) {
  static const char* const ply[3] = {"nx", "ny", "nz"};
  static const char* const pcl[3] = {"normal_x", "normal_y", "normal_z"};
  Column* n[3] = {nullptr, nullptr, nullptr};
  for (Column& c : cols)
    for (int k = 0; k < 3; ++k)
      if (c.name == ply[k]) n[k] = &c;
  if (n[0] && n[1] && n[2])
    for (int k = 0; k < 3; ++k) n[k]->name = pcl[k];
  return cols;
}

void putPoint(detail::AtomicFile& out, const char* tag, const Eigen::Matrix3Xf& m, Eigen::Index i) {
  out.put(tag);
  for (int c = 0; c < 3; ++c) {
    out.put(' ');
    out.putNumber(m(c, i));
  }
  out.put('\n');
}

}  // namespace

void writePointFields(const std::string& path, const Eigen::Matrix3Xf& xyz, const std::vector<Column>& fields,
                      PlyEncoding enc, int width, int height) {
  const std::size_t n = static_cast<std::size_t>(xyz.cols());
  checkColumns(path, fields, n, "field");
  const std::string ext = detail::lowerExtension(path);
  if (ext == ".pcd" && width > 0 && height > 0 && static_cast<std::size_t>(width) * static_cast<std::size_t>(height) != n)
    throw OutputError(path, "width x height = " + std::to_string(width) + " x " + std::to_string(height) + " does not match " +
                                std::to_string(n) + " points");
  if (ext == ".ply") {
    detail::writePlyElements(path, {Element{"vertex", withXyz(xyz, fields)}}, enc, nullptr, {});
  } else if (ext == ".pcd") {
    writePcd(path, pcdNames(withXyz(xyz, fields)), width, height, nullptr);
  } else if (ext == ".xyz" || ext == ".txt" || ext == ".csv") {
    writeText(path, withXyz(xyz, fields), ext == ".csv" ? ',' : ' ');
  } else {
    throw OutputError(path, "unknown output format '" + ext + "' for per-point fields (use .ply, .pcd, .xyz, .txt or .csv)");
  }
}

void writeSurface(const std::string& path, const SurfaceData& s, PlyEncoding enc) {
  const Eigen::Index n = s.points.cols();
  const std::string ext = detail::lowerExtension(path);
  for (const auto& t : s.triangles)
    for (int v : t)
      if (v < 0 || v >= n) throw OutputError(path, "triangle index " + std::to_string(v) + " outside the point list");
  std::vector<Column> normals;
  if (s.hasNormals()) {
    normals.push_back(Column::floats("nx", row(s.normals, 0)));
    normals.push_back(Column::floats("ny", row(s.normals, 1)));
    normals.push_back(Column::floats("nz", row(s.normals, 2)));
  }
  if (ext == ".ply") {
    detail::writePlyElements(path, {Element{"vertex", withXyz(s.points, normals)}}, enc,
                             s.triangles.empty() ? nullptr : &s.triangles, {});
    return;
  }
  if (ext == ".pcd") {
    writePcd(path, pcdNames(withXyz(s.points, normals)), s.width, s.height, s.has_sensor_origin ? &s.sensor_origin : nullptr);
    return;
  }
  if (ext == ".xyz" || ext == ".txt" || ext == ".csv") {
    writeText(path, withXyz(s.points, normals), ext == ".csv" ? ',' : ' ');
    return;
  }
  if (ext == ".off") {
    detail::AtomicFile out(path);
    out.put(s.hasNormals() ? "NOFF\n" : "OFF\n");
    out.put(std::to_string(n) + " " + std::to_string(s.triangles.size()) + " 0\n");
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        if (c) out.put(' ');
        out.putNumber(s.points(c, i));
      }
      if (s.hasNormals())
        for (int c = 0; c < 3; ++c) {
          out.put(' ');
          out.putNumber(s.normals(c, i));
        }
      out.put('\n');
    }
    for (const auto& t : s.triangles) out.put("3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n");
    out.commit();
    return;
  }
  if (ext == ".obj") {
    detail::AtomicFile out(path);
    for (Eigen::Index i = 0; i < n; ++i) putPoint(out, "v", s.points, i);
    if (s.hasNormals())
      for (Eigen::Index i = 0; i < n; ++i) putPoint(out, "vn", s.normals, i);
    for (const auto& t : s.triangles) {
      out.put('f');
      for (int v : t) {
        const std::string k = std::to_string(v + 1);
        out.put(" " + k + (s.hasNormals() ? "//" + k : std::string()));
      }
      out.put('\n');
    }
    out.commit();
    return;
  }
  if (ext == ".stl") {
    if (s.triangles.empty()) throw OutputError(path, "an STL file needs triangles; this surface has none");
    detail::AtomicFile out(path);
    char header[80] = "binary STL written by crest";
    out.write(header, 80);
    const std::uint32_t count = static_cast<std::uint32_t>(s.triangles.size());
    out.write(&count, 4);
    for (const auto& t : s.triangles) {
      const Eigen::Vector3f a = s.points.col(t[0]), b = s.points.col(t[1]), c = s.points.col(t[2]);
      Eigen::Vector3f nrm = (b - a).cross(c - a);
      const float len = nrm.norm();
      nrm = len > 0 ? Eigen::Vector3f(nrm / len) : Eigen::Vector3f::Zero();
      float rec[12] = {nrm.x(), nrm.y(), nrm.z(), a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), c.x(), c.y(), c.z()};
      out.write(rec, sizeof rec);
      const std::uint16_t attr = 0;
      out.write(&attr, 2);
    }
    out.commit();
    return;
  }
  throw OutputError(path, "unknown output format '" + ext + "' for a surface (use .ply .pcd .xyz .off .obj .stl)");
}

std::vector<std::vector<int>> polylineChains(int num_vertices, const std::vector<std::array<int, 2>>& edges) {
  const std::size_t nv = static_cast<std::size_t>(std::max(0, num_vertices));
  std::vector<int> start(nv + 1, 0);
  for (const auto& e : edges)
    if (e[0] != e[1]) {
      ++start[static_cast<std::size_t>(e[0]) + 1];
      ++start[static_cast<std::size_t>(e[1]) + 1];
    }
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<int> adj(static_cast<std::size_t>(start[nv])), fill(start.begin(), start.end() - 1);
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const auto& e = edges[k];
    if (e[0] == e[1]) continue;  // a self loop is not a segment
    adj[static_cast<std::size_t>(fill[static_cast<std::size_t>(e[0])]++)] = static_cast<int>(k);
    adj[static_cast<std::size_t>(fill[static_cast<std::size_t>(e[1])]++)] = static_cast<int>(k);
  }
  auto degree = [&](int v) { return start[static_cast<std::size_t>(v) + 1] - start[static_cast<std::size_t>(v)]; };
  std::vector<std::uint8_t> used(edges.size(), 0);
  auto unusedEdge = [&](int v) {
    for (int a = start[static_cast<std::size_t>(v)]; a < start[static_cast<std::size_t>(v) + 1]; ++a)
      if (!used[static_cast<std::size_t>(adj[static_cast<std::size_t>(a)])]) return adj[static_cast<std::size_t>(a)];
    return -1;
  };
  std::vector<std::vector<int>> chains;
  auto walk = [&](int v, int e) {
    std::vector<int> chain{v};
    while (e >= 0) {
      used[static_cast<std::size_t>(e)] = 1;
      const auto& ed = edges[static_cast<std::size_t>(e)];
      v = ed[0] == v ? ed[1] : ed[0];
      chain.push_back(v);
      if (degree(v) != 2) break;
      e = unusedEdge(v);
    }
    chains.push_back(std::move(chain));
  };
  for (int v = 0; v < static_cast<int>(nv); ++v) {
    if (degree(v) == 2 || degree(v) == 0) continue;
    for (int e = unusedEdge(v); e >= 0; e = unusedEdge(v)) walk(v, e);
  }
  for (std::size_t k = 0; k < edges.size(); ++k)  // what is left are closed loops
    if (!used[k] && edges[k][0] != edges[k][1]) walk(edges[k][0], static_cast<int>(k));
  return chains;
}

namespace {

const char* vtkTypeName(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return "char";
    case ScalarType::UInt8: return "unsigned_char";
    case ScalarType::Int16: return "short";
    case ScalarType::UInt16: return "unsigned_short";
    case ScalarType::Int32: return "int";
    case ScalarType::UInt32: return "unsigned_int";
    case ScalarType::Float32: return "float";
    case ScalarType::Float64: return "double";
  }
  return "float";
}

}  // namespace

void writePolylines(const std::string& path, const Polylines& lines, PlyEncoding enc) {
  const Eigen::Index nv = lines.vertices.cols();
  checkColumns(path, lines.vertex_columns, static_cast<std::size_t>(nv), "vertex column");
  for (const auto& e : lines.edges)
    for (int v : e)
      if (v < 0 || v >= nv)
        throw OutputError(path, "edge index " + std::to_string(v) + " outside the " + std::to_string(nv) + " vertices");
  const std::string ext = detail::lowerExtension(path);
  if (ext == ".ply") {
    std::vector<std::int32_t> a(lines.edges.size()), b(lines.edges.size());
    for (std::size_t k = 0; k < lines.edges.size(); ++k) {
      a[k] = lines.edges[k][0];
      b[k] = lines.edges[k][1];
    }
    detail::writePlyElements(path,
                             {Element{"vertex", withXyz(lines.vertices, lines.vertex_columns)},
                              Element{"edge", {Column::ints("vertex1", std::move(a)), Column::ints("vertex2", std::move(b))}}},
                             enc, nullptr, {});
    return;
  }
  if (ext != ".obj" && ext != ".vtk")
    throw OutputError(path, "unknown output format '" + ext + "' for polylines (use .ply, .obj or .vtk)");
  const auto chains = polylineChains(static_cast<int>(nv), lines.edges);
  detail::AtomicFile out(path);
  if (ext == ".obj") {
    out.put("# crest polylines: " + std::to_string(chains.size()) + " chains\n");
    for (Eigen::Index i = 0; i < nv; ++i) putPoint(out, "v", lines.vertices, i);
    for (const auto& c : chains) {
      out.put('l');
      for (int v : c) {
        out.put(' ');
        out.putNumber(v + 1);
      }
      out.put('\n');
    }
    out.commit();
    return;
  }
  std::size_t total = 0;
  for (const auto& c : chains) total += c.size() + 1;
  out.put("# vtk DataFile Version 3.0\ncrest polylines\nASCII\nDATASET POLYDATA\nPOINTS " + std::to_string(nv) + " float\n");
  for (Eigen::Index i = 0; i < nv; ++i) {
    for (int c = 0; c < 3; ++c) {
      if (c) out.put(' ');
      out.putNumber(lines.vertices(c, i));
    }
    out.put('\n');
  }
  out.put("LINES " + std::to_string(chains.size()) + " " + std::to_string(total) + "\n");
  for (const auto& c : chains) {
    out.putNumber(static_cast<int>(c.size()));
    for (int v : c) {
      out.put(' ');
      out.putNumber(v);
    }
    out.put('\n');
  }
  if (!lines.vertex_columns.empty() && nv > 0) {
    out.put("POINT_DATA " + std::to_string(nv) + "\n");
    for (const Column& col : lines.vertex_columns) {
      out.put(std::string("SCALARS ") + col.name + " " + vtkTypeName(col.type) + " 1\nLOOKUP_TABLE default\n");
      for (std::size_t i = 0; i < col.size(); ++i) {
        detail::putColumnValue(out, col, i);
        out.put('\n');
      }
    }
  }
  out.commit();
}

}  // namespace crest
