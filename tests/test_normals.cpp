// Orientation figures of issue 2 item 5, measured against the exact normals of the analytic
// surfaces: printed (so the figure is visible in the ctest log) and asserted.
#include <crest/analytic_surface.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

using namespace crest;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Figure {
  double outward = 0;  // % of all points whose normal is valid and has n . exact > 0
  double inward = 0;   // % valid with n . exact < 0
  double valid = 0;    // % with a normal
};

Figure measure(const SurfaceSamples& s, const NormalResult& r) {
  Figure f;
  const int n = s.size();
  for (int i = 0; i < n; ++i) {
    if (!r.valid[i]) continue;
    f.valid += 1;
    const float d = r.normals.col(i).dot(s.normals.col(i));
    if (d > 0) f.outward += 1;
    if (d < 0) f.inward += 1;
  }
  f.outward *= 100.0 / n;
  f.inward *= 100.0 / n;
  f.valid *= 100.0 / n;
  return f;
}

Figure orientationFigure(const AnalyticSurface& surface, double noise, int count = 20000, int k = 20,
                         std::uint64_t seed = 1) {
  SampleParams sp;
  sp.count = count;
  sp.noise = noise;
  sp.seed = seed;
  const SurfaceSamples s = sampleSurface(surface, sp);
  const NeighborGraph g = buildNeighborGraph(s.points, NeighborhoodParams::knn(k));
  NormalParams np;
  np.orientation = NormalParams::Orientation::Mst;
  const Figure f = measure(s, estimateNormals(s.points, g, np));
  std::printf("orientation %-12s n=%d k=%d noise=%.2f x spacing: outward %.3f%%  inward %.3f%%  valid %.3f%%\n",
              surface.name().c_str(), count, k, noise, f.outward, f.inward, f.valid);
  return f;
}

}  // namespace

TEST(NormalOrientation, ClosedSurfacesComeOutOutward) {
  for (const char* name : {"sphere", "torus", "ellipsoid", "sharp_box", "rounded_box"}) {
    const Figure f = orientationFigure(*makeSurface(name), 0.0);
    EXPECT_GE(f.outward, 99.5) << name;
  }
}

TEST(NormalOrientation, ClosedSurfacesWithNoiseComeOutOutward) {
  for (const char* name : {"sphere", "torus", "ellipsoid", "sharp_box", "rounded_box"}) {
    const Figure f = orientationFigure(*makeSurface(name), 0.2);
    EXPECT_GE(f.outward, 99.0) << name;
  }
}

TEST(NormalOrientation, OtherSeedsAndSizes) {
  // The figure must not hinge on one lucky sample.
  for (std::uint64_t seed : {7, 8}) {
    EXPECT_GE(orientationFigure(*makeSurface("sharp_box"), 0.2, 20000, 20, seed).outward, 99.0);
    EXPECT_GE(orientationFigure(*makeSurface("torus"), 0.2, 20000, 20, seed).outward, 99.0);
  }
  EXPECT_GE(orientationFigure(*makeSurface("ellipsoid"), 0.0, 5000, 12).outward, 99.5);
  EXPECT_GE(orientationFigure(*makeTorus(1, 0.25), 0.0, 8000, 16).outward, 99.5);
}

TEST(NormalOrientation, OpenMongePatchIsConsistentlyOriented) {
  for (const char* name : {"monge", "monge_patch", "cylinder"}) {
    const auto surface = makeSurface(name);
    for (double noise : {0.0, 0.2}) {
      const Figure f = orientationFigure(*surface, noise);
      const double one_side = std::max(f.outward, f.inward);
      std::printf("  %s noise %.1f: consistent on one side %.3f%%\n", surface->name().c_str(), noise, one_side);
      EXPECT_GE(one_side, 99.0) << surface->name();
    }
  }
}

TEST(NormalOrientation, TowardsTheViewpoint) {
  // Front-facing samples (as a scanner at `eye` sees them, self-occlusion aside) must come out
  // facing the sensor, i.e. outward, silhouette points included.
  struct Case {
    const char* name;
    Eigen::Vector3f eye;
  };
  for (const Case& c : {Case{"sphere", {0, 0, 4}}, Case{"torus", {0.5f, -0.3f, 3}}, Case{"sharp_box", {2, 1.5f, 2.5f}}}) {
    SampleParams sp;
    sp.count = 20000;
    sp.noise = 0.2;
    const SurfaceSamples all = sampleSurface(*makeSurface(c.name), sp);
    std::vector<int> keep;
    for (int i = 0; i < all.size(); ++i)
      if (all.normals.col(i).dot(c.eye - all.points.col(i)) > 0) keep.push_back(i);
    SurfaceSamples s;
    s.points.resize(3, keep.size());
    s.normals.resize(3, keep.size());
    for (std::size_t t = 0; t < keep.size(); ++t) {
      s.points.col(t) = all.points.col(keep[t]);
      s.normals.col(t) = all.normals.col(keep[t]);
    }
    const NeighborGraph g = buildNeighborGraph(s.points, NeighborhoodParams::knn(20));
    NormalParams np;
    np.has_viewpoint = true;
    np.viewpoint = c.eye;  // Auto picks the viewpoint
    const Figure f = measure(s, estimateNormals(s.points, g, np));
    // The plain rule sign(n . (eye - p)) alone, for comparison: it fails at grazing points,
    // where estimateNormals propagates from the confident ones instead.
    NormalResult plain = estimatePcaNormals(s.points, g);
    orientTowardsViewpoint(s.points, c.eye, plain.normals);
    const Figure fp = measure(s, plain);
    std::printf("orientation viewpoint %-9s front n=%d noise 0.2: outward %.3f%% (plain n.(eye-p) rule %.3f%%)\n",
                c.name, s.size(), f.outward, fp.outward);
    EXPECT_GE(f.outward, 99.5) << c.name;
    for (int i = 0; i < s.size(); ++i) {
      if (plain.valid[i]) {
        ASSERT_GE(plain.normals.col(i).dot(c.eye - s.points.col(i)), 0.0f);
      }
    }
  }
}

TEST(NormalOrientation, FromFaceWinding) {
  // A latitude-longitude triangulated sphere, wound counter-clockwise seen from outside.
  // 40 stray vertices on the sphere belong to no triangle: they take the orientation of the
  // face-oriented points through the graph.
  const int nu = 24, nv = 12, stray = 40;
  Eigen::Matrix3Xf p(3, nu * (nv - 1) + 2 + stray);
  std::vector<std::array<int, 3>> tri;
  for (int j = 1; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double u = 2 * kPi * i / nu, v = kPi * j / nv;
      p.col((j - 1) * nu + i) = Eigen::Vector3f(std::cos(u) * std::sin(v), std::sin(u) * std::sin(v), std::cos(v));
    }
  const int north = nu * (nv - 1), south = north + 1;
  p.col(north) = Eigen::Vector3f(0, 0, 1);
  p.col(south) = Eigen::Vector3f(0, 0, -1);
  std::mt19937_64 rng(4);
  for (int t = 0; t < stray; ++t) {
    const double u = 2 * kPi * double(rng() >> 11) * 0x1.0p-53, z = 2 * double(rng() >> 11) * 0x1.0p-53 - 1;
    p.col(south + 1 + t) = Eigen::Vector3f(std::sqrt(1 - z * z) * std::cos(u), std::sqrt(1 - z * z) * std::sin(u), z);
  }
  auto id = [&](int j, int i) { return (j - 1) * nu + (i % nu); };
  for (int i = 0; i < nu; ++i) {
    tri.push_back({north, id(1, i), id(1, i + 1)});
    tri.push_back({south, id(nv - 1, i + 1), id(nv - 1, i)});
    for (int j = 1; j < nv - 1; ++j) {
      tri.push_back({id(j, i), id(j + 1, i), id(j + 1, i + 1)});
      tri.push_back({id(j, i), id(j + 1, i + 1), id(j, i + 1)});
    }
  }
  // Check the winding of the fixture itself.
  for (const auto& t : tri) {
    const Eigen::Vector3f c = (p.col(t[0]) + p.col(t[1]) + p.col(t[2])) / 3;
    ASSERT_GT((p.col(t[1]) - p.col(t[0])).cross(p.col(t[2]) - p.col(t[0])).dot(c), 0);
  }
  const NeighborGraph g = buildNeighborGraph(p, NeighborhoodParams::knn(8));
  NormalParams np;  // Auto picks the faces
  NormalResult r = estimateNormals(p, g, np, &tri);
  int outward = 0, valid = 0;
  for (int i = 0; i < p.cols(); ++i)
    if (r.valid[i]) {
      ++valid;
      outward += r.normals.col(i).dot(p.col(i)) > 0;
    }
  std::printf("orientation face winding: outward %d of %d valid\n", outward, valid);
  EXPECT_EQ(outward, valid);
  EXPECT_EQ(valid, int(p.cols()));
  // Reversed winding gives inward normals: the faces, not a heuristic, decide.
  for (auto& t : tri) std::swap(t[1], t[2]);
  r = estimateNormals(p, g, np, &tri);
  for (int i = 0; i < p.cols(); ++i) EXPECT_LT(r.normals.col(i).dot(p.col(i)), 0) << i;
  // Without the propagation the stray points would keep the arbitrary PCA sign.
  NormalResult bare = estimatePcaNormals(p, g);
  orientByFaces(p, tri, bare.normals);
  int stray_inward = 0;
  for (int t = 0; t < stray; ++t) stray_inward += bare.normals.col(south + 1 + t).dot(p.col(south + 1 + t)) < 0;
  std::printf("  stray vertices with the bare face rule: %d of %d inward (reversed winding)\n", stray_inward, stray);
}

TEST(PcaNormals, ExactOnAPlaneAndInvalidWhenDegenerate) {
  Eigen::Matrix3Xf p(3, 400);
  std::mt19937_64 rng(3);
  const Eigen::Vector3f n = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  const Eigen::Vector3f a = n.unitOrthogonal(), b = n.cross(a);
  for (int i = 0; i < 400; ++i) {
    const float x = float(rng() >> 11) * 0x1.0p-53f, y = float(rng() >> 11) * 0x1.0p-53f;
    p.col(i) = Eigen::Vector3f(100, -50, 20) + x * a + y * b;  // far from the origin
  }
  const NormalResult r = estimatePcaNormals(p, buildNeighborGraph(p, NeighborhoodParams::knn(10)));
  EXPECT_EQ(r.countValid(), 400);
  for (int i = 0; i < 400; ++i) {
    EXPECT_NEAR(std::abs(r.normals.col(i).dot(n)), 1, 1e-4);
    EXPECT_LT(r.surface_variation[i], 1e-5);
  }
  // Identical points, a line, NaN points, too few neighbours: no normal, NaN, never a crash.
  Eigen::Matrix3Xf bad(3, 60);
  for (int i = 0; i < 20; ++i) bad.col(i) = Eigen::Vector3f(1, 1, 1);
  for (int i = 20; i < 50; ++i) bad.col(i) = Eigen::Vector3f(0.1f * i, 5, 5);
  for (int i = 50; i < 60; ++i) bad.col(i).setConstant(std::numeric_limits<float>::quiet_NaN());
  const NeighborGraph gb = buildNeighborGraph(bad, NeighborhoodParams::knn(6));
  const NormalResult rb = estimateNormals(bad, gb);
  EXPECT_EQ(rb.countValid(), 0);
  for (int i = 0; i < 60; ++i) EXPECT_TRUE(rb.normals.col(i).hasNaN());
}
