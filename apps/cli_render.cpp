// crest render: a PNG of any input or output file. Inputs are read with the library reader
// (crest/io.h); PLY outputs of crest additionally give their fields (for --color) and their
// edge element (crest lines, drawn red for ridges and blue for valleys).
#include "cli_view.h"

#include <cstring>
#include <fstream>

namespace crest {
namespace cli {

namespace {

struct PlyProp {
  std::string name, type, list_count_type;  // list_count_type empty: scalar
};
struct PlyElem {
  std::string name;
  long long count = 0;
  std::vector<PlyProp> props;
};

int typeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double load(const unsigned char* p, const std::string& t, bool swap) {
  unsigned char b[8];
  const int n = typeSize(t);
  for (int k = 0; k < n; ++k) b[k] = swap ? p[n - 1 - k] : p[k];
  auto as = [&](auto v) {
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return as(std::int8_t{});
  if (t == "uchar" || t == "uint8") return as(std::uint8_t{});
  if (t == "short" || t == "int16") return as(std::int16_t{});
  if (t == "ushort" || t == "uint16") return as(std::uint16_t{});
  if (t == "int" || t == "int32") return as(std::int32_t{});
  if (t == "uint" || t == "uint32") return as(std::uint32_t{});
  if (t == "float" || t == "float32") return as(float{});
  return as(double{});
}

}  // namespace

PlyExtras readPlyExtras(const std::string& path) {
  PlyExtras out;
  std::ifstream in(path, std::ios::binary);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto bad = [&](const std::string& why) { return DataError(path + ": " + why); };
  const auto end_hdr = data.find("end_header");
  if (data.compare(0, 3, "ply") != 0 || end_hdr == std::string::npos) return out;  // not PLY
  std::istringstream hdr(data.substr(0, end_hdr));
  std::string line, format;
  std::vector<PlyElem> elems;
  while (std::getline(hdr, line)) {
    std::istringstream t(line);
    std::string kw;
    t >> kw;
    if (kw == "format") {
      t >> format;
    } else if (kw == "element") {
      PlyElem e;
      t >> e.name >> e.count;
      elems.push_back(e);
    } else if (kw == "property" && !elems.empty()) {
      PlyProp p;
      t >> p.type;
      if (p.type == "list") t >> p.list_count_type >> p.type;
      t >> p.name;
      if (typeSize(p.type) == 0 || (!p.list_count_type.empty() && typeSize(p.list_count_type) == 0))
        throw bad("unknown PLY property type in '" + line + "'");
      elems.back().props.push_back(p);
    }
  }
  std::size_t pos = data.find('\n', end_hdr);
  pos = pos == std::string::npos ? data.size() : pos + 1;
  const bool ascii = format == "ascii", swap = format == "binary_big_endian";
  std::istringstream text(ascii ? data.substr(pos) : std::string());
  const std::size_t size = data.size();
  auto next = [&](const std::string& type) -> double {
    if (ascii) {
      double v;
      if (!(text >> v)) throw bad("PLY body ends early or holds a bad number");
      return v;
    }
    const int n = typeSize(type);
    if (pos + static_cast<std::size_t>(n) > size) throw bad("PLY body ends early");
    const double v = load(reinterpret_cast<const unsigned char*>(data.data()) + pos, type, swap);
    pos += static_cast<std::size_t>(n);
    return v;
  };
  for (const PlyElem& e : elems) {
    const bool vertex = e.name == "vertex", edge = e.name == "edge";
    if (e.count < 0 || static_cast<std::size_t>(e.count) > size) throw bad("absurd count for element " + e.name);
    int v1 = -1, v2 = -1;
    if (vertex)
      for (const PlyProp& p : e.props)
        if (p.list_count_type.empty()) {
          out.vertex_names.push_back(p.name);
          out.vertex_values.emplace_back();
          out.vertex_values.back().reserve(static_cast<std::size_t>(e.count));
        }
    if (edge) {
      out.has_edges = true;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        if (e.props[k].name == "vertex1") v1 = static_cast<int>(k);
        if (e.props[k].name == "vertex2") v2 = static_cast<int>(k);
      }
      if (v1 < 0 || v2 < 0) throw bad("edge element without vertex1 / vertex2");
    }
    for (long long r = 0; r < e.count; ++r) {
      std::size_t col = 0;
      std::array<long long, 2> ends{-1, -1};
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const PlyProp& p = e.props[k];
        if (!p.list_count_type.empty()) {
          const double c = next(p.list_count_type);
          if (c < 0 || c > 1e6) throw bad("bad list length in element " + e.name);
          for (int j = 0; j < static_cast<int>(c); ++j) next(p.type);
          continue;
        }
        const double v = next(p.type);
        if (vertex) out.vertex_values[col++].push_back(static_cast<float>(v));
        if (edge && static_cast<int>(k) == v1) ends[0] = static_cast<long long>(v);
        if (edge && static_cast<int>(k) == v2) ends[1] = static_cast<long long>(v);
      }
      if (edge) {
        const long long nv = out.vertex_values.empty() ? 0 : static_cast<long long>(out.vertex_values[0].size());
        if (ends[0] < 0 || ends[1] < 0 || ends[0] >= nv || ends[1] >= nv)
          throw bad("edge " + std::to_string(r) + " indexes past the vertex list");
        out.edges.push_back({static_cast<int>(ends[0]), static_cast<int>(ends[1])});
      }
    }
  }
  return out;
}

namespace {

int runRender(const Args& args) {
  const std::string path = args.positional()[0];
  if (!args.has("output")) throw UsageError("missing -o OUT.png");
  const std::string out = args.str("output");
  requireExtension("-o", out, {"png"});
  const std::string lines_path = args.str("lines");
  std::vector<std::string> inputs{path};
  if (!lines_path.empty()) inputs.push_back(lines_path);
  checkOutputPath(out, inputs);
  StageTimes times;

  const SurfaceData s = times.time("read", [&] { return readSurface(path); });
  RenderParams rp = renderParams(args, s.organized());
  const PlyExtras extras = s.format == "ply" ? readPlyExtras(path) : PlyExtras{};

  RenderInput in;
  RenderLines lines;
  Eigen::Matrix3Xf normals;
  Eigen::VectorXf scalar;
  if (extras.has_edges) {
    lines = linesFromPly(s, extras);  // a crest-line file: draw it as lines
  } else {
    in.points = &s.points;
    normals = times.time("normals", [&] { return shadingNormals(s, args.threads()); });
    in.normals = &normals;
  }
  if (!lines_path.empty()) {
    if (extras.has_edges) throw UsageError("--lines: INPUT is a lines file already");
    const SurfaceData ls = readSurface(lines_path);
    const PlyExtras lx = ls.format == "ply" ? readPlyExtras(lines_path) : PlyExtras{};
    if (!lx.has_edges) throw DataError(lines_path + ": no edge element (expected a lines PLY from 'crest extract')");
    lines = linesFromPly(ls, lx);
  }
  if (lines.vertices.cols() > 0 || extras.has_edges) in.lines = &lines;

  if (args.has("color")) {
    const std::string field = args.str("color");
    if (extras.has_edges) throw UsageError("--color: INPUT is a lines file; colour a cloud instead");
    scalar.resize(s.points.cols());
    if (field == "x" || field == "y" || field == "z") {
      scalar = s.points.row(field[0] - 'x').transpose();
    } else {
      const std::vector<float>* v = extras.find(field);
      if (!v) {
        std::string avail = "x, y, z";
        for (const auto& n : extras.vertex_names)
          if (n != "x" && n != "y" && n != "z") avail += ", " + n;
        throw UsageError("--color: no field '" + field + "' in " + path + " (available: " + avail + ")");
      }
      if (static_cast<Eigen::Index>(v->size()) != s.points.cols())
        throw DataError(path + ": field '" + field + "' has a different length than the points");
      scalar = Eigen::Map<const Eigen::VectorXf>(v->data(), s.points.cols());
    }
    in.scalar = &scalar;
    if (args.has("range")) {
      const auto r = args.numbers("range", 2, 2, "MIN,MAX with MIN < MAX");
      if (!(r[0] < r[1])) throw UsageError("--range: expected MIN < MAX");
      rp.scalar_min = static_cast<float>(r[0]);
      rp.scalar_max = static_cast<float>(r[1]);
    }
  } else if (args.has("range")) {
    throw UsageError("--range needs --color FIELD");
  }
  rp.color_bar = !args.flag("no-bar");

  const Image img = times.time("render", [&] { return render(in, rp); });
  times.time("write", [&] { writePng(out, img); });
  if (!args.quiet()) std::fprintf(stderr, "crest render: wrote %s (%dx%d)\n", out.c_str(), img.width, img.height);
  if (args.verbose()) std::fputs(times.summary().c_str(), stderr);
  return kExitOk;
}

std::vector<Option> renderOptions() {
  std::vector<Option> o = {
      {"output", 'o', "OUT.png", "", "the picture (required)"},
      {"lines", 0, "FILE", "", "also draw the crest lines of this lines PLY (from 'crest extract')"},
      {"color", 0, "FIELD", "", "colour the points by a vertex field of a PLY input (e.g. k_max,\nk_min, "
                                "e_max, saliency) or by x, y or z; with a colour bar"},
      {"range", 0, "MIN,MAX", "2nd..98th percentile", "colour range of --color (a range spanning 0 is\nsymmetric: blue < 0 < red)"},
      {"no-bar", 0, "", "", "no colour bar"},
  };
  for (Option v : viewOptions()) o.push_back(v);
  for (Option c : commonOptions(true)) o.push_back(c);
  return o;
}

const Register kRender(Command{
    "render",
    "PNG picture of any input or output file (points, curvature fields, lines)",
    "INPUT -o OUT.png [options]",
    "INPUT: any file crest reads (drawn as shaded points; PCA normals if it has none) or a\n"
    "lines PLY from 'crest extract' (ridges red, valleys blue). No display or GPU needed.",
    renderOptions(),
    {"crest render data/part_scan.ply --lines out/part_lines.ply -o out/part.png",
     "crest render out/curvature.ply --color k_max --view top -o out/k_max.png"},
    1,
    1,
    runRender});

}  // namespace
}  // namespace cli
}  // namespace crest
