// XYZ / PTS / CSV / TXT text clouds: x y z [nx ny nz] [more columns ignored], one point per
// line, separated by spaces, tabs, commas or semicolons; '#' and '//' comment lines; a PTS
// count line; an optional header line of column names (plain or as the last comment line
// before the data, as CloudCompare writes "//X,Y,Z,Nx,Ny,Nz").
//
// Own parser instead of pcl::ASCIIReader: that one needs the field layout up front and turns
// unparsable tokens into zeros without saying so.
#include "detail/io_read.h"

#include <algorithm>
#include <cctype>

namespace crest {
namespace detail {
namespace {

constexpr std::string_view kSeps = " \t,;\r";

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Column indices of x y z (and normals) from a header line; false if it is not one.
bool headerColumns(const std::vector<std::string_view>& tok, int xyz[3], int nrm[3]) {
  for (int c = 0; c < 3; ++c) xyz[c] = nrm[c] = -1;
  static const char* const xn[3] = {"x", "y", "z"};
  static const char* const nn[3][2] = {{"nx", "normal_x"}, {"ny", "normal_y"}, {"nz", "normal_z"}};
  for (std::size_t k = 0; k < tok.size(); ++k) {
    const std::string t = lower(tok[k]);
    double d;
    if (parseNumber(t, d)) return false;
    for (int c = 0; c < 3; ++c) {
      if (t == xn[c] && xyz[c] < 0) xyz[c] = static_cast<int>(k);
      if ((t == nn[c][0] || t == nn[c][1]) && nrm[c] < 0) nrm[c] = static_cast<int>(k);
    }
  }
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) return false;
  if (nrm[0] < 0 || nrm[1] < 0 || nrm[2] < 0) nrm[0] = nrm[1] = nrm[2] = -1;
  return true;
}

bool isComment(std::string_view line) { return line.front() == '#' || line.substr(0, 2) == "//"; }

}  // namespace

RawSurface readXyz(const MappedFile& f, const ReadOptions& opts, bool is_pts, std::vector<Column>* columns) {
  RawSurface out;
  LineReader lines(f.data(), f.data() + f.size());
  std::string_view line, last_comment;
  std::vector<std::string_view> tok;
  int xyz[3] = {0, 1, 2}, nrm[3] = {-1, -1, -1};
  bool first = true, guess_normals = false;
  std::size_t need = 3;
  std::vector<float> cand;  // columns 3..5 when they might be normals (no header)
  std::vector<std::string> names;  // header names (collecting columns)
  bool count_checked = false, named = false;
  if (columns) columns->clear();
  while (lines.next(line)) {
    line = trim(line);
    if (line.empty()) continue;
    if (isComment(line)) {
      last_comment = line.substr(line.front() == '#' ? 1 : 2);
      continue;
    }
    splitTokens(line, kSeps, tok);
    const std::string where = "line " + std::to_string(lines.lineNumber()) + ": ";
    if (first) {
      std::int64_t count;
      if (!count_checked) {
        count_checked = true;
        if (tok.size() == 1 && parseInt(tok[0], count)) continue;  // PTS point count
      }
      first = false;
      std::vector<std::string_view> ctok;
      bool header_line = false;
      if (headerColumns(tok, xyz, nrm)) {
        header_line = true;
        names.assign(tok.begin(), tok.end());
      } else if (splitTokens(last_comment, kSeps, ctok), !ctok.empty() && headerColumns(ctok, xyz, nrm)) {
        names.assign(ctok.begin(), ctok.end());
      } else {
        xyz[0] = 0, xyz[1] = 1, xyz[2] = 2;
        nrm[0] = nrm[1] = nrm[2] = -1;
        guess_normals = !is_pts && tok.size() >= 6;
      }
      for (int c = 0; c < 3; ++c) need = std::max<std::size_t>(need, static_cast<std::size_t>(std::max(xyz[c], nrm[c]) + 1));
      named = !names.empty();
      if (columns) {
        if (names.empty()) {
          names = {"x", "y", "z"};
          for (std::size_t k = 3; k < tok.size(); ++k) names.push_back("column_" + std::to_string(k));
        }
        for (const std::string& nm : names) {
          Column c;
          c.name = nm;
          columns->push_back(std::move(c));
        }
      }
      if (header_line) continue;
    }
    if (columns) {
      if (tok.size() != columns->size())
        throw InputError(f.path(), where + std::to_string(tok.size()) + " columns, the " + (named ? "header names " : "first line has ") +
                                       std::to_string(columns->size()));
      for (std::size_t k = 0; k < tok.size(); ++k) {
        float v;
        if (!parseNumber(tok[k], v)) throw InputError(f.path(), where + "unparsable number " + quote(tok[k]));
        appendScalar((*columns)[k], v);
      }
    }
    if (tok.size() < need) {
      double d;
      for (const auto& t : tok)
        if (!parseNumber(t, d)) throw InputError(f.path(), where + "unparsable number " + quote(t));
      throw InputError(f.path(), where + "too few columns (" + std::to_string(tok.size()) + ", need " + std::to_string(need) + ")");
    }
    float v[3];
    for (int c = 0; c < 3; ++c)
      if (!parseNumber(tok[static_cast<std::size_t>(xyz[c])], v[c]))
        throw InputError(f.path(), where + "unparsable number " + quote(tok[static_cast<std::size_t>(xyz[c])]));
    out.xyz.insert(out.xyz.end(), v, v + 3);
    if (static_cast<std::int64_t>(out.xyz.size() / 3) > opts.max_points)
      throw InputError(f.path(), "more than the limit of " + std::to_string(opts.max_points) + " points");
    if (nrm[0] >= 0) {
      for (int c = 0; c < 3; ++c)
        if (!parseNumber(tok[static_cast<std::size_t>(nrm[c])], v[c]))
          throw InputError(f.path(), where + "unparsable number " + quote(tok[static_cast<std::size_t>(nrm[c])]));
      out.normals.insert(out.normals.end(), v, v + 3);
    } else if (guess_normals) {
      if (tok.size() < 6) {
        guess_normals = false;  // rows of different widths: columns 4-6 are not normals
        cand.clear();
        continue;
      }
      for (int c = 0; c < 3; ++c)
        if (!parseNumber(tok[3 + static_cast<std::size_t>(c)], v[c])) v[c] = std::numeric_limits<float>::quiet_NaN();
      cand.insert(cand.end(), v, v + 3);
    }
  }
  if (guess_normals && cand.size() == out.xyz.size()) {
    // Without a header, columns 4-6 are taken as normals only when they look like unit vectors
    // (x y z r g b or x y z intensity ... files are common too).
    std::size_t unit = 0, finite = 0;
    for (std::size_t i = 0; i < cand.size(); i += 3) {
      const double n2 = double(cand[i]) * cand[i] + double(cand[i + 1]) * cand[i + 1] + double(cand[i + 2]) * cand[i + 2];
      if (!std::isfinite(n2)) continue;
      ++finite;
      if (n2 > 0.81 && n2 < 1.21) ++unit;
    }
    if (finite > 0 && unit >= 0.95 * static_cast<double>(finite)) out.normals = std::move(cand);
  }
  return out;
}

}  // namespace detail
}  // namespace crest
