// The malformed, odd and degenerate input files of issue 2 item 7, as one table shared by the
// library-level tests (test_io_bad_input.cpp) and the CLI-level tests (test_cli_bad_input.cpp),
// so both check exactly the same files. Each case is written byte for byte into a scratch folder.
#pragma once

#include <sys/stat.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <ostream>
#include <string>
#include <vector>

namespace crest_test {

/// A file every reader must refuse with InputError "<path>: <problem>" (CLI: exit 2).
struct BadCase {
  enum class Kind { File, Missing, Folder, Fifo };
  std::string name;    ///< test name (letters, digits, '_')
  std::string file;    ///< file name inside the scratch folder
  std::string bytes;   ///< content (Kind::File)
  std::string needle;  ///< expected in the problem text
  Kind kind = Kind::File;
};

/// A file that must be read (CLI: exit 0): `points` columns, `non_finite` of them NaN/Inf;
/// the curvature pipeline gives a valid estimate for at least `min_valid` points (-1: all
/// finite ones).
struct GoodCase {
  std::string name, file, bytes;
  int points = 0, non_finite = 0;
  int min_valid = -1;
};

// gtest prints a failing parameter with these instead of its raw bytes.
inline void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name << " (" << c.file << ")"; }
inline void PrintTo(const GoodCase& c, std::ostream* os) { *os << c.name << " (" << c.file << ")"; }

namespace cases {

template <typename T>
std::string le(T v) {  // little-endian bytes (every machine we build for is little endian)
  std::string s(sizeof(T), '\0');
  std::memcpy(&s[0], &v, sizeof(T));
  return s;
}

template <typename T>
std::string be(T v) {
  std::string s = le(v);
  return std::string(s.rbegin(), s.rend());
}

inline std::string floatsLe(std::initializer_list<float> v) {
  std::string s;
  for (float f : v) s += le(f);
  return s;
}

/// Deterministic non-text bytes (a 64-bit LCG), never starting with a known magic.
inline std::string garbage(std::size_t n, std::uint64_t seed) {
  std::string s(n, '\0');
  std::uint64_t x = seed;
  for (std::size_t i = 0; i < n; ++i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    s[i] = static_cast<char>(x >> 56);
  }
  s[0] = '\x01';
  return s;
}

inline std::string plyHead(const std::string& format, const std::string& vertex_count,
                           const std::string& extra_elements = "") {
  return "ply\nformat " + format + " 1.0\nelement vertex " + vertex_count +
         "\nproperty float x\nproperty float y\nproperty float z\n" + extra_elements + "end_header\n";
}

inline std::string faceElem(const std::string& n) {
  return "element face " + n + "\nproperty list uchar int vertex_indices\n";
}

inline std::string pcdHead(const std::string& points, const std::string& data,
                           const std::string& width = "") {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
         "COUNT 1 1 1\nWIDTH " + (width.empty() ? points : width) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         points + "\nDATA " + data + "\n";
}

/// 80-byte binary STL header that does not start with "solid", then the triangle count.
inline std::string stlHead(std::uint32_t count) { return std::string(80, 'x') + le(count); }

inline std::string stlTriangle(float z) {
  return floatsLe({0, 0, 1, 0, 0, z, 1, 0, z, 0, 1, z}) + std::string(2, '\0');
}

/// n x n grid on z = 0 with spacing 1, one "x y z" per line.
inline std::string gridXyz(int n, int repeat = 1) {
  std::string s;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int r = 0; r < repeat; ++r) s += std::to_string(i) + " " + std::to_string(j) + " 0\n";
  return s;
}

}  // namespace cases

inline std::vector<BadCase> badInputCases() {
  using namespace cases;
  const std::string ascii3 = "0 0 0\n1 0 0\n0 1 0\n";
  const std::string face1 = "3 0 1 2\n";
  std::vector<BadCase> c = {
      // -- the file itself
      {"MissingFile", "missing.ply", "", "no such file", BadCase::Kind::Missing},
      {"Directory", "folder.ply", "", "is a folder", BadCase::Kind::Folder},
      {"NamedPipe", "pipe.xyz", "", "is not a regular file", BadCase::Kind::Fifo},  // must not block
      {"SpacesInTheName", "my bad cloud.xyz", "0 0 0\n1 one 1\n", "unparsable number"},
      {"EmptyPly", "empty.ply", "", "empty file"},
      {"EmptyPcd", "empty.pcd", "", "empty file"},
      {"EmptyXyz", "empty.xyz", "", "empty file"},
      {"EmptyOff", "empty.off", "", "empty file"},
      {"EmptyObj", "empty.obj", "", "empty file"},
      {"EmptyStl", "empty.stl", "", "empty file"},
      {"UnknownExtension", "cloud.bin", "0 0 0\n1 1 1\n", "unknown format"},
      {"NoExtension", "cloud", "0 0 0\n1 1 1\n", "unknown format"},
      {"OnlyComments", "comments.xyz", "# x y z\n# nothing else\n", "no points"},
      // -- garbage bytes under every extension
      {"GarbagePly", "garbage.ply", garbage(4096, 1), "not a PLY file"},
      {"GarbagePcd", "garbage.pcd", garbage(4096, 2), "PCD"},
      {"GarbageXyz", "garbage.xyz", garbage(4096, 3), ""},
      {"GarbageCsv", "garbage.csv", garbage(4096, 4), ""},
      {"GarbageOff", "garbage.off", garbage(4096, 5), "not an OFF file"},
      {"GarbageObj", "garbage.obj", garbage(4096, 6), "not a text OBJ file"},
      {"GarbageStl", "garbage.stl", garbage(4096, 7), "not an STL"},
      {"GarbageNoExtension", "garbage", garbage(4096, 8), "unknown format"},
      // -- truncated binary files
      {"TruncatedPlyLittleEndian", "trunc_le.ply", plyHead("binary_little_endian", "3") + floatsLe({0, 0, 0, 1, 1, 1, 2, 2}),
       "truncated"},
      {"TruncatedPlyBigEndian", "trunc_be.ply",
       plyHead("binary_big_endian", "2") + be(0.0f) + be(0.0f) + be(0.0f) + be(1.0f), "truncated"},
      {"TruncatedPlyFaces", "trunc_faces.ply",
       plyHead("binary_little_endian", "3", faceElem("2")) + floatsLe({0, 0, 0, 1, 0, 0, 0, 1, 0}) + "\x03" + le(0) + le(1) +
           le(2) + "\x03" + le(0),
       "truncated"},
      {"TruncatedPcdBinary", "trunc.pcd", pcdHead("3", "binary") + floatsLe({0, 0, 0, 1, 1, 1, 2, 2}), "truncated"},
      {"TruncatedPcdCompressed", "trunc_c.pcd", pcdHead("3", "binary_compressed") + le(std::uint32_t(100)) + le(std::uint32_t(36)) +
                                                    std::string(10, '\x05'),
       "truncated"},
      {"TruncatedStl", "trunc.stl", stlHead(2) + stlTriangle(0), "truncated"},
      {"TruncatedStlHeader", "short.stl", std::string(40, 'x'), "too short"},
      // -- header lies
      {"PlyMoreVerticesThanPresent", "more.ply", plyHead("ascii", "4") + ascii3, "truncated"},
      {"PlyMoreFacesThanPresent", "more_faces.ply", plyHead("ascii", "3", faceElem("2")) + ascii3 + face1, "truncated"},
      {"PcdMorePointsThanPresent", "more.pcd", pcdHead("4", "ascii") + ascii3, "truncated"},
      {"OffMoreVerticesThanPresent", "more.off", "OFF\n4 1 0\n" + ascii3 + face1, "truncated"},
      {"PlyNegativeCount", "neg.ply", plyHead("ascii", "-3") + ascii3, "negative"},
      {"PlyNegativeFaceCount", "neg_faces.ply", plyHead("ascii", "3", faceElem("-1")) + ascii3, "negative"},
      {"PcdNegativePoints", "neg.pcd", pcdHead("-3", "ascii") + ascii3, "negative"},
      {"OffNegativeCount", "neg.off", "OFF\n-3 1 0\n" + ascii3 + face1, "negative"},
      {"PlyMissingEndHeader", "noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                            "property float z\n" + ascii3,
       "end_header"},
      {"PcdMissingDataLine", "nodata.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n",
       "DATA"},
      {"PcdWidthHeightMismatch", "wh.pcd", pcdHead("3", "ascii", "2") + ascii3, "does not match"},
      {"OffMissingCounts", "nocount.off", "OFF\n", "count"},
      // -- unparsable numbers
      {"PlyUnparsableNumber", "num.ply", plyHead("ascii", "3") + "0 0 0\n1 x1 0\n0 1 0\n", "unparsable number"},
      {"PcdUnparsableNumber", "num.pcd", pcdHead("3", "ascii") + "0 0 0\n1 1,5 0\n0 1 0\n", "unparsable number"},
      {"XyzUnparsableNumber", "num.xyz", "0 0 0\n1 1.0.0 0\n0 1 0\n", "unparsable number"},
      {"CsvUnparsableNumber", "num.csv", "x,y,z\n0,0,0\n1,abc,0\n", "unparsable number"},
      {"OffUnparsableNumber", "num.off", "OFF\n3 1 0\n0 0 0\n1 0 zero\n0 1 0\n" + face1, "unparsable number"},
      {"ObjUnparsableNumber", "num.obj", "v 0 0 0\nv 1 0 0x\nv 0 1 0\nf 1 2 3\n", "unparsable number"},
      {"StlUnparsableNumber", "num.stl",
       "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 one\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
       "unparsable number"},
      {"PlyUnparsableFaceIndex", "faceidx.ply", plyHead("ascii", "3", faceElem("1")) + ascii3 + "3 0 1 2.5\n", "vertex index"},
      // -- too few columns
      {"XyzTooFewColumns", "cols.xyz", "0 0 0\n1 1\n0 1 0\n", "too few columns"},
      {"CsvTooFewColumns", "cols.csv", "0,0,0\n1,1\n", "too few columns"},
      {"PlyTooFewValues", "cols.ply", plyHead("ascii", "3") + "0 0 0\n1 1\n0 1 0\n", "too few values"},
      {"PcdTooFewValues", "cols.pcd", pcdHead("3", "ascii") + "0 0 0\n1 1\n0 1 0\n", "too few values"},
      {"OffTooFewValues", "cols.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n" + face1, "too few values"},
      {"ObjTooFewCoordinates", "cols.obj", "v 0 0 0\nv 1 0\nv 0 1 0\n", "needs 3 coordinates"},
      // -- faces outside the vertex list
      {"PlyFacePastVertices", "past.ply", plyHead("ascii", "3", faceElem("1")) + ascii3 + "3 0 1 3\n", "outside 0..2"},
      {"PlyBinaryFacePastVertices", "past_bin.ply",
       plyHead("binary_little_endian", "3", faceElem("1")) + floatsLe({0, 0, 0, 1, 0, 0, 0, 1, 0}) + "\x03" + le(0) + le(1) +
           le(7),
       "outside 0..2"},
      {"PlyFaceBelowZero", "below.ply", plyHead("ascii", "3", faceElem("1")) + ascii3 + "3 0 -1 2\n", "outside 0..2"},
      {"OffFacePastVertices", "past.off", "OFF\n3 1 0\n" + ascii3 + "3 0 1 3\n", "outside 0..2"},
      {"OffFaceBelowZero", "below.off", "OFF\n3 1 0\n" + ascii3 + "3 0 -1 2\n", "outside 0..2"},
      {"ObjFacePastVertices", "past.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "face references vertex 4"},
      {"ObjFaceBeforeFirstVertex", "below.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", "before the first vertex"},
      {"ObjFaceIndexZero", "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "bad face vertex"},
      // -- absurd sizes: refused from the header, before anything is allocated
      {"PlyAbsurdVertexCount", "absurd.ply", plyHead("binary_little_endian", "1000000000000") + floatsLe({0, 0, 0}), "limit"},
      {"PlyAbsurdAsciiCount", "absurd_a.ply", plyHead("ascii", "1000000000000") + ascii3, "limit"},
      {"PlyAbsurdFaceCount", "absurd_f.ply", plyHead("ascii", "3", faceElem("1000000000000")) + ascii3 + face1, "limit"},
      {"PlyCountOverflowsInt64", "overflow.ply", plyHead("ascii", "99999999999999999999999") + ascii3, "not an integer"},
      {"PcdAbsurdPointCount", "absurd.pcd", pcdHead("1000000000000", "binary") + floatsLe({0, 0, 0}), "limit"},
      {"OffAbsurdCount", "absurd.off", "OFF\n1000000000000 1 0\n" + ascii3 + face1, "limit"},
      {"StlAbsurdTriangleCount", "absurd.stl", stlHead(0xFFFFFFFFu) + stlTriangle(0), "truncated"},
      // -- no finite point
      {"PlyNoFinitePoint", "nan.ply", plyHead("ascii", "2") + "nan 0 0\n0 inf 0\n", "no finite point"},
      {"PcdNoFinitePoint", "nan.pcd", pcdHead("2", "ascii") + "nan nan nan\n0 0 -inf\n", "no finite point"},
      {"XyzNoFinitePoint", "nan.xyz", "nan nan nan\ninf 0 0\n1e39 0 0\n", "no finite point"},
      {"OffNoFinitePoint", "nan.off", "OFF\n3 1 0\nnan 0 0\nnan 1 0\n0 nan 0\n" + face1, "no finite point"},
      {"ObjNoFinitePoint", "nan.obj", "v nan 0 0\nv 0 nan 0\nv 0 0 nan\nf 1 2 3\n", "no finite point"},
      {"StlNoFinitePoint", "nan.stl", stlHead(1) + floatsLe({0, 0, 1, NAN, 0, 0, 1, NAN, 0, 0, 1, NAN}) + std::string(2, '\0'),
       "no finite point"},
      {"PlyZeroVertices", "zero.ply", plyHead("ascii", "0"), "no points"},
  };
  return c;
}

inline std::vector<GoodCase> goodInputCases() {
  using namespace cases;
  std::string nan_grid = gridXyz(8);
  nan_grid += "nan 1 2\n1 inf 0\n-inf -inf -inf\n";
  std::string nan_ply = plyHead("ascii", "67");
  nan_ply += "nan nan nan\n" + gridXyz(8) + "0 0 nan\n3 inf 3\n";
  // An organized 8 x 8 depth image with 3 NaN holes, as PCL writes one.
  std::string organized = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                          "COUNT 1 1 1\nWIDTH 8\nHEIGHT 8\nVIEWPOINT 0 0 10 1 0 0 0\nPOINTS 64\nDATA ascii\n";
  for (int r = 0; r < 8; ++r)
    for (int c = 0; c < 8; ++c)
      organized += (r * 8 + c == 9 || r * 8 + c == 30 || r * 8 + c == 63) ? "nan nan nan\n"
                                                                           : std::to_string(c) + " " + std::to_string(r) + " 0\n";
  return {
      {"NaNAndInfPointsXyz", "nan_inf.xyz", nan_grid, 67, 3},
      // Through the CLI an organized cloud gets the 5 x 5 pixel-window graph: near the border
      // that is too few samples for the default quartic, and the jet steps down a degree.
      {"OrganizedPcdWithNaNHoles", "depth.pcd", organized, 64, 3},
      {"NaNAndInfPointsPly", "nan_inf.ply", nan_ply, 67, 3},
      // Every point twice: 26 samples are only 13 distinct positions, too few for the default
      // quartic; the jet steps down a degree and every point is estimated.
      {"ExactDuplicates", "dups.xyz", gridXyz(7, 2), 98, 0},
      {"FlatPlane", "plane.xyz", gridXyz(10), 100, 0},
  };
}

/// Degenerate clouds: read fine; the pipeline gives a clear error or all-invalid output.
inline std::vector<GoodCase> degenerateCases() {
  std::string same, line, few;
  for (int i = 0; i < 30; ++i) same += "1 2 3\n";
  for (int i = 0; i < 30; ++i) line += std::to_string(i) + " " + std::to_string(2 * i) + " " + std::to_string(-i) + "\n";
  few = "0 0 0\n1 0 0\n0 1 0\n1 1 0.5\n0.5 0.5 1\n";
  return {
      {"AllPointsIdentical", "same.xyz", same, 30, 0},
      {"Collinear", "line.xyz", line, 30, 0},
      {"FewerPointsThanK", "few.xyz", few, 5, 0},
      {"SinglePoint", "one.xyz", "1 2 3\n", 1, 0},
  };
}

/// Writes a case into `dir`; returns its path.
inline std::string materialize(const std::string& dir, const std::string& file, const std::string& bytes,
                               BadCase::Kind kind = BadCase::Kind::File) {
  const std::string path = dir + "/" + file;
  if (kind == BadCase::Kind::Missing) return path;
  if (kind == BadCase::Kind::Folder) {
    ::mkdir(path.c_str(), 0755);
    return path;
  }
  if (kind == BadCase::Kind::Fifo) {
    ::mkfifo(path.c_str(), 0644);
    return path;
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

}  // namespace crest_test
