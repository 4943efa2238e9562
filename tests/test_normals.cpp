// Orientation figures of issue 2 item 5, measured against the exact normals of the analytic
// surfaces: printed (so the figure is visible in the ctest log) and asserted.
#include <crest/analytic_surface.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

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

// The robust second pass (refitOutlierPlanes, NormalParams::robust): PCA planes that outliers
// pull are re-fitted as least-quantile planes; everything else keeps its PCA normal bit for bit.
namespace {

double angleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::min(1.0, std::abs(double(a.dot(b))))) * 180.0 / kPi;
}

// Points of a unit square on a tilted plane far from the origin; mode 0: noise of 0.2 x spacing
// and 5 % isolated spikes of +-[1, 3] x spacing along the normal; mode 1: a noise-free 90-degree
// roof (ridge along x = 0.5).
struct PlaneCase {
  Eigen::Matrix3Xf p;
  std::vector<char> spike;
  std::vector<Eigen::Vector2d> uv;
  Eigen::Vector3f n, a;
};

PlaneCase planeCase(int mode, double roof_noise = 0.0) {
  const int n = 2000;
  std::mt19937_64 rng(5);
  auto u01 = [&] { return double(rng() >> 11) * 0x1.0p-53; };
  PlaneCase c;
  c.n = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  c.a = c.n.unitOrthogonal();
  const Eigen::Vector3f b = c.n.cross(c.a);
  const double spacing = std::sqrt(1.0 / n);
  c.p.resize(3, n);
  c.spike.assign(n, 0);
  c.uv.resize(n);
  for (int i = 0; i < n; ++i) {
    c.uv[i] = {u01(), u01()};
    c.p.col(i) = Eigen::Vector3f(100, -50, 20) + float(c.uv[i].x()) * c.a + float(c.uv[i].y()) * b;
  }
  if (mode == 0) {
    // Gaussian noise of 0.2 x spacing along the normal (Box-Muller), then the spikes.
    for (int i = 0; i < n; ++i) {
      const double g = std::sqrt(-2 * std::log(1 - u01())) * std::cos(2 * kPi * u01());
      c.p.col(i) += float(0.2 * spacing * g) * c.n;
    }
    for (int made = 0; made < n / 20;) {
      const int s = int(u01() * n);
      const double d = (u01() < 0.5 ? -1 : 1) * (1 + 2 * u01()) * spacing;
      if (c.spike[s]) continue;
      c.spike[s] = 1;
      c.p.col(s) += float(d) * c.n;
      ++made;
    }
  } else {
    for (int i = 0; i < n; ++i) {
      const double g = std::sqrt(-2 * std::log(1 - u01())) * std::cos(2 * kPi * u01());
      c.p.col(i) -= float(std::abs(c.uv[i].x() - 0.5) - roof_noise * spacing * g) * c.n;
    }
  }
  return c;
}

bool interior(const Eigen::Vector2d& uv) { return uv.x() > 0.05 && uv.x() < 0.95 && uv.y() > 0.05 && uv.y() < 0.95; }

}  // namespace

TEST(RobustNormals, CleanSmoothCloudsKeepTheirPcaNormalsBitForBit) {
  // No plane of a clean or slightly noisy smooth cloud is suspicious (the trigger's floor is
  // above curvature heights, the variation trigger above the clean variation), so the default
  // pipeline's normals, and all that follows, are unchanged there.
  for (const char* name : {"ellipsoid", "monge", "sphere", "torus", "cylinder"})
    for (int count : {5000, 20000})
      for (double noise : {0.0, 0.05}) {
        SampleParams sp;
        sp.count = count;
        sp.noise = noise;
        const SurfaceSamples s = sampleSurface(*makeSurface(name), sp);
        const NeighborGraph g = buildNeighborGraph(s.points, NeighborhoodParams::knn(20));
        NormalResult r = estimatePcaNormals(s.points, g);
        EXPECT_EQ(refitOutlierPlanes(s.points, g, r), 0) << name << " " << count << " " << noise;
        if (count == 20000 && noise == 0.0 && (std::string(name) == "ellipsoid" || std::string(name) == "monge")) {
          NormalParams off;
          off.robust.enabled = false;
          const NormalResult a = estimateNormals(s.points, g), b = estimateNormals(s.points, g, off);
          EXPECT_EQ(std::memcmp(a.normals.data(), b.normals.data(), sizeof(float) * a.normals.size()), 0) << name;
        }
      }
}

TEST(RobustNormals, NoisyPlaneWithSpikes) {
  // Plane with noise of 0.2 x spacing and 5 % isolated spikes of +-[1, 3] x spacing: plain PCA
  // tilts the normals of the spikes' neighbours; the least-quantile plane drops the spikes.
  const PlaneCase c = planeCase(0);
  const NeighborGraph g = buildNeighborGraph(c.p, NeighborhoodParams::knn(20));
  const NormalResult plain = estimatePcaNormals(c.p, g);
  NormalResult rob = plain;
  const int refits = refitOutlierPlanes(c.p, g, rob);
  int off_plain = 0, off_rob = 0, evaluated = 0;
  double ss_plain = 0, ss_rob = 0;
  for (int i = 0; i < int(c.p.cols()); ++i) {
    if (c.spike[i] || !interior(c.uv[i])) continue;
    ++evaluated;
    const double a0 = angleDeg(plain.normals.col(i), c.n), a1 = angleDeg(rob.normals.col(i), c.n);
    off_plain += a0 > 5.0;
    off_rob += a1 > 5.0;
    ss_plain += a0 * a0;
    ss_rob += a1 * a1;
  }
  const double rms_plain = std::sqrt(ss_plain / evaluated), rms_rob = std::sqrt(ss_rob / evaluated);
  std::printf("noisy plane + 5%% spikes: %d re-fitted; of %d normals > 5 deg off: plain PCA %d, robust %d; rms angle "
              "%.2f -> %.2f deg\n", refits, evaluated, off_plain, off_rob, rms_plain, rms_rob);
  EXPECT_GE(off_plain, 365);         // 406 measured
  EXPECT_LE(off_rob, 165);           // 150 measured (239 with the one-ring fit of 7d6476a)
  EXPECT_LE(rms_rob, 3.5);           // 3.16 measured (3.77)
  EXPECT_LT(rms_rob, 0.7 * rms_plain);  // 5.09 measured
}

TEST(RobustNormals, CreaseKeepsItsPcaNormals) {
  // A 90-degree roof: the other face is no outlier. Near the ridge the PCA normal (between the
  // faces) is the better frame for the jets: in a face's frame the other face stands vertical and
  // is no height function, and a face normal there cost the 20k sharp box's crest recall 0.913 ->
  // 0.869 (test_crest_lines_accuracy) before the crease guards. So where two planes at a large
  // angle each hold their share of the neighbourhood, the PCA normal stays. Noise-free, the pass
  // does not run at all (RobustPlaneParams::min_cloud_variation). With noise, the plane is fitted
  // on the nearest 2 x 21 of the two-ring (RobustPlaneParams::score_factor): there the other
  // face is a planar sheet of >= crease_min_points points at 90 degrees and the crease guard
  // holds; over the one-ring alone the few points of the other face often did not pass it
  // (measured at 7d6476a, noise 0.2: 78 re-fits, 38 of the 91 ridge normals tilted, 27 to the
  // point's own face, 2 to the other; noise 0.3: 83 re-fits, 48 of 93).
  for (double noise : {0.0, 0.2, 0.3}) {
    const PlaneCase c = planeCase(1, noise);
    const NeighborGraph g = buildNeighborGraph(c.p, NeighborhoodParams::knn(20));
    const NormalResult plain = estimatePcaNormals(c.p, g);
    NormalResult rob = plain;
    const int refits = refitOutlierPlanes(c.p, g, rob);
    int near = 0, kept = 0;
    for (int i = 0; i < int(c.p.cols()); ++i) {
      int across = 0;
      for (const int* j = g.begin(i); j != g.end(i); ++j) across += (c.uv[*j].x() > 0.5) != (c.uv[i].x() > 0.5);
      if (across < 5 || !interior(c.uv[i])) continue;
      ++near;
      kept += plain.normals.col(i) == rob.normals.col(i);
    }
    std::printf("roof, noise %.1f: %d of %d re-fitted; near the ridge (>= 5 neighbours across) %d of %d keep the PCA "
                "normal\n", noise, refits, int(c.p.cols()), kept, near);
    if (noise == 0.0) {
      EXPECT_EQ(refits, 0);
    } else if (noise == 0.2) {
      EXPECT_LE(refits, 10);  // 5 measured (seeds 6, 7 of the roof: 3, 1)
      EXPECT_GE(kept, 85);    // 88 of 91 measured (seeds 6, 7: 102 of 103, 120 of 120)
    } else {
      EXPECT_LE(refits, 25);  // 19 measured
      EXPECT_GE(kept, 78);    // 82 of 93 measured
    }
  }
}

namespace {

struct OffCounts {
  int evaluated = 0, over10 = 0, over30 = 0, over60 = 0;
  double oriented = 0;  // closed: fraction n . exact > 0; open: the larger side
};

OffCounts offCounts(const SurfaceSamples& s, const Eigen::Matrix3Xf& normals, bool closed) {
  OffCounts c;
  int pos = 0;
  for (int i = 0; i < s.size(); ++i) {
    if (s.outlier[i] || !(s.boundary_distance[i] > 0.15)) continue;
    ++c.evaluated;
    const double a = angleDeg(normals.col(i), s.normals.col(i));
    c.over10 += a > 10;
    c.over30 += a > 30;
    c.over60 += a > 60;
    pos += normals.col(i).dot(s.normals.col(i)) > 0;
  }
  const double f = double(pos) / std::max(c.evaluated, 1);
  c.oriented = closed ? f : std::max(f, 1 - f);
  return c;
}

}  // namespace

TEST(RobustNormals, SpikesAndBurstsOnEllipsoidAndMonge) {
  // Scan-like outliers that land in the neighbourhoods (SampleParams::OutlierModel Spike, Mixed;
  // isolated or in bursts of 8): normals more than 10 / 30 / 60 degrees off the exact ones with
  // plain PCA and with the robust pass, over the surface samples (5k, seed 7, noise 0.2 x
  // spacing, MST orientation as the pipeline's). Limits: measured + ~10 %.
  using Model = SampleParams::OutlierModel;
  struct Case {
    const char* surface;
    Model model;
    double fraction;
    int burst;
    int plain10_min, rob10_max, rob30_max, rob60_max;
  };
  const Case cases[] = {
      // measured plain PCA > 10 deg, robust > 10 / 30 / 60: 190, 54 / 0 / 0 (plain > 30 / 60: 2 / 2);
      // in brackets robust with the one-ring fit of 7d6476a (RobustPlaneParams::score_factor 1)
      {"ellipsoid", Model::Spike, 0.05, 1, 171, 60, 1, 1},
      {"ellipsoid", Model::Spike, 0.10, 1, 410, 220, 8, 3},  // 456, 200 / 7 / 2 (plain 14 / 6; [262 / 7 / 2])
      {"ellipsoid", Model::Spike, 0.05, 8, 270, 81, 8, 1},   // 300, 73 / 7 / 0 (plain 51 / 0; [76 / 10 / 0])
      {"ellipsoid", Model::Mixed, 0.10, 8, 555, 297, 22, 2}, // 617, 270 / 20 / 1 (plain 74 / 1; [263 / 23 / 1])
      {"monge", Model::Spike, 0.05, 1, 104, 14, 1, 1},       // 116, 12 / 0 / 0 (plain 0 / 0; [25 / 0 / 0])
      {"monge", Model::Spike, 0.05, 8, 245, 99, 9, 1},       // 273, 90 / 8 / 0 (plain 32 / 0; [114 / 22 / 0])
      {"monge", Model::Mixed, 0.10, 8, 325, 105, 10, 2},     // 361, 95 / 9 / 1 (plain 62 / 3; [107 / 16 / 2])
  };
  for (const Case& c : cases) {
    SampleParams sp;
    sp.count = 5000;
    sp.seed = 7;
    sp.noise = 0.2;
    sp.outlier_fraction = c.fraction;
    sp.outlier_model = c.model;
    sp.spike_burst = c.burst;
    const auto surface = makeSurface(c.surface);
    const SurfaceSamples s = sampleSurface(*surface, sp);
    const NeighborGraph g = buildNeighborGraph(s.points, NeighborhoodParams::knn(20));
    NormalParams off;
    off.robust.enabled = false;
    const OffCounts p = offCounts(s, estimateNormals(s.points, g, off).normals, surface->closed());
    const OffCounts r = offCounts(s, estimateNormals(s.points, g).normals, surface->closed());
    std::printf("%-9s %-5s %4.0f%% burst %d: of %d normals off > 10 / 30 / 60 deg: plain PCA %d / %d / %d, robust %d / "
                "%d / %d; oriented %.2f%% / %.2f%%\n",
                c.surface, toString(c.model), 100 * c.fraction, c.burst, r.evaluated, p.over10, p.over30, p.over60,
                r.over10, r.over30, r.over60, 100 * p.oriented, 100 * r.oriented);
    EXPECT_GE(p.over10, c.plain10_min) << c.surface << " " << toString(c.model) << " " << c.fraction << " " << c.burst;
    EXPECT_LE(r.over10, c.rob10_max) << c.surface << " " << toString(c.model) << " " << c.fraction << " " << c.burst;
    EXPECT_LE(r.over30, c.rob30_max) << c.surface << " " << toString(c.model) << " " << c.fraction << " " << c.burst;
    EXPECT_LE(r.over60, c.rob60_max) << c.surface << " " << toString(c.model) << " " << c.fraction << " " << c.burst;
    EXPECT_GE(r.oriented, 0.99) << c.surface << " " << toString(c.model) << " " << c.fraction << " " << c.burst;
  }
}
