// Software renderer for clouds and crest lines (see crest/render.h for what it draws and why).
#include "crest/render.h"

#include "crest/neighbor_graph.h"

#include <Eigen/Geometry>
#include <png.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace crest {

namespace {

constexpr float kPi = 3.14159265358979f;

struct ViewFrame {
  Eigen::Vector3f right, up, forward;  // forward = viewing direction (into the screen)
};

ViewFrame frameFrom(const Eigen::Vector3f& forward_in, const Eigen::Vector3f& up_in) {
  ViewFrame f;
  f.forward = forward_in.normalized();
  Eigen::Vector3f r = f.forward.cross(up_in);
  if (r.norm() < 1e-6f) r = f.forward.cross(Eigen::Vector3f::UnitX());  // up parallel to view
  if (r.norm() < 1e-6f) r = f.forward.cross(Eigen::Vector3f::UnitY());
  f.right = r.normalized();
  f.up = f.right.cross(f.forward);
  return f;
}

ViewFrame viewFrame(const RenderParams& p) {
  if (p.use_camera) return frameFrom(p.camera.target - p.camera.eye, p.camera.up);
  const Eigen::Vector3f z = Eigen::Vector3f::UnitZ();
  switch (p.view) {
    case ViewPreset::Front: return frameFrom({0, 1, 0}, z);
    case ViewPreset::Side: return frameFrom({-1, 0, 0}, z);
    case ViewPreset::Top: return frameFrom({0, 0, -1}, Eigen::Vector3f::UnitY());
    case ViewPreset::Iso: return frameFrom({-1, 1, -1}, z);
    case ViewPreset::Sensor: return frameFrom({0, 0, 1}, {0, -1, 0});
    case ViewPreset::Auto:
    default: {
      const float az = 30.0f * kPi / 180.0f, el = 25.0f * kPi / 180.0f;
      const Eigen::Vector3f to_eye(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el),
                                   std::sin(el));
      return frameFrom(-to_eye, z);
    }
  }
}

using Rgb = std::array<float, 3>;

Rgb lerp(const Rgb& a, const Rgb& b, float t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}

Rgb rampColor(const Rgb* stops, int n, float t) {
  t = std::min(1.0f, std::max(0.0f, t)) * static_cast<float>(n - 1);
  const int i = std::min(n - 2, static_cast<int>(t));
  return lerp(stops[i], stops[i + 1], t - static_cast<float>(i));
}

// Signed fields: blue (negative) - white (0) - red (positive); otherwise a viridis-like ramp.
Rgb colorMap(float t, bool diverging) {
  static const Rgb kDiverging[] = {{40, 70, 200}, {140, 170, 240}, {245, 245, 245},
                                   {240, 150, 120}, {200, 30, 30}};
  static const Rgb kSequential[] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140},
                                    {94, 201, 98}, {253, 231, 37}};
  return rampColor(diverging ? kDiverging : kSequential, 5, t);
}

// 3x5 glyphs for colour-bar labels (digits and what %g prints).
const char* glyph(char c) {
  switch (c) {
    case '0': return "111101101101111";
    case '1': return "010110010010111";
    case '2': return "111001111100111";
    case '3': return "111001111001111";
    case '4': return "101101111001001";
    case '5': return "111100111001111";
    case '6': return "111100111101111";
    case '7': return "111001001001001";
    case '8': return "111101111101111";
    case '9': return "111101111001111";
    case '-': return "000000111000000";
    case '+': return "000010111010000";
    case '.': return "000000000000010";
    case 'e': case 'E': return "111100111100111";
    default: return "000000000000000";
  }
}

class Canvas {
 public:
  Canvas(int w, int h, const std::array<std::uint8_t, 3>& bg)
      : w_(w), h_(h), depth_(static_cast<std::size_t>(w) * h, kFar), line_depth_(depth_) {
    img_.width = w;
    img_.height = h;
    img_.rgb.resize(static_cast<std::size_t>(w) * h * 3);
    for (std::size_t i = 0; i < depth_.size(); ++i) std::copy(bg.begin(), bg.end(), &img_.rgb[i * 3]);
  }

  void set(int x, int y, const Rgb& c) {
    std::uint8_t* px = &img_.rgb[(static_cast<std::size_t>(y) * w_ + x) * 3];
    for (int k = 0; k < 3; ++k)
      px[k] = static_cast<std::uint8_t>(std::lround(std::min(255.0f, std::max(0.0f, c[k]))));
  }

  // A screen-space disc at one depth, z-tested against the splat buffer.
  void splat(float cx, float cy, float z, float r, const Rgb& c) {
    forDisc(cx, cy, r, [&](int x, int y, std::size_t i) {
      if (z >= depth_[i]) return;
      depth_[i] = z;
      set(x, y, c);
    });
  }

  // A line disc: visible unless a splat is clearly in front (by more than `slack`).
  void lineDot(float cx, float cy, float z, float r, float slack, const Rgb& c) {
    forDisc(cx, cy, r, [&](int x, int y, std::size_t i) {
      if (z - slack > depth_[i] || z >= line_depth_[i]) return;
      line_depth_[i] = z;
      set(x, y, c);
    });
  }

  void rect(int x0, int y0, int x1, int y1, const Rgb& c) {
    for (int y = std::max(0, y0); y < std::min(h_, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(w_, x1); ++x) set(x, y, c);
  }

  void text(int x, int y, const std::string& s, int scale, const Rgb& c) {
    for (char ch : s) {
      const char* g = glyph(ch);
      for (int gy = 0; gy < 5; ++gy)
        for (int gx = 0; gx < 3; ++gx)
          if (g[gy * 3 + gx] == '1')
            rect(x + gx * scale, y + gy * scale, x + (gx + 1) * scale, y + (gy + 1) * scale, c);
      x += 4 * scale;
    }
  }

  Image take() { return std::move(img_); }

 private:
  template <class F>
  void forDisc(float cx, float cy, float r, F&& f) {
    const int x0 = std::max(0, static_cast<int>(std::floor(cx - r)));
    const int x1 = std::min(w_ - 1, static_cast<int>(std::ceil(cx + r)));
    const int y0 = std::max(0, static_cast<int>(std::floor(cy - r)));
    const int y1 = std::min(h_ - 1, static_cast<int>(std::ceil(cy + r)));
    const float r2 = std::max(r * r, 0.5f);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const float dx = x + 0.5f - cx, dy = y + 0.5f - cy;
        if (dx * dx + dy * dy <= r2) f(x, y, static_cast<std::size_t>(y) * w_ + x);
      }
  }

  static constexpr float kFar = std::numeric_limits<float>::infinity();
  int w_, h_;
  std::vector<float> depth_, line_depth_;
  Image img_;
};

Rgb toRgb(const std::array<std::uint8_t, 3>& c) {
  return {static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])};
}

std::string label(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", static_cast<double>(v));
  return buf;
}

double estimateSpacing(const Eigen::Matrix3Xf& points) {
  // Mean nearest-neighbour distance; a strided subset keeps huge clouds cheap (the spacing of
  // a subset over-estimates, so rescale by sqrt of the stride for a surface sample).
  const Eigen::Index n = points.cols();
  const Eigen::Index stride = std::max<Eigen::Index>(1, n / 200000);
  Eigen::Matrix3Xf sub(3, (n + stride - 1) / stride);
  for (Eigen::Index i = 0, j = 0; i < n; i += stride, ++j) sub.col(j) = points.col(i);
  const double s = buildNeighborGraph(sub, NeighborhoodParams::knn(1)).meanSpacing();
  return s / std::sqrt(static_cast<double>(stride));
}

}  // namespace

ViewPreset parseViewPreset(const std::string& name) {
  for (ViewPreset v : {ViewPreset::Auto, ViewPreset::Front, ViewPreset::Side, ViewPreset::Top,
                       ViewPreset::Iso, ViewPreset::Sensor})
    if (name == toString(v)) return v;
  throw std::invalid_argument("view: expected auto, front, side, top, iso or sensor, got '" + name +
                              "'");
}

const char* toString(ViewPreset v) {
  switch (v) {
    case ViewPreset::Auto: return "auto";
    case ViewPreset::Front: return "front";
    case ViewPreset::Side: return "side";
    case ViewPreset::Top: return "top";
    case ViewPreset::Iso: return "iso";
    case ViewPreset::Sensor: return "sensor";
  }
  return "auto";
}

void RenderParams::validate() const {
  if (width < 16 || width > 16384) throw std::invalid_argument("RenderParams.width: expected 16..16384");
  if (height < 16 || height > 16384)
    throw std::invalid_argument("RenderParams.height: expected 16..16384");
  if (!(point_radius_px >= 0.0f && point_radius_px <= 100.0f))
    throw std::invalid_argument("RenderParams.point_radius_px: expected 0..100");
  if (!(line_width_px >= 0.0f && line_width_px <= 100.0f))
    throw std::invalid_argument("RenderParams.line_width_px: expected 0..100");
  if (!(margin >= 0.0f && margin < 0.45f)) throw std::invalid_argument("RenderParams.margin: expected 0..0.45");
  if (use_camera && (camera.target - camera.eye).norm() <= 0.0f)
    throw std::invalid_argument("RenderParams.camera: eye and target coincide");
}

Image render(const RenderInput& in, const RenderParams& p) {
  p.validate();
  const Eigen::Matrix3Xf empty(3, 0);
  const Eigen::Matrix3Xf& pts = in.points ? *in.points : empty;
  const Eigen::Index n = pts.cols();
  if (in.normals && in.normals->cols() != n)
    throw std::invalid_argument("render: normals must have one column per point");
  if (in.scalar && in.scalar->size() != n)
    throw std::invalid_argument("render: scalar must have one value per point");
  if (in.lines) {
    const Eigen::Index m = in.lines->vertices.cols();
    for (const auto& e : in.lines->edges)
      if (e[0] < 0 || e[1] < 0 || e[0] >= m || e[1] >= m)
        throw std::invalid_argument("render: a line edge indexes past the line vertices");
    if (!in.lines->vertex_type.empty() && static_cast<Eigen::Index>(in.lines->vertex_type.size()) != m)
      throw std::invalid_argument("render: vertex_type must have one entry per line vertex");
  }

  // Fit the orthographic projection to everything finite that will be drawn.
  const ViewFrame f = viewFrame(p);
  Eigen::Matrix3f rot;
  rot.row(0) = f.right.transpose();
  rot.row(1) = f.up.transpose();
  rot.row(2) = f.forward.transpose();
  // The sensor view is a pinhole projection from the origin (a depth image is in the sensor
  // frame): an orthographic view along +z would collapse a floor seen at a grazing angle into a
  // line. Every other view is orthographic. Points behind the sensor are not drawn.
  const bool perspective = !p.use_camera && p.view == ViewPreset::Sensor;
  auto view = [&](const Eigen::Vector3f& q, Eigen::Vector3f& c) {
    c = rot * q;
    if (!perspective) return true;
    if (!(c[2] > 0.0f)) return false;
    c[0] /= c[2];
    c[1] /= c[2];
    return true;
  };
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  std::vector<float> depths;
  auto grow = [&](const Eigen::Vector3f& q) {
    Eigen::Vector3f c;
    if (!q.allFinite() || !view(q, c)) return;
    if (perspective) depths.push_back(c[2]);
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], c[k]), hi[k] = std::max(hi[k], c[k]);
  };
  for (Eigen::Index i = 0; i < n; ++i) grow(pts.col(i));
  if (in.lines)
    for (const auto& e : in.lines->edges) grow(in.lines->vertices.col(e[0])), grow(in.lines->vertices.col(e[1]));
  if (!(lo[0] <= hi[0])) throw std::runtime_error("render: nothing finite to draw");

  const bool by_scalar = in.scalar != nullptr;
  const bool bar = by_scalar && p.color_bar;
  const int bar_space = bar ? std::max(60, p.width / 10) : 0;
  const float avail_w = (p.width - bar_space) * (1.0f - 2.0f * p.margin);
  const float avail_h = p.height * (1.0f - 2.0f * p.margin);
  const float ext_x = std::max(hi[0] - lo[0], 1e-12f), ext_y = std::max(hi[1] - lo[1], 1e-12f);
  float scale = std::min(avail_w / ext_x, avail_h / ext_y);
  if (!(hi[0] - lo[0] > 0.0f) && !(hi[1] - lo[1] > 0.0f)) scale = 1.0f;  // a single point
  const float cx = 0.5f * (lo[0] + hi[0]), cy = 0.5f * (lo[1] + hi[1]);
  const float ox = 0.5f * (p.width - bar_space), oy = 0.5f * p.height;
  auto screen = [&](const Eigen::Vector3f& q, float& sx, float& sy, float& z) {
    Eigen::Vector3f c;
    if (!view(q, c)) return false;
    sx = ox + (c[0] - cx) * scale;
    sy = oy - (c[1] - cy) * scale;
    z = c[2];
    return true;
  };
  // Perspective: lengths at the median depth set the splat size (world length -> pixels).
  float length_scale = scale;
  if (perspective && !depths.empty()) {
    std::nth_element(depths.begin(), depths.begin() + static_cast<std::ptrdiff_t>(depths.size() / 2), depths.end());
    length_scale = scale / std::max(depths[depths.size() / 2], 1e-12f);
  }

  double spacing = in.spacing;
  if (spacing <= 0.0 && n > 1) spacing = estimateSpacing(pts);
  if (!(spacing > 0.0)) spacing = std::max(ext_x, ext_y) / 200.0;
  const float min_side = static_cast<float>(std::min(p.width, p.height));
  const float radius = p.point_radius_px > 0.0f
                           ? p.point_radius_px
                           : std::min(0.03f * min_side, std::max(1.0f, 2.0f * static_cast<float>(spacing) * length_scale));

  // Scalar range (robust by default) and map type.
  float smin = p.scalar_min, smax = p.scalar_max;
  bool diverging = false;
  if (by_scalar) {
    std::vector<float> vals;
    vals.reserve(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i)
      if (std::isfinite((*in.scalar)[i]) && pts.col(i).allFinite()) vals.push_back((*in.scalar)[i]);
    if (!vals.empty() && (std::isnan(smin) || std::isnan(smax))) {
      auto at = [&](double q) {
        std::size_t k = static_cast<std::size_t>(q * static_cast<double>(vals.size() - 1));
        std::nth_element(vals.begin(), vals.begin() + static_cast<std::ptrdiff_t>(k), vals.end());
        return vals[k];
      };
      if (std::isnan(smin)) smin = at(0.02);
      if (std::isnan(smax)) smax = at(0.98);
    }
    if (std::isnan(smin)) smin = 0.0f;
    if (std::isnan(smax)) smax = 1.0f;
    if (smin < 0.0f && smax > 0.0f) {
      diverging = true;
      const float a = std::max(-smin, smax);
      smin = -a;
      smax = a;
    }
    if (!(smax > smin)) smax = smin + 1e-6f * std::max(1.0f, std::abs(smin));
  }

  // Light from the viewer's upper left, slightly in front; two-sided Lambert.
  const Eigen::Vector3f light = (-0.35f * f.right + 0.45f * f.up - 0.82f * f.forward).normalized();
  const Rgb base = toRgb(p.surface_color);
  Canvas canvas(p.width, p.height, p.background);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3f q = pts.col(i);
    if (!q.allFinite()) continue;
    float sx, sy, z;
    if (!screen(q, sx, sy, z)) continue;
    float shade;
    const bool have_n = in.normals && in.normals->col(i).allFinite() && in.normals->col(i).norm() > 0.0f;
    if (have_n) {
      shade = 0.25f + 0.75f * std::abs(in.normals->col(i).normalized().dot(light));
    } else {
      shade = 0.35f + 0.65f * (1.0f - (z - lo[2]) / std::max(hi[2] - lo[2], 1e-12f));
    }
    Rgb c;
    if (by_scalar && std::isfinite((*in.scalar)[i])) {
      c = colorMap(((*in.scalar)[i] - smin) / (smax - smin), diverging);
      const float s = in.normals ? 0.6f + 0.4f * shade : 1.0f;
      for (float& v : c) v *= s;
    } else {
      c = {base[0] * shade, base[1] * shade, base[2] * shade};
    }
    canvas.splat(sx, sy, z, radius, c);
  }

  if (in.lines) {
    const float width = p.line_width_px > 0.0f ? p.line_width_px : std::max(2.0f, min_side / 300.0f);
    // Lines lie on the surface: accept them unless a splat is in front by a few spacings.
    const float slack = 3.0f * std::max(static_cast<float>(spacing), radius / length_scale);
    const Rgb ridge = toRgb(p.ridge_color), valley = toRgb(p.valley_color);
    const Rgb other{0, 0, 0};
    const auto& lv = in.lines->vertices;
    for (const auto& e : in.lines->edges) {
      const Eigen::Vector3f a = lv.col(e[0]), b = lv.col(e[1]);
      if (!a.allFinite() || !b.allFinite()) continue;
      float ax, ay, az, bx, by, bz;
      if (!screen(a, ax, ay, az) || !screen(b, bx, by, bz)) continue;
      const int steps = 1 + static_cast<int>(std::ceil(std::max(std::abs(bx - ax), std::abs(by - ay))));
      for (int s = 0; s <= steps; ++s) {
        const float t = static_cast<float>(s) / static_cast<float>(steps);
        const int vi = t < 0.5f ? e[0] : e[1];
        const std::uint8_t type = in.lines->vertex_type.empty() ? 0 : in.lines->vertex_type[vi];
        const Rgb& c = type == 0 ? ridge : type == 1 ? valley : other;
        canvas.lineDot(ax + (bx - ax) * t, ay + (by - ay) * t, az + (bz - az) * t, 0.5f * width, slack, c);
      }
    }
  }

  if (bar) {
    // Vertical bar on the right, max at the top, labelled with the range ends (and 0).
    const int scale_txt = std::max(1, (p.height + 150) / 300);
    const int bx0 = p.width - bar_space + bar_space / 6, bx1 = bx0 + std::max(10, bar_space / 5);
    const int by0 = p.height / 8, by1 = p.height - p.height / 8;
    const Rgb ink{30, 30, 30};
    canvas.rect(bx0 - 1, by0 - 1, bx1 + 1, by1 + 1, ink);
    for (int y = by0; y < by1; ++y) {
      const float t = 1.0f - static_cast<float>(y - by0) / static_cast<float>(by1 - by0 - 1);
      canvas.rect(bx0, y, bx1, y + 1, colorMap(t, diverging));
    }
    const int tx = bx1 + 3 * scale_txt;
    canvas.text(tx, by0 - 2 * scale_txt, label(smax), scale_txt, ink);
    canvas.text(tx, by1 - 3 * scale_txt, label(smin), scale_txt, ink);
    if (diverging) canvas.text(tx, (by0 + by1) / 2 - 2 * scale_txt, "0", scale_txt, ink);
  }
  return canvas.take();
}

void writePng(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw std::invalid_argument(path + ": image has inconsistent size");
  std::string tmp = path + ".tmpXXXXXX";
  const int fd = mkstemp(&tmp[0]);
  if (fd < 0) throw std::runtime_error(path + ": cannot create file (" + std::strerror(errno) + ")");
  fchmod(fd, 0644);
  FILE* fp = fdopen(fd, "wb");
  if (!fp) {
    close(fd);
    unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot open for writing");
  }
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  pi.width = static_cast<png_uint_32>(image.width);
  pi.height = static_cast<png_uint_32>(image.height);
  pi.format = PNG_FORMAT_RGB;
  const int ok = png_image_write_to_stdio(&pi, fp, 0, image.rgb.data(), 0, nullptr);
  const std::string why = ok ? "" : pi.message;
  png_image_free(&pi);
  const bool flushed = std::fflush(fp) == 0 && fsync(fileno(fp)) == 0;
  const bool closed = std::fclose(fp) == 0;
  if (!ok || !flushed || !closed) {
    unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot write PNG" + (why.empty() ? "" : " (" + why + ")"));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename into place (" + err + ")");
  }
}

Image readPng(const std::string& path) {
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&pi, path.c_str())) {
    const std::string why = pi.message;
    png_image_free(&pi);
    throw std::runtime_error(path + ": cannot read PNG (" + why + ")");
  }
  pi.format = PNG_FORMAT_RGB;
  Image img;
  img.width = static_cast<int>(pi.width);
  img.height = static_cast<int>(pi.height);
  img.rgb.resize(PNG_IMAGE_SIZE(pi));
  if (!png_image_finish_read(&pi, nullptr, img.rgb.data(), 0, nullptr)) {
    const std::string why = pi.message;
    png_image_free(&pi);
    throw std::runtime_error(path + ": cannot decode PNG (" + why + ")");
  }
  return img;
}

}  // namespace crest
