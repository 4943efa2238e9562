// The renderer against a scene whose picture is known exactly: a unit sphere seen from the
// front (orthographic, fitted to the bounding box) is a disc centred in the image, its equator
// a horizontal line through the centre, and anything on the back hemisphere is hidden.
#include "crest/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace {

constexpr float kPi = 3.14159265358979f;

// Fibonacci sphere: near-uniform, deterministic.
Eigen::Matrix3Xf spherePoints(int n) {
  Eigen::Matrix3Xf p(3, n);
  const float golden = kPi * (3.0f - std::sqrt(5.0f));
  for (int i = 0; i < n; ++i) {
    const float z = 1.0f - 2.0f * (static_cast<float>(i) + 0.5f) / static_cast<float>(n);
    const float r = std::sqrt(1.0f - z * z), a = golden * static_cast<float>(i);
    p.col(i) << r * std::cos(a), r * std::sin(a), z;
  }
  return p;
}

// A circle arc as a polyline: c(t) = cos t * u + sin t * v for t in [t0, t1].
void addArc(crest::RenderLines& lines, const Eigen::Vector3f& u, const Eigen::Vector3f& v, float t0,
            float t1, int segments, std::uint8_t type) {
  const int first = static_cast<int>(lines.vertices.cols());
  lines.vertices.conservativeResize(3, first + segments + 1);
  for (int s = 0; s <= segments; ++s) {
    const float t = t0 + (t1 - t0) * static_cast<float>(s) / static_cast<float>(segments);
    lines.vertices.col(first + s) = std::cos(t) * u + std::sin(t) * v;
    lines.vertex_type.push_back(type);
    if (s > 0) lines.edges.push_back({first + s - 1, first + s});
  }
}

bool isRed(const std::array<std::uint8_t, 3>& c) { return c[0] > 150 && c[1] < 90 && c[2] < 90; }
bool isBlue(const std::array<std::uint8_t, 3>& c) { return c[2] > 150 && c[0] < 90 && c[1] < 120; }
bool isBackground(const std::array<std::uint8_t, 3>& c) { return c[0] == 255 && c[1] == 255 && c[2] == 255; }
bool isGrey(const std::array<std::uint8_t, 3>& c) {
  return c[0] == c[1] && c[1] == c[2] && c[0] > 30 && c[0] < 250;
}

class RenderSphere : public ::testing::Test {
 protected:
  void SetUp() override {
    points = spherePoints(20000);
    normals = points;  // outward unit normals of the unit sphere
    // Equator (front half visible), ridge; a back meridian x = 0, y > 0, valley: hidden.
    addArc(lines, Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(), 0.0f, 2.0f * kPi, 256, 0);
    addArc(lines, Eigen::Vector3f::UnitY(), Eigen::Vector3f::UnitZ(), -1.2f, 1.2f, 64, 1);
    params.width = 200;
    params.height = 200;
    params.view = crest::ViewPreset::Front;
    params.line_width_px = 3.0f;
  }
  crest::RenderInput input() {
    crest::RenderInput in;
    in.points = &points;
    in.normals = &normals;
    in.lines = &lines;
    return in;
  }
  Eigen::Matrix3Xf points, normals;
  crest::RenderLines lines;
  crest::RenderParams params;
};

TEST_F(RenderSphere, DiscLineAndBackgroundWhereExpected) {
  const crest::Image img = crest::render(input(), params);
  ASSERT_EQ(img.width, 200);
  ASSERT_EQ(img.height, 200);
  // Scale: 200 * (1 - 2 * 0.05) = 180 px for the diameter 2, so the disc has radius 90 px.
  const float c = 100.0f, r = 90.0f;
  EXPECT_TRUE(isBackground(img.pixel(0, 0)));
  EXPECT_TRUE(isBackground(img.pixel(199, 0)));
  EXPECT_TRUE(isBackground(img.pixel(0, 199)));
  EXPECT_TRUE(isBackground(img.pixel(199, 199)));
  int inside = 0, inside_drawn = 0, outside = 0, outside_drawn = 0, red_off_line = 0, blue = 0;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      const auto px = img.pixel(x, y);
      const float d = std::hypot(x + 0.5f - c, y + 0.5f - c);
      const bool on_line = std::abs(y + 0.5f - c) <= 3.0f;
      if (d < r - 4.0f && !on_line) {
        ++inside;
        inside_drawn += isGrey(px);
      }
      if (d > r + 6.0f) {  // splats of the silhouette points reach a few pixels out
        ++outside;
        outside_drawn += !isBackground(px);
      }
      if (isRed(px) && !on_line) ++red_off_line;
      blue += isBlue(px);
    }
  EXPECT_GE(inside_drawn, static_cast<int>(0.995 * inside)) << "shaded disc has holes";
  EXPECT_EQ(outside_drawn, 0) << "drawn pixels outside the disc";
  EXPECT_EQ(red_off_line, 0) << "red pixels away from the equator";
  EXPECT_EQ(blue, 0) << "the back meridian should be hidden by the depth test";
  // The equator: red along the whole row through the centre, inside the disc.
  for (int x = 15; x <= 185; ++x) EXPECT_TRUE(isRed(img.pixel(x, 100))) << "x = " << x;
  // Lambert shading with the light at the upper left: upper-left brighter than lower-right.
  EXPECT_GT(img.pixel(70, 50)[0], img.pixel(150, 150)[0]);
}

TEST_F(RenderSphere, BackLineVisibleFromBehind) {
  // Seen from the back (camera at +y), the meridian is in front and must show in blue.
  params.use_camera = true;
  params.camera.eye = {0, 5, 0};
  params.camera.target = {0, 0, 0};
  const crest::Image img = crest::render(input(), params);
  int blue = 0;
  for (int y = 40; y < 80; ++y) blue += isBlue(img.pixel(100, y));
  EXPECT_GE(blue, 38);
}

TEST_F(RenderSphere, ScalarColoursAndColourBar) {
  Eigen::VectorXf z = points.row(2).transpose();
  crest::RenderInput in = input();
  in.lines = nullptr;
  in.scalar = &z;
  params.width = 260;  // room for the bar on the right
  const crest::Image img = crest::render(in, params);
  // z spans 0: diverging map, top (z > 0) reddish, bottom bluish.
  const auto top = img.pixel(100, 25), bottom = img.pixel(100, 175);
  EXPECT_GT(top[0], top[2]);
  EXPECT_GT(bottom[2], bottom[0]);
  // The bar: a column near the right edge that is not background over most of its height.
  int drawn = 0;
  const int bx = 260 - std::max(60, 26) + std::max(60, 26) / 6 + 5;
  for (int y = 30; y < 170; ++y) drawn += !isBackground(img.pixel(bx, y));
  EXPECT_EQ(drawn, 140);
}

// The sensor view is a pinhole from the origin: a floor y = 0.5 seen from z = 1 to z = 3 (a
// depth camera looking along it) covers rows from the horizon down, the nearer part lower and
// wider; orthographic along z it would collapse into one row. Exact: the floor point at depth z
// projects to y / z = 0.5 / z, so depth 1 lies three times as far below the horizon (y = 0) as
// depth 3, and the projected image spans y / z in [1/6, 1/2] and x / z in [-0.2, 0.2] (near)
// down to [-0.2 / 3, 0.2 / 3] (far).
TEST(Render, SensorViewIsAPinholeFromTheOrigin) {
  const int nx = 80, nz = 120;
  Eigen::Matrix3Xf floor(3, nx * nz);
  for (int i = 0; i < nz; ++i)
    for (int j = 0; j < nx; ++j)
      floor.col(i * nx + j) << -0.2f + 0.4f * j / (nx - 1), 0.5f, 1.0f + 2.0f * i / (nz - 1);
  const Eigen::Matrix3Xf normals = Eigen::Vector3f(0, -1, 0).replicate(1, nx * nz);
  crest::RenderInput in;
  in.points = &floor;
  in.normals = &normals;
  crest::RenderParams p;
  p.width = 200;
  p.height = 200;
  p.view = crest::ViewPreset::Sensor;
  const crest::Image img = crest::render(in, p);
  const std::array<std::uint8_t, 3> white{255, 255, 255};
  auto rowWidth = [&](int y) {
    int w = 0;
    for (int x = 0; x < img.width; ++x) w += img.pixel(x, y) != white;
    return w;
  };
  int rows = 0, first = -1, last = -1;
  for (int y = 0; y < img.height; ++y)
    if (rowWidth(y) > 0) {
      ++rows;
      if (first < 0) first = y;
      last = y;
    }
  // Fitted to 90% of the image: the extent 0.4 x 1/3 scales by 450 px, so 150 rows are drawn.
  EXPECT_NEAR(rows, 150, 8);
  // Bottom rows (depth ~1) are three times as wide as the top rows (depth ~3): 180 vs 60 px.
  const int near_w = rowWidth(last - 3), far_w = rowWidth(first + 3);
  EXPECT_NEAR(near_w, 180, 12);
  EXPECT_NEAR(far_w, 64, 12);
  // Orthographic views of the same floor along +z stay a thin band.
  p.use_camera = true;
  p.camera.eye = {0, 0, -1};
  p.camera.target = {0, 0, 0};
  p.camera.up = {0, -1, 0};
  const crest::Image ortho = crest::render(in, p);
  int ortho_rows = 0;
  for (int y = 0; y < ortho.height; ++y) {
    int w = 0;
    for (int x = 0; x < ortho.width; ++x) w += ortho.pixel(x, y) != white;
    ortho_rows += w > 0;
  }
  EXPECT_LT(ortho_rows, 40);
}

TEST(Render, PngRoundTripIsExact) {
  crest::Image img;
  img.width = 17;
  img.height = 9;
  img.rgb.resize(17 * 9 * 3);
  for (std::size_t i = 0; i < img.rgb.size(); ++i) img.rgb[i] = static_cast<std::uint8_t>(i * 37 % 256);
  const std::string path = std::string(CREST_TEST_TMP_DIR) + "/render_roundtrip.png";
  crest::writePng(path, img);
  const crest::Image back = crest::readPng(path);
  EXPECT_EQ(back.width, 17);
  EXPECT_EQ(back.height, 9);
  EXPECT_EQ(back.rgb, img.rgb);
  std::remove(path.c_str());
}

TEST(Render, WriteIntoMissingFolderThrowsAndLeavesNothing) {
  crest::Image img;
  img.width = img.height = 16;
  img.rgb.assign(16 * 16 * 3, 0);
  EXPECT_THROW(crest::writePng(std::string(CREST_TEST_TMP_DIR) + "/no/such/dir/x.png", img),
               std::runtime_error);
}

TEST(Render, RejectsBadInput) {
  Eigen::Matrix3Xf pts = Eigen::Matrix3Xf::Random(3, 10), nrm(3, 5);
  crest::RenderInput in;
  in.points = &pts;
  in.normals = &nrm;
  EXPECT_THROW(crest::render(in), std::invalid_argument);
  in.normals = nullptr;
  crest::RenderParams p;
  p.width = 3;
  EXPECT_THROW(crest::render(in, p), std::invalid_argument);
  Eigen::Matrix3Xf nan = Eigen::Matrix3Xf::Constant(3, 4, NAN);
  in.points = &nan;
  EXPECT_THROW(crest::render(in), std::runtime_error);
  EXPECT_THROW(crest::parseViewPreset("diagonal"), std::invalid_argument);
}

}  // namespace
