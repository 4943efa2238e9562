// Readers and writers for the formats crest users bring and expect back.
//
// Reading: PCD (ascii / binary / binary_compressed, organized width x height with NaN holes,
// VIEWPOINT), PLY (ascii, binary little / big endian; vertices, optional normals, optional
// polygon faces), XYZ / PTS / CSV / TXT text, OFF (and NOFF / COFF / CNOFF), OBJ (v, vn, f with
// any polygon size and index form), STL (ascii and binary). The format is chosen by content
// (magic bytes) first, then by extension. Every problem with an input file -- missing, empty,
// truncated, lying header, unparsable number, out-of-range face index, absurd size, no finite
// point -- throws InputError with a one-line message "<path>: <problem>"; nothing is allocated
// from a header count before that count has been checked against the file size.
// readPointFields and readPolylines read crest's own outputs back (every per-point column in
// its type; polylines from PLY / OBJ / VTK) under the same rules.
//
// Writing: per-point PLY / PCD with any set of scalar columns, generic PLY elements, polylines
// as PLY (vertex + edge), OBJ (v + l) and legacy VTK POLYDATA. Every writer writes a temporary
// file in the target folder and renames it into place, so a target is either the complete new
// file or untouched; no writer ever writes over one of its inputs (checkOutputPath).
#pragma once

#include <pcl/memory.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace crest {

/// A problem with an input file; what() == "<path>: <problem>" on one line.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& path, const std::string& problem);
  const std::string& path() const { return path_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string path_, problem_;
};

/// A problem writing an output file (missing folder, output == input, disk full, bad data
/// handed to a writer); what() == "<path>: <problem>" on one line.
class OutputError : public std::runtime_error {
 public:
  OutputError(const std::string& path, const std::string& problem);
  const std::string& path() const { return path_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string path_, problem_;
};

/// What a reader found in a file, before any PCL conversion.
struct SurfaceData {
  Eigen::Matrix3Xf points;   ///< 3 x N; non-finite points are stored as all-NaN columns
  Eigen::Matrix3Xf normals;  ///< 3 x N, or 3 x 0 when the file has none
  bool hasNormals() const { return normals.cols() > 0 && normals.cols() == points.cols(); }
  /// Faces fan-triangulated, indices into `points` after welding; faces that touch a
  /// non-finite point or became degenerate by welding are dropped.
  std::vector<std::array<int, 3>> triangles;
  int width = 0, height = 1;  ///< width * height == N; height > 1: organized (PCD depth image)
  bool organized() const { return height > 1; }
  /// True when the file says where the sensor was: a PCD VIEWPOINT that is not PCL's default
  /// identity, or any VIEWPOINT of an organized cloud (a depth image is in the sensor frame).
  bool has_sensor_origin = false;
  Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();
  std::string format;  ///< "pcd" "ply" "xyz" "off" "obj" "stl"
  int welded = 0;      ///< vertices removed by welding
  int non_finite = 0;  ///< points with a NaN/Inf coordinate (stored as NaN columns)
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

struct ReadOptions {
  /// Weld duplicate vertices when the file has faces (triangle soups such as STL repeat every
  /// vertex once per face); point clouds without faces are never welded.
  bool weld = true;
  /// Weld distance as a fraction of the bounding-box diagonal; 0 = exact duplicates only.
  double weld_tolerance = 1e-6;
  /// Refuse files whose header claims more points (or faces) than this, before allocating.
  std::int64_t max_points = 500'000'000;
};

/// Reads any supported file. Throws InputError on every problem with the file.
SurfaceData readSurface(const std::string& path, const ReadOptions& opts = {});

/// Copies into a PCL cloud, keeping width x height (organized clouds), NaN normals when the
/// file has none, is_dense = no non-finite point, sensor_origin_ from the file.
void toPointCloud(const SurfaceData& s, pcl::PointCloud<pcl::PointNormal>& out);

/// readSurface + toPointCloud.
pcl::PointCloud<pcl::PointNormal>::Ptr readPointCloud(const std::string& path,
                                                      const ReadOptions& opts = {});

// ---- writing ------------------------------------------------------------------------------

enum class ScalarType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::size_t scalarSize(ScalarType t);
const char* plyTypeName(ScalarType t);  ///< "char" "uchar" "short" ... "float" "double"

/// One named per-element property (a PLY property, a PCD field, a VTK scalar array). Values are
/// stored packed in their own type (native byte order), so a float column costs 4 bytes a value.
struct Column {
  std::string name;
  ScalarType type = ScalarType::Float32;
  std::vector<unsigned char> bytes;  ///< size() * scalarSize(type) bytes

  static Column floats(std::string name, std::vector<float> v);
  static Column doubles(std::string name, std::vector<double> v);
  static Column ints(std::string name, std::vector<std::int32_t> v);
  static Column uints(std::string name, std::vector<std::uint32_t> v);
  static Column uchars(std::string name, std::vector<std::uint8_t> v);

  std::size_t size() const { return bytes.size() / scalarSize(type); }
  double get(std::size_t i) const;  ///< value i converted to double
  const unsigned char* raw(std::size_t i) const { return bytes.data() + i * scalarSize(type); }
};

/// A PLY element: `element <name> <size>` with one scalar property per column.
struct Element {
  std::string name;
  std::vector<Column> columns;
  std::size_t size() const { return columns.empty() ? 0 : columns.front().size(); }
};

enum class PlyEncoding { BinaryLittleEndian, BinaryBigEndian, Ascii };

/// Writes the elements in order. All columns of an element must have the same size and names
/// must be non-empty without whitespace (OutputError otherwise).
void writePly(const std::string& path, const std::vector<Element>& elements,
              PlyEncoding enc = PlyEncoding::BinaryLittleEndian);

/// Per-point file: x y z then `fields` (each of size N), chosen by extension:
/// .ply (encoding `enc`), .pcd (binary; width x height kept when width * height == N, else
/// N x 1), .xyz / .txt / .csv (ascii, space / comma separated, a '#' header line with names).
/// In .pcd a field triple nx ny nz is written under PCL's names normal_x normal_y normal_z
/// (pcl::io::loadPCDFile into a PointNormal cloud fills the normals; readSurface reads both).
void writePointFields(const std::string& path, const Eigen::Matrix3Xf& xyz,
                      const std::vector<Column>& fields,
                      PlyEncoding enc = PlyEncoding::BinaryLittleEndian, int width = 0,
                      int height = 0);

/// Writes a surface back: .ply (vertices, normals when present, faces), .pcd (normals as
/// normal_x normal_y normal_z), .xyz, .off, .obj,
/// .stl (binary). Mainly for round trips and for handing welded soups to other tools.
void writeSurface(const std::string& path, const SurfaceData& s,
                  PlyEncoding enc = PlyEncoding::BinaryLittleEndian);

struct Polylines {
  Eigen::Matrix3Xf vertices;            ///< 3 x V
  std::vector<Column> vertex_columns;   ///< each of size V
  std::vector<std::array<int, 2>> edges;  ///< indices into vertices
};

/// By extension: .ply (element vertex x y z + vertex_columns, element edge int vertex1,
/// int vertex2), .obj (v + one `l` per connected chain, 1-based; closed loops repeat their first
/// vertex), .vtk (legacy ASCII POLYDATA, LINES = the same chains, POINT_DATA scalars for
/// vertex_columns).
void writePolylines(const std::string& path, const Polylines& lines,
                    PlyEncoding enc = PlyEncoding::BinaryLittleEndian);

/// Reads what writePolylines writes: .ply (element vertex with any scalar properties, element
/// edge vertex1 vertex2), .obj (v + l; each chain comes back as consecutive edges) and legacy
/// ASCII .vtk POLYDATA (POINTS, LINES, POINT_DATA SCALARS as vertex columns). An empty file of
/// lines (0 vertices) is valid. Throws InputError on every problem, edges outside the vertex
/// list included.
Polylines readPolylines(const std::string& path, const ReadOptions& opts = {});

/// Every per-point column of a file, as writePointFields writes them: for reading results back.
struct PointFields {
  Eigen::Matrix3Xf xyz;          ///< 3 x N; points with a NaN/Inf coordinate are all-NaN columns
  std::vector<Column> columns;   ///< every other column, file order, each of size N
  int width = 0, height = 1;     ///< as readSurface
  /// The column called `name`, or nullptr.
  const Column* find(const std::string& name) const;
};

/// .ply: the vertex element's scalar properties in their own types; .pcd: every field with
/// COUNT 1 (8-byte integers as Float64); text: every column as Float32, named by the header
/// line ("# x y z k_max" as writePointFields writes it), else column_3, column_4 ... Throws
/// InputError like readSurface, and for formats without per-point fields (OFF, OBJ, STL).
PointFields readPointFields(const std::string& path, const ReadOptions& opts = {});

/// Splits an edge list into chains: maximal paths through vertices of degree 2; a closed loop
/// repeats its first vertex at the end. Deterministic (follows edge order).
std::vector<std::vector<int>> polylineChains(int num_vertices,
                                             const std::vector<std::array<int, 2>>& edges);

/// Throws OutputError if `out` is a folder, if its folder does not exist, or if it names the
/// same file as one of `inputs` (also through a symlink or a hard link).
void checkOutputPath(const std::string& out, const std::vector<std::string>& inputs = {});

}  // namespace crest
