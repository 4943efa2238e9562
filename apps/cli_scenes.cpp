// Sample scenes for data/ (see cli_scenes.h). Own uniform and Gaussian transforms over
// mt19937_64 so the files are the same on every platform.
#include "cli_scenes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

namespace crest {
namespace cli {
namespace {

constexpr double kPi = 3.14159265358979323846;

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  double uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double gauss() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 g_;
};

// One proposal patch of a surface: uniform samples over `area`; sample() may reject (returns
// false) to carve holes, which keeps the accepted samples uniform over what remains.
struct Patch {
  double area;
  std::function<bool(Rng&, Eigen::Vector3d&, Eigen::Vector3d&)> sample;
};

// The part: a block with rounded vertical edges (radius kRc) and sharp top and bottom rims, a
// groove across the top (sharp convex rims, sharp concave floor edges) and a cylindrical boss
// whose base meets the top face in a sharp concave edge and whose top rim is filleted.
constexpr double kA = 1.0, kB = 0.6, kH = 0.25, kRc = 0.2;  // half extents, corner radius
constexpr double kG0 = 0.3, kG1 = 0.6, kGz = 0.1;           // groove x range and floor height
constexpr double kBx = -0.4, kBy = 0.0, kRb = 0.25;          // boss centre and radius
constexpr double kTop = 0.55, kF = 0.08;                     // boss top height, fillet radius

bool inRoundedRect(double x, double y) {
  const double dx = std::abs(x) - (kA - kRc), dy = std::abs(y) - (kB - kRc);
  return !(dx > 0 && dy > 0 && dx * dx + dy * dy > kRc * kRc);
}

std::vector<Patch> partPatches() {
  using V = Eigen::Vector3d;
  std::vector<Patch> ps;
  // Top face (minus groove and boss) and bottom face, by rejection from the rectangle.
  ps.push_back({4 * kA * kB, [](Rng& r, V& p, V& n) {
                  const double x = r.uniform(-kA, kA), y = r.uniform(-kB, kB);
                  if (!inRoundedRect(x, y) || (x > kG0 && x < kG1) || std::hypot(x - kBx, y - kBy) < kRb)
                    return false;
                  p = {x, y, kH}, n = {0, 0, 1};
                  return true;
                }});
  ps.push_back({4 * kA * kB, [](Rng& r, V& p, V& n) {
                  const double x = r.uniform(-kA, kA), y = r.uniform(-kB, kB);
                  if (!inRoundedRect(x, y)) return false;
                  p = {x, y, -kH}, n = {0, 0, -1};
                  return true;
                }});
  // Side walls: four flat sides and four quarter cylinders; the groove notches the y = +-B sides.
  const double ha = kA - kRc, hb = kB - kRc;
  for (int side = 0; side < 4; ++side) {
    const bool along_x = side % 2 == 0;
    const double len = 2 * (along_x ? ha : hb);
    ps.push_back({len * 2 * kH, [side, along_x, ha, hb](Rng& r, V& p, V& n) {
                    const double s = r.uniform(-1, 1), z = r.uniform(-kH, kH);
                    const double sign = side < 2 ? -1.0 : 1.0;
                    if (along_x) {
                      p = {s * ha, sign * kB, z}, n = {0, sign, 0};
                      if (p.x() > kG0 && p.x() < kG1 && z > kGz) return false;
                    } else {
                      p = {-sign * kA, s * hb, z}, n = {-sign, 0, 0};
                    }
                    return true;
                  }});
  }
  for (int corner = 0; corner < 4; ++corner) {
    const double cx = corner == 0 || corner == 3 ? ha : -ha, cy = corner < 2 ? hb : -hb;
    const double a0 = corner * kPi / 2;
    ps.push_back({kPi / 2 * kRc * 2 * kH, [cx, cy, a0](Rng& r, V& p, V& n) {
                    const double a = a0 + r.uniform(0, kPi / 2), z = r.uniform(-kH, kH);
                    n = {std::cos(a), std::sin(a), 0};
                    p = {cx + kRc * n.x(), cy + kRc * n.y(), z};
                    return true;
                  }});
  }
  // Groove floor and its two walls.
  ps.push_back({(kG1 - kG0) * 2 * kB, [](Rng& r, V& p, V& n) {
                  p = {r.uniform(kG0, kG1), r.uniform(-kB, kB), kGz}, n = {0, 0, 1};
                  return true;
                }});
  for (int w = 0; w < 2; ++w)
    ps.push_back({2 * kB * (kH - kGz), [w](Rng& r, V& p, V& n) {
                    p = {w == 0 ? kG0 : kG1, r.uniform(-kB, kB), r.uniform(kGz, kH)};
                    n = {w == 0 ? 1.0 : -1.0, 0, 0};
                    return true;
                  }});
  // Boss: cylinder, quarter-torus fillet (area element f (Rb - f + f cos phi), by rejection),
  // top disc.
  ps.push_back({2 * kPi * kRb * (kTop - kF - kH), [](Rng& r, V& p, V& n) {
                  const double a = r.uniform(0, 2 * kPi);
                  n = {std::cos(a), std::sin(a), 0};
                  p = {kBx + kRb * n.x(), kBy + kRb * n.y(), r.uniform(kH, kTop - kF)};
                  return true;
                }});
  ps.push_back({2 * kPi * kF * kRb * kPi / 2, [](Rng& r, V& p, V& n) {
                  const double a = r.uniform(0, 2 * kPi), phi = r.uniform(0, kPi / 2);
                  if (r.uniform() * kRb > kRb - kF + kF * std::cos(phi)) return false;
                  n = {std::cos(phi) * std::cos(a), std::cos(phi) * std::sin(a), std::sin(phi)};
                  const double rr = kRb - kF + kF * std::cos(phi);
                  p = {kBx + rr * std::cos(a), kBy + rr * std::sin(a), kTop - kF + kF * std::sin(phi)};
                  return true;
                }});
  ps.push_back({kPi * (kRb - kF) * (kRb - kF), [](Rng& r, V& p, V& n) {
                  const double rr = (kRb - kF) * std::sqrt(r.uniform()), a = r.uniform(0, 2 * kPi);
                  p = {kBx + rr * std::cos(a), kBy + rr * std::sin(a), kTop}, n = {0, 0, 1};
                  return true;
                }});
  return ps;
}

Scene makePart(const SceneParams& sp) {
  const std::vector<Patch> ps = partPatches();
  std::vector<double> cum;
  double total = 0;
  for (const Patch& p : ps) cum.push_back(total += p.area);
  Rng rng(sp.seed);
  const int n = sp.count;
  const int outliers = static_cast<int>(std::lround(sp.outlier_fraction * n));
  Scene s;
  s.points.resize(3, n);
  s.normals.resize(3, n);
  std::vector<double> accepted_area(ps.size(), 0.0);
  Eigen::Vector3d p, nn;
  for (int i = 0; i < n - outliers; ++i) {
    for (;;) {
      const double u = rng.uniform(0, total);
      std::size_t k = 0;
      while (k + 1 < cum.size() && u >= cum[k]) ++k;
      if (ps[k].sample(rng, p, nn)) break;
    }
    s.points.col(i) = p.cast<float>();
    s.normals.col(i) = nn.cast<float>();
  }
  // Noise along the normal in units of the mean spacing sqrt(area / count), area exact.
  const double rr = 4 * kA * kB - (4 - kPi) * kRc * kRc;
  const double area = rr - (kG1 - kG0) * 2 * kB - kPi * kRb * kRb  // top
                      + rr                                           // bottom
                      + 4 * (kA - kRc) * 2 * kH + 4 * (kB - kRc) * 2 * kH - 2 * (kG1 - kG0) * (kH - kGz) +
                      2 * kPi * kRc * 2 * kH                         // sides and corners
                      + (kG1 - kG0) * 2 * kB + 2 * 2 * kB * (kH - kGz)  // groove
                      + 2 * kPi * kRb * (kTop - kF - kH) + 2 * kPi * kF * ((kRb - kF) * kPi / 2 + kF) +
                      kPi * (kRb - kF) * (kRb - kF);                 // boss
  const double sigma = sp.noise * std::sqrt(area / n);
  for (int i = 0; i < n - outliers; ++i)
    if (sigma > 0) s.points.col(i) += static_cast<float>(sigma * rng.gauss()) * s.normals.col(i);
  const Eigen::Vector3d lo(-kA, -kB, -kH), hi(kA, kB, kTop);
  const Eigen::Vector3d glo = lo - 0.1 * (hi - lo), ghi = hi + 0.1 * (hi - lo);
  for (int i = n - outliers; i < n; ++i) {
    for (int k = 0; k < 3; ++k) s.points(k, i) = static_cast<float>(rng.uniform(glo[k], ghi[k]));
    s.normals.col(i).setConstant(std::numeric_limits<float>::quiet_NaN());
  }
  return s;
}

// ---- blob: a smooth free-form closed surface (a star-shaped bumpy ellipsoid) --------------

Eigen::Vector3d blobPoint(double u, double v) {
  const Eigen::Vector3d d(std::sin(v) * std::cos(u), std::sin(v) * std::sin(u), std::cos(v));
  auto bump = [&](const Eigen::Vector3d& c, double h, double w) {
    return h * std::exp(-(d - c.normalized()).squaredNorm() / w);
  };
  const double r = 1.0 + bump({1, 0.4, 0.5}, 0.5, 0.25) + bump({-0.6, 0.8, -0.2}, 0.4, 0.2) +
                   bump({-0.3, -0.7, 0.6}, 0.45, 0.15) - bump({0.2, -0.5, -0.8}, 0.25, 0.3);
  return Eigen::Vector3d(1.3, 1.0, 0.85).cwiseProduct(r * d);
}

Scene makeBlob(const SceneParams& sp) {
  // Area-uniform: (u, v) uniform, accepted with probability |p_u x p_v| / max (central differences).
  const double h = 1e-5;
  auto element = [&](double u, double v, Eigen::Vector3d* normal) {
    const Eigen::Vector3d pu = (blobPoint(u + h, v) - blobPoint(u - h, v)) / (2 * h);
    const Eigen::Vector3d pv = (blobPoint(u, v + h) - blobPoint(u, v - h)) / (2 * h);
    const Eigen::Vector3d c = pu.cross(pv);
    if (normal) *normal = (c.dot(blobPoint(u, v)) < 0 ? -c : c).normalized();  // star-shaped: outward
    return c.norm();
  };
  double max_el = 0, area = 0;
  const int gu = 400, gv = 200;
  for (int i = 0; i < gu; ++i)
    for (int j = 0; j < gv; ++j) {
      const double el = element((i + 0.5) * 2 * kPi / gu, (j + 0.5) * kPi / gv, nullptr);
      max_el = std::max(max_el, el);
      area += el * (2 * kPi / gu) * (kPi / gv);
    }
  max_el *= 1.25;
  Rng rng(sp.seed);
  Scene s;
  s.points.resize(3, sp.count);
  s.normals.resize(3, sp.count);
  const double sigma = sp.noise * std::sqrt(area / sp.count);
  Eigen::Vector3d n;
  for (int i = 0; i < sp.count; ++i) {
    double u, v;
    do {
      u = rng.uniform(0, 2 * kPi);
      v = rng.uniform(0, kPi);
    } while (rng.uniform() * max_el > element(u, v, &n));
    s.points.col(i) = (blobPoint(u, v) + sigma * rng.gauss() * n).cast<float>();
    s.normals.col(i) = n.cast<float>();
  }
  return s;
}

// ---- depth scene: pinhole camera at the origin looking along +z, x right, y down ----------

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
};

void hitPlaneRect(const Eigen::Vector3d& d, int axis, double value, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi, const Eigen::Vector3d& normal, Hit& h) {
  if (std::abs(d[axis]) < 1e-12) return;
  const double t = value / d[axis];
  if (t <= 0 || t >= h.t) return;
  const Eigen::Vector3d p = t * d;
  for (int k = 0; k < 3; ++k)
    if (k != axis && (p[k] < lo[k] || p[k] > hi[k])) return;
  h.t = t, h.n = normal;
}

void hitSphere(const Eigen::Vector3d& d, const Eigen::Vector3d& c, double r, Hit& h) {
  const double b = d.dot(c), disc = b * b - d.squaredNorm() * (c.squaredNorm() - r * r);
  if (disc < 0) return;
  const double t = (b - std::sqrt(disc)) / d.squaredNorm();
  if (t <= 0 || t >= h.t) return;
  h.t = t, h.n = (t * d - c).normalized();
}

void hitBox(const Eigen::Vector3d& d, const Eigen::Vector3d& c, const Eigen::Vector3d& half,
            const Eigen::Matrix3d& rot, Hit& h) {
  const Eigen::Vector3d o = rot.transpose() * (-c), dl = rot.transpose() * d;
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  int axis = -1;
  double sign = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dl[k]) < 1e-12) {
      if (std::abs(o[k]) > half[k]) return;
      continue;
    }
    double a = (-half[k] - o[k]) / dl[k], b = (half[k] - o[k]) / dl[k];
    double s = -1;
    if (a > b) std::swap(a, b), s = 1;
    if (a > t0) t0 = a, axis = k, sign = s;
    t1 = std::min(t1, b);
    if (t0 > t1) return;
  }
  if (axis < 0 || t0 <= 0 || t0 >= h.t) return;
  Eigen::Vector3d nl = Eigen::Vector3d::Zero();
  nl[axis] = sign;
  h.t = t0, h.n = rot * nl;
}

Scene makeDepthScene(const SceneParams& sp) {
  Scene s;
  s.width = sp.width;
  s.height = sp.height;
  const int n = sp.width * sp.height;
  s.points.resize(3, n);
  s.normals.resize(3, n);
  const double f = 0.9 * sp.width, cx = 0.5 * sp.width, cy = 0.5 * sp.height;
  const Eigen::Matrix3d box_rot = Eigen::AngleAxisd(35.0 * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Rng rng(sp.seed);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < sp.height; ++v)
    for (int u = 0; u < sp.width; ++u) {
      const Eigen::Vector3d d((u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1.0);
      Hit h;
      // Floor (y = 0.45, below the camera) and back wall (z = 3.2), both finite: rays past them
      // get no return (NaN), like a sensor's maximum range.
      hitPlaneRect(d, 1, 0.45, {-1.5, 0, 0.5}, {1.5, 1, 3.2}, {0, -1, 0}, h);
      hitPlaneRect(d, 2, 3.2, {-1.0, -0.5, 0}, {1.0, 0.45, 4}, {0, 0, -1}, h);
      hitSphere(d, {-0.35, 0.17, 2.1}, 0.28, h);
      hitBox(d, {0.3, 0.2, 2.4}, {0.25, 0.25, 0.25}, box_rot, h);
      const int i = v * sp.width + u;
      // Draw the dropout and noise for every pixel so a pixel's value depends only on the seed.
      const double drop = rng.uniform(), g = rng.gauss();
      if (!std::isfinite(h.t) || drop < sp.outlier_fraction) {
        s.points.col(i).setConstant(nan);
        s.normals.col(i).setConstant(nan);
        continue;
      }
      Eigen::Vector3d p = h.t * d;
      const double z = p.z(), sigma = sp.noise * 1e-3 * z * z;  // depth noise grows as z^2
      p *= (z + sigma * g) / z;
      s.points.col(i) = p.cast<float>();
      s.normals.col(i) = h.n.cast<float>();
    }
  return s;
}

}  // namespace

std::vector<SceneFeature> partFeatures(double step) {
  using V = Eigen::Vector3d;
  std::vector<SceneFeature> fs;
  auto add = [&](std::vector<V> pts, bool ridge, double half_width) {
    SceneFeature f;
    f.points.resize(3, static_cast<Eigen::Index>(pts.size()));
    for (std::size_t i = 0; i < pts.size(); ++i) f.points.col(static_cast<Eigen::Index>(i)) = pts[i];
    f.ridge = ridge, f.half_width = half_width;
    fs.push_back(std::move(f));
  };
  auto segment = [&](V a, V b, bool ridge, double half_width = 0) {
    const int n = std::max(2, static_cast<int>(std::ceil((b - a).norm() / step)) + 1);
    std::vector<V> pts;
    for (int i = 0; i < n; ++i) pts.push_back(a + (b - a) * (double(i) / (n - 1)));
    add(pts, ridge, half_width);
  };
  auto arc = [&](double cx, double cy, double r, double a0, double a1, double z, bool ridge,
                 double half_width = 0) {
    const int n = std::max(2, static_cast<int>(std::ceil(std::abs(a1 - a0) * r / step)) + 1);
    std::vector<V> pts;
    for (int i = 0; i < n; ++i) {
      const double a = a0 + (a1 - a0) * (double(i) / (n - 1));
      pts.push_back({cx + r * std::cos(a), cy + r * std::sin(a), z});
    }
    add(pts, ridge, half_width);
  };
  const double ha = kA - kRc, hb = kB - kRc;
  const double cx[4] = {ha, -ha, -ha, ha}, cy[4] = {hb, hb, -hb, -hb};
  // Sharp rims of the block; the groove cuts the top one on both y = +-B sides.
  for (const double z : {kH, -kH}) {
    for (const double s : {-1.0, 1.0}) {
      if (z > 0) {
        segment({-ha, s * kB, z}, {kG0, s * kB, z}, true);
        segment({kG1, s * kB, z}, {ha, s * kB, z}, true);
      } else {
        segment({-ha, s * kB, z}, {ha, s * kB, z}, true);
      }
      segment({s * kA, -hb, z}, {s * kA, hb, z}, true);
    }
    for (int c = 0; c < 4; ++c) arc(cx[c], cy[c], kRc, c * kPi / 2, (c + 1) * kPi / 2, z, true);
  }
  // The groove: convex rims on the top face and on the sides, concave floor edges.
  for (const double x : {kG0, kG1}) {
    segment({x, -kB, kH}, {x, kB, kH}, true);
    for (const double s : {-1.0, 1.0}) segment({x, s * kB, kGz}, {x, s * kB, kH}, true);
    segment({x, -kB, kGz}, {x, kB, kGz}, false);
  }
  for (const double s : {-1.0, 1.0}) segment({kG0, s * kB, kGz}, {kG1, s * kB, kGz}, true);
  // Rounded vertical edges and the boss fillet: their middles, half a chord of the arc either way.
  for (int c = 0; c < 4; ++c) {
    const double a = c * kPi / 2 + kPi / 4;
    const V m(cx[c] + kRc * std::cos(a), cy[c] + kRc * std::sin(a), 0);
    segment({m.x(), m.y(), -kH}, {m.x(), m.y(), kH}, true, 2 * kRc * std::sin(kPi / 8));
  }
  const double c45 = std::cos(kPi / 4);
  arc(kBx, kBy, kRb - kF + kF * c45, 0, 2 * kPi, kTop - kF + kF * c45, true, 2 * kF * std::sin(kPi / 8));
  arc(kBx, kBy, kRb, 0, 2 * kPi, kH, false);  // the boss base
  return fs;
}

std::vector<std::string> sceneNames() { return {"part", "blob", "depth_scene"}; }

bool isScene(const std::string& name) {
  const auto n = sceneNames();
  return std::find(n.begin(), n.end(), name) != n.end();
}

Scene makeScene(const std::string& name, const SceneParams& p) {
  if (name == "part") return makePart(p);
  if (name == "blob") return makeBlob(p);
  if (name == "depth_scene") return makeDepthScene(p);
  throw std::invalid_argument("makeScene: unknown scene '" + name + "' (expected part, blob or depth_scene)");
}

}  // namespace cli
}  // namespace crest
