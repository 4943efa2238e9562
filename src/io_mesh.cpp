// Triangle-soup readers: OFF (and NOFF / COFF / CNOFF / STOFF), OBJ (v, vn, f in every index
// form, negative indices, polygons) and STL (ascii and binary).
//
// PCL 1.13 has no OFF reader; its OBJReader accepts face indices past the vertex list, and STL
// goes through VTK (a dependency we keep out of the library), so all three are our own.
#include "detail/io_read.h"

#include <algorithm>
#include <limits>

namespace crest {
namespace detail {
namespace {

// Next non-empty line with '#' comments removed.
bool nextContent(LineReader& lines, std::string_view& line) {
  while (lines.next(line)) {
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    line = trim(line);
    if (!line.empty()) return true;
  }
  return false;
}

}  // namespace

RawSurface readOff(const MappedFile& f, const ReadOptions& opts) {
  auto fail = [&](const std::string& what) { throw InputError(f.path(), what); };
  const char* end = f.data() + f.size();
  LineReader lines(f.data(), end);
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!nextContent(lines, line)) fail("contains no points");
  splitTokens(line, " \t", tok);
  const std::string_view kw = tok[0];
  if (kw.size() < 3 || kw.substr(kw.size() - 3) != "OFF") fail("not an OFF file (no OFF keyword on the first line)");
  const std::string_view prefix = kw.substr(0, kw.size() - 3);
  if (prefix.find('4') != std::string_view::npos || prefix.find('n') != std::string_view::npos)
    fail("4-D and n-D OFF files are not supported");
  const bool has_normals = prefix.find('N') != std::string_view::npos;
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (!counts.empty() && counts[0] == "BINARY") fail("binary OFF is not supported");
  std::vector<std::string_view> ctok;
  if (counts.empty()) {
    if (!nextContent(lines, line)) fail("truncated: no vertex / face count line");
    splitTokens(line, " \t", ctok);
    counts = ctok;
  }
  std::int64_t nv = 0, nf = 0;
  if (counts.size() < 2 || !parseInt(counts[0], nv) || !parseInt(counts[1], nf))
    fail("line " + std::to_string(lines.lineNumber()) + ": expected 'vertices faces edges' counts, found " + quote(line));
  if (nv < 0 || nf < 0) fail("negative vertex or face count (" + std::to_string(nv) + ", " + std::to_string(nf) + ")");
  if (nv > opts.max_points || nf > 4 * opts.max_points) fail("the header claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) + " faces, more than the limit");
  const std::uint64_t left = static_cast<std::uint64_t>(end - lines.position());
  if (static_cast<std::uint64_t>(nv) + static_cast<std::uint64_t>(nf) > left / 6 + 1)
    fail("truncated: the header declares " + std::to_string(nv) + " vertices and " + std::to_string(nf) + " faces but only " +
         std::to_string(left) + " bytes follow");
  RawSurface out;
  out.xyz.resize(3 * static_cast<std::size_t>(nv));
  if (has_normals) out.normals.resize(3 * static_cast<std::size_t>(nv));
  const std::size_t need = has_normals ? 6 : 3;
  for (std::int64_t i = 0; i < nv; ++i) {
    if (!nextContent(lines, line))
      fail("truncated: the header declares " + std::to_string(nv) + " vertices, the file ends after " + std::to_string(i));
    splitTokens(line, " \t", tok);
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    if (tok.size() < need) fail(where + "too few values for a vertex (" + std::to_string(tok.size()) + ", need " + std::to_string(need) + ")");
    for (std::size_t c = 0; c < need; ++c) {
      float& dst = c < 3 ? out.xyz[3 * static_cast<std::size_t>(i) + c] : out.normals[3 * static_cast<std::size_t>(i) + c - 3];
      if (!parseNumber(tok[c], dst)) fail(where + "unparsable number " + quote(tok[c]));
    }
  }
  std::vector<int> poly;
  for (std::int64_t j = 0; j < nf; ++j) {
    if (!nextContent(lines, line))
      fail("truncated: the header declares " + std::to_string(nf) + " faces, the file ends after " + std::to_string(j));
    splitTokens(line, " \t", tok);
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    std::int64_t k;
    if (!parseInt(tok[0], k) || k < 0) fail(where + "bad face vertex count " + quote(tok[0]));
    if (static_cast<std::uint64_t>(k) > tok.size() - 1)
      fail(where + "the face declares " + std::to_string(k) + " vertices, the line has " + std::to_string(tok.size() - 1));
    poly.clear();
    for (std::int64_t a = 1; a <= k; ++a) {
      std::int64_t v;
      if (!parseInt(tok[static_cast<std::size_t>(a)], v)) fail(where + "unparsable vertex index " + quote(tok[static_cast<std::size_t>(a)]));
      if (v < 0 || v >= nv)
        fail(where + "face " + std::to_string(j) + " references vertex " + std::to_string(v) + ", outside 0.." + std::to_string(nv - 1));
      poly.push_back(static_cast<int>(v));
    }
    addFan(out.triangles, poly.data(), poly.size());  // trailing colour values are ignored
  }
  return out;
}

RawSurface readObj(const MappedFile& f, const ReadOptions& opts) {
  auto fail = [&](const std::string& what) { throw InputError(f.path(), what); };
  LineReader lines(f.data(), f.data() + f.size());
  std::string_view line;
  std::string joined;
  std::vector<std::string_view> tok;
  RawSurface out;
  std::vector<float> vn;
  std::vector<std::int64_t> corner_v, corner_n;  // flattened polygon corners, resolved, 0-based
  std::vector<std::size_t> poly_start;
  std::vector<std::size_t> poly_line;
  bool any_corner_normal = false;
  while (lines.next(line)) {
    while (!line.empty() && line.back() == '\\') {  // line continuation
      joined.assign(line.substr(0, line.size() - 1));
      std::string_view more;
      if (!lines.next(more)) break;
      joined.append(more);
      line = joined;
    }
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    splitTokens(line, " \t\r", tok);
    if (tok.empty()) continue;
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    const std::string_view kw = tok[0];
    // Unknown keywords are skipped (OBJ has dozens we do not use), so binary bytes would
    // otherwise pass silently and end as "contains no points".
    for (char ch : kw)
      if (static_cast<unsigned char>(ch) < 32 || static_cast<unsigned char>(ch) >= 127)
        fail(where + "unexpected bytes " + quote(kw) + " (not a text OBJ file)");
    if (kw == "v" || kw == "vn") {
      if (tok.size() < 4) fail(where + "'" + std::string(kw) + "' needs 3 coordinates, has " + std::to_string(tok.size() - 1));
      float v[3];
      for (int c = 0; c < 3; ++c)
        if (!parseNumber(tok[static_cast<std::size_t>(c) + 1], v[c])) fail(where + "unparsable number " + quote(tok[static_cast<std::size_t>(c) + 1]));
      auto& dst = kw == "v" ? out.xyz : vn;
      dst.insert(dst.end(), v, v + 3);
      if (static_cast<std::int64_t>(dst.size() / 3) > opts.max_points)
        fail("more than the limit of " + std::to_string(opts.max_points) + " vertices");
    } else if (kw == "f" || kw == "fo") {
      if (tok.size() < 4) fail(where + "a face needs at least 3 vertices, has " + std::to_string(tok.size() - 1));
      poly_start.push_back(corner_v.size());
      poly_line.push_back(lines.lineNumber());
      const std::int64_t nv_now = static_cast<std::int64_t>(out.xyz.size() / 3);
      const std::int64_t nn_now = static_cast<std::int64_t>(vn.size() / 3);
      for (std::size_t a = 1; a < tok.size(); ++a) {
        // v, v/vt, v//vn, v/vt/vn
        const std::string_view t = tok[a];
        const auto s1 = t.find('/');
        std::int64_t vi, ni = 0;
        if (!parseInt(t.substr(0, s1), vi) || vi == 0) fail(where + "bad face vertex " + quote(t));
        if (s1 != std::string_view::npos) {
          const auto s2 = t.find('/', s1 + 1);
          if (s2 != std::string_view::npos && s2 + 1 < t.size()) {
            if (!parseInt(t.substr(s2 + 1), ni) || ni == 0) fail(where + "bad normal index in " + quote(t));
          }
        }
        // Negative indices count back from the last vertex defined so far.
        vi = vi < 0 ? nv_now + vi : vi - 1;
        if (vi < 0) fail(where + "face vertex " + quote(t) + " points before the first vertex");
        if (ni != 0) {
          ni = ni < 0 ? nn_now + ni : ni - 1;
          if (ni < 0) fail(where + "face normal " + quote(t) + " points before the first normal");
          any_corner_normal = true;
        } else {
          ni = -1;
        }
        corner_v.push_back(vi);
        corner_n.push_back(ni);
      }
    }
    // vt, vp, l, p, o, g, s, usemtl, mtllib and the rest carry nothing we use.
    if (corner_v.size() > static_cast<std::size_t>(8 * opts.max_points)) fail("more face corners than the limit");
  }
  const std::int64_t nv = static_cast<std::int64_t>(out.xyz.size() / 3);
  const std::int64_t nn = static_cast<std::int64_t>(vn.size() / 3);
  poly_start.push_back(corner_v.size());
  std::vector<int> poly;
  for (std::size_t p = 0; p + 1 < poly_start.size(); ++p) {
    poly.clear();
    for (std::size_t c = poly_start[p]; c < poly_start[p + 1]; ++c) {
      if (corner_v[c] >= nv)
        fail("line " + std::to_string(poly_line[p]) + ": face references vertex " + std::to_string(corner_v[c] + 1) + ", the file has " +
             std::to_string(nv) + " vertices");
      if (corner_n[c] >= nn)
        fail("line " + std::to_string(poly_line[p]) + ": face references normal " + std::to_string(corner_n[c] + 1) + ", the file has " +
             std::to_string(nn) + " normals");
      poly.push_back(static_cast<int>(corner_v[c]));
    }
    addFan(out.triangles, poly.data(), poly.size());
  }
  if (any_corner_normal) {
    // OBJ normals belong to face corners; a vertex takes the normal of its first corner.
    out.normals.assign(out.xyz.size(), std::numeric_limits<float>::quiet_NaN());
    std::vector<std::uint8_t> set(static_cast<std::size_t>(nv), 0);
    for (std::size_t c = 0; c < corner_v.size(); ++c) {
      const std::size_t v = static_cast<std::size_t>(corner_v[c]);
      if (corner_n[c] < 0 || set[v]) continue;
      set[v] = 1;
      for (int k = 0; k < 3; ++k) out.normals[3 * v + static_cast<std::size_t>(k)] = vn[3 * static_cast<std::size_t>(corner_n[c]) + static_cast<std::size_t>(k)];
    }
  } else if (nn == nv) {
    out.normals = std::move(vn);  // point clouds written as v / vn pairs
  }
  return out;
}

namespace {

RawSurface readBinaryStl(const MappedFile& f, const ReadOptions& opts) {
  std::uint32_t n;
  std::memcpy(&n, f.data() + 80, 4);
  if (3 * static_cast<std::int64_t>(n) > opts.max_points)
    throw InputError(f.path(), "binary STL with " + std::to_string(n) + " triangles, more than the limit of " + std::to_string(opts.max_points) + " points");
  RawSurface out;
  out.xyz.resize(9 * static_cast<std::size_t>(n));
  out.triangles.resize(n);
  const char* p = f.data() + 84;
  for (std::uint32_t t = 0; t < n; ++t, p += 50) {
    std::memcpy(&out.xyz[9 * static_cast<std::size_t>(t)], p + 12, 36);  // skip the facet normal
    const int b = static_cast<int>(3 * t);
    out.triangles[t] = {b, b + 1, b + 2};
  }
  return out;
}

RawSurface readAsciiStl(const MappedFile& f, const ReadOptions& opts) {
  auto fail = [&](const std::string& what) { throw InputError(f.path(), what); };
  LineReader lines(f.data(), f.data() + f.size());
  std::string_view line;
  std::vector<std::string_view> tok;
  RawSurface out;
  bool in_facet = false;
  std::vector<int> poly;
  while (lines.next(line)) {
    splitTokens(line, " \t\r", tok);
    if (tok.empty()) continue;
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    const std::string_view kw = tok[0];
    if (kw == "solid" || kw == "endsolid" || kw == "outer" || kw == "endloop") continue;
    if (kw == "facet") {
      if (in_facet) fail(where + "'facet' inside a facet");
      in_facet = true;
      poly.clear();
    } else if (kw == "vertex") {
      if (!in_facet) fail(where + "'vertex' outside a facet");
      if (tok.size() < 4) fail(where + "a vertex needs 3 coordinates, has " + std::to_string(tok.size() - 1));
      float v[3];
      for (int c = 0; c < 3; ++c)
        if (!parseNumber(tok[static_cast<std::size_t>(c) + 1], v[c])) fail(where + "unparsable number " + quote(tok[static_cast<std::size_t>(c) + 1]));
      poly.push_back(static_cast<int>(out.xyz.size() / 3));
      out.xyz.insert(out.xyz.end(), v, v + 3);
      if (static_cast<std::int64_t>(out.xyz.size() / 3) > opts.max_points) fail("more than the limit of " + std::to_string(opts.max_points) + " points");
    } else if (kw == "endfacet") {
      if (!in_facet) fail(where + "'endfacet' without 'facet'");
      if (poly.size() < 3) fail(where + "a facet with " + std::to_string(poly.size()) + " vertices");
      addFan(out.triangles, poly.data(), poly.size());
      in_facet = false;
    } else {
      fail(where + "unexpected " + quote(kw) + " in an ascii STL");
    }
  }
  if (in_facet) fail("truncated: the file ends inside a facet");
  return out;
}

}  // namespace

RawSurface readStl(const MappedFile& f, const ReadOptions& opts) {
  if (looksLikeBinaryStl(f)) return readBinaryStl(f, opts);
  const std::string_view head = f.view().substr(0, 1024);
  const bool ascii = trim(head).substr(0, 5) == "solid" &&
                     (head.find("facet") != std::string_view::npos || head.find("endsolid") != std::string_view::npos);
  if (ascii) return readAsciiStl(f, opts);
  if (f.size() < 84) throw InputError(f.path(), "too short for a binary STL (" + std::to_string(f.size()) + " bytes, the header alone is 84)");
  std::uint32_t n;
  std::memcpy(&n, f.data() + 80, 4);
  throw InputError(f.path(), "truncated or not an STL: the binary header declares " + std::to_string(n) + " triangles (" +
                                 std::to_string(84 + 50 * static_cast<std::uint64_t>(n)) + " bytes) but the file has " +
                                 std::to_string(f.size()) + " bytes");
}

}  // namespace detail
}  // namespace crest
