// readPolylines: the inverse of writePolylines, for round trips and for tools that draw crest
// lines from a file (PLY vertex + edge, OBJ v + l, legacy ASCII VTK POLYDATA).
//
// Own parsers: PCL reads none of these as lines (its PLY reader drops edge elements, its OBJ
// reader drops 'l' records, and VTK goes through VTK itself, kept out of the library).
#include "detail/io_read.h"

#include <algorithm>
#include <limits>

namespace crest {

namespace {

using detail::MappedFile;

[[noreturn]] void fail(const MappedFile& f, const std::string& what) { throw InputError(f.path(), what); }

void checkEdges(const MappedFile& f, const Polylines& p) {
  const std::int64_t nv = p.vertices.cols();
  for (std::size_t k = 0; k < p.edges.size(); ++k)
    for (int v : p.edges[k])
      if (v < 0 || v >= nv)
        fail(f, "edge " + std::to_string(k) + " references vertex " + std::to_string(v) + ", outside 0.." + std::to_string(nv - 1) +
                    " (the file has " + std::to_string(nv) + " vertices)");
}

Eigen::Matrix3Xf toMatrix(const std::vector<float>& xyz) {
  return Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
}

Polylines readPlyLines(const MappedFile& f, const ReadOptions& opts) {
  std::vector<Element> elements;
  const detail::RawSurface raw = detail::readPlyElements(f, opts, elements);
  Polylines out;
  out.vertices = toMatrix(raw.xyz);
  for (Element& e : elements) {
    if (e.name == "vertex") {
      for (Column& c : e.columns)
        if (c.name != "x" && c.name != "y" && c.name != "z") out.vertex_columns.push_back(std::move(c));
    } else if (e.name == "edge") {
      const Column *a = nullptr, *b = nullptr;
      for (const Column& c : e.columns) {
        if (c.name == "vertex1") a = &c;
        if (c.name == "vertex2") b = &c;
      }
      if (!a || !b) fail(f, "the 'edge' element needs 'vertex1' and 'vertex2' properties");
      if (!detail::isIntegerType(a->type) || !detail::isIntegerType(b->type))
        fail(f, "'vertex1' / 'vertex2' must be integer properties");
      out.edges.resize(a->size());
      for (std::size_t k = 0; k < a->size(); ++k) {
        const double u = a->get(k), v = b->get(k);
        auto idx = [](double d) {
          return d < 0 ? -1 : d > std::numeric_limits<int>::max() ? std::numeric_limits<int>::max() : static_cast<int>(d);
        };
        out.edges[k] = {idx(u), idx(v)};
      }
    }
  }
  return out;
}

Polylines readObjLines(const MappedFile& f, const ReadOptions& opts) {
  detail::LineReader lines(f.data(), f.data() + f.size());
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<float> xyz;
  Polylines out;
  std::vector<std::size_t> edge_line;
  while (lines.next(line)) {
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    detail::splitTokens(line, " \t\r", tok);
    if (tok.empty()) continue;
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    for (char ch : tok[0])
      if (static_cast<unsigned char>(ch) < 32 || static_cast<unsigned char>(ch) >= 127)
        fail(f, where + "unexpected bytes " + detail::quote(tok[0]) + " (not a text OBJ file)");
    if (tok[0] == "v") {
      if (tok.size() < 4) fail(f, where + "'v' needs 3 coordinates, has " + std::to_string(tok.size() - 1));
      for (std::size_t c = 1; c <= 3; ++c) {
        float v;
        if (!detail::parseNumber(tok[c], v)) fail(f, where + "unparsable number " + detail::quote(tok[c]));
        xyz.push_back(v);
      }
      if (static_cast<std::int64_t>(xyz.size() / 3) > opts.max_points)
        fail(f, "more than the limit of " + std::to_string(opts.max_points) + " vertices");
    } else if (tok[0] == "l") {
      if (tok.size() < 3) fail(f, where + "a line needs at least 2 vertices, has " + std::to_string(tok.size() - 1));
      const std::int64_t nv_now = static_cast<std::int64_t>(xyz.size() / 3);
      int prev = -1;
      for (std::size_t a = 1; a < tok.size(); ++a) {
        std::int64_t v;
        const std::string_view t = tok[a].substr(0, tok[a].find('/'));  // v/vt form
        if (!detail::parseInt(t, v) || v == 0) fail(f, where + "bad line vertex " + detail::quote(tok[a]));
        v = v < 0 ? nv_now + v : v - 1;  // negative: relative to the vertices so far
        if (v < 0) fail(f, where + "line vertex " + detail::quote(tok[a]) + " points before the first vertex");
        if (v > std::numeric_limits<int>::max()) fail(f, where + "line vertex " + detail::quote(tok[a]) + " is out of range");
        if (prev >= 0) {
          out.edges.push_back({prev, static_cast<int>(v)});
          edge_line.push_back(lines.lineNumber());
        }
        prev = static_cast<int>(v);
      }
    }
  }
  out.vertices = toMatrix(xyz);
  for (std::size_t k = 0; k < out.edges.size(); ++k)
    for (int v : out.edges[k])
      if (v >= out.vertices.cols())
        fail(f, "line " + std::to_string(edge_line[k]) + ": references vertex " + std::to_string(v + 1) + ", the file has " +
                    std::to_string(out.vertices.cols()) + " vertices");
  return out;
}

// Whitespace-separated tokens of a legacy VTK file (sections may wrap anywhere).
class Tokens {
 public:
  explicit Tokens(const MappedFile& f) : f_(f), p_(f.data()), end_(f.data() + f.size()) {}
  bool next(std::string_view& t) {
    while (p_ < end_ && isSpace(*p_)) ++p_;
    if (p_ >= end_) return false;
    const char* s = p_;
    while (p_ < end_ && !isSpace(*p_)) ++p_;
    t = std::string_view(s, static_cast<std::size_t>(p_ - s));
    return true;
  }
  std::string_view need(const char* what) {
    std::string_view t;
    if (!next(t)) fail(f_, std::string("truncated: the file ends before ") + what);
    return t;
  }
  /// A non-negative count; `values_follow`: that many values must follow (checked against the
  /// bytes left before anything is allocated for them).
  std::int64_t count(const char* what, bool values_follow = true) {
    const std::string_view t = need(what);
    std::int64_t v;
    if (!detail::parseInt(t, v)) fail(f_, std::string(what) + " " + detail::quote(t) + " is not an integer");
    if (v < 0) fail(f_, std::string(what) + " is negative (" + std::to_string(v) + ")");
    // Every value takes at least two bytes (a digit and a separator): refuse before allocating.
    if (values_follow && static_cast<std::uint64_t>(v) > left() / 2 + 1)
      fail(f_, "truncated: " + std::string(what) + " " + std::to_string(v) + " but only " + std::to_string(left()) + " bytes follow");
    return v;
  }
  double number(const char* what) {
    const std::string_view t = need(what);
    double v;
    if (!detail::parseNumber(t, v)) fail(f_, std::string("unparsable number ") + detail::quote(t) + " in " + what);
    return v;
  }
  std::uint64_t left() const { return static_cast<std::uint64_t>(end_ - p_); }
  // The rest of the current line (the VTK header lines are line based).
  std::string_view line() {
    const char* s = p_;
    while (p_ < end_ && *p_ != '\n') ++p_;
    std::string_view l(s, static_cast<std::size_t>(p_ - s));
    if (p_ < end_) ++p_;
    return detail::trim(l);
  }

 private:
  static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  const MappedFile& f_;
  const char* p_;
  const char* end_;
};

bool vtkType(std::string_view s, ScalarType& t) {
  static const std::pair<const char*, ScalarType> table[] = {
      {"char", ScalarType::Int8},         {"unsigned_char", ScalarType::UInt8}, {"short", ScalarType::Int16},
      {"unsigned_short", ScalarType::UInt16}, {"int", ScalarType::Int32},   {"unsigned_int", ScalarType::UInt32},
      {"float", ScalarType::Float32},     {"double", ScalarType::Float64}};
  for (const auto& e : table)
    if (s == e.first) {
      t = e.second;
      return true;
    }
  return false;
}

Polylines readVtkLines(const MappedFile& f, const ReadOptions& opts) {
  Tokens in(f);
  const std::string_view magic = in.line();
  if (magic.substr(0, 22) != "# vtk DataFile Version") fail(f, "not a legacy VTK file (no '# vtk DataFile Version' line)");
  in.line();  // title
  const std::string_view enc = in.line();
  if (enc == "BINARY") fail(f, "binary legacy VTK is not supported (ASCII only)");
  if (enc != "ASCII") fail(f, "line 3 must be ASCII or BINARY, found " + detail::quote(enc));
  Polylines out;
  std::string_view t;
  bool have_points = false;
  while (in.next(t)) {
    if (t == "DATASET") {
      const std::string_view kind = in.need("the dataset type");
      if (kind != "POLYDATA") fail(f, "DATASET " + detail::quote(kind) + " is not POLYDATA");
    } else if (t == "POINTS") {
      const std::int64_t n = in.count("POINTS");
      if (n > opts.max_points) fail(f, "POINTS " + std::to_string(n) + " is more than the limit of " + std::to_string(opts.max_points));
      in.need("the POINTS type");
      if (static_cast<std::uint64_t>(3 * n) > in.left() / 2 + 1) fail(f, "truncated: POINTS " + std::to_string(n) + " but only " + std::to_string(in.left()) + " bytes follow");
      out.vertices.resize(3, static_cast<Eigen::Index>(n));
      for (Eigen::Index i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) out.vertices(c, i) = static_cast<float>(in.number("POINTS"));
      have_points = true;
    } else if (t == "LINES") {
      const std::int64_t nl = in.count("LINES");
      const std::int64_t total = in.count("the LINES size");
      std::int64_t seen = 0;
      for (std::int64_t l = 0; l < nl; ++l) {
        const std::int64_t k = in.count("a line's vertex count");
        seen += k + 1;
        if (seen > total) fail(f, "LINES declares " + std::to_string(total) + " values, the lines hold more");
        std::int64_t prev = -1;
        for (std::int64_t j = 0; j < k; ++j) {
          const double v = in.number("LINES");
          if (v != std::floor(v) || v < 0 || v > std::numeric_limits<int>::max())
            fail(f, "line " + std::to_string(l) + " has a bad vertex index " + std::to_string(v));
          if (prev >= 0) out.edges.push_back({static_cast<int>(prev), static_cast<int>(v)});
          prev = static_cast<std::int64_t>(v);
        }
      }
      if (seen != total) fail(f, "LINES declares " + std::to_string(total) + " values, the lines hold " + std::to_string(seen));
    } else if (t == "POINT_DATA") {
      const std::int64_t n = in.count("POINT_DATA", false);
      if (!have_points || n != out.vertices.cols())
        fail(f, "POINT_DATA " + std::to_string(n) + " does not match POINTS " + std::to_string(out.vertices.cols()));
    } else if (t == "SCALARS") {
      Column c;
      c.name = std::string(in.need("the SCALARS name"));
      const std::string_view type = in.need("the SCALARS type");
      if (!vtkType(type, c.type)) fail(f, "SCALARS " + c.name + ": unknown type " + detail::quote(type));
      std::string_view next = in.need("LOOKUP_TABLE");
      if (next != "LOOKUP_TABLE") {
        std::int64_t comps;
        if (!detail::parseInt(next, comps) || comps != 1) fail(f, "SCALARS " + c.name + ": only 1 component is supported");
        next = in.need("LOOKUP_TABLE");
      }
      if (next != "LOOKUP_TABLE") fail(f, "SCALARS " + c.name + ": expected LOOKUP_TABLE, found " + detail::quote(next));
      in.need("the lookup table name");
      const Eigen::Index n = out.vertices.cols();
      c.bytes.reserve(static_cast<std::size_t>(n) * scalarSize(c.type));
      for (Eigen::Index i = 0; i < n; ++i) detail::appendScalar(c, in.number(c.name.c_str()));
      out.vertex_columns.push_back(std::move(c));
    } else {
      fail(f, "unexpected " + detail::quote(t) + " (a POLYDATA file of lines has POINTS, LINES and POINT_DATA)");
    }
  }
  if (!have_points) fail(f, "no POINTS section");
  return out;
}

}  // namespace

Polylines readPolylines(const std::string& path, const ReadOptions& opts) {
  const MappedFile f(path);
  const std::string ext = detail::lowerExtension(path);
  const std::string_view v = f.view();
  Polylines out;
  const bool ply_magic = v.substr(0, 4) == "ply\n" || v.substr(0, 5) == "ply\r\n";
  const bool vtk_magic = v.substr(0, 5) == "# vtk";
  if (ply_magic || (ext == ".ply" && !vtk_magic)) {
    out = readPlyLines(f, opts);
  } else if (vtk_magic || ext == ".vtk") {
    out = readVtkLines(f, opts);
  } else if (ext == ".obj") {
    out = readObjLines(f, opts);
  } else {
    throw InputError(path, "unknown polyline format" + (ext.empty() ? std::string(" (no extension)") : " (extension '" + ext + "')") +
                               "; expected .ply .obj .vtk");
  }
  checkEdges(f, out);
  for (const Column& c : out.vertex_columns)
    if (static_cast<Eigen::Index>(c.size()) != out.vertices.cols())
      throw InputError(path, "vertex column '" + c.name + "' has " + std::to_string(c.size()) + " values for " +
                                 std::to_string(out.vertices.cols()) + " vertices");
  return out;
}

}  // namespace crest
