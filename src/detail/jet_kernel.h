// The per-point jet kernel: weighted polynomial height fit with IRLS, a refit in the frame of
// the fitted normal, and the exact Monge quantities at the projection of p (implicit function
// theorem, as in Cazals & Pouget's Monge_via_jet_fitting, re-derived for our sign convention).
// Pure functions over small Eigen types; the caller owns the workspace so nothing allocates
// per point once the buffers have grown.
#pragma once

#include <crest/jet_fit.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

namespace crest {
namespace detail {

constexpr int kMaxJetCoeffs = 15;  // degree 4
constexpr int kMaxJetMoments = 45;  // monomials of degree <= 8: the entries of A^T W A for degree 4
using CoeffVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJetCoeffs, 1>;
using CoeffMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJetCoeffs, kMaxJetCoeffs>;

inline int jetCoeffCount(int degree) { return (degree + 1) * (degree + 2) / 2; }
/// Index of monomial x^a y^b in our ordering (by total degree, then decreasing power of x).
inline int jetIndex(int a, int b) { const int d = a + b; return d * (d + 1) / 2 + b; }
constexpr int jetCoeffCountC(int degree) { return (degree + 1) * (degree + 2) / 2; }

/// Entry (p, q) of the normal matrix A^T W A is the weighted moment sum_i w_i x_i^a y_i^b with
/// x^a y^b = monomial p times monomial q: index of that moment in jetIndex order.
struct MomentTable {
  int idx[kMaxJetCoeffs][kMaxJetCoeffs];
  constexpr MomentTable() : idx() {
    int pa[kMaxJetCoeffs] = {}, pb[kMaxJetCoeffs] = {};
    int c = 0;
    for (int t = 0; t <= 4; ++t)
      for (int b = 0; b <= t; ++b, ++c) {
        pa[c] = t - b;
        pb[c] = b;
      }
    for (int p = 0; p < kMaxJetCoeffs; ++p)
      for (int q = 0; q < kMaxJetCoeffs; ++q) {
        const int a = pa[p] + pa[q], b = pb[p] + pb[q], d = a + b;
        idx[p][q] = d * (d + 1) / 2 + b;
      }
  }
};
inline constexpr MomentTable kMomentTable{};

/// Residual scale and weights of the M-estimators (u = r / scale).
inline double robustConstant(RobustLoss loss, double c) {
  if (c > 0.0) return c;
  switch (loss) {
    case RobustLoss::Huber: return 1.345;
    case RobustLoss::Tukey: return 4.685;
    case RobustLoss::Welsch: return 2.985;
    case RobustLoss::None: break;
  }
  return 1.0;
}
inline double robustWeight(RobustLoss loss, double u) {
  const double a = std::abs(u);
  switch (loss) {
    case RobustLoss::None: return 1.0;
    case RobustLoss::Huber: return a <= 1.0 ? 1.0 : 1.0 / a;
    case RobustLoss::Tukey: { if (a >= 1.0) return 0.0; const double t = 1.0 - a * a; return t * t; }
    case RobustLoss::Welsch: return std::exp(-a * a);
  }
  return 1.0;
}

/// Orthonormal (u, v) with u x v = n.
inline void tangentFrame(const Eigen::Vector3d& n, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  const Eigen::Vector3d a = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX()
                            : std::abs(n.y()) < 0.6 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  u = n.cross(a).normalized();
  v = n.cross(u);
  u = v.cross(n);  // re-orthogonalise; (u, v, n) right-handed
}

/// The Monge data of a fit, in its own tangent basis (m1, m2) with m1 x m2 = normal:
/// shape operator W (convex positive) and the cubic c(a,b,c) = d^3 k / ... as the fully
/// symmetric tensor with entries c111, c112, c122, c222 (graphics sign: e along t = -h_ttt).
struct MongeData {
  Eigen::Vector3d origin, normal, m1, m2;
  Eigen::Matrix2d W;
  double c111 = 0, c112 = 0, c122 = 0, c222 = 0;
  bool has_cubic = false;
  /// Cubic form evaluated on tangent 2-vectors.
  double cubic(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) const {
    // symmetric trilinear form from its 4 distinct entries
    const double t111 = c111, t112 = c112, t122 = c122, t222 = c222;
    double s = 0.0;
    const double A[2] = {a.x(), a.y()}, B[2] = {b.x(), b.y()}, C[2] = {c.x(), c.y()};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int k = 0; k < 2; ++k) {
          const int ones = i + j + k;  // number of "2" indices
          const double t = ones == 0 ? t111 : ones == 1 ? t112 : ones == 2 ? t122 : t222;
          s += t * A[i] * B[j] * C[k];
        }
    return s;
  }
};

/// Per-thread buffers.
struct JetWorkspace {
  Eigen::Matrix3Xd d;          // samples relative to p (world axes)
  // Scaled monomials x^a y^b of degree <= 2 x the jet degree, one column per sample in jetIndex
  // order: the first (degree) ones are the sample's row of the Vandermonde matrix A, all of
  // them together the moments A^T W A is made of.
  Eigen::Matrix<double, kMaxJetMoments, Eigen::Dynamic> At;
  Eigen::VectorXd z, w, r;     // heights, weights, residuals
  Eigen::VectorXd mask;        // admissibility of each sample (1 or 0), kept across fits
  std::vector<double> tmp;     // median scratch
  std::vector<double> band;    // median scratch: the values near the expected median
  // The last residual median found, a guess for the next one, in world units (times the h of
  // its rows): each fit scales its heights by its own h, and the fits of one noisy point span
  // radii from 26 to 400 samples, so scaled medians do not carry over from one fit to the next.
  double median_hint = 0.0;
  double rows_inv_h = 1.0;     // the 1 / h the rows in At / z were scaled by (buildRows)
  // > 0: fitJetCoreAtDegree stops the IRLS of the first frame (the guess's) after this many
  // solves and always refits in the fitted normal's frame, converged there (see there).
  int first_frame_iterations = 0;
  // > 0: irlsFitFixed's stop test reads only the coefficients of degree 1..stop_degree (those the
  // caller reads: k comes from degree <= 2, e from degree 3; the constant term only places the
  // origin), each converged when its step is below max(tolerance, stop_sigma x its own standard
  // deviation scale * sqrt((A^T W A)^-1_jj)). The noisy refits set it (kRefitStopSigma): there
  // the absolute tolerance is ~0.005 sigma of the quadratic coefficients, and the quartic check's
  // degree-3 and 4 coefficients, which it does not read, kept iterating after k had settled.
  // 0: every coefficient to the absolute tolerance. Fits that want the full covariance (their
  // every coefficient is read: biasCorrect's quartic) always take the full test.
  double stop_sigma = 0.0;
  int stop_degree = 3;
  Eigen::VectorXd w0, w_start; // start weights of irlsFit / fitJetCore (no allocation per fit)
  Eigen::VectorXd w_prev;      // an IRLS iteration's weights before the update
};

/// JetWorkspace::stop_sigma of the noisy refits: a step of 0.05 sigma is far below what the fit
/// knows. Measured on 5k / 10k noisy ellipsoids (0.2 x spacing + 2 % box outliers): IRLS solves of
/// the quartic check -32 %, of the quadratic and cubic refits -10 to -19 %; the issue-3 table moves
/// in the 4th digit.
constexpr double kRefitStopSigma = 0.05;

struct PolyFit {
  CoeffVec c;            // coefficients in scaled units
  double scale = 0.0;    // robust residual scale (scaled units)
  double condition = 0.0;
  int inliers = 0;
  bool ok = false;
  CoeffMat cov;          // (A^T W A)^-1: times scale^2, the covariance of c
  // Rows / columns 3..5 of (A^T W A)^-1 (the quadratic coefficients, scaled units), when asked
  // for: times scale^2 the covariance the curvature's predicted variance comes from.
  Eigen::Matrix3d cov2 = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// LDL^T with symmetric diagonal pivoting of a fixed-size symmetric matrix (lower triangle read):
/// Eigen::LDLT's algorithm (same pivots, the same pseudo-inverse of D in solve), written out for
/// a compile-time size. Eigen runs its fixed-size LDLT through dynamic-size blocks and GEMV
/// kernels, which for 15 x 15 cost several times the arithmetic.
template <int M>
struct PivotedLdlt {
  using Mat = Eigen::Matrix<double, M, M>;
  using Vec = Eigen::Matrix<double, M, 1>;
  Mat L;       // strict lower part: L (unit diagonal implied); diagonal: D
  int t[M];    // transposition k <-> t[k], applied for k = 0, 1, ...
  bool ok = false;

  /// Returns false where Eigen::LDLT reports NumericalIssue.
  bool compute(const Mat& A) {
    L = A;
    ok = true;
    bool found_zero_pivot = false;
    double temp[M];
    for (int k = 0; k < M; ++k) {
      int piv = k;
      double big = std::abs(L(k, k));
      for (int j = k + 1; j < M; ++j)
        if (std::abs(L(j, j)) > big) {
          big = std::abs(L(j, j));
          piv = j;
        }
      t[k] = piv;
      if (piv != k) {  // symmetric swap of k and piv, lower triangle only
        for (int j = 0; j < k; ++j) std::swap(L(k, j), L(piv, j));
        for (int i = piv + 1; i < M; ++i) std::swap(L(i, k), L(i, piv));
        std::swap(L(k, k), L(piv, piv));
        for (int i = k + 1; i < piv; ++i) std::swap(L(i, k), L(piv, i));
      }
      if (k > 0) {
        double s = 0.0;
        for (int j = 0; j < k; ++j) {
          temp[j] = L(j, j) * L(k, j);
          s += L(k, j) * temp[j];
        }
        L(k, k) -= s;
        for (int i = k + 1; i < M; ++i) {
          double r = 0.0;
          for (int j = 0; j < k; ++j) r += L(i, j) * temp[j];
          L(i, k) -= r;
        }
      }
      const double akk = L(k, k);
      const bool valid = std::abs(akk) > 0.0;
      if (k == 0 && !valid) {  // zero diagonal: nothing to factor
        for (int j = 0; j < M; ++j) {
          t[j] = j;
          for (int i = j + 1; i < M; ++i) ok = ok && L(i, j) == 0.0;
        }
        return ok;
      }
      if (valid) {
        const double inv = 1.0 / akk;
        for (int i = k + 1; i < M; ++i) L(i, k) *= inv;
      } else {
        for (int i = k + 1; i < M; ++i) ok = ok && L(i, k) == 0.0;
      }
      if (found_zero_pivot && valid) ok = false;
      else if (!valid) found_zero_pivot = true;
    }
    return ok;
  }
  Vec vectorD() const { return L.diagonal(); }
  Vec solve(const Vec& b) const {
    Vec x = b;
    for (int k = 0; k < M; ++k) std::swap(x[k], x[t[k]]);
    for (int i = 1; i < M; ++i) {
      double s = 0.0;
      for (int j = 0; j < i; ++j) s += L(i, j) * x[j];
      x[i] -= s;
    }
    for (int i = 0; i < M; ++i) x[i] = std::abs(L(i, i)) > std::numeric_limits<double>::min() ? x[i] / L(i, i) : 0.0;
    for (int i = M - 2; i >= 0; --i) {
      double s = 0.0;
      for (int j = i + 1; j < M; ++j) s += L(j, i) * x[j];
      x[i] -= s;
    }
    for (int k = M - 1; k >= 0; --k) std::swap(x[k], x[t[k]]);
    return x;
  }
  /// Rows / columns first..first+2 of the inverse (the pseudo-inverse of D as in solve), from
  /// forward substitutions only: with y = L^-1 Q e (Q the pivoting), e_a^T A^-1 e_b = y_a^T
  /// D^-1 y_b, and y is zero above the pivoted position of e, so each costs (M - p)^2 / 2
  /// instead of the M^2 + swaps of a full solve.
  /// x = L^-1 P e_col (the permuted unit vector, forward-substituted); returns the first index
  /// where x may be non-zero (the entries before it stay 0).
  int forwardUnit(int col, double* x) const {
    for (int k = 0; k < M; ++k) x[k] = k == col ? 1.0 : 0.0;
    for (int k = 0; k < M; ++k) std::swap(x[k], x[t[k]]);
    int p = 0;
    while (p < M && x[p] == 0.0) ++p;
    for (int i = p + 1; i < M; ++i) {
      double sum = 0.0;
      for (int j = p; j < i; ++j) sum += L(i, j) * x[j];
      x[i] -= sum;
    }
    return p;
  }
  Eigen::Matrix3d inverseBlock3(int first) const {
    double y[3][M];
    int start[3];
    for (int a = 0; a < 3; ++a) start[a] = forwardUnit(first + a, y[a]);
    Eigen::Matrix3d c;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b) {
        double sum = 0.0;
        for (int k = std::max(start[a], start[b]); k < M; ++k)
          if (std::abs(L(k, k)) > std::numeric_limits<double>::min()) sum += y[a][k] * y[b][k] / L(k, k);
        c(a, b) = c(b, a) = sum;
      }
    return c;
  }
  /// Diagonal entries first..first+count-1 of the inverse (the pseudo-inverse of D as in solve),
  /// by forwardUnit as inverseBlock3.
  void inverseDiagonal(int first, int count, double* out) const {
    for (int a = 0; a < count; ++a) {
      double x[M];
      const int p = forwardUnit(first + a, x);
      double sum = 0.0;
      for (int k = p; k < M; ++k)
        if (std::abs(L(k, k)) > std::numeric_limits<double>::min()) sum += x[k] * x[k] / L(k, k);
      out[a] = sum;
    }
  }
  Mat inverse() const {
    Mat inv;
    for (int c = 0; c < M; ++c) inv.col(c) = solve(Vec::Unit(c));
    return inv;
  }
};

/// Two doubles in one SSE2 / NEON register (GCC / Clang vector extension): lane-wise IEEE
/// products and sums, so each lane rounds exactly as the scalar code would.
typedef double JetV2 __attribute__((vector_size(16)));
inline JetV2 loadJetV2(const double* p) {
  JetV2 v;
  std::memcpy(&v, p, sizeof v);  // columns are 8-byte aligned only
  return v;
}
inline void storeJetV2(double* p, JetV2 v) { std::memcpy(p, &v, sizeof v); }
typedef long long JetI2 __attribute__((vector_size(16)));  // lane masks of JetV2 compares

/// The h-th smallest of v[0..k) (0-based, 0 <= h < k) and, with need_prev (h > 0), the
/// (h-1)-th, exactly as std::nth_element finds them, faster when `hint` is near them: one pass
/// counts the values below hint / 1.25 and copies those up to hint x 1.25 into band, and the
/// selection runs on that band only (for |residuals| of near-Gaussian noise about a fifth of
/// them around their median). Order statistics are values, so the result does not depend on the
/// hint: a hint that misses (or a NaN among the values) falls back to nth_element on all of v.
/// v is reordered.
inline void selectOrderStatistics(double* v, int k, int h, bool need_prev, double hint, std::vector<double>& band,
                                  double& s_h, double& s_prev) {
  if (k >= 64 && hint > 0.0 && std::isfinite(hint)) {
    const double lo = hint / 1.25, hi = hint * 1.25;
    if (band.size() < 2 * std::size_t(k)) band.resize(2 * std::size_t(k));  // the band, then its inner band
    double* b = band.data();
    int below = 0, m = 0, above = 0;
    double max_below = -INFINITY;
    // Branch-free: which side a residual falls on is a coin flip the predictor cannot learn.
    // Two values at a time: the compares, counts and the running max in vector lanes (a max and
    // counts do not depend on the order), the band written in the same order as one at a time.
    int j = 0;
    {
      const JetV2 lo2 = {lo, lo}, hi2 = {hi, hi};
      JetI2 nb = {0, 0}, na = {0, 0};
      JetV2 mx = {-INFINITY, -INFINITY};
      for (; j + 1 < k; j += 2) {
        const JetV2 x = loadJetV2(v + j);
        const JetI2 isb = x < lo2, inb = (x >= lo2) & (x <= hi2);
        nb -= isb;
        na -= x > hi2;  // NaNs are counted nowhere
        const JetI2 take = isb & (x > mx);
        mx = (JetV2)(((JetI2)x & take) | ((JetI2)mx & ~take));
        b[m] = x[0];
        m += int(inb[0] & 1);
        b[m] = x[1];
        m += int(inb[1] & 1);
      }
      below = int(nb[0] + nb[1]);
      above = int(na[0] + na[1]);
      max_below = std::max(mx[0], mx[1]);
    }
    for (; j < k; ++j) {  // the odd one
      const double x = v[j];
      const bool is_below = x < lo, in_band = x >= lo && x <= hi;
      below += is_below;
      above += x > hi;  // NaNs are counted nowhere
      max_below = is_below && x > max_below ? x : max_below;
      b[m] = x;
      m += in_band;
    }
    if (below + m + above == k && below <= h && below + m > h) {
      const int r = h - below;
      // Within an IRLS loop the median moves by a few per cent from one iteration to the next:
      // a band of +-4 % around the hint holds about a fifth of this band, and the selection
      // (its compares mispredicted half the time) runs on that. Same partition logic, so the
      // same order statistics; where the rank falls outside it, the band as it is.
      if (m >= 32) {
        const double lo2 = hint / 1.04, hi2 = hint * 1.04;
        double* b2 = b + m;  // band holds 2 k values: the band, then its inner band
        int below2 = 0, m2 = 0;
        double max_below2 = max_below;
        for (int t = 0; t < m; ++t) {
          const double x = b[t];
          const bool is_below = x < lo2, in_band = !is_below && x <= hi2;
          below2 += is_below;
          max_below2 = is_below && x > max_below2 ? x : max_below2;
          b2[m2] = x;
          m2 += in_band;
        }
        if (below2 <= r && below2 + m2 > r) {
          const int r2 = r - below2;
          std::nth_element(b2, b2 + r2, b2 + m2);
          s_h = b2[r2];
          if (need_prev) s_prev = r2 > 0 ? *std::max_element(b2, b2 + r2) : max_below2;
          return;
        }
      }
      std::nth_element(b, b + r, b + m);
      s_h = b[r];
      if (need_prev) s_prev = r > 0 ? *std::max_element(b, b + r) : max_below;
      return;
    }
  }
  std::nth_element(v, v + h, v + k);
  s_h = v[h];
  if (need_prev) s_prev = *std::max_element(v, v + h);
}

/// out[offset + e] = sum_i w_i a_i[offset + e] for e < B, the terms added in sample order
/// (a_i = column i of At, `stride` doubles apart; zero weights skipped): a block of the moment
/// vector at a time, so the B partial sums stay in registers. The whole 45-vector (degree 4) did
/// not fit: every sample spilled and reloaded it. Each entry is the same sum, to the bit.
/// With R > 0 (z non-null), the same pass also sums the right-hand side A^T W z:
/// rhs[p] = sum_i (w_i z_i) a_i[p] for p < R, the terms in the same order and rounded the same
/// way as `rhs += (w_i z_i) * a_i.head(R)` in a loop of its own (one pass over the samples less).
template <int B, int R = 0>
inline void weightedColumnSums(const double* At, int stride, const double* w, int n, int offset, double* out,
                               const double* z = nullptr, double* rhs = nullptr) {
  // Pairs of partial sums in vector registers, written out explicitly: left to itself the
  // compiler kept the odd-sized blocks scalar and spilled them (21 sums for degree 2).
  constexpr int BP = B / 2, RP = R / 2;
  JetV2 acc[BP], accr[RP > 0 ? RP : 1];
  double acc_odd = 0.0, accr_odd = 0.0;
  for (int e = 0; e < BP; ++e) acc[e] = JetV2{0.0, 0.0};
  for (int p = 0; p < RP; ++p) accr[p] = JetV2{0.0, 0.0};
  for (int i = 0; i < n; ++i) {
    const double wi = w[i];
    if (wi == 0.0) continue;  // adds exact zeros only
    const double* col = At + std::size_t(i) * stride;
    const double* a = col + offset;
    const JetV2 wv = {wi, wi};
    for (int e = 0; e < BP; ++e) acc[e] += wv * loadJetV2(a + 2 * e);
    if constexpr (B % 2 != 0) acc_odd += wi * a[B - 1];
    if constexpr (R > 0) {
      const double s = wi * z[i];
      const JetV2 sv = {s, s};
      for (int p = 0; p < RP; ++p) accr[p] += sv * loadJetV2(col + 2 * p);
      if constexpr (R % 2 != 0) accr_odd += s * col[R - 1];
    }
  }
  for (int e = 0; e < BP; ++e) storeJetV2(out + offset + 2 * e, acc[e]);
  if constexpr (B % 2 != 0) out[offset + B - 1] = acc_odd;
  for (int p = 0; p < RP; ++p) storeJetV2(rhs + 2 * p, accr[p]);
  if constexpr (R % 2 != 0) rhs[R - 1] = accr_odd;
}

/// The weighted moments of K = 15, 28 or 45 entries (degree 2, 3, 4) in blocks of at most 16,
/// and the M-entry right-hand side A^T W z with the last (smallest) block: at most 28 partial
/// sums per pass, which still stay in registers.
template <int K, int M>
inline void weightedMoments(const double* At, int stride, const double* w, const double* z, int n, double* out,
                            double* rhs) {
  static_assert((K == 15 && M == 6) || (K == 28 && M == 10) || (K == 45 && M == 15),
                "moment vectors of degree 2, 3 or 4");
  if constexpr (K == 15) {
    weightedColumnSums<15, M>(At, stride, w, n, 0, out, z, rhs);
  } else if constexpr (K == 28) {
    weightedColumnSums<14>(At, stride, w, n, 0, out);
    weightedColumnSums<14, M>(At, stride, w, n, 14, out, z, rhs);
  } else {
    weightedColumnSums<16>(At, stride, w, n, 0, out);
    weightedColumnSums<16>(At, stride, w, n, 16, out);
    weightedColumnSums<13, M>(At, stride, w, n, 32, out, z, rhs);
  }
}

/// Weighted least squares + IRLS on the samples in ws.At / ws.z (n samples, M coefficients);
/// ws.w holds the starting weights (0 = excluded for good).
/// Fixed-size normal equations from moments: for 15 unknowns and a few dozen samples, the
/// dynamic-size product (Eigen's blocked GEMM with packing) and LDLT cost several times the
/// arithmetic. The 120 distinct entries of A^T W A are only 45 distinct weighted moments
/// sum_i w_i x_i^a y_i^b (a + b <= 8), accumulated as one contiguous vector per sample; the
/// lower triangle (all that LDLT reads) is filled from them.
template <int M>
inline PolyFit irlsFitFixed(JetWorkspace& ws, int n, const JetParams& prm, bool want_cov, bool want_cov2,
                            double cov2_tilt) {
  using Mat = Eigen::Matrix<double, M, M>;
  using Vec = Eigen::Matrix<double, M, 1>;
  constexpr int degree = M == 6 ? 2 : M == 10 ? 3 : 4;
  constexpr int K = jetCoeffCountC(2 * degree);
  using MomVec = Eigen::Matrix<double, K, 1>;
  PolyFit f;
  const double cst = robustConstant(prm.robust, prm.robust_constant);
  ws.w0 = ws.w.head(n);  // mask of admissible samples
  const Eigen::VectorXd& w0 = ws.w0;
  Mat A = Mat::Zero();  // only the lower triangle is filled (and read); the rest stays 0
  MomVec mom;
  Vec b, c, c_old = Vec::Zero();
  PivotedLdlt<M> ldlt;
  const int iters = prm.robust == RobustLoss::None ? 1 : std::max(1, prm.max_iterations + 1);
  int admissible = 0;
  for (int i = 0; i < n; ++i) admissible += w0[i] > 0.0;
  if (admissible < M) return f;
  ws.r.resize(n);
  ws.tmp.resize(n);
  // Residuals of c and their robust scale f.scale: MAD over the admissible samples (outliers
  // included: that is what makes it robust). One pass gives the residuals, the |residuals| of
  // the admissible samples (ws.tmp, in sample order: the MAD's input) and how many of those are
  // at most t_floor (floorDecides' count; below).
  int abs_count = 0, below_floor = 0;
  double t_floor = 0.0;
  auto residuals = [&](const Vec& cc) {
    int k = 0, below = 0;
    for (int i = 0; i < n; ++i) {
      const double r = ws.z[i] - ws.At.col(i).template head<M>().dot(cc);
      ws.r[i] = r;
      if (w0[i] > 0.0) {
        const double a = std::abs(r);
        ws.tmp[k++] = a;
        below += a <= t_floor;
      }
    }
    abs_count = k;
    below_floor = below;
  };
  auto scaleOfResiduals = [&]() {
    const int k = abs_count;
    const int h = k / 2;
    const bool even = k % 2 == 0 && h > 0;
    double med = 0.0, prev = 0.0;
    selectOrderStatistics(ws.tmp.data(), k, h, even, ws.median_hint * ws.rows_inv_h, ws.band, med, prev);
    ws.median_hint = med / ws.rows_inv_h;
    if (even) med = 0.5 * (med + prev);
    // LS residuals are smaller than the noise by sqrt((n - m) / n): undo it so the scale is a
    // noise estimate.
    const double dof = k > M ? std::sqrt(double(k) / double(k - M)) : 1.0;
    f.scale = 1.4826 * med * dof;
  };
  auto residualsAndScale = [&](const Vec& cc) {
    residuals(cc);
    scaleOfResiduals();
  };
  // Between iterations the scale only enters as max(scale, scale_floor): where the floor decides
  // (clean data: the MAD is far below it), counting the residuals at most t_floor shows it
  // without the selection. The MAD is at most the (h+1)-th smallest |r| (h = k / 2; the even-k
  // mean of two order statistics too), and 1.4826 * med * dof rounds monotonically in med, so
  // if h + 1 residuals are <= t_floor and 1.4826 * t_floor * dof <= floor, the scale is <= the
  // floor: the same weights to the bit. Otherwise (or for the final scale) the exact MAD.
  const double dof_all = admissible > M ? std::sqrt(double(admissible) / double(admissible - M)) : 1.0;
  t_floor = prm.scale_floor / (1.4826 * dof_all);
  const bool floor_test = prm.scale_floor > 0.0 && 1.4826 * t_floor * dof_all <= prm.scale_floor;
  auto floorDecides = [&]() { return floor_test && below_floor >= admissible / 2 + 1; };
  // JetWorkspace::stop_sigma: the coefficients of degree 1..stop_degree and their step limits
  // max(tolerance, stop_sigma x sigma_j), from the factorisation at hand and the scale the
  // weights were built with.
  const double stop_f = want_cov ? 0.0 : ws.stop_sigma;
  const int stop_last = stop_f > 0.0 ? jetCoeffCountC(std::min(std::max(ws.stop_degree, 1), degree)) - 1 : 0;
  double step_limit[M] = {};
  auto stepLimits = [&]() {
    double dg[M];
    ldlt.inverseDiagonal(1, stop_last, dg);
    const double s = std::max(f.scale, prm.scale_floor);
    for (int j = 0; j < stop_last; ++j)
      step_limit[j] = std::max(prm.tolerance, stop_f * s * std::sqrt(std::max(dg[j], 0.0)));
  };
  // Whether step dc is converged (limits times `factor`): every coefficient below the tolerance,
  // or (stop_sigma) those of degree 1..stop_degree below their limits.
  auto stepConverged = [&](const Vec& dc, double factor) {
    if (stop_last == 0) return dc.cwiseAbs().maxCoeff() < factor * prm.tolerance;
    for (int j = 0; j < stop_last; ++j)
      if (!(std::abs(dc[1 + j]) < factor * step_limit[j])) return false;
    return true;
  };
  for (int it = 0; it < iters; ++it) {
    weightedMoments<K, M>(ws.At.data(), kMaxJetMoments, ws.w.data(), ws.z.data(), n, mom.data(), b.data());
    for (int q = 0; q < M; ++q)
      for (int p = q; p < M; ++p) A(p, q) = mom[kMomentTable.idx[p][q]];
    if (!ldlt.compute(A)) return f;
    c = ldlt.solve(b);
    if (!c.allFinite()) return f;
    f.c = c;
    residuals(c);
    if (stop_last > 0 && prm.robust != RobustLoss::None) stepLimits();
    const bool converged = it > 0 && stepConverged(c - c_old, 1.0);
    if (prm.robust == RobustLoss::None || converged || it + 1 == iters) {
      scaleOfResiduals();  // the fit's scale
      break;
    }
    c_old = c;
    if (!floorDecides()) scaleOfResiduals();
    else f.scale = prm.scale_floor;  // only max(scale, floor) is read before the next scale
    const double s = std::max(f.scale, prm.scale_floor) * cst;
    int live = 0;
    double dw_max = 0.0;
    if (ws.w_prev.size() < n) ws.w_prev.resize(n);
    for (int i = 0; i < n; ++i) {
      const double old = ws.w[i];
      ws.w_prev[i] = old;
      const double wn = w0[i] > 0.0 ? robustWeight(prm.robust, ws.r[i] / s) : 0.0;
      ws.w[i] = wn;
      live += wn > 1e-3;
      dw_max = std::max(dw_max, std::abs(wn - old));
    }
    if (live < M + 1) {  // the loss rejected too much: keep the last solution
      for (int i = 0; i < n; ++i) ws.w[i] = w0[i] > 0.0 ? robustWeight(prm.robust, ws.r[i] / (3.0 * s)) : 0.0;
      continue;
    }
    // Predicted convergence: the next solve would be c + (A^T W_new A)^-1 g. When the weights
    // barely moved, (A^T W A)^-1 g is that step to first order (relative error ~ dw_max); if it
    // is far below the tolerance, the next iteration would only confirm convergence, so take
    // the step without rebuilding and refactoring the system. On clean data (weights ~ 1
    // throughout) this halves the solves of every fit.
    if (dw_max <= 0.05) {
      // g = A^T (W_new - W) r: with it, the current factorisation predicts the next solution.
      // Only built here: on noisy data the weights move more than that for most iterations.
      Vec g = Vec::Zero();
      for (int i = 0; i < n; ++i) {
        const double dw = ws.w[i] - ws.w_prev[i];
        if (dw != 0.0) g.noalias() += (dw * ws.r[i]) * ws.At.col(i).template head<M>();
      }
      const Vec dc = ldlt.solve(g);
      if (dc.allFinite() && stepConverged(dc, 0.1)) {
        c += dc;
        f.c = c;
        residualsAndScale(c);
        break;
      }
    }
  }
  f.inliers = 0;
  for (int i = 0; i < n; ++i) f.inliers += ws.w[i] >= 0.5;
  // Condition number of the (weighted) scaled Vandermonde matrix ~ sqrt of that of A^T W A,
  // estimated from the pivoted LDLT diagonal (an eigen-decomposition per point costs more than
  // the fit).
  const Vec D = ldlt.vectorD();
  const double dmin = D.minCoeff(), dmax = D.maxCoeff();
  f.condition = dmin > 0.0 ? std::sqrt(dmax / dmin) : INFINITY;
  if (want_cov) f.cov = ldlt.inverse();
  if (want_cov2 || f.c[1] * f.c[1] + f.c[2] * f.c[2] < cov2_tilt * cov2_tilt) f.cov2 = ldlt.inverseBlock3(3);
  f.ok = true;
  return f;
}

/// irlsFitFixed for m = 6, 10 or 15 coefficients (degree 2, 3, 4).
/// want_cov2: fill PolyFit::cov2 (3 forward substitutions with the factorisation at hand); also
/// filled when the fitted slope |(c1, c2)| is below cov2_tilt (a fit that will not be refitted).
inline PolyFit irlsFit(JetWorkspace& ws, int n, int m, const JetParams& prm, bool want_cov, bool want_cov2 = false,
                       double cov2_tilt = 0.0) {
  switch (m) {
    case 6: return irlsFitFixed<6>(ws, n, prm, want_cov, want_cov2, cov2_tilt);
    case 10: return irlsFitFixed<10>(ws, n, prm, want_cov, want_cov2, cov2_tilt);
    case 15: return irlsFitFixed<15>(ws, n, prm, want_cov, want_cov2, cov2_tilt);
  }
  return PolyFit{};
}

/// Fills ws.At / ws.z with the scaled monomials (up to twice the degree) of the samples in
/// frame (u, v, n).
/// D2 (twice the degree) fixed at compile time: the monomial loops unroll (with a run-time bound
/// they were most of fitJetCoreAtDegree's own time). Same products, same bits.
/// Exponents (a, b) of monomial c = jetIndex(a, b) of the row, for degrees up to 8.
struct RowExponents {
  int a[kMaxJetMoments], b[kMaxJetMoments];
  constexpr RowExponents() : a(), b() {
    int c = 0;
    for (int t = 0; t <= 8; ++t)
      for (int bb = 0; bb <= t; ++bb, ++c) {
        a[c] = t - bb;
        b[c] = bb;
      }
  }
};
inline constexpr RowExponents kRowExponents{};

/// Entries C... of a row: a[c] = x^a(c) * y^b(c) from the power tables, one expression each so
/// the whole row compiles to straight-line products of values held in registers (the nested
/// loops over an indexed table kept the powers on the stack: 2 cycles an entry).
template <std::size_t... C>
inline void fillRow(double* a, const double* px, const double* py, std::index_sequence<C...>) {
  ((a[C] = px[kRowExponents.a[C]] * py[kRowExponents.b[C]]), ...);
}

template <int d2>
inline void buildRowsFixed(JetWorkspace& ws, int n, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                           const Eigen::Vector3d& nn, double inv_h) {
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d = ws.d.col(i) * inv_h;
    const double x = d.dot(u), y = d.dot(v);
    ws.z[i] = d.dot(nn);
    double px[d2 + 1], py[d2 + 1];
    px[0] = py[0] = 1.0;
    for (int t = 1; t <= d2; ++t) {
      px[t] = px[t - 1] * x;
      py[t] = py[t - 1] * y;
    }
    fillRow(ws.At.col(i).data(), px, py, std::make_index_sequence<jetCoeffCountC(d2)>{});
  }
}

inline void buildRows(JetWorkspace& ws, int n, int degree, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                      const Eigen::Vector3d& nn, double inv_h) {
  if (ws.At.cols() < n) ws.At.resize(kMaxJetMoments, n);
  ws.z.resize(std::max<Eigen::Index>(ws.z.size(), n));
  ws.rows_inv_h = inv_h;
  switch (degree) {
    case 2: buildRowsFixed<4>(ws, n, u, v, nn, inv_h); break;
    case 3: buildRowsFixed<6>(ws, n, u, v, nn, inv_h); break;
    default: buildRowsFixed<8>(ws, n, u, v, nn, inv_h); break;
  }
}

/// Monge quantities at (0, 0, f(0,0)) of the graph Z = f(X, Y) (scaled by h) in frame
/// (u, v, n) at p: re-expressed in the Monge frame of that point by the implicit function
/// theorem, so the (small) residual gradient is accounted for exactly.
inline MongeData mongeFromPoly(const CoeffVec& c, int degree, const Eigen::Vector3d& p, const Eigen::Vector3d& u,
                               const Eigen::Vector3d& v, const Eigen::Vector3d& n, double h) {
  MongeData md;
  const double fx = c[1], fy = c[2];
  const double fxx = 2 * c[3], fxy = c[4], fyy = 2 * c[5];
  double f3[2][2][2] = {};
  if (degree >= 3) {
    const double fxxx = 6 * c[6], fxxy = 2 * c[7], fxyy = 2 * c[8], fyyy = 6 * c[9];
    f3[0][0][0] = fxxx;
    f3[0][0][1] = f3[0][1][0] = f3[1][0][0] = fxxy;
    f3[0][1][1] = f3[1][0][1] = f3[1][1][0] = fxyy;
    f3[1][1][1] = fyyy;
  }
  // F(X,Y,Z) = Z - f(X,Y): gradient (-fx, -fy, 1); its Hessian and third derivatives live in
  // the XY block only.
  const Eigen::Vector3d grad(-fx, -fy, 1.0);
  const double g = grad.norm();
  const Eigen::Vector3d e3 = grad / g;
  const Eigen::Vector3d e1 = Eigen::Vector3d(1.0, 0.0, fx).normalized();
  const Eigen::Vector3d e2 = e3.cross(e1);
  const Eigen::Vector3d E[3] = {e1, e2, e3};
  auto G2 = [&](int a, int b) {
    const double ax = E[a].x(), ay = E[a].y(), bx = E[b].x(), by = E[b].y();
    return -(fxx * ax * bx + fxy * (ax * by + ay * bx) + fyy * ay * by);
  };
  auto G3 = [&](int a, int b, int cc) {
    const double A[2] = {E[a].x(), E[a].y()}, B[2] = {E[b].x(), E[b].y()}, C[2] = {E[cc].x(), E[cc].y()};
    double s = 0.0;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int k = 0; k < 2; ++k) s += f3[i][j][k] * A[i] * B[j] * C[k];
    return -s;
  };
  double h2[2][2];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) h2[a][b] = -G2(a, b) / g;
  // Height h over the Monge tangent plane: h_ab = -G_ab / |grad F|,
  // h_abc = -(G_abc + G_a3 h_bc + G_b3 h_ac + G_c3 h_ab) / |grad F|.
  auto h3 = [&](int a, int b, int cc) {
    return -(G3(a, b, cc) + G2(a, 2) * h2[b][cc] + G2(b, 2) * h2[a][cc] + G2(cc, 2) * h2[a][b]) / g;
  };
  // Convex positive with the normal pointing away from the bend: W = -Hess h.
  md.W << -h2[0][0], -h2[0][1], -h2[1][0], -h2[1][1];
  md.W /= h;
  if (degree >= 3) {
    const double s = 1.0 / (h * h);
    md.c111 = -h3(0, 0, 0) * s;
    md.c112 = -h3(0, 0, 1) * s;
    md.c122 = -h3(0, 1, 1) * s;
    md.c222 = -h3(1, 1, 1) * s;
    md.has_cubic = true;
  }
  auto world = [&](const Eigen::Vector3d& l) { return (l.x() * u + l.y() * v + l.z() * n).eval(); };
  md.origin = p + h * c[0] * n;
  md.normal = world(e3).normalized();
  md.m1 = world(e1).normalized();
  md.m2 = md.normal.cross(md.m1);
  return md;
}

/// Principal curvatures, directions and extremalities from Monge data.
inline void principalFromMonge(const MongeData& md, JetFit& out) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(md.W);
  const Eigen::Vector2d tmax2 = es.eigenvectors().col(1);
  const Eigen::Vector2d tmin2(-tmax2.y(), tmax2.x());
  out.k_max = static_cast<float>(es.eigenvalues()(1));
  out.k_min = static_cast<float>(es.eigenvalues()(0));
  out.normal = md.normal.cast<float>();
  out.t_max = (tmax2.x() * md.m1 + tmax2.y() * md.m2).normalized().cast<float>();
  out.t_min = (tmin2.x() * md.m1 + tmin2.y() * md.m2).normalized().cast<float>();
  out.origin = md.origin.cast<float>();
  if (md.has_cubic) {
    out.e_max = static_cast<float>(md.cubic(tmax2, tmax2, tmax2));
    out.e_min = static_cast<float>(md.cubic(tmin2, tmin2, tmin2));
    out.b1 = static_cast<float>(md.cubic(tmax2, tmax2, tmin2));
    out.b2 = static_cast<float>(md.cubic(tmax2, tmin2, tmin2));
  } else {
    out.e_max = out.e_min = out.b1 = out.b2 = std::numeric_limits<float>::quiet_NaN();
  }
}

/// Result of the two-frame fit of one neighbourhood (the samples in ws.d, first n columns).
struct JetCore {
  MongeData monge;
  PolyFit fit;
  int degree = 0;
  double h = 0.0;
  Eigen::Vector3d u, v, n;  // final fitting frame
  EstimateQuality quality = EstimateQuality::FitFailed;
};

/// ws.d holds the samples relative to p (p itself included as a zero column, or not), ws.mask
/// their admissibility (1 or 0); the first n are fitted. n0 is the unit normal guess; `degree`
/// overrides prm.degree when > 0.
inline JetCore fitJetCoreAtDegree(JetWorkspace& ws, int n, const Eigen::Vector3d& p, const Eigen::Vector3d& n0,
                                  const JetParams& prm, bool want_cov, int degree_override) {
  JetCore jc;
  ws.w.resize(std::max<Eigen::Index>(ws.w.size(), n));
  ws.w.head(n) = ws.mask.head(n);
  int admissible = 0;
  double h2 = 0.0;
  for (int i = 0; i < n; ++i)
    if (ws.w[i] > 0.0) {
      ++admissible;
      h2 = std::max(h2, ws.d.col(i).squaredNorm());
    }
  // One square root: sqrt is correctly rounded, hence monotonic, so this is the largest norm()
  // to the bit.
  const double h = std::sqrt(h2);
  int degree = degree_override > 0 ? degree_override : prm.degree;
  // Degree 4 needs a clear surplus of samples over its 15 unknowns, or the quartic fits noise.
  if (degree == 4 && admissible < 24) degree = 3;
  if (admissible < jetCoeffCount(degree) || !(h > 0.0)) {
    jc.quality = EstimateQuality::TooFewNeighbors;
    return jc;
  }
  const int m = jetCoeffCount(degree);
  ws.w_start = ws.w.head(n);
  const Eigen::VectorXd& w_start = ws.w_start;
  Eigen::Vector3d u, v, nn = n0;
  tangentFrame(nn, u, v);
  buildRows(ws, n, degree, u, v, nn, 1.0 / h);
  // The refit below is skipped where the fitted normal is within prm.refit_tilt of the guess
  // (the frame is then already that of the fitted normal, up to the tilt): this fit is the
  // result, so it brings its own cov2. want_cov (the full inverse) always refits.
  const double skip_tilt = want_cov ? 0.0 : prm.refit_tilt;
  // ws.first_frame_iterations: the first frame only gives the refit its frame (the fitted
  // normal) and its start weights, and the refit converges from there; a few solves get the
  // normal close enough (the Monge quantities are exact in any frame near it).
  const int cap = ws.first_frame_iterations;
  JetParams p1;
  if (cap > 0) {
    p1 = prm;
    p1.max_iterations = std::min(prm.max_iterations, cap - 1);
  }
  PolyFit f = irlsFit(ws, n, m, cap > 0 ? p1 : prm, false, false, cap > 0 ? 0.0 : skip_tilt);
  if (!f.ok) return jc;
  if (cap > 0 || !(f.c[1] * f.c[1] + f.c[2] * f.c[2] < skip_tilt * skip_tilt)) {
    // Refit once in the frame of the fitted normal (less tilt, better-posed height function),
    // warm-started from the weights found so far.
    const Eigen::Vector3d nl(-f.c[1], -f.c[2], 1.0);
    nn = (nl.x() * u + nl.y() * v + nl.z() * nn).normalized();
    tangentFrame(nn, u, v);
    buildRows(ws, n, degree, u, v, nn, 1.0 / h);
    // Keep excluded samples excluded, but give the others a fresh chance: the frame changed.
    for (int i = 0; i < n; ++i) ws.w[i] = w_start[i] > 0.0 ? std::max(ws.w[i], 1e-3) : 0.0;
    f = irlsFit(ws, n, m, prm, want_cov, true);
    if (!f.ok) return jc;
  }
  jc.fit = f;
  jc.degree = degree;
  jc.h = h;
  if (!(f.condition <= prm.max_condition)) {
    jc.quality = EstimateQuality::IllConditioned;
    return jc;
  }
  jc.u = u;
  jc.v = v;
  jc.n = nn;
  jc.monge = mongeFromPoly(f.c, degree, p, u, v, nn, h);
  jc.quality = EstimateQuality::Ok;
  return jc;
}

/// fitJetCoreAtDegree, stepping the degree down while the system is singular, ill-conditioned or
/// short of samples for the degree (15, 10, 6 for degrees 4, 3, 2):
/// samples on a few lines (a scan row, a regular grid, a neighbourhood near a corner of the
/// sampling) cannot pin the quartic or cubic terms, but still give a sound lower-degree jet.
inline JetCore fitJetCore(JetWorkspace& ws, int n, const Eigen::Vector3d& p, const Eigen::Vector3d& n0,
                          const JetParams& prm, bool want_cov, int degree_override = 0) {
  int degree = degree_override > 0 ? degree_override : prm.degree;
  JetCore jc = fitJetCoreAtDegree(ws, n, p, n0, prm, want_cov, degree);
  while (jc.quality != EstimateQuality::Ok && degree > 2) {
    --degree;
    jc = fitJetCoreAtDegree(ws, n, p, n0, prm, want_cov, degree);
  }
  return jc;
}

/// Predicted standard deviation (1/length) of the fit's normal curvature along a world tangent t
/// of its Monge frame (a principal direction: then it is that of the principal curvature, to
/// first order, since an eigenvalue moves by t^T dW t). With X = (t.u, t.v) in the fitting frame
/// and f_x, f_y the fitted slopes, k = -(f_xx X_x^2 + 2 f_xy X_x X_y + f_yy X_y^2) / (|grad| h):
/// linear in the quadratic coefficients (c3, c4, c5) = (f_xx / 2, f_xy, f_yy / 2), whose
/// covariance is scale^2 cov2. The slopes' own noise enters k at second order only.
inline double curvatureSigmaAlong(const JetCore& jc, const Eigen::Vector3d& t) {
  const double x = t.dot(jc.u), y = t.dot(jc.v);
  const Eigen::Vector3d g(2.0 * x * x, 2.0 * x * y, 2.0 * y * y);
  const double var = g.dot(jc.fit.cov2 * g);
  const double grad = std::sqrt(1.0 + jc.fit.c[1] * jc.fit.c[1] + jc.fit.c[2] * jc.fit.c[2]);
  return jc.fit.scale * std::sqrt(std::max(0.0, var)) / (grad * jc.h);
}

/// The fit's extremality along a world tangent t (projected on its tangent plane).
inline double extremalityAlong(const JetCore& jc, const Eigen::Vector3d& t) {
  Eigen::Vector2d t2(t.dot(jc.monge.m1), t.dot(jc.monge.m2));
  const double len = t2.norm();
  if (!(len > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  t2 /= len;
  return jc.monge.cubic(t2, t2, t2);
}

}  // namespace detail
}  // namespace crest
