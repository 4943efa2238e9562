// extractCrestLines: saliency -> crest points -> linking -> strengths -> filtering (automatic
// threshold with hysteresis, or a user threshold) -> optional regional re-extraction.
#include <crest/crest_lines.h>

#include "detail/crest_spatial_hash.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace crest {

const char* toString(CrestType t) { return t == CrestType::Ridge ? "ridge" : "valley"; }

const char* toString(CrestThresholdMode m) {
  switch (m) {
    case CrestThresholdMode::Auto: return "auto";
    case CrestThresholdMode::None: return "none";
    case CrestThresholdMode::T1: return "T1";
    case CrestThresholdMode::T2: return "T2";
    case CrestThresholdMode::Length: return "length";
  }
  return "?";
}

void CrestLineParams::validate() const {
  auto req = [](bool ok, const char* field, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("CrestLineParams.") + field + " must be " + what);
  };
  req(dominance >= 1.0f, "dominance", ">= 1");
  req(min_edge_cos >= 0.0f && min_edge_cos < 1.0f, "min_edge_cos", "in [0, 1)");
  req(umbilic_ratio >= 0.0f && umbilic_ratio < 1.0f, "umbilic_ratio", "in [0, 1)");
  req(e_from_k_rings >= 0 && e_from_k_rings <= 4, "e_from_k_rings", "in [0, 4]");
  req(e_noise_tolerance >= 0.0f, "e_noise_tolerance", ">= 0");
  req(e_noise_max_rings >= 0 && e_noise_max_rings <= 4, "e_noise_max_rings", "in [0, 4]");
  req(smooth_e_passes >= 0 && smooth_e_passes <= 100, "smooth_e_passes", "in [0, 100]");
  req(merge_fraction >= 0.0f && merge_fraction <= 2.0f, "merge_fraction", "in [0, 2]");
  req(suppress_radius >= 0.0f && suppress_radius <= 20.0f, "suppress_radius", "in [0, 20]");
  req(link_k >= 1, "link_k", ">= 1");
  req(link_radius > 0.0f, "link_radius", "> 0");
  req(direction_weight >= 0.0f, "direction_weight", ">= 0");
  req(max_link_angle_deg > 0.0f && max_link_angle_deg <= 90.0f, "max_link_angle_deg", "in (0, 90]");
  req(min_cycle_length >= 0.0f, "min_cycle_length", ">= 0");
  req(prune_length >= 0.0f, "prune_length", ">= 0");
  req(smooth_line_passes >= 0 && smooth_line_passes <= 100, "smooth_line_passes", "in [0, 100]");
  req(max_gap >= 0.0f, "max_gap", ">= 0");
  req(gap_alpha_deg > 0.0f && gap_alpha_deg <= 60.0f, "gap_alpha_deg", "in (0, 60]");
  req(gap_beta_deg > 0.0f && gap_beta_deg <= 60.0f, "gap_beta_deg", "in (0, 60]");
  req(gap_gamma_deg > 0.0f && gap_gamma_deg <= 90.0f, "gap_gamma_deg", "in (0, 90]");
  req(max_collinear_gap >= 0.0f, "max_collinear_gap", ">= 0");
  req(collinear_gap_deg > 0.0f && collinear_gap_deg <= gap_alpha_deg && collinear_gap_deg <= gap_beta_deg,
      "collinear_gap_deg", "in (0, min(gap_alpha_deg, gap_beta_deg)]");
  req(collinear_gap_gamma_deg > 0.0f && collinear_gap_gamma_deg <= gap_gamma_deg, "collinear_gap_gamma_deg",
      "in (0, gap_gamma_deg]");
  req(max_straight_gap >= 0.0f, "max_straight_gap", ">= 0");
  req(straight_gap_offset > 0.0f, "straight_gap_offset", "> 0");
  req(end_direction_length > 0.0f, "end_direction_length", "> 0");
  req(std::isfinite(threshold_value) && threshold_value >= 0.0, "threshold_value", "finite and >= 0");
  req(saliency_curv_weight >= 0.0f && saliency_var_weight >= 0.0f, "saliency_*_weight", ">= 0");
  req(saliency_scales >= 1 && saliency_scales <= 8, "saliency_scales", "in [1, 8]");
  req(saliency_lambda > 0.0f, "saliency_lambda", "> 0");
  req(knee_slope_ratio > 1.0f, "knee_slope_ratio", "> 1");
  req(knee_min_slope >= 0.0f, "knee_min_slope", ">= 0");
  req(weak_fraction > 0.0f && weak_fraction <= 1.0f, "weak_fraction", "in (0, 1]");
  req(min_line_length >= 0.0f, "min_line_length", ">= 0");
  req(significance_min >= 0.0f && std::isfinite(significance_min), "significance_min", "finite and >= 0");
  req(significance_radius > 0.0f && significance_radius <= 100.0f, "significance_radius", "in (0, 100]");
  req(significance_curvature_radii >= 0.0f && significance_curvature_radii <= 100.0f, "significance_curvature_radii",
      "in [0, 100]");
  req(significance_max_radius >= significance_radius && significance_max_radius <= 200.0f, "significance_max_radius",
      "in [significance_radius, 200]");
  req(significance_plateau >= 0.0f && significance_plateau <= 10.0f, "significance_plateau", "in [0, 10]");
  req(significance_rise >= 0.0f && significance_rise <= 10.0f, "significance_rise", "in [0, 10]");
  req(significance_centring >= 0.0f && significance_centring <= 0.5f, "significance_centring", "in [0, 0.5]");
  req(significance_predicted_noise >= 0.0f && significance_predicted_noise <= 10.0f, "significance_predicted_noise",
      "in [0, 10]");
  req(significance_length_floor > 0.0f && significance_length_floor <= 1.0f, "significance_length_floor", "in (0, 1]");
  req(significance_scales >= 1 && significance_scales <= 3, "significance_scales", "in [1, 3]");
  req(significance_wide_rise >= 0.0f && significance_wide_rise <= 1.0f, "significance_wide_rise", "in [0, 1]");
  req(region_radius >= 0.0f && region_center.allFinite(), "region_radius", ">= 0 with a finite center");
  req(region_top_fraction > 0.0f && region_top_fraction <= 1.0f, "region_top_fraction", "in (0, 1]");
}

double CrestLines::totalLength() const {
  double s = 0.0;
  for (const CrestLine& l : lines) s += l.length;
  return s;
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Strengths of a polyline over crest points (trapezoidal rule).
CrestLine measure(const CrestPoints& cp, const std::vector<int>& pts, bool closed) {
  CrestLine l;
  l.type = cp.type[pts.front()];
  l.closed = closed;
  double e_int = 0.0;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const int a = pts[i], b = pts[i + 1];
    const double ds = (cp.position.col(a) - cp.position.col(b)).norm();
    auto t1 = [&](int v) { return std::sqrt(std::abs(double(cp.e[v])) + std::abs(double(cp.e_other[v]))); };
    auto t2 = [&](int v) { return std::sqrt(double(cp.e[v]) * cp.e[v] + double(cp.e_other[v]) * cp.e_other[v]); };
    l.length += ds;
    l.T1 += 0.5 * (t1(a) + t1(b)) * ds;
    e_int += 0.5 * (t2(a) + t2(b)) * ds;
    l.integral_k += 0.5 * (std::abs(cp.k[a]) + std::abs(cp.k[b])) * ds;
    l.saliency += 0.5 * (double(cp.saliency[a]) + cp.saliency[b]) * ds;
  }
  l.T2 = l.length * e_int;
  l.saliency = l.length > 0.0 ? l.saliency / l.length : (pts.empty() ? 0.0 : cp.saliency[pts.front()]);
  return l;
}

// Maximal runs of kept vertices of a polyline (a closed loop with every vertex kept stays one).
std::vector<std::pair<std::vector<int>, bool>> keptPieces(const CrestPolyline& pl, const std::vector<char>& keep) {
  std::vector<std::pair<std::vector<int>, bool>> out;
  const std::vector<int>& p = pl.points;
  const int n = static_cast<int>(p.size());
  const bool all = std::all_of(p.begin(), p.end(), [&](int v) { return keep[v] != 0; });
  if (all) {
    out.push_back({p, pl.closed});
    return out;
  }
  // For a loop, start after a dropped vertex so no run wraps around.
  int start = 0;
  const int m = pl.closed ? n - 1 : n;  // distinct vertices
  if (pl.closed)
    for (int i = 0; i < m; ++i)
      if (!keep[p[i]]) {
        start = i + 1;
        break;
      }
  std::vector<int> run;
  for (int k = 0; k < (pl.closed ? m : n); ++k) {
    const int v = p[pl.closed ? (start + k) % m : k];
    if (keep[v]) {
      run.push_back(v);
    } else {
      if (run.size() >= 2) out.push_back({run, false});
      run.clear();
    }
  }
  if (run.size() >= 2) out.push_back({run, false});
  return out;
}

// Crest points side by side across a crest (the survivors of suppression, from noisy or
// flat-topped e) make a linked polyline zigzag, which inflates its length and strengths.
// Jacobi passes of x_i <- (x_{i-1} + 2 x_i + x_{i+1}) / 4 on interior vertices (every vertex of
// a closed loop) damp the zigzag; end points and junctions stay. On a circle of radius R with
// vertex spacing h a pass moves a vertex inwards by about h^2 / (4 R): negligible.
void smoothPolylines(Eigen::Matrix3Xf& x, const std::vector<CrestPolyline>& lines, int passes) {
  for (const CrestPolyline& pl : lines) {
    const std::vector<int>& p = pl.points;
    const int n = pl.closed ? static_cast<int>(p.size()) - 1 : static_cast<int>(p.size());
    if (n < 3) continue;
    std::vector<Eigen::Vector3f> cur(n), next(n);
    for (int i = 0; i < n; ++i) cur[i] = x.col(p[i]);
    for (int pass = 0; pass < passes; ++pass) {
      next = cur;
      for (int i = pl.closed ? 0 : 1; i < (pl.closed ? n : n - 1); ++i)
        next[i] = 0.25f * (cur[(i + n - 1) % n] + 2.0f * cur[i] + cur[(i + 1) % n]);
      cur.swap(next);
    }
    for (int i = 0; i < n; ++i) x.col(p[i]) = cur[i];
  }
}

double quantile(std::vector<float> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::infinity();
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::floor(q * (v.size() - 1))));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

CrestLines extractCrestLines(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const CurvatureField& field, const CrestLineParams& params,
                             const ProgressCallback& progress) {
  params.validate();
  const int n = static_cast<int>(points.cols());
  if (graph.size() != n || field.size() != n)
    throw std::invalid_argument("extractCrestLines: points (" + std::to_string(n) + "), graph (" +
                                std::to_string(graph.size()) + ") and field (" + std::to_string(field.size()) +
                                ") sizes differ");
  auto report = [&](double f) {
    if (progress) progress("crest lines", f);
  };
  CrestLines out;
  CrestLines::Report& rep = out.report;
  rep.mode = toString(params.threshold_mode);
  report(0.0);

  auto t0 = Clock::now();
  const NeighborGraph sym = graph.symmetrized();
  rep.mean_spacing = sym.meanSpacing();
  rep.stage_seconds.push_back({"symmetrize", since(t0)});

  t0 = Clock::now();
  Eigen::VectorXf saliency = crestSaliency(points, sym, field, params, &rep.saliency_curvature_scale);
  rep.stage_seconds.push_back({"saliency", since(t0)});
  report(0.25);

  t0 = Clock::now();
  CrestPoints cp = findCrestPoints(points, sym, field, params, &saliency);
  rep.crossings = cp.crossings;
  rep.crest_points = cp.size();
  rep.ridge_points = static_cast<int>(std::count(cp.type.begin(), cp.type.end(), CrestType::Ridge));
  rep.valley_points = rep.crest_points - rep.ridge_points;
  rep.stage_seconds.push_back({"crest_points", since(t0)});
  report(0.5);

  // Significance against the estimation noise (Auto only), on the unsmoothed crest points.
  t0 = Clock::now();
  const bool use_significance = params.threshold_mode == CrestThresholdMode::Auto && params.significance_min > 0.0f;
  Eigen::MatrixXf significance;
  Eigen::VectorXf fit_radius;
  if (use_significance) significance = crestSignificance(points, field, cp, params, &rep.noise_k, &fit_radius);
  rep.significance_min = use_significance ? params.significance_min : 0.0;
  rep.stage_seconds.push_back({"significance", since(t0)});

  t0 = Clock::now();
  const std::vector<CrestPolyline> polylines = linkCrestPoints(cp, params);
  smoothPolylines(cp.position, polylines, params.smooth_line_passes);
  rep.stage_seconds.push_back({"linking", since(t0)});
  report(0.75);

  // ---- filtering: per crest point, keep (weak or better) and strong masks
  t0 = Clock::now();
  const int m = cp.size();
  std::vector<CrestLine> measured;
  for (const CrestPolyline& pl : polylines) {
    measured.push_back(measure(cp, pl.points, pl.closed));
    rep.length_before += measured.back().length;
  }
  rep.lines_before = static_cast<int>(polylines.size());
  // Per line: significant when, at one of the scales, the length-weighted mean z over its
  // segments (both ends with a z) reaches the bar. A line without any z is not significant.
  std::vector<char> significant(polylines.size(), 1);
  if (use_significance) {
    rep.lines_significant = 0;
    for (std::size_t l = 0; l < polylines.size(); ++l) {
      const std::vector<int>& p = polylines[l].points;
      double best = -std::numeric_limits<double>::infinity();
      for (int sc = 0; sc < significance.rows(); ++sc) {
        double zs = 0.0, len = 0.0;
        for (std::size_t i = 0; i + 1 < p.size(); ++i) {
          const float za = significance(sc, p[i]), zb = significance(sc, p[i + 1]);
          if (!std::isfinite(za) || !std::isfinite(zb)) continue;
          const double ds = (cp.position.col(p[i]) - cp.position.col(p[i + 1])).norm();
          zs += 0.5 * (double(za) + zb) * ds;
          len += ds;
        }
        if (len > 0.0) best = std::max(best, zs / len);
      }
      // About L / rho independent estimates along the line (rho: the fits' radius).
      double bar = params.significance_min;
      if (params.significance_length_floor < 1.0f) {
        std::vector<float> rho;
        double length = 0.0;
        for (std::size_t i = 0; i < p.size(); ++i) {
          if (std::isfinite(fit_radius[p[i]])) rho.push_back(fit_radius[p[i]]);
          if (i + 1 < p.size()) length += (cp.position.col(p[i]) - cp.position.col(p[i + 1])).norm();
        }
        if (!rho.empty()) {
          const double r = quantile(rho, 0.5);
          if (r > 0.0) bar = std::max(params.significance_length_floor * bar, bar / std::sqrt(std::max(1.0, length / r)));
        }
      }
      significant[l] = best >= bar;
    }
    // Hysteresis along the feature: a line with an end within the gap-jumping distance of a
    // significant line of its type continues that feature (a short piece cut off at a box
    // corner, where the window straddles the other edges and z means little).
    std::vector<float> spc(cp.spacing.data(), cp.spacing.data() + m);
    const float h_med = m > 0 ? static_cast<float>(quantile(spc, 0.5)) : 0.0f;
    const float reach = params.link_radius * h_med;
    if (reach > 0.0f) {
      detail::SpatialHash hash(reach);
      for (std::size_t l = 0; l < polylines.size(); ++l)
        if (significant[l])
          for (const int v : polylines[l].points) hash.insert(cp.position.col(v), v);
      std::vector<char> inherited(polylines.size(), 0);
      for (std::size_t l = 0; l < polylines.size(); ++l) {
        if (significant[l] || polylines[l].points.empty()) continue;
        const CrestType t = cp.type[polylines[l].points.front()];
        for (const int end : {polylines[l].points.front(), polylines[l].points.back()}) {
          const Eigen::Vector3f x = cp.position.col(end);
          hash.forEachNear(x, reach, [&](int v) {
            if (cp.type[v] == t && (cp.position.col(v) - x).squaredNorm() <= reach * reach) inherited[l] = 1;
          });
        }
      }
      for (std::size_t l = 0; l < polylines.size(); ++l) significant[l] |= inherited[l];
    }
    for (std::size_t l = 0; l < polylines.size(); ++l) rep.lines_significant += significant[l];
  }
  std::vector<char> keep(m, 0), strong(m, 0), global(m, 0);
  const CrestThresholdMode mode = params.threshold_mode;
  if (mode == CrestThresholdMode::Auto) {
    // The knee of the sorted saliency of the surface points (not of the crest points: on a
    // surface whose crest points are all genuine, their own sorted curve has no knee).
    std::vector<float> s;
    s.reserve(n);
    for (int i = 0; i < n; ++i)
      if (field.valid(i)) s.push_back(saliency[i]);
    const double T = kneeThreshold(std::move(s), params.knee_slope_ratio, params.knee_min_slope);
    rep.saliency_threshold = T;
    for (int i = 0; i < m; ++i) {
      strong[i] = cp.saliency[i] >= T;
      keep[i] = cp.saliency[i] >= params.weak_fraction * T;
    }
  } else {
    for (std::size_t l = 0; l < polylines.size(); ++l) {
      const CrestLine& ml = measured[l];
      bool pass = true;
      if (mode == CrestThresholdMode::T1) pass = ml.T1 >= params.threshold_value;
      if (mode == CrestThresholdMode::T2) pass = ml.T2 >= params.threshold_value;
      if (mode == CrestThresholdMode::Length) pass = ml.length >= params.threshold_value;
      if (pass)
        for (const int v : polylines[l].points) keep[v] = strong[v] = global[v] = 1;
    }
    if (mode == CrestThresholdMode::T1) rep.threshold_T1 = params.threshold_value;
    if (mode == CrestThresholdMode::T2) rep.threshold_T2 = params.threshold_value;
    if (mode == CrestThresholdMode::Length) rep.threshold_length = params.threshold_value;
  }
  // Points beside the middle of a rounded crest (significance -inf at every scale: the wide
  // window found the crest, centred elsewhere) leave the kept lines: on a fillet's plateau the
  // crest points scatter across it and lines wander from its middle to its borders.
  if (use_significance)
    for (int i = 0; i < m; ++i) {
      bool off = significance.rows() > 0;
      for (int sc = 0; sc < significance.rows(); ++sc) off = off && significance(sc, i) == -std::numeric_limits<float>::infinity();
      if (off) keep[i] = strong[i] = 0;
    }
  // Pieces of kept vertices touching a strong vertex; pieces made only of hysteresis survivors
  // must also be long enough (whole lines passing a user threshold are kept as they are).
  const double h = m > 0 ? quantile(std::vector<float>(cp.spacing.data(), cp.spacing.data() + m), 0.5) : 0.0;
  std::vector<std::pair<std::vector<int>, bool>> kept;
  for (std::size_t l = 0; l < polylines.size(); ++l) {
    if (!significant[l]) continue;
    for (auto& piece : keptPieces(polylines[l], keep)) {
      const auto& v = piece.first;
      if (!std::any_of(v.begin(), v.end(), [&](int i) { return strong[i] != 0; })) continue;
      const bool user_kept = std::any_of(v.begin(), v.end(), [&](int i) { return global[i] != 0; });
      if (!user_kept && measure(cp, v, piece.second).length < params.min_line_length * h) continue;
      kept.push_back(std::move(piece));
    }
  }
  // Regional re-extraction: inside the sphere, the crest points in the top fraction by |k| (of
  // the crest points inside) are strong and those above the weak fraction of that threshold
  // keep (also on lines the significance test dropped: the user asked for this region). The
  // regional pieces are merged with the global ones along each polyline: a regional run that
  // continues a global piece becomes one line with it (no duplicate vertices at the border),
  // and outside the sphere the result is the global one (regional hysteresis stops at the
  // border, as does the global weak band: it may not grow lines out of the region).
  if (params.region_radius > 0.0f) {
    std::vector<char> inside(m, 0), region_strong(m, 0), candidate(m, 0), global_kept(m, 0);
    std::vector<float> curv;
    const float r2 = params.region_radius * params.region_radius;
    for (int i = 0; i < m; ++i)
      if ((cp.position.col(i) - params.region_center).squaredNorm() <= r2) {
        inside[i] = 1;
        curv.push_back(std::abs(cp.k[i]));
      }
    const double Tr = quantile(curv, 1.0 - params.region_top_fraction);
    rep.region_threshold = std::isfinite(Tr) ? Tr : 0.0;
    for (const auto& piece : kept)
      for (const int v : piece.first) global_kept[v] = 1;
    for (int i = 0; i < m; ++i) {
      const float a = std::abs(cp.k[i]);
      region_strong[i] = inside[i] && a >= Tr;
      candidate[i] = global_kept[i] || (inside[i] && a >= params.weak_fraction * Tr);
    }
    kept.clear();
    for (std::size_t l = 0; l < polylines.size(); ++l)
      for (auto& piece : keptPieces(polylines[l], candidate)) {
        const auto& v = piece.first;
        const bool has_global = std::any_of(v.begin(), v.end(), [&](int i) { return global_kept[i] != 0; });
        if (!has_global) {
          if (!std::any_of(v.begin(), v.end(), [&](int i) { return region_strong[i] != 0; })) continue;
          if (measure(cp, v, piece.second).length < params.min_line_length * h) continue;
        }
        kept.push_back(std::move(piece));
      }
  }

  // ---- assemble the output with the kept vertices only
  int nv = 0;
  for (const auto& piece : kept) nv += static_cast<int>(piece.first.size());
  out.vertices.resize(3, nv);
  out.vertex_type.resize(nv);
  out.vertex_line.resize(nv);
  out.k.resize(nv);
  out.e.resize(nv);
  out.strength.resize(nv);
  out.saliency.resize(nv);
  int at = 0;
  for (const auto& [pts, closed] : kept) {
    CrestLine line = measure(cp, pts, closed);
    line.salient = true;
    const int li = static_cast<int>(out.lines.size());
    // A closed loop repeats its first vertex: reuse the output index instead of copying it.
    const int first = at;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (closed && i + 1 == pts.size()) {
        line.vertices.push_back(first);
        continue;
      }
      const int v = pts[i];
      out.vertices.col(at) = cp.position.col(v);
      out.vertex_type[at] = cp.type[v];
      out.vertex_line[at] = li;
      out.k[at] = cp.k[v];
      out.e[at] = std::abs(cp.e_other[v]);
      out.strength[at] = static_cast<float>(line.integral_k);
      out.saliency[at] = cp.saliency[v];
      line.vertices.push_back(at++);
    }
    rep.length_after += line.length;
    out.lines.push_back(std::move(line));
  }
  out.vertices.conservativeResize(3, at);
  out.vertex_type.resize(at);
  out.vertex_line.resize(at);
  out.k.conservativeResize(at);
  out.e.conservativeResize(at);
  out.strength.conservativeResize(at);
  out.saliency.conservativeResize(at);
  rep.lines_after = out.size();
  rep.stage_seconds.push_back({"filtering", since(t0)});

  rep.parameters = {{"dominance", params.dominance},
                    {"min_edge_cos", params.min_edge_cos},
                    {"umbilic_ratio", params.umbilic_ratio},
                    {"e_from_k_rings", params.e_from_k_rings},
                    {"e_noise_tolerance", params.e_noise_tolerance},
                    {"e_noise_max_rings", params.e_noise_max_rings},
                    {"smooth_e_passes", params.smooth_e_passes},
                    {"merge_fraction", params.merge_fraction},
                    {"suppress_radius", params.suppress_radius},
                    {"link_k", params.link_k},
                    {"link_radius", params.link_radius},
                    {"direction_weight", params.direction_weight},
                    {"max_link_angle_deg", params.max_link_angle_deg},
                    {"min_cycle_length", params.min_cycle_length},
                    {"prune_length", params.prune_length},
                    {"smooth_line_passes", params.smooth_line_passes},
                    {"max_gap", params.max_gap},
                    {"gap_alpha_deg", params.gap_alpha_deg},
                    {"gap_beta_deg", params.gap_beta_deg},
                    {"gap_gamma_deg", params.gap_gamma_deg},
                    {"max_collinear_gap", params.max_collinear_gap},
                    {"collinear_gap_deg", params.collinear_gap_deg},
                    {"collinear_gap_gamma_deg", params.collinear_gap_gamma_deg},
                    {"max_straight_gap", params.max_straight_gap},
                    {"straight_gap_offset", params.straight_gap_offset},
                    {"threshold_value", params.threshold_value},
                    {"saliency_curv_weight", params.saliency_curv_weight},
                    {"saliency_var_weight", params.saliency_var_weight},
                    {"saliency_scales", params.saliency_scales},
                    {"saliency_lambda", params.saliency_lambda},
                    {"knee_slope_ratio", params.knee_slope_ratio},
                    {"knee_min_slope", params.knee_min_slope},
                    {"weak_fraction", params.weak_fraction},
                    {"min_line_length", params.min_line_length},
                    {"significance_min", params.significance_min},
                    {"significance_radius", params.significance_radius},
                    {"significance_curvature_radii", params.significance_curvature_radii},
                    {"significance_max_radius", params.significance_max_radius},
                    {"significance_plateau", params.significance_plateau},
                    {"significance_rise", params.significance_rise},
                    {"significance_centring", params.significance_centring},
                    {"significance_predicted_noise", params.significance_predicted_noise},
                    {"significance_length_floor", params.significance_length_floor},
                    {"significance_scales", params.significance_scales},
                    {"significance_wide_ends", params.significance_wide_ends ? 1.0 : 0.0},
                    {"significance_wide_rise", params.significance_wide_rise},
                    {"region_radius", params.region_radius},
                    {"region_top_fraction", params.region_top_fraction}};
  report(1.0);
  return out;
}

}  // namespace crest
