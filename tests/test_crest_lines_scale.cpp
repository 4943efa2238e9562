// The ellipsoid rim must stay one closed ridge when float32 rounding of the coordinates, not the
// sampling, limits the extremalities (issue 5: a 1,000,000-point ellipsoid near the origin gave
// ~190 rim pieces). The 26-sample quartic jet turns the coordinates' rounding (std ~ulp / sqrt(12))
// into e noise growing like 1 / spacing^3. At 1M points near the origin that noise is ~10 % of
// |e| and scatters the rim's zero crossings up to 12 spacings across it; the same regime is
// reached cheaply with 20,000 points and the ellipsoid centred at x = 2000 (ulp 2.4e-4 instead of
// 1.2e-7). Reference: the rim z = 0, an ellipse with semi-axes 1.5 and 1, length 7.9327.
#include "support/crest_eval.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

namespace {

using namespace crest_test;
using crest::CrestLineParams;
using crest::CrestLines;
using crest::CrestType;

constexpr double kRimLength = 7.932719;  // ellipse perimeter, semi-axes 1.5 and 1
constexpr float kOffset = 2000.0f;

struct Offset {
  Eigen::Matrix3Xf pts;
  crest::CurvatureResult curv;
};

const Offset& offsetEllipsoid() {
  static const Offset o = [] {
    crest::SampleParams sp;
    sp.count = 20000;
    Offset c;
    c.pts = crest::sampleSurface(*crest::makeEllipsoid(1.5, 1.0, 0.6), sp).points;
    c.pts.row(0).array() += kOffset;  // stored as float: rounded to the ulp at 2000
    crest::CurvatureInput in;
    in.points = &c.pts;
    c.curv = crest::computeCurvature(in);
    return c;
  }();
  return o;
}

std::vector<Eigen::Vector3f> shiftedRim() {
  std::vector<Eigen::Vector3f> rim;
  for (int i = 0; i < 8000; ++i) {
    const double t = 2 * M_PI * i / 8000;
    rim.push_back(Eigen::Vector3f(float(kOffset + 1.5 * std::cos(t)), float(std::sin(t)), 0.0f));
  }
  return rim;
}

CrestLines extract(float tolerance, int threads = 0) {
  const Offset& o = offsetEllipsoid();
  CrestLineParams p;
  p.e_noise_tolerance = tolerance;
  p.threads = threads;
  return crest::extractCrestLines(o.pts, o.curv.graph, o.curv.field, p);
}

void print(const char* name, const CrestLines& cl) {
  std::printf("%-30s crossings %5d, crest points %5d, lines %3d -> %d, length %7.3f -> %6.3f\n", name,
              cl.report.crossings, cl.report.crest_points, cl.report.lines_before, cl.report.lines_after,
              cl.report.length_before, cl.report.length_after);
}

// Without the rounding-aware re-fit of e the rim breaks (measured: 161 unfiltered lines, 4 kept
// pieces of 7.983 in total): the test below can fail.
TEST(CrestScale, RawExtremalitiesFragmentTheRim) {
  const CrestLines cl = extract(0.0f);
  print("offset ellipsoid, raw e", cl);
  const bool one_closed = cl.size() == 1 && cl.lines[0].closed;
  EXPECT_FALSE(one_closed);
  EXPECT_GT(cl.report.lines_before, 100);
}

// With it (default): one closed ridge on the rim, of the rim's length, P = R = 1 at 1 % of the
// bounding-box diagonal; measured 7.953 (+0.25 %), 10 unfiltered lines.
TEST(CrestScale, RoundingLimitedRimIsOneClosedLine) {
  const CrestLines cl = extract(CrestLineParams{}.e_noise_tolerance);
  print("offset ellipsoid, default", cl);
  ASSERT_EQ(cl.size(), 1);
  EXPECT_EQ(cl.lines[0].type, CrestType::Ridge);
  EXPECT_TRUE(cl.lines[0].closed);
  EXPECT_NEAR(cl.lines[0].length, kRimLength, 0.01 * kRimLength);
  const float tol = float(0.01 * bboxDiagonal(offsetEllipsoid().pts));
  const PR pr = precisionRecall(densify(cl, tol / 4), shiftedRim(), tol);
  std::printf("P %.3f R %.3f\n", pr.precision, pr.recall);
  EXPECT_GE(pr.precision, 0.999);
  EXPECT_GE(pr.recall, 0.999);
  EXPECT_LT(cl.report.lines_before, 40);
}

// The re-fit reads only its input field (Jacobi), so 1 and 2 threads agree bit for bit.
TEST(CrestScale, OneVsTwoThreadsIdentical) {
  const CrestLines a = extract(CrestLineParams{}.e_noise_tolerance, 1);
  const CrestLines b = extract(CrestLineParams{}.e_noise_tolerance, 2);
  ASSERT_EQ(a.report.crest_points, b.report.crest_points);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.vertices.cols(), b.vertices.cols());
  EXPECT_TRUE((a.vertices.array() == b.vertices.array()).all());
  for (int i = 0; i < a.size(); ++i) EXPECT_EQ(a.lines[i].vertices, b.lines[i].vertices);
}

}  // namespace
