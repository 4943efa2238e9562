// PLY reader (ascii, binary little / big endian) and writer.
//
// Own parser instead of pcl::PLYReader: PCL 1.13 aborts on absurd or negative element counts,
// silently accepts unparsable ascii numbers and face indices past the vertex list, and has no
// edge elements for the writer side.
#include "detail/atomic_file.h"
#include "detail/io_read.h"

#include <algorithm>
#include <limits>

namespace crest {
namespace detail {
namespace {

enum class Encoding { Ascii, Little, Big };

struct Prop {
  std::string name;
  bool is_list = false;
  ScalarType count_type = ScalarType::UInt8;
  ScalarType type = ScalarType::Float32;
};

struct Elem {
  std::string name;
  std::int64_t count = 0;
  std::vector<Prop> props;
};

bool plyType(std::string_view s, ScalarType& t) {
  static const std::pair<const char*, ScalarType> table[] = {
      {"char", ScalarType::Int8},     {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
      {"uint8", ScalarType::UInt8},   {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
      {"ushort", ScalarType::UInt16}, {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
      {"int32", ScalarType::Int32},   {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
      {"float", ScalarType::Float32}, {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
      {"float64", ScalarType::Float64}};
  for (const auto& e : table)
    if (s == e.first) {
      t = e.second;
      return true;
    }
  return false;
}

int findProp(const Elem& e, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (std::size_t k = 0; k < e.props.size(); ++k)
      if (!e.props[k].is_list && e.props[k].name == n) return static_cast<int>(k);
  return -1;
}

int findList(const Elem& e, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (std::size_t k = 0; k < e.props.size(); ++k)
      if (e.props[k].is_list && e.props[k].name == n) return static_cast<int>(k);
  return -1;
}

// Where the values of one element go while its rows are parsed.
struct Sink {
  int xyz[3] = {-1, -1, -1};
  int nrm[3] = {-1, -1, -1};
  int faces = -1;  // index of the vertex-index list property
  bool is_vertex = false, is_face = false;
};

class PlyParser {
 public:
  PlyParser(const MappedFile& f, const ReadOptions& opts, bool collect = false)
      : f_(f), opts_(opts), collect_(collect) {}

  /// After parse() with collect: every element with its scalar properties as columns.
  std::vector<Element>& collected() { return collected_; }

  RawSurface parse() {
    parseHeader();
    const Elem* vertex = nullptr;
    for (const Elem& e : elems_)
      if (e.name == "vertex") vertex = &e;
    if (!vertex) fail("no 'vertex' element in the header");
    nverts_ = vertex->count;
    std::vector<Sink> sinks(elems_.size());
    for (std::size_t k = 0; k < elems_.size(); ++k) {
      const Elem& e = elems_[k];
      Sink& s = sinks[k];
      if (&e == vertex) {
        s.is_vertex = true;
        s.xyz[0] = findProp(e, {"x"});
        s.xyz[1] = findProp(e, {"y"});
        s.xyz[2] = findProp(e, {"z"});
        for (int c = 0; c < 3; ++c)
          if (s.xyz[c] < 0) fail(std::string("the vertex element has no '") + "xyz"[c] + "' property");
        s.nrm[0] = findProp(e, {"nx", "normal_x"});
        s.nrm[1] = findProp(e, {"ny", "normal_y"});
        s.nrm[2] = findProp(e, {"nz", "normal_z"});
        if (s.nrm[0] < 0 || s.nrm[1] < 0 || s.nrm[2] < 0) s.nrm[0] = s.nrm[1] = s.nrm[2] = -1;
      } else if (e.name == "face") {
        s.faces = findList(e, {"vertex_indices", "vertex_index"});
        s.is_face = s.faces >= 0;
      }
    }
    const bool has_normals = sinks[static_cast<std::size_t>(vertex - elems_.data())].nrm[0] >= 0;
    if (collect_) {
      collected_.resize(elems_.size());
      for (std::size_t k = 0; k < elems_.size(); ++k) {
        collected_[k].name = elems_[k].name;
        for (const Prop& pr : elems_[k].props) {
          if (pr.is_list) continue;  // lists (faces) come back as triangles, not columns
          Column c;
          c.name = pr.name;
          c.type = pr.type;
          collected_[k].columns.push_back(std::move(c));
        }
      }
    }
    const char* p = data_;
    const char* end = f_.data() + f_.size();
    for (std::size_t k = 0; k < elems_.size(); ++k) {
      current_ = collect_ ? &collected_[k] : nullptr;
      if (enc_ == Encoding::Ascii) p = parseAscii(elems_[k], sinks[k], p, end, has_normals);
      else p = parseBinary(elems_[k], sinks[k], p, end, has_normals);
    }
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw InputError(f_.path(), what); }

  void parseHeader() {
    const char* end = f_.data() + f_.size();
    LineReader lines(f_.data(), end);
    std::string_view line;
    std::vector<std::string_view> tok;
    lines.next(line);  // "ply", checked by the caller's magic test
    if (trim(line) != "ply") fail("not a PLY file (it does not start with 'ply')");
    bool have_format = false;
    while (true) {
      if (!lines.next(line)) fail("the header has no 'end_header' line");
      splitTokens(line, " \t\r", tok);
      const std::size_t ln = lines.lineNumber();
      if (tok.empty()) continue;
      const std::string_view kw = tok[0];
      if (kw == "end_header") break;
      if (kw == "comment" || kw == "obj_info") continue;
      if (kw == "format") {
        if (tok.size() < 2) fail("header line " + std::to_string(ln) + ": 'format' without an encoding");
        if (tok[1] == "ascii") enc_ = Encoding::Ascii;
        else if (tok[1] == "binary_little_endian") enc_ = Encoding::Little;
        else if (tok[1] == "binary_big_endian") enc_ = Encoding::Big;
        else fail("header line " + std::to_string(ln) + ": unknown PLY encoding " + quote(tok[1]));
        have_format = true;
      } else if (kw == "element") {
        std::int64_t count = 0;
        if (tok.size() < 3) fail("header line " + std::to_string(ln) + ": 'element' needs a name and a count");
        if (!parseInt(tok[2], count)) fail("header line " + std::to_string(ln) + ": element count " + quote(tok[2]) + " is not an integer");
        if (count < 0) fail("element '" + std::string(tok[1]) + "' has a negative count (" + std::to_string(count) + ")");
        const std::int64_t limit = tok[1] == "vertex" ? opts_.max_points : 4 * opts_.max_points;
        if (count > limit)
          fail("element '" + std::string(tok[1]) + "' claims " + std::to_string(count) + " items, more than the limit of " + std::to_string(limit));
        elems_.push_back(Elem{std::string(tok[1]), count, {}});
      } else if (kw == "property") {
        if (elems_.empty()) fail("header line " + std::to_string(ln) + ": 'property' before any 'element'");
        Prop pr;
        if (tok.size() >= 5 && tok[1] == "list") {
          pr.is_list = true;
          if (!plyType(tok[2], pr.count_type) || !plyType(tok[3], pr.type))
            fail("header line " + std::to_string(ln) + ": unknown property type in " + quote(line));
          if (!isIntegerType(pr.count_type)) fail("header line " + std::to_string(ln) + ": list count type must be an integer");
          pr.name = std::string(tok[4]);
        } else if (tok.size() >= 3 && tok[1] != "list") {
          if (!plyType(tok[1], pr.type)) fail("header line " + std::to_string(ln) + ": unknown property type " + quote(tok[1]));
          pr.name = std::string(tok[2]);
        } else {
          fail("header line " + std::to_string(ln) + ": malformed property " + quote(line));
        }
        elems_.back().props.push_back(pr);
      } else {
        if (f_.view().find("end_header") == std::string_view::npos) fail("the header has no 'end_header' line");
        fail("header line " + std::to_string(ln) + ": unexpected " + quote(kw));
      }
    }
    if (!have_format) fail("the header has no 'format' line");
    data_ = lines.position();
  }

  void storeVertex(const Sink& s, std::size_t i, const double* vals, bool has_normals) {
    for (int c = 0; c < 3; ++c) out_.xyz[3 * i + c] = static_cast<float>(vals[s.xyz[c]]);
    if (has_normals)
      for (int c = 0; c < 3; ++c) out_.normals[3 * i + c] = static_cast<float>(vals[s.nrm[c]]);
  }

  // Appends one row of scalar properties to the collected columns, each in its own type (the
  // double holds every value of every PLY type exactly).
  void storeColumns(const Elem& e, const double* vals) {
    std::size_t c = 0;
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      if (e.props[k].is_list) continue;
      appendScalar(current_->columns[c++], vals[k]);
    }
  }

  void storeFace(std::int64_t row, const std::vector<std::int64_t>& idx) {
    face_.clear();
    for (std::int64_t v : idx) {
      if (v < 0 || v >= nverts_)
        fail("face " + std::to_string(row) + " references vertex " + std::to_string(v) + ", outside 0.." +
             std::to_string(nverts_ - 1) + " (the file has " + std::to_string(nverts_) + " vertices)");
      face_.push_back(static_cast<int>(v));
    }
    addFan(out_.triangles, face_.data(), face_.size());
  }

  void prepare(const Elem& e, const Sink& s, bool has_normals) {
    if (s.is_vertex) {
      out_.xyz.assign(3 * static_cast<std::size_t>(e.count), 0.0f);
      if (has_normals) out_.normals.assign(3 * static_cast<std::size_t>(e.count), 0.0f);
    }
  }

  const char* parseBinary(const Elem& e, const Sink& s, const char* p, const char* end, bool has_normals) {
    if (e.count == 0 || e.props.empty()) return p;
    const bool swap = enc_ == Encoding::Big;
    // The smallest row this element can have; checked against what is left before anything
    // is allocated, so a header claiming 10^12 vertices is refused here.
    std::uint64_t min_row = 0;
    bool fixed = true;
    for (const Prop& pr : e.props) {
      min_row += scalarSize(pr.is_list ? pr.count_type : pr.type);
      fixed = fixed && !pr.is_list;
    }
    const std::uint64_t left = static_cast<std::uint64_t>(end - p);
    if (static_cast<std::uint64_t>(e.count) > left / min_row)
      fail("truncated: the header declares " + std::to_string(e.count) + " '" + e.name + "' items (at least " +
           std::to_string(static_cast<std::uint64_t>(e.count) * min_row) + " bytes) but only " + std::to_string(left) +
           " bytes are left");
    if (fixed && !s.is_vertex && !current_) return p + static_cast<std::uint64_t>(e.count) * min_row;  // skipped element
    prepare(e, s, has_normals);
    std::vector<double> vals(e.props.size(), 0.0);
    std::vector<std::int64_t> idx;
    for (std::int64_t r = 0; r < e.count; ++r) {
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Prop& pr = e.props[k];
        if (!pr.is_list) {
          const std::size_t sz = scalarSize(pr.type);
          if (static_cast<std::size_t>(end - p) < sz) truncated(e, r);
          vals[k] = loadScalar(reinterpret_cast<const unsigned char*>(p), pr.type, swap);
          p += sz;
          continue;
        }
        const std::size_t csz = scalarSize(pr.count_type);
        if (static_cast<std::size_t>(end - p) < csz) truncated(e, r);
        const double cnt = loadScalar(reinterpret_cast<const unsigned char*>(p), pr.count_type, swap);
        p += csz;
        if (cnt < 0) fail("'" + e.name + "' item " + std::to_string(r) + " has a list of negative length");
        const std::size_t vsz = scalarSize(pr.type);
        const std::uint64_t bytes = static_cast<std::uint64_t>(cnt) * vsz;
        if (static_cast<std::uint64_t>(end - p) < bytes) truncated(e, r);
        if (s.is_face && static_cast<int>(k) == s.faces) {
          idx.resize(static_cast<std::size_t>(cnt));
          for (std::size_t j = 0; j < idx.size(); ++j) {
            const double v = loadScalar(reinterpret_cast<const unsigned char*>(p + j * vsz), pr.type, swap);
            if (v != std::floor(v) || !std::isfinite(v)) fail("face " + std::to_string(r) + " has a non-integer vertex index");
            idx[j] = static_cast<std::int64_t>(v);
          }
          storeFace(r, idx);
        }
        p += bytes;
      }
      if (s.is_vertex) storeVertex(s, static_cast<std::size_t>(r), vals.data(), has_normals);
      if (current_) storeColumns(e, vals.data());
    }
    return p;
  }

  [[noreturn]] void truncated(const Elem& e, std::int64_t row) const {
    fail("truncated: the data ends inside '" + e.name + "' item " + std::to_string(row) + " of " + std::to_string(e.count));
  }

  const char* parseAscii(const Elem& e, const Sink& s, const char* p, const char* end, bool has_normals) {
    if (e.count == 0) return p;
    const std::uint64_t left = static_cast<std::uint64_t>(end - p);
    // Each row needs at least one character and one separator per property.
    const std::uint64_t min_row = 2 * std::max<std::uint64_t>(1, e.props.size());
    if (static_cast<std::uint64_t>(e.count) > left / min_row + 1)
      fail("the header declares " + std::to_string(e.count) + " '" + e.name + "' rows but only " + std::to_string(left) +
           " bytes of data follow");
    prepare(e, s, has_normals);
    const std::size_t first_line = static_cast<std::size_t>(std::count(f_.data(), p, '\n')) + 1;
    LineReader lines(p, end, first_line);
    std::string_view line;
    std::vector<std::string_view> tok;
    std::vector<double> vals(e.props.size(), 0.0);
    std::vector<std::int64_t> idx;
    for (std::int64_t r = 0; r < e.count; ++r) {
      do {
        if (!lines.next(line))
          fail("truncated: the header declares " + std::to_string(e.count) + " '" + e.name + "' rows, the file ends after " +
               std::to_string(r));
        splitTokens(line, " \t\r", tok);
      } while (tok.empty());
      const std::string where = "line " + std::to_string(lines.lineNumber()) + " ('" + e.name + "' " + std::to_string(r) + "): ";
      std::size_t t = 0;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Prop& pr = e.props[k];
        if (t >= tok.size()) fail(where + "too few values (" + std::to_string(tok.size()) + ")");
        if (!pr.is_list) {
          if (!parseNumber(tok[t], vals[k])) fail(where + "unparsable number " + quote(tok[t]));
          ++t;
          continue;
        }
        std::int64_t cnt;
        if (!parseInt(tok[t], cnt)) fail(where + "unparsable list length " + quote(tok[t]));
        if (cnt < 0) fail(where + "negative list length " + std::to_string(cnt));
        ++t;
        if (static_cast<std::uint64_t>(cnt) > tok.size() - t)
          fail(where + "the list declares " + std::to_string(cnt) + " values, the line has " + std::to_string(tok.size() - t));
        const bool is_faces = s.is_face && static_cast<int>(k) == s.faces;
        if (is_faces) idx.resize(static_cast<std::size_t>(cnt));
        for (std::int64_t j = 0; j < cnt; ++j, ++t) {
          double v;
          if (!parseNumber(tok[t], v)) fail(where + "unparsable number " + quote(tok[t]));
          if (is_faces) {
            if (v != std::floor(v) || !std::isfinite(v)) fail(where + "non-integer vertex index " + quote(tok[t]));
            idx[static_cast<std::size_t>(j)] = static_cast<std::int64_t>(v);
          }
        }
        if (is_faces) storeFace(r, idx);
      }
      if (t != tok.size())
        fail(where + "too many values (" + std::to_string(tok.size()) + ", the header declares " + std::to_string(t) + ")");
      if (s.is_vertex) storeVertex(s, static_cast<std::size_t>(r), vals.data(), has_normals);
      if (current_) storeColumns(e, vals.data());
    }
    return lines.position();
  }

  const MappedFile& f_;
  const ReadOptions& opts_;
  Encoding enc_ = Encoding::Ascii;
  std::vector<Elem> elems_;
  const char* data_ = nullptr;
  std::int64_t nverts_ = 0;
  std::vector<int> face_;
  RawSurface out_;
  bool collect_ = false;
  std::vector<Element> collected_;
  Element* current_ = nullptr;
};

}  // namespace

RawSurface readPly(const MappedFile& f, const ReadOptions& opts) { return PlyParser(f, opts).parse(); }

RawSurface readPlyElements(const MappedFile& f, const ReadOptions& opts, std::vector<Element>& elements) {
  PlyParser parser(f, opts, true);
  RawSurface raw = parser.parse();
  elements = std::move(parser.collected());
  return raw;
}

void appendScalar(Column& c, double v) {
  const std::size_t n = c.bytes.size();
  c.bytes.resize(n + scalarSize(c.type));
  unsigned char* p = c.bytes.data() + n;
  auto put = [p](auto x) { std::memcpy(p, &x, sizeof x); };
  // Integers: clamped to the type's range (an ascii "300" in a uchar column), NaN as 0, so the
  // conversion is always defined.
  auto clamped = [v](auto lo_hi) {
    using T = decltype(lo_hi);
    if (!(v == v)) return T(0);
    if (v <= static_cast<double>(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
    if (v >= static_cast<double>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
    return static_cast<T>(v);
  };
  switch (c.type) {
    case ScalarType::Int8: put(clamped(std::int8_t())); break;
    case ScalarType::UInt8: put(clamped(std::uint8_t())); break;
    case ScalarType::Int16: put(clamped(std::int16_t())); break;
    case ScalarType::UInt16: put(clamped(std::uint16_t())); break;
    case ScalarType::Int32: put(clamped(std::int32_t())); break;
    case ScalarType::UInt32: put(clamped(std::uint32_t())); break;
    case ScalarType::Float32: put(static_cast<float>(v)); break;
    case ScalarType::Float64: put(v); break;
  }
}

// ---- writing ------------------------------------------------------------------------------

namespace {

void checkName(const std::string& path, const std::string& what, const std::string& name) {
  if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos)
    throw OutputError(path, what + " name " + quote(name) + " is empty or contains whitespace");
}

void putBinary(AtomicFile& out, const Column& c, std::size_t i, bool swap) {
  const std::size_t n = scalarSize(c.type);
  if (!swap) {
    out.write(c.raw(i), n);
    return;
  }
  unsigned char b[8];
  const unsigned char* s = c.raw(i);
  for (std::size_t k = 0; k < n; ++k) b[k] = s[n - 1 - k];
  out.write(b, n);
}

}  // namespace

void writePlyElements(const std::string& path, const std::vector<Element>& elements, PlyEncoding enc,
                      const std::vector<std::array<int, 3>>* faces, const std::vector<std::string>& inputs) {
  for (const Element& e : elements) {
    checkName(path, "element", e.name);
    for (const Column& c : e.columns) {
      checkName(path, "property", c.name);
      if (c.size() != e.size())
        throw OutputError(path, "column '" + c.name + "' of element '" + e.name + "' has " + std::to_string(c.size()) +
                                    " values, expected " + std::to_string(e.size()));
    }
  }
  AtomicFile out(path, inputs);
  out.put("ply\nformat ");
  out.put(enc == PlyEncoding::Ascii ? "ascii" : enc == PlyEncoding::BinaryBigEndian ? "binary_big_endian" : "binary_little_endian");
  out.put(" 1.0\ncomment written by crest\n");
  for (const Element& e : elements) {
    out.put("element " + e.name + " " + std::to_string(e.size()) + "\n");
    for (const Column& c : e.columns) out.put(std::string("property ") + plyTypeName(c.type) + " " + c.name + "\n");
  }
  if (faces) out.put("element face " + std::to_string(faces->size()) + "\nproperty list uchar int vertex_indices\n");
  out.put("end_header\n");
  const bool swap = enc == PlyEncoding::BinaryBigEndian;
  for (const Element& e : elements) {
    const std::size_t n = e.size();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t k = 0; k < e.columns.size(); ++k) {
        if (enc == PlyEncoding::Ascii) {
          if (k) out.put(' ');
          putColumnValue(out, e.columns[k], i);
        } else {
          putBinary(out, e.columns[k], i, swap);
        }
      }
      if (enc == PlyEncoding::Ascii) out.put('\n');
    }
  }
  if (faces) {
    for (const auto& t : *faces) {
      if (enc == PlyEncoding::Ascii) {
        out.put("3 ");
        out.putNumber(t[0]);
        out.put(' ');
        out.putNumber(t[1]);
        out.put(' ');
        out.putNumber(t[2]);
        out.put('\n');
        continue;
      }
      out.put(static_cast<char>(3));
      for (int v : t) {
        unsigned char b[4];
        std::memcpy(b, &v, 4);
        if (swap) std::reverse(b, b + 4);
        out.write(b, 4);
      }
    }
  }
  out.commit();
}

}  // namespace detail

void writePly(const std::string& path, const std::vector<Element>& elements, PlyEncoding enc) {
  detail::writePlyElements(path, elements, enc, nullptr, {});
}

}  // namespace crest
