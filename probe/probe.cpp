// Diagnostic probe (not part of the build).
#include "jet_accuracy_eval.h"
#include "detail/jet_kernel.h"
#include <crest/analytic_surface.h>
#include <crest/curvature.h>
#include <cstdio>
#include <cstdlib>
#include <vector>
#include <algorithm>
using namespace crest;

static double g_kclip = 1e9;
static std::vector<int> g_Ks = {52, 104, 208, 400};
struct Ctx {
  SurfaceSamples s;
  CurvatureResult r;
  std::vector<std::vector<int>> nb;  // sorted nearest (excluding self)
  bool closed;
  std::vector<int> eval;
};

Ctx make(const std::string& name, double noise, double outl, int maxK) {
  Ctx c;
  auto surf = makeSurface(name);
  SampleParams sp; sp.count = 5000; sp.seed = 7; sp.noise = noise; sp.outlier_fraction = outl;
  c.s = sampleSurface(*surf, sp);
  c.closed = surf->closed();
  CurvatureInput in; in.points = &c.s.points;
  c.r = computeCurvature(in, {});
  const int n = c.s.size();
  c.nb.resize(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<float,int>> d(n);
    for (int j = 0; j < n; ++j) d[j] = {(c.s.points.col(j) - c.s.points.col(i)).squaredNorm(), j};
    std::partial_sort(d.begin(), d.begin() + maxK + 1, d.end());
    for (int t = 1; t <= maxK; ++t) c.nb[i].push_back(d[t].second);
  }
  for (int i = 0; i < n; ++i) if (!c.s.outlier[i] && c.s.boundary_distance[i] > 0.15) c.eval.push_back(i);
  return c;
}

struct Res { float kmax, kmin, emax, emin; Eigen::Vector3f tmax; bool ok; double sdmax = 0, sdmin = 0; int K = 0; Eigen::Vector3f tmin; double sda = 0, sdb = 0, sdc = 0; };

Res fitAt(const Ctx& c, int i, int K, int degree, RobustLoss loss, bool exact_normal, detail::JetWorkspace& ws) {
  const auto& P = c.s.points;
  const auto& N = exact_normal ? c.s.normals : c.r.normals.normals;
  const Eigen::Vector3d p = P.col(i).cast<double>();
  ws.d.resize(3, K + 1); ws.mask.resize(K + 1);
  int m = 0; ws.d.col(m).setZero(); ws.mask[m++] = 1;
  for (int t = 0; t < K; ++t) {
    const int j = c.nb[i][t];
    ws.d.col(m) = P.col(j).cast<double>() - p;
    ws.mask[m++] = N.col(j).dot(N.col(i)) < 0 ? 0.0 : 1.0;
  }
  JetParams prm; prm.robust = loss;
  const detail::JetCore jc = detail::fitJetCore(ws, m, p, N.col(i).cast<double>().normalized(), prm, false, degree);
  Res r{}; r.ok = jc.quality == EstimateQuality::Ok;
  if (!r.ok) return r;
  JetFit f; detail::principalFromMonge(jc.monge, f);
  r.kmax = f.k_max; r.kmin = f.k_min; r.emax = f.e_max; r.emin = f.e_min; r.tmax = f.t_max;
  return r;
}


// Fit with the circle correction: z - (circle height - kappa rho^2 / 2), kappa from the quadratic.
Res fitCirc(const Ctx& c, int i, int K, int degree, bool exact_normal, int corr_iters, detail::JetWorkspace& ws, double* sdk = nullptr) {
  using namespace detail;
  const auto& P = c.s.points;
  const auto& N = exact_normal ? c.s.normals : c.r.normals.normals;
  const Eigen::Vector3d p = P.col(i).cast<double>();
  ws.d.resize(3, K + 1); ws.mask.resize(K + 1);
  int n = 0; ws.d.col(n).setZero(); ws.mask[n++] = 1;
  for (int t = 0; t < K; ++t) {
    const int j = c.nb[i][t];
    ws.d.col(n) = P.col(j).cast<double>() - p;
    ws.mask[n++] = N.col(j).dot(N.col(i)) < 0 ? 0.0 : 1.0;
  }
  JetParams prm;
  Res r{}; r.ok = false;
  ws.w.resize(n); ws.w.head(n) = ws.mask.head(n);
  double h = 0; for (int t = 0; t < n; ++t) h = std::max(h, ws.d.col(t).norm());
  const int m = jetCoeffCount(degree);
  Eigen::VectorXd wst = ws.w.head(n);
  Eigen::Vector3d u, v, nn = N.col(i).cast<double>().normalized();
  tangentFrame(nn, u, v);
  buildRows(ws, n, degree, u, v, nn, 1.0 / h);
  PolyFit f = irlsFit(ws, n, m, prm, false);
  if (!f.ok) return r;
  const Eigen::Vector3d nl(-f.c[1], -f.c[2], 1.0);
  nn = (nl.x() * u + nl.y() * v + nl.z() * nn).normalized();
  tangentFrame(nn, u, v);
  buildRows(ws, n, degree, u, v, nn, 1.0 / h);
  for (int t = 0; t < n; ++t) ws.w[t] = wst[t] > 0.0 ? std::max(ws.w[t], 1e-3) : 0.0;
  Eigen::VectorXd z0 = ws.z.head(n);
  f = irlsFit(ws, n, m, prm, sdk != nullptr);
  if (!f.ok) return r;
  for (int it = 0; it < corr_iters; ++it) {
    for (int t = 0; t < n; ++t) {
      const double x = ws.A(t, 1), y = ws.A(t, 2);
      const double rho2 = x * x + y * y;
      double g = 0;
      if (rho2 > 0) {
        const double Q = 2 * (f.c[3] * x * x + f.c[4] * x * y + f.c[5] * y * y);
        double kap = Q / rho2; const double kc = g_kclip; kap = std::max(-kc, std::min(kc, kap));
        double s = kap * kap * rho2; s = std::min(s, 0.9);
        g = kap * rho2 / (1 + std::sqrt(1 - s)) - 0.5 * kap * rho2;
      }
      ws.z[t] = z0[t] - g;
    }
    for (int t = 0; t < n; ++t) ws.w[t] = wst[t] > 0.0 ? std::max(ws.w[t], 1e-3) : 0.0;
    f = irlsFit(ws, n, m, prm, sdk != nullptr);
    if (!f.ok) return r;
  }
  MongeData md = mongeFromPoly(f.c, degree, p, u, v, nn, h);
  JetFit jf; principalFromMonge(md, jf);
  r.kmax = jf.k_max; r.kmin = jf.k_min; r.emax = jf.e_max; r.emin = jf.e_min; r.tmax = jf.t_max; r.ok = true;
  r.tmin = jf.t_min;
  if (sdk) {
    { const double s2 = std::max(f.scale, 1e-3) * std::max(f.scale, 1e-3);
      r.sda = std::sqrt(s2 * 4 * f.cov(3, 3)) / h; r.sdb = std::sqrt(s2 * f.cov(4, 4)) / h; r.sdc = std::sqrt(s2 * 4 * f.cov(5, 5)) / h; }
    const double s2 = std::max(f.scale, 1e-3) * std::max(f.scale, 1e-3);
    for (int which = 0; which < 2; ++which) {
      const Eigen::Vector3d t3 = (which == 0 ? jf.t_max : jf.t_min).cast<double>();
      const double tx = t3.dot(u), ty = t3.dot(v);
      Eigen::Vector3d g(2 * tx * tx, 2 * tx * ty, 2 * ty * ty);
      const double var = s2 * g.dot(f.cov.block(3, 3, 3, 3) * g) / (h * h);
      (which == 0 ? r.sdmax : r.sdmin) = std::sqrt(var);
    }
  }
  return r;
}

void report(const Ctx& c, const char* label, const std::vector<Res>& R) {
  double dk1=0,dk2=0,k1=0,k2=0,de1=0,de2=0,e1=0,e2=0; int n=0;
  std::vector<double> err;
  for (int i : c.eval) {
    const Res& r = R[i]; if (!r.ok) continue; ++n;
    const double a = r.kmax - c.s.k_max[i], b = r.kmin - c.s.k_min[i];
    dk1 += a*a; dk2 += b*b; k1 += c.s.k_max[i]*c.s.k_max[i]; k2 += c.s.k_min[i]*c.s.k_min[i];
    err.push_back(std::sqrt(0.5*(a*a+b*b)));
    if (std::isfinite(r.emax)) {
      de1 += std::pow(std::abs(r.emax) - std::abs(c.s.e_max[i]), 2);
      de2 += std::pow(std::abs(r.emin) - std::abs(c.s.e_min[i]), 2);
    }
    e1 += c.s.e_max[i]*c.s.e_max[i]; e2 += c.s.e_min[i]*c.s.e_min[i];
  }
  { double bs[5] = {0}, bn[5] = {0};
    for (int i : c.eval) { const Res& r = R[i]; if (!r.ok) continue; int b = std::min(4, int(c.s.k_max[i]));
      bs[b] += std::pow(r.kmax - c.s.k_max[i], 2) + std::pow(r.kmin - c.s.k_min[i], 2); bn[b] += 2; }
    std::printf("   bins kmax<1,<2,<3,<4,>=4 (n, rms abs err):");
    for (int b = 0; b < 5; ++b) std::printf(" [%d %.3f]", int(bn[b] / 2), bn[b] ? std::sqrt(bs[b] / bn[b]) : 0.0);
    std::printf("\n"); }
  std::sort(err.begin(), err.end());
  auto q = [&](double f){ return err.empty()?0:err[std::min<size_t>(err.size()-1, size_t(f*err.size()))]; };
  const double krms = std::sqrt((k1+k2)/(2*std::max(n,1)));
  std::printf("%-34s n=%4d kmax %.4f kmin %.4f |emax| %.3f |emin| %.3f  abs-err q50 %.4f q90 %.4f q99 %.4f max %.4f (krms %.3f)\n",
      label, n, std::sqrt(dk1/k1), std::sqrt(dk2/k2), e1>0?std::sqrt(de1/e1):std::sqrt(de1/n), e2>0?std::sqrt(de2/e2):std::sqrt(de2/n),
      q(0.5), q(0.9), q(0.99), err.empty()?0:err.back(), krms);
}

int main(int argc, char** argv) {
  const std::string name = argc > 1 ? argv[1] : "sphere";
  const double noise = argc > 2 ? atof(argv[2]) : 0.2;
  const double outl = argc > 3 ? atof(argv[3]) : 0.02;
  if (getenv("KS")) { g_Ks.clear(); std::string s = getenv("KS"); size_t p0 = 0; while (p0 < s.size()) { size_t q = s.find(',', p0); if (q == std::string::npos) q = s.size(); g_Ks.push_back(atoi(s.substr(p0, q - p0).c_str())); p0 = q + 1; } }
  Ctx c = make(name, noise, outl, 400);
  const int n = c.s.size();
  std::printf("%s noise %.2f spacing %.4f\n", name.c_str(), noise, c.s.mean_spacing);
  {
    std::vector<Res> R(n);
    for (int i = 0; i < n; ++i) { const auto& f = c.r.field; R[i] = {f.k_max[i], f.k_min[i], f.e_max[i], f.e_min[i], f.t_max.col(i), f.valid(i)}; }
    report(c, "pipeline default", R);
  }

  const int mode = argc > 4 ? atoi(argv[4]) : 0;






  if (mode == 7) {  // ICI on tensor components in a fixed frame
    const double Gam = atof(argv[5]); const int corr = atoi(argv[6]);
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    std::vector<Res> R(n); std::vector<int> hist(g_Ks.size(), 0);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) {
        int i = c.eval[t];
        Eigen::Vector3d u0, v0; detail::tangentFrame(c.r.normals.normals.col(i).cast<double>().normalized(), u0, v0);
        double lo[3] = {-1e30, -1e30, -1e30}, hi[3] = {1e30, 1e30, 1e30};
        Res best{}; best.ok = false; int bj = -1;
        for (size_t j = 0; j < g_Ks.size(); ++j) {
          double sd = 0; Res r = fitCirc(c, i, g_Ks[j], 2, false, corr, ws, &sd);
          if (!r.ok) break;
          const Eigen::Vector3d a = r.tmax.cast<double>(), b = r.tmin.cast<double>();
          auto W = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q) { return r.kmax * a.dot(p) * a.dot(q) + r.kmin * b.dot(p) * b.dot(q); };
          const double val[3] = {W(u0, u0), W(u0, v0), W(v0, v0)}, sdv[3] = {r.sda, r.sdb / 2 * 2, r.sdc};
          bool empty = false;
          for (int q = 0; q < 3; ++q) { lo[q] = std::max(lo[q], val[q] - Gam * sdv[q]); hi[q] = std::min(hi[q], val[q] + Gam * sdv[q]); empty |= lo[q] > hi[q]; }
          if (empty) break;
          best = r; bj = j;
        }
        R[i] = best;
        if (bj >= 0) {
#pragma omp atomic
          hist[bj]++;
        }
      } }
    char lab[128]; std::snprintf(lab, sizeof lab, "ICI-W G%.1f circ%d", Gam, corr);
    report(c, lab, R);
    for (size_t j = 0; j < g_Ks.size(); ++j) std::printf("  K%d: %d", g_Ks[j], hist[j]); std::printf("\n");
    return 0;
  }
  if (mode == 6) {  // sd calibration
    const int corr = atoi(argv[5]);
    for (int K : g_Ks) {
      std::vector<Res> R(n);
#pragma omp parallel
      { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
        for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; double sd; R[i] = fitCirc(c, i, K, 2, false, corr, ws, &sd); } }
      double e2 = 0, s2 = 0, z2 = 0; int m = 0;
      for (int i : c.eval) if (R[i].ok) { double e = R[i].kmax - c.s.k_max[i]; e2 += e * e; s2 += R[i].sdmax * R[i].sdmax; z2 += e * e / (R[i].sdmax * R[i].sdmax); ++m; }
      std::printf("K%d rms err kmax %.4f  rms predicted sd %.4f  rms z %.3f\n", K, std::sqrt(e2 / m), std::sqrt(s2 / m), std::sqrt(z2 / m));
    }
    return 0;
  }
  if (mode == 5) {  // K rule from pilot kappa
    const double K0 = atof(argv[5]), pexp = atof(argv[6]); const int corr = atoi(argv[7]);
    const int pilotK = argc > 8 ? atoi(argv[8]) : 104;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    const double sp = c.s.mean_spacing;
    std::vector<Res> R(n); std::vector<int> Kused(n, 0);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; Res r = fitCirc(c, i, pilotK, 2, false, 0, ws);
        double kap = r.ok ? std::max(std::abs(r.kmax), std::abs(r.kmin)) : 0;
        int K = int(std::lround(K0 * std::pow(std::max(kap * sp, 1e-3) / 0.05, -pexp)));
        K = std::max(26, std::min(400, K)); Kused[i] = K;
        R[i] = fitCirc(c, i, K, 2, false, corr, ws); } }
    char lab[128]; std::snprintf(lab, sizeof lab, "rule K0 %.0f p %.2f corr %d", K0, pexp, corr);
    report(c, lab, R);
    return 0;
  }

  if (mode == 8) {  // K rule from pilot kappa, then grow by ICI test
    const double K0 = atof(argv[5]), pexp = atof(argv[6]); const int corr = atoi(argv[7]); const double Gam = atof(argv[8]);
    const double gf = getenv("GROW") ? atof(getenv("GROW")) : 1.5;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    const double sp = c.s.mean_spacing;
    std::vector<Res> R(n); std::vector<int> Kused(n, 0);
    double grown = 0;
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64) reduction(+:grown)
      for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; Res r = fitCirc(c, i, 104, 2, false, 0, ws);
        double kap = r.ok ? std::max(std::abs(r.kmax), std::abs(r.kmin)) : 0;
        int K = int(std::lround(K0 * std::pow(std::max(kap * sp, 1e-3) / 0.05, -pexp)));
        K = std::max(26, std::min(400, K));
        double sd; Res cur = fitCirc(c, i, K, 2, false, corr, ws, &sd);
        Eigen::Vector3d u0, v0; detail::tangentFrame(c.r.normals.normals.col(i).cast<double>().normalized(), u0, v0);
        auto comp = [&](const Res& q, double* v) { const Eigen::Vector3d a = q.tmax.cast<double>(), b = q.tmin.cast<double>();
          auto W = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& qq) { return q.kmax * a.dot(p) * a.dot(qq) + q.kmin * b.dot(p) * b.dot(qq); };
          v[0] = W(u0, u0); v[1] = W(u0, v0); v[2] = W(v0, v0); };
        while (K < 400 && cur.ok) {
          int K2 = std::min(400, int(K * gf));
          Res nx = fitCirc(c, i, K2, 2, false, corr, ws, &sd);
          if (!nx.ok) break;
          double a[3], b[3]; comp(cur, a); comp(nx, b);
          const double sdv[3] = {cur.sda, cur.sdb, cur.sdc};
          bool okk = true; for (int q = 0; q < 3; ++q) okk &= std::abs(a[q] - b[q]) <= Gam * sdv[q];
          if (!okk) break;
          cur = nx; K = K2; grown += 1;
        }
        R[i] = cur; } }
    char lab[128]; std::snprintf(lab, sizeof lab, "rule+grow K0 %.0f p %.2f G %.1f", K0, pexp, Gam);
    report(c, lab, R);
    std::printf("  grow steps per point %.2f\n", grown / c.eval.size());
    return 0;
  }

  if (mode == 9) {  // separate scales for kmax and kmin
    const double K0 = atof(argv[5]), pexp = atof(argv[6]); const int corr = atoi(argv[7]); const double mix = atof(argv[8]);
    const int Kmax_cap = getenv("KCAP") ? atoi(getenv("KCAP")) : 400;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    const double sp = c.s.mean_spacing;
    std::vector<Res> R(n);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; Res r = fitCirc(c, i, 104, 2, false, 0, ws);
        double kap = r.ok ? std::max(std::abs(r.kmax), std::abs(r.kmin)) : 0;
        double kap2 = r.ok ? std::min(std::abs(r.kmax), std::abs(r.kmin)) : 0;
        kap2 = std::max(kap2, mix * kap);
        auto rule = [&](double k) { int K = int(std::lround(K0 * std::pow(std::max(k * sp, 1e-3) / 0.05, -pexp))); return std::max(26, std::min(Kmax_cap, K)); };
        const int K1 = rule(kap), K2 = rule(kap2);
        Res a = fitCirc(c, i, K1, 2, false, corr, ws);
        if (K2 != K1 && a.ok) {
          Res b = fitCirc(c, i, K2, 2, false, corr, ws);
          if (b.ok) {
            const Eigen::Vector3d tmax = a.tmax.cast<double>(), tmin = a.tmin.cast<double>();
            auto W = [&](const Res& q, const Eigen::Vector3d& p) { return q.kmax * std::pow(q.tmax.cast<double>().dot(p), 2) + q.kmin * std::pow(q.tmin.cast<double>().dot(p), 2); };
            // the smaller-|k| principal value from the larger scale
            if (std::abs(a.kmin) <= std::abs(a.kmax)) a.kmin = W(b, tmin); else a.kmax = W(b, tmax);
            if (a.kmin > a.kmax) std::swap(a.kmin, a.kmax);
          }
        }
        if (a.ok) {
          const double ef = getenv("EF") ? atof(getenv("EF")) : 2.0; const int ec = getenv("ECORR") ? atoi(getenv("ECORR")) : 0;
          const int edeg = getenv("EDEG") ? atoi(getenv("EDEG")) : 3;
          const int Ke = std::min(400, int(ef * K1));
          Res e = fitCirc(c, i, Ke, edeg, false, ec, ws);
          if (e.ok) { // e along a's directions: approximate by matching sign-free magnitudes along own frame
            const double ca = std::abs(e.tmax.dot(a.tmax));
            if (ca > 0.7071) { a.emax = e.emax; a.emin = e.emin; } else { a.emax = e.emin; a.emin = e.emax; }
          }
        }
        R[i] = a; } }
    char lab[128]; std::snprintf(lab, sizeof lab, "2scale K0 %.0f p %.2f mix %.2f", K0, pexp, mix);
    report(c, lab, R);
    return 0;
  }
  if (mode == 4) {  // best fixed K per pilot-|k| bin
    const int corr = argc > 5 ? atoi(argv[5]) : 0;
    const int pilotK = argc > 6 ? atoi(argv[6]) : 104;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    std::vector<double> pil(n, 0);
    const double edges[] = {0, 0.5, 1, 1.5, 2, 3, 4, 100};
    const int NB = 7;
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; Res r = fitCirc(c, i, pilotK, 2, false, 0, ws);
        pil[i] = r.ok ? std::max(std::abs(r.kmax), std::abs(r.kmin)) : 0; } }
    std::printf("pilot bins:"); for (int b = 0; b < NB; ++b) std::printf(" %8.1f", edges[b]); std::printf("\n");
    for (int K : g_Ks) {
      std::vector<Res> R(n);
#pragma omp parallel
      { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
        for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; R[i] = fitCirc(c, i, K, 2, false, corr, ws); } }
      double s[NB] = {0}; int cnt[NB] = {0};
      for (int i : c.eval) { if (!R[i].ok) continue; int b = 0; while (b + 1 < NB && pil[i] >= edges[b + 1]) ++b;
        s[b] += std::pow(R[i].kmax - c.s.k_max[i], 2) + std::pow(R[i].kmin - c.s.k_min[i], 2); cnt[b]++; }
      std::printf("K%4d     ", K); for (int b = 0; b < NB; ++b) std::printf(" %4d:%.3f", cnt[b], cnt[b] ? std::sqrt(s[b] / (2 * cnt[b])) : 0.0); std::printf("\n");
    }
    return 0;
  }
  if (mode == 3) {
    const int corr = argc > 5 ? atoi(argv[5]) : 1;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    std::vector<Res> R(n);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) {
        int i = c.eval[t]; double be = 1e30;
        for (int K : g_Ks) { Res r = fitCirc(c, i, K, 2, false, corr, ws);
          if (!r.ok) continue; double e = std::pow(r.kmax - c.s.k_max[i], 2) + std::pow(r.kmin - c.s.k_min[i], 2);
          if (e < be) { be = e; R[i] = r; } }
      } }
    report(c, "oracle", R);
    return 0;
  }
  if (mode == 2) {
    const double Gam = argc > 5 ? atof(argv[5]) : 2.0;
    const int corr = argc > 6 ? atoi(argv[6]) : 1;
    const int deg = argc > 7 ? atoi(argv[7]) : 2;
    const std::vector<int>& Ks = g_Ks;
    if (getenv("KCLIP")) g_kclip = atof(getenv("KCLIP"));
    std::vector<Res> R(n);
    std::vector<int> hist(Ks.size(), 0);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) {
        int i = c.eval[t];
        double lo1 = -1e30, hi1 = 1e30, lo2 = -1e30, hi2 = 1e30;
        Res best{}; best.ok = false; int bj = -1;
        for (size_t j = 0; j < Ks.size(); ++j) {
          double sd = 0;
          Res r = fitCirc(c, i, Ks[j], Ks[j] < 40 ? std::max(deg, 3) : deg, false, corr, ws, &sd);
          if (!r.ok) break;
          lo1 = std::max(lo1, r.kmax - Gam * r.sdmax); hi1 = std::min(hi1, r.kmax + Gam * r.sdmax);
          lo2 = std::max(lo2, r.kmin - Gam * r.sdmin); hi2 = std::min(hi2, r.kmin + Gam * r.sdmin);
          if (lo1 > hi1 || lo2 > hi2) break;
          best = r; bj = j;
        }
        R[i] = best;
        if (bj >= 0) {
#pragma omp atomic
          hist[bj]++;
        }
      } }
    char lab[128]; std::snprintf(lab, sizeof lab, "ICI G%.1f circ%d deg%d", Gam, corr, deg);
    report(c, lab, R);
    for (size_t j = 0; j < Ks.size(); ++j) std::printf("  K%d: %d", Ks[j], hist[j]); std::printf("\n");
    return 0;
  }
  if (mode == 1) {
    for (int corr : {0, 1, 3})
    for (int deg : {2, 3})
    for (int K : {52, 104, 208, 400}) {
      std::vector<Res> R(n);
#pragma omp parallel
      { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
        for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; R[i] = fitCirc(c, i, K, deg, false, corr, ws); } }
      char lab[128]; std::snprintf(lab, sizeof lab, "circ%d deg%d K%d", corr, deg, K);
      report(c, lab, R);
    }
    return 0;
  }
  for (bool exact : {false, true})
  for (int deg : {2, 3, 4})
  for (int K : {26, 52, 104, 208, 400}) {
    if (deg == 4 && K < 52) continue;
    std::vector<Res> R(n);
#pragma omp parallel
    { detail::JetWorkspace ws;
#pragma omp for schedule(dynamic, 64)
      for (int t = 0; t < (int)c.eval.size(); ++t) { int i = c.eval[t]; R[i] = fitAt(c, i, K, deg, RobustLoss::Tukey, exact, ws); } }
    char lab[128]; std::snprintf(lab, sizeof lab, "%s deg%d K%d", exact ? "exactN" : "pcaN", deg, K);
    report(c, lab, R);
  }
}
