// Mutated files for every reader: every truncation length and seeded byte flips, inserts and
// deletions of valid PLY (3 encodings, with faces), PCD (3 encodings), XYZ, CSV, OFF, OBJ,
// STL (ascii, binary) and polyline VTK / OBJ files. A reader may accept a mutant or throw
// InputError; anything else (another exception, an out-of-range face, a crash) fails.
#include "test_io_util.h"

#include <pcl/io/pcd_io.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <random>

using namespace crest;
using namespace crest_test;

namespace {

SurfaceData tetra() {
  SurfaceData s;
  s.points.resize(3, 4);
  s.points << 0, 1, 0, 0,  //
      0, 0, 1, 0,          //
      0, 0, 0, 1;
  s.normals = s.points.colwise() - Eigen::Vector3f(0.25f, 0.25f, 0.25f);
  s.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  s.width = 4;
  return s;
}

// Checks what a reader accepted: consistent sizes, faces inside the point list.
void checkSurface(const SurfaceData& s, const std::string& what) {
  const Eigen::Index n = s.points.cols();
  ASSERT_GT(n, 0) << what;
  ASSERT_TRUE(s.normals.cols() == 0 || s.normals.cols() == n) << what;
  ASSERT_EQ(static_cast<Eigen::Index>(s.width) * s.height, n) << what;
  for (const auto& t : s.triangles)
    for (int v : t) ASSERT_TRUE(v >= 0 && v < n) << what;
}

std::vector<std::string> mutants(const std::string& good, std::uint32_t seed, int random_count) {
  std::vector<std::string> out;
  const std::size_t step = std::max<std::size_t>(1, good.size() / 80);
  for (std::size_t len = 0; len < good.size(); len += step) out.push_back(good.substr(0, len));
  std::mt19937 rng(seed);
  for (int k = 0; k < random_count; ++k) {
    std::string m = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !m.empty(); ++e) {
      const std::size_t at = rng() % m.size();
      switch (rng() % 4) {
        case 0: m[at] = static_cast<char>(rng()); break;                     // any byte
        case 1: m[at] = "0123456789-.e \n"[rng() % 15]; break;              // plausible text
        case 2: m.insert(at, 1, static_cast<char>(rng())); break;
        default: m.erase(at, 1 + rng() % 8); break;
      }
    }
    out.push_back(m);
  }
  return out;
}

// Thousands of small files: in memory (/dev/shm) when the machine has it.
std::string mutantDir(const std::string& fallback) {
  char templ[] = "/dev/shm/crest_fuzz_XXXXXX";
  if (::mkdtemp(templ)) return templ;
  return fallback;
}

template <typename Read>
void fuzz(const std::string& dir, const std::string& name, const std::string& good, Read read, std::uint32_t seed) {
  int accepted = 0, refused = 0;
  int k = 0;
  for (const std::string& m : mutants(good, seed, 200)) {
    const std::string path = writeFile(dir + "/m" + std::to_string(k++ % 4) + "_" + name, m);
    try {
      read(path);
      ++accepted;
    } catch (const InputError& e) {
      ASSERT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
      ASSERT_EQ(e.path(), path);
      ++refused;
    } catch (const std::exception& e) {
      FAIL() << name << " mutant " << k - 1 << ": " << typeid(e).name() << ": " << e.what();
    }
  }
  EXPECT_GT(refused, 0) << name;
  EXPECT_GT(accepted + refused, 150) << name;
  for (int j = 0; j < 4; ++j) std::remove((dir + "/m" + std::to_string(j) + "_" + name).c_str());
}

}  // namespace

TEST(IoFuzz, EverySurfaceReaderRefusesOrAcceptsMutants) {
  const std::string dir = scratchDir();
  const SurfaceData t = tetra();
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& e : {std::make_pair("le.ply", PlyEncoding::BinaryLittleEndian), std::make_pair("be.ply", PlyEncoding::BinaryBigEndian),
                        std::make_pair("a.ply", PlyEncoding::Ascii)}) {
    writeSurface(dir + "/" + e.first, t, e.second);
    files.push_back({e.first, readFile(dir + "/" + e.first)});
  }
  for (const char* ext : {".off", ".obj", ".stl", ".xyz", ".csv", ".pcd"}) {
    writeSurface(dir + "/good" + ext, t);
    files.push_back({std::string("good") + ext, readFile(dir + "/good" + ext)});
  }
  files.push_back({"ascii.stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
                                "facet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n"});
  // PCD written by PCL itself in its three encodings.
  pcl::PointCloud<pcl::PointNormal> cloud;
  toPointCloud(t, cloud);
  pcl::PCDWriter w;
  w.writeASCII(dir + "/pa.pcd", cloud);
  w.writeBinary(dir + "/pb.pcd", cloud);
  w.writeBinaryCompressed(dir + "/pc.pcd", cloud);
  for (const char* f : {"pa.pcd", "pb.pcd", "pc.pcd"}) files.push_back({f, readFile(dir + "/" + f)});

  std::uint32_t seed = 1;
  const std::string mdir = mutantDir(dir);
  for (const auto& f : files) {
    SCOPED_TRACE(f.first);
    ASSERT_NO_THROW(checkSurface(readSurface(writeFile(dir + "/check_" + f.first, f.second)), f.first));
    fuzz(mdir, f.first, f.second, [&](const std::string& p) { checkSurface(readSurface(p), p); }, seed++);
    fuzz(mdir, f.first, f.second, [&](const std::string& p) {
      ReadOptions o;
      o.weld_tolerance = 1e-3;
      const PointFields pf = readPointFields(p, o);
      for (const Column& c : pf.columns) ASSERT_EQ(static_cast<Eigen::Index>(c.size()), pf.xyz.cols());
    }, seed++);
  }
  if (mdir != dir) ::rmdir(mdir.c_str());
}

TEST(IoFuzz, PolylineReaderRefusesOrAcceptsMutants) {
  const std::string dir = scratchDir();
  Polylines pl;
  pl.vertices.resize(3, 5);
  for (int i = 0; i < 5; ++i) pl.vertices.col(i) = Eigen::Vector3f(float(i), 0.5f * float(i), -float(i));
  pl.edges = {{0, 1}, {1, 2}, {3, 4}};
  pl.vertex_columns = {Column::floats("strength", {1, 2, 3, 4, 5}), Column::uchars("type", {1, 1, 1, 2, 2})};
  std::uint32_t seed = 100;
  const std::string mdir = mutantDir(dir);
  for (const char* ext : {".ply", ".obj", ".vtk"}) {
    SCOPED_TRACE(ext);
    writePolylines(dir + "/l" + ext, pl, PlyEncoding::Ascii);
    fuzz(mdir, std::string("l") + ext, readFile(dir + "/l" + ext), [&](const std::string& p) {
      const Polylines r = readPolylines(p);
      for (const auto& e : r.edges)
        for (int v : e) ASSERT_TRUE(v >= 0 && v < r.vertices.cols());
      for (const Column& c : r.vertex_columns) ASSERT_EQ(static_cast<Eigen::Index>(c.size()), r.vertices.cols());
    }, seed++);
  }
  writePolylines(dir + "/b.ply", pl);
  fuzz(mdir, "b.ply", readFile(dir + "/b.ply"), [&](const std::string& p) { readPolylines(p); }, seed++);
  if (mdir != dir) ::rmdir(mdir.c_str());
}
