// Robust osculating-jet fitting: principal curvatures, directions and extremalities per point.
//
// In a local frame (u, v, n) at p a bivariate polynomial height z(x, y) of degree 2, 3 or 4 is
// fitted to the neighbours (Cazals & Pouget, "Estimating differential quantities using
// polynomial fitting of osculating jets", CAGD 2005), with the coordinates scaled by the
// neighbourhood radius for conditioning and the constant and linear terms fitted too; the fit is
// repeated once in the frame of the fitted normal. Outliers are handled by iteratively
// reweighted least squares with an M-estimator and a median-absolute-deviation scale
// (Kalogerakis, Simari, Nowrouzezahrai, Singh, "Robust statistical estimation of curvature on
// discretized surfaces", SGP 2007), plus the adjacent-normal filter.
//
// The differential quantities are taken exactly at the projection of p onto the fitted surface:
// the polynomial is re-expressed (implicit function theorem) in the Monge frame of that point, so
// a residual tilt of the fitting frame does not leak into k or e.
//
// \note Sign conventions (DESIGN.md): outward normals, convex positive (sphere k = +1/R),
//       k_max >= k_min, t_max x t_min = normal, e_max = dk_max/ds along the stored t_max,
//       e_min = dk_min/ds along the stored t_min (flip t, flip e).
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>
#include <crest/progress.h>

#include <Eigen/Core>

#include <limits>
#include <vector>

namespace crest {

/// M-estimator of the IRLS loop. Weights w(r / s) with s the MAD residual scale.
enum class RobustLoss {
  None,    ///< plain least squares
  Huber,   ///< convex, w = min(1, c/|u|), c = 1.345 by default
  Tukey,   ///< biweight, redescending, w = (1 - (u/c)^2)^2 for |u| < c, c = 4.685 by default
  Welsch,  ///< w = exp(-(u/c)^2), c = 2.985 by default
};
const char* toString(RobustLoss loss);
/// "none" | "huber" | "tukey" | "welsch"; throws std::invalid_argument otherwise.
RobustLoss robustLossFromString(const char* name);

struct JetParams {
  /// Polynomial degree 2, 3 or 4. Degree 2 gives no extremalities (e is NaN). With degree 4 the
  /// curvature error is O(r^3) instead of O(r^2) and e is O(r^2) instead of O(r): the default,
  /// because neighbourhoods of 20+ points always have the 15 samples it needs; points with fewer
  /// samples fall back to degree 3.
  int degree = 4;
  /// IRLS M-estimator; Tukey measured best on noisy samples with outliers (tests/test_jet_accuracy).
  RobustLoss robust = RobustLoss::Tukey;
  /// Tuning constant c of the loss in units of the residual scale; <= 0 picks the classic 95 %
  /// efficiency value of the loss (1.345 Huber, 4.685 Tukey, 2.985 Welsch).
  double robust_constant = 0.0;
  /// IRLS iterations per frame at most (the first solve is plain least squares).
  int max_iterations = 8;
  /// The jet is refitted once in the frame of its fitted normal unless that normal is within
  /// refit_tilt of the guess (|grad| of the fitted height, i.e. the tangent of the angle; 0.003 is
  /// 0.17 degrees): there the refit moves the fields by ~2e-7 (k) and ~1e-5 (|e|) relative L2
  /// (20k clean Monge patch) and cost 40 % of the jet stage. At 0.01 / 0.02 the clean Monge crest
  /// lines lost precision (tests/test_crest_lines_accuracy P 0.948 -> 0.914 / 0.890; 0.967 at
  /// 0.003). 0 = always refit.
  double refit_tilt = 0.003;
  /// IRLS stops when no coefficient changes by more than tolerance (scaled units, so this is
  /// relative to the neighbourhood radius).
  double tolerance = 1e-4;
  /// Lower bound of the residual scale, relative to the neighbourhood radius: on exact data the
  /// MAD is ~0 and every weight would collapse onto the few points the polynomial fits best.
  double scale_floor = 1e-3;
  /// Drop neighbours whose guessed normal makes an obtuse angle with the centre's (the other
  /// side of a thin sheet, or a badly oriented outlier). Needs neighbour normals.
  bool adjacent_normal_filter = true;
  /// Samples of the per-point jet: p and its jet_neighbors nearest (gathered through the graph
  /// rings when the graph has fewer; 0 = the graph's own neighbourhood). 26 with degree 4: the
  /// smallest size at which the quartic (15 unknowns) is well determined; measured on the clean
  /// analytic surfaces (tests/test_jet_accuracy), 26 beats 30 and 33 on both k and |e| (bias
  /// grows with the radius), and below 24 samples degree 4 falls back to 3.
  int jet_neighbors = 26;
  /// Per-point scale. eta = the jet's robust residual scale in units of the local sample spacing,
  /// median over the point and its graph neighbours. Clean data: eta < noise_threshold, the
  /// first jet is kept (k, t, e exact to O(r^3) / O(r^2)). A threshold of 0.02 leaves no clean
  /// point refitted and no noisy one unrefitted (0.05 let some noisy points through). Off: the
  /// first jet everywhere.
  ///
  /// Noisy data, default (curvature_scale off): k and t are refitted with degree min(degree,
  /// noisy_degree) on K = noisy_neighbors * (eta / noise_threshold)^noise_exponent samples (at
  /// least jet_neighbors, at most max_neighbors), and e on 2K. The exponent 1.5 is the measured
  /// best of 1, 1.5, 2 on the noisy ellipsoid and Monge bumps (0.2 x spacing gives K ~ 240).
  bool adaptive_scale = true;
  double noise_threshold = 0.02;
  double noise_exponent = 1.5;
  int noisy_degree = 3;
  int noisy_neighbors = 8;
  int max_neighbors = 256;
  /// Noisy data, curvature_scale on (opt-in; tests/test_jet_accuracy, 0.2 x spacing + 2 %
  /// outliers: ellipsoid k 0.22 / 0.16 -> 0.068 / 0.099, Monge 0.15 / 0.20 -> 0.13 / 0.18, |e|
  /// 0.62 / 0.98 -> 0.58 / 0.71 and 1.52 / 0.28 -> 0.78 / 0.29): k and t are refitted at degree
  /// scale_degree with a per-point number of samples chosen from the curvature. The curvature
  /// noise of a quadratic fit of radius r falls like sigma / (r^3 sqrt(density)), its bias grows
  /// like r^2 times the curvature variation, so the best r shrinks where the surface bends:
  /// K(kappa) = scale_neighbors * (eta / scale_noise_ref)^scale_noise_exponent *
  /// (kappa * spacing / 0.05)^-scale_curvature_exponent, clamped to [jet_neighbors,
  /// scale_max_neighbors], kappa = max |k| of a pilot fit on pilot_neighbors samples. The smaller
  /// principal curvature bends the neighbourhood less, so it is refitted on K(max(|k_small|,
  /// minor_curvature_floor x |k_large|)) samples (projected on the first fit's direction).
  /// Measured on the ellipsoid, Monge bumps, torus and sphere: the best fixed K per curvature
  /// bin follows kappa^-0.4 (K ~ 300 where kappa * spacing ~ 0.01, ~ 100 at 0.15); an ICI /
  /// Lepski selection over K = 52..400 with the fits' own covariance was worse everywhere (the
  /// nested estimates are correlated and a single early stop at a noisy small scale costs more
  /// than the bias it avoids). e, a derivative more, comes from a degree-3 fit on
  /// extremality_factor x K samples (4: the measured best of 1, 2, 4 for the ellipsoid and Monge
  /// |e|; on the torus, whose tube is narrower than such a neighbourhood, 2 is better).
  /// Its k errors are smooth over the neighbourhood size, so a crest significance test that
  /// reads the local spread of k as the noise takes them for features (20k noisy sphere /
  /// cylinder kept 24 % / 9 % of the crest length); the test also reads the fit's predicted
  /// sigma_k, and with it they keep 0 % (tests/test_crest_significance). Reached by default
  /// through noisy_scale = Auto on noisy clouds.
  bool curvature_scale = false;
  /// Which refit the noisy points get. curvature_scale = true is the same as Curvature.
  enum class NoisyScale {
    Noise,      ///< K from the noise level alone (noisy_degree, noisy_neighbors, noise_exponent)
    Curvature,  ///< the curvature-adapted K above, for every point with eta > curvature_noise_threshold
    /// Curvature where the cloud is noisy: cloud noise ratio detail::medianNoiseRatio(first-jet
    /// residuals, graph mean nearest-neighbour distance) (median residual / twice the mean
    /// nearest-neighbour distance, ~ sigma / spacing) > auto_noise_threshold; else Noise, so a
    /// clean cloud keeps the Noise path bit for bit (and a noisy one the Curvature path).
    Auto,
  };
  /// Default Auto: clean clouds keep the Noise path bit for bit; noisy ones (0.2 x spacing +
  /// 2 % outliers, 5k) get ellipsoid k 0.068 / 0.099 instead of 0.224 / 0.163 at 1.6-1.9x the
  /// jet time, and 20k noisy crest lines ellipsoid P / R 0.993 / 0.993 instead of 0.876 / 0.888.
  NoisyScale noisy_scale = NoisyScale::Auto;
  /// Auto's cloud threshold. Clean analytic clouds read <= 0.0011 (the rounded box's fillets;
  /// ellipsoid, torus, Monge ~ 1e-5); noise 0.005 x spacing reads 0.004, 0.01 reads 0.008.
  double auto_noise_threshold = 0.003;
  /// Per-point threshold (used instead of noise_threshold) of the Curvature path, and of the
  /// Noise path on a noisy cloud (ratio > auto_noise_threshold, whatever noisy_scale says): the
  /// first degree-4 jet on 26 samples amplifies noise so much that even sigma = 0.005-0.03 x
  /// spacing, whose eta falls below 0.02, costs k errors of 0.2-0.9 (5k ellipsoid, k_min); the
  /// curvature-adapted refit brings them to ~0.04-0.05, the Noise path's to 0.1-0.3
  /// (tests/test_jet_scale). Clean clouds' eta: p99 <= 0.0004 (ellipsoid); a clean cloud stays
  /// on noise_threshold, so its output does not change.
  double curvature_noise_threshold = 0.001;
  int scale_degree = 2;
  int pilot_neighbors = 104;
  double scale_neighbors = 150.0;
  double scale_noise_ref = 0.17;  // the eta measured at noise 0.2 x spacing (it reads ~15 % low)
  double scale_noise_exponent = 0.4;
  double scale_curvature_exponent = 0.4;
  double minor_curvature_floor = 0.3;
  int extremality_factor = 4;
  int scale_max_neighbors = 400;
  /// curvature_scale, opt-in (> 1): e_max, the derivative of k_max along t_max, is fitted on
  /// the extremality_factor x K samples nearest in a metric that counts distances across t_max
  /// extremality_anisotropy times (an ellipse elongated along t_max), chosen among the
  /// extremality_max_neighbors nearest (which truncate the ellipse's ends where K is large).
  /// Same number of samples, but the cubic term along t_max gets more leverage and the terms
  /// across t_max, which bias it, less room. Measured, 5k, 0.2 x spacing + 2 % outliers, jets'
  /// own e (extremality post-pass off), anisotropy 1 -> 2: ellipsoid |e_max| 0.58 -> 0.29,
  /// Monge 0.78 -> 0.66, rms |e_max| torus 3.23 -> 1.99, sphere 0.218 -> 0.085 (2 the best of
  /// 1.5, 2, 2.5, 3; 800 the best of 500, 600, 800, 1200, 1600). At lower noise the Monge loses:
  /// 0.05 x spacing 0.67 -> 0.84, 0.01 / 0.03 ~0.62 / ~0.65 -> 0.77 / 0.84 (ellipsoid 0.36 ->
  /// 0.22 at 0.05). Not the default: it costs 1.5-1.9x the noisy-cloud jet time (the 800-sample
  /// gather and a fit more), and above cloud noise ratio 0.05 the extremality post-pass
  /// (crest/extremality.h) replaces the jets' e anyway. e_min keeps the isotropic
  /// neighbourhood (elongated along t_min it lost: ellipsoid 0.71 -> 0.83, Monge 0.29 -> 0.43).
  double extremality_anisotropy = 1.0;
  int extremality_max_neighbors = 800;
  /// curvature_scale: osculating-circle correction of the noisy quadratic fits: a parabola fitted to a surface of
  /// normal curvature kappa over radius r reads kappa (1 + (kappa r)^2 / 4) (the quartic term
  /// kappa^3 r^4 / 8 of every normal section), which at the scales noise needs is the dominant
  /// bias (unit sphere, K = 400: k error 0.096 -> 0.012). The heights are corrected by the
  /// circle-minus-parabola term of the fitted quadratic's own normal curvature, refitted
  /// circle_iterations times; |kappa| r is capped at circle_clip, since where the neighbourhood
  /// spans most of a radius of curvature the curvature varies too and the circle overshoots.
  int circle_iterations = 1;
  double circle_clip = 0.6;
  /// curvature_scale: quartic check of the quadratic k (quartic_neighbors 0 = off). At the
  /// noise that needs the curvature-adapted scale the quadratic's k is biased wherever the
  /// curvature varies across the neighbourhood (5k Monge bumps, 0.2 x spacing: k_max -0.27 at
  /// |k| 2-3, the bump tops flattened), while a degree-4 fit on quartic_neighbors samples is
  /// unbiased there but noisier, and biased itself where that neighbourhood wraps around (the
  /// ellipsoid's tips, k 4.2 over radius 0.58). Per principal curvature, the quartic's k along
  /// the stored direction replaces the quadratic's when (1) they differ by more than
  /// quartic_gate x the quartic's predicted sigma (a Hausman-style test: the quadratic is biased)
  /// and (2) a degree-4 fit on half as many samples agrees with it within quartic_consistency x
  /// the predicted sigma of their difference (nested fits: sigma_half^2 - sigma^2), i.e. the
  /// quartic is not biased itself. Measured (5k, 0.2 x spacing + 2 % outliers, gates 2 / 1.5
  /// the best of 1-4 / 1.5-2): see smoothing_neighbors for the figures with both.
  int quartic_neighbors = 400;
  double quartic_gate = 2.0;
  double quartic_consistency = 1.5;
  /// Where the quartic check replaced k_max (k_min), the share of the refit's r^2 that the
  /// shape-operator smoothing's de-biasing (smoothing_debias) still reads for it (0 = none, the
  /// behaviour before), unless |k| r > quartic_debias_wrap (r the refit's radius, k the quartic's:
  /// the neighbourhood spans a large arc, as across part_scan's fillets, k ~ 25-38, where the r^2
  /// series does not hold). The smoothed value at a point is a regression over ~250 neighbours'
  /// fits, most of them quadratic refits carrying their r^2 / 16 x Laplacian bias whatever the
  /// centre's own fit was, so dropping the correction at the replaced points left that bias in
  /// (they carried 71 % of the noisy Monge's k_max error). Measured (5k, 0.2 x spacing + 2 % box
  /// outliers, k_max / k_min, mean of seeds 7, 1, 2; shares 0 / 0 -> 1 / 0.5, wrap 1.5): Monge
  /// 0.0832 / 0.1188 -> 0.0624 / 0.1068, ellipsoid 0.0442 / 0.0611 -> 0.0433 / 0.0615, sphere
  /// 0.0317 / 0.0384 -> 0.0317 / 0.0384, torus 0.0345 / 0.0666 -> 0.0347 / 0.0666. k_max share: 1 the best of 0.75,
  /// 1, 1.5 (Monge k_max 0.0644, 0.0624, 0.0663); k_min: 0.5 the best of 0, 0.25, 0.5, 1 (Monge
  /// k_min 0.1188, 0.1113, 0.1068, 0.1065; ellipsoid 0.0611, 0.0612, 0.0615, 0.0626). Without the
  /// wrap limit the README demo (data/part_scan.ply) went from 17 lines to 18; with 1.5 (or 2) it
  /// gives 16 (ridges within 0.02: P 1.000 / R 0.986 -> 0.999 / 0.971), 1 cost the ellipsoid's
  /// k_max 0.0011. Only on smoothed clouds (noise ratio above smoothing_noise_threshold): clean
  /// and low-noise clouds keep their bits.
  double quartic_debias_max = 1.0;
  double quartic_debias_min = 0.5;
  double quartic_debias_wrap = 1.5;
  /// On smoothed clouds (noise ratio above smoothing_noise_threshold; quartic_blend_variance 0 =
  /// off), k_min is blended with the quartic check's by an estimated-MSE weight instead of
  /// replaced. The default since refit_outlier_cut and quartic_blend_gate 2. Before them, with the
  /// wide ring for k_min (smoothing_wide_neighbors) and the post-pass's shape slope
  /// (ExtremalityParams::shape_neighbors), it cost the 20k noisy ellipsoid + 2 % outliers' crest
  /// lines P 0.972 -> 0.869 (3 -> 6 lines): every spurious line ran between box outliers, which
  /// any change of the fields reshuffles (refit_outlier_cut removes them: 1.000 with or without the
  /// blend). Measured (5k, 0.2 x spacing + 2 % box, mean of seeds 7, 1, 2; seed 7 in brackets;
  /// off -> gate 1 -> gate 2, the default), k_max / k_min: Monge 0.0622 / 0.1067 (0.0567 / 0.1107)
  /// -> 0.0615 / 0.0988 (0.0563 / 0.1042) -> 0.0617 / 0.1008 (0.0564 / 0.1054), |e_max| 0.422
  /// (0.408) -> 0.417 (0.398) -> 0.418 (0.399); ellipsoid 0.0433 / 0.0534 -> 0.0434 / 0.0545 ->
  /// 0.0433 / 0.0534; sphere 0.0309 / 0.0322 -> 0.0309 / 0.0319 (gate 2); torus 0.0347 / 0.0631
  /// -> 0.0347 / 0.0630 (gate 2). Gate 1.5: Monge k_min 0.0992, ellipsoid 0.0542. README demo
  /// (data/part_scan.ply, with refit_outlier_cut): 13 lines -> 17 (gate 1) / 16 (gate 2), ridges
  /// within 0.02 P / R 1.000 / 0.964 -> 1.000 / 0.981 / 1.000 / 0.973, valleys 1.000 / 0.981 ->
  /// 1.000 / 0.979 / 0.998 / 0.979 (more pieces of the same edges, none off them). Dropped:
  /// keeping the refit's sigma_k_min at blended points (Monge k_min 0.0958 / 0.0978 at gate 1 / 2,
  /// ellipsoid 0.0553 / 0.0540); quartic_blend_residual 1.1 / 1.05 at gate 2 (Monge k_min 0.1022
  /// / 0.1044, ellipsoid 0.0529 / 0.0526; part_scan 15 / 17 lines). The weight: l = b2 / (b2 +
  /// quartic_blend_variance x vn + b4), vn = max(sigma_4^2 - sigma_2^2, sigma_4^2 / 4) the nested
  /// fits' difference variance, b2 = (k_4 - k_2)^2 - vn the quadratic's squared bias, b4 the
  /// quartic's own from its half-sample fit (16 / 9 x its excess squared difference); its
  /// sigma_k_min as nested fits', sqrt(s2^2 + l^2 (s4^2 - s2^2)) (the linear (1 - l) s2 + l s4
  /// read Monge k_min 0.1003, ellipsoid 0.0621; the refit's s2 kept 0.0958 / 0.0631); the
  /// smoothing's de-biasing reads 1 - l x (1 - quartic_debias_min) of the refit's r^2 there.
  /// Only where k_max - k_min > quartic_blend_anisotropy x hypot(sigma_k_max, sigma_k_min) and
  /// (k_4 - k_2)^2 > quartic_blend_gate^2 x vn (1 before: a difference of one sigma passes 32 %
  /// of unbiased points, and blending their noise cost the ellipsoid k_min 0.0534 -> 0.0545), and
  /// where the quartic's residual spread (scale x radius) is at most
  /// quartic_blend_residual x the refit's (it wraps, as on the ellipsoid's tips); elsewhere the
  /// replacement test above (quartic_gate, quartic_consistency); and only where the refit's
  /// neighbourhood spans a small arc, max(|k_max|, |k_min|) r <= quartic_blend_wrap (r the k_min
  /// refit's radius; without it the README demo data/part_scan.ply went from 16 lines to 20, with it 15).
  /// quartic_blend_variance 0 = off (replacement only).
  /// Measured (gate 1) before the wide ring and the shape slope (5k, 0.2 x spacing + 2 % box outliers, k_max / k_min, mean of seeds 7, 1, 2;
  /// replacement -> blend): Monge 0.0624 / 0.1068 -> 0.0617 / 0.0988 (seed 7 0.0568 / 0.1108 ->
  /// 0.0564 / 0.1042), ellipsoid 0.0433 / 0.0615 -> 0.0434 / 0.0622, sphere 0.0317 / 0.0384 ->
  /// 0.0317 / 0.0380, torus 0.0347 / 0.0666 -> 0.0347 / 0.0666. Dropped: the blend at every
  /// point (inverse-MSE weights, no gates) Monge 0.0623 / 0.0997 but ellipsoid k_min 0.0626,
  /// sphere k_max 0.0339 (blending a noisier k_min near umbilics widens the smoothed tensors);
  /// anisotropy gate 4: ellipsoid 0.0631; variance factor 1 / 4: Monge k_min 0.0995 / 0.1019,
  /// ellipsoid 0.0629 / 0.0619 (2 chosen: 0.0623 before the wrap gate); keeping the refit's
  /// sigma_k_min at blended points: Monge k_min 0.0958 but ellipsoid 0.0631; wrap gate 0.5 /
  /// 1: part_scan 13 / 18 lines, Monge k_min 0.1014 / 0.1003.
  double quartic_blend_variance = 2.0;
  double quartic_blend_gate = 2.0;
  double quartic_blend_anisotropy = 2.0;
  double quartic_blend_residual = 1.3;
  double quartic_blend_wrap = 0.75;
  /// On smoothed clouds (noise ratio above smoothing_noise_threshold; 0 = off): a point whose
  /// own sample lies more than refit_outlier_cut robust residual scales off its curvature refit
  /// (|c_0| > cut x scale: its robust fit rejects it, Tukey's weight is 0 past 4.685) is
  /// invalidated (EstimateQuality::Outlier) after the smoothing, which still reads its fit. Its fit is that of
  /// the surface beside it, but crest lines are drawn through the point itself, and box outliers
  /// link into lines in the air.
  double refit_outlier_cut = 6.0;
  /// curvature_scale: bias correction of the refits' k (0 = off), on clouds whose noise ratio
  /// (that of noisy_scale Auto, ~ sigma / spacing) is at most bias_noise_threshold, where the
  /// refits' k errors are mostly bias (the complement of the smoothing below). The quadratic
  /// refits read k + bias where the curvature varies across their neighbourhood (the Monge
  /// bumps' tops flattened). A quartic is fitted on the samples within bias_kappa_radius /
  /// kappa_major of p (kappa_major of the pilot fit; at most the samples loaded), the refits
  /// (same samples, osculating-circle correction, plain least squares) are rerun on its
  /// noise-free heights at the same sample positions, and their error against the quartic's own
  /// k is subtracted. Its noise enters through the quartic's cubic and quartic terms only,
  /// scaled by the refit's smaller radius; its predicted variance (first order in those terms,
  /// times bias_sigma_factor^2: the first-order figure reads about half the measured added
  /// variance, noisy cylinder and sphere) is added to sigma_k, so the crest significance test
  /// does not take it for signal. A component whose refit has more than 1 / bias_min_ratio of
  /// the quartic's samples keeps its value (the correction would be mostly the quartic's noise).
  /// The radius limit keeps the quartic where it follows the surface: on the 4 x K1 nearest it
  /// over-corrected the noisy ellipsoid (mean k_max error +0.06 -> -0.11 where k_max is 1-1.5).
  /// Measured, 5k, quartic check on (tests/test_jet_scale), k_max / k_min without -> with:
  /// noise 0.01 x spacing: ellipsoid 0.036 / 0.032 -> 0.035 / 0.032, Monge 0.048 / 0.058 ->
  /// 0.027 / 0.032; 0.03: ellipsoid 0.039 / 0.041 -> 0.040 / 0.042, Monge 0.049 / 0.057 -> 0.039 /
  /// 0.043; 0.05: ellipsoid 0.041 / 0.053 -> 0.041 / 0.054, Monge 0.053 / 0.065 -> 0.044 / 0.055.
  /// Not at 0.2 x spacing + 2 % outliers (issue 3's noisy bar), where the errors are mostly
  /// variance: ellipsoid 0.0615 / 0.0852 -> 0.063 / 0.085, Monge 0.093 / 0.140 -> 0.085 / 0.132,
  /// but sphere 0.054 / 0.057 -> 0.063 / 0.063 (unbiased refits: the correction is noise there),
  /// noisy ellipsoid |e_min| (e from the gradient of k) 0.393 -> 0.401 (over the 0.4 bar), and
  /// the 20k crest lines lost (tests/test_crest_lines_accuracy, noisy ellipsoid P / R 0.937 /
  /// 0.947 -> 0.918 / 0.933, Monge 0.890 / 0.791 -> 0.874 / 0.758). Cost at 0.01 x spacing
  /// (5k, 1 thread, whole computeCurvature): 1.0-1.4x (a quartic fit per point); none above the
  /// threshold.
  double bias_kappa_radius = 0.5;
  double bias_min_ratio = 2.0;
  double bias_sigma_factor = 1.7;
  double bias_noise_threshold = 0.05;
  /// curvature_scale: after the refits each point's shape operator is replaced by a local
  /// regression (smoothing_order) of those of itself and its smoothing_neighbors nearest
  /// (0 = off; graph rows, or the graph's rings beyond its degree), each rotated into the
  /// point's tangent plane by the minimal rotation between the normals (neighbours whose normal
  /// is more than 60 degrees off, or invalid, left out), weights exp(-2 d^2 / d_M^2) (d_M the
  /// distance of the farthest one) / (sigma_k_max^2 + sigma_k_min^2), the fits' own noise. The
  /// refits' k errors at this noise are mostly variance (the spread matches the predicted
  /// sigma_k), correlated over ~3-6 spacings (neighbouring fits share most samples: 5k noisy
  /// ellipsoid, error autocorrelation 0.9 at 1 spacing, 0.5 at 3, ~0 beyond 6), so only a ring
  /// wider than that averages it out, and over such a ring the weighted mean is biased where k
  /// varies (the ellipsoid's k_max, the Monge bumps); a quadratic regression of the tensor
  /// field over the same ring is not, to second order. Measured, 5k, 0.2 x spacing + 2 %
  /// outliers, k_max / k_min relative L2 (tests/test_jet_accuracy; seed 7):
  /// | smoothing                    | ellipsoid     | Monge         | sphere        | torus         |
  /// | none (quartic check only)    | 0.078 / 0.106 | 0.095 / 0.146 | 0.073 / 0.072 | 0.088 / 0.106 |
  /// | mean over 16 (the old default)| 0.062 / 0.085 | 0.093 / 0.140 | 0.054 / 0.057 | 0.052 / 0.091 |
  /// | mean over 64 / 128           | 0.066 / 0.071, 0.114 / 0.072 | 0.138 / 0.164, 0.210 / 0.218 | | |
  /// | quadratic over 160           | 0.052 / 0.076 | 0.081 / 0.129 | 0.043 / 0.048 | 0.036 / 0.065 |
  /// | quadratic over 200           | 0.050 / 0.072 | 0.087 / 0.131 | 0.037 / 0.044 | 0.032 / 0.062 |
  /// | quadratic over 250           | 0.052 / 0.069 | 0.098 / 0.136 | 0.032 / 0.039 | 0.030 / 0.059 |
  /// | quadratic 250 + debias 1, gate 10 (opt-in)  | 0.043 / 0.067 | 0.078 / 0.121 | 0.033 / 0.040 | 0.032 / 0.064 |
  /// A cubic regression (over 100-400) was no better than the quadratic (ellipsoid 0.063 /
  /// 0.059 at 400, Monge 0.076 / 0.128 at 128). Smaller refits under the wider regression
  /// (scale_neighbors 100 / 60) lost: ellipsoid k_min 0.082 / 0.173 at 250.
  /// sigma_k_max / sigma_k_min stay those of the fits (an upper bound of the smoothed field's
  /// noise: the gain is not modelled; the 5k noisy sphere's spread reads ~0.55 of it).
  /// Only on clouds noisier than smoothing_noise_threshold (the cloud noise ratio of
  /// noisy_scale Auto, ~ sigma / spacing; 0.2 x spacing reads 0.17): at low noise the refits' k
  /// errors are bias, which the (16-neighbour mean) smoothing spread (Monge, 0.01 / 0.03 x
  /// spacing: 0.048 / 0.059 -> 0.069 / 0.080 and 0.049 / 0.057 -> 0.084 / 0.098 with it), while
  /// the quartic check alone helps there too (0.059 / 0.068 -> 0.048 / 0.059, 0.071 / 0.087 ->
  /// 0.049 / 0.057; ellipsoid 0.037 / 0.038 -> 0.036 / 0.030, 0.044 / 0.049 -> 0.040 / 0.039).
  /// 0.05: the threshold of the extremality post-pass (CurvatureParams::extremality_mode).
  /// The default since the ring selection (smoothing_shrink_sigmas below): the quadratic over
  /// 250 with debias 1, gate 10 and sigma floor 0.5 (the opt-in of before; the mean over 16 is
  /// smoothing_neighbors 16, smoothing_order 0, smoothing_debias 0, smoothing_sigma_floor 0).
  /// Without the ring selection the README demo (data/part_scan.ply, a CAD-like scan) went from
  /// 19 lines (15 / 4) to 43 (34 / 9): a ring of 250 reaches across its fillets and sharp edges
  /// and breaks their lines into pieces (precision held: the pieces lie on the edges). With it:
  /// 17 lines; see smoothing_shrink_sigmas for the figures.
  int smoothing_neighbors = 250;
  double smoothing_noise_threshold = 0.05;
  /// Order of the smoothing's local regression in the tangent coordinates: 0 the weighted mean
  /// (the default before the ring selection; see above), 1 linear, 2 quadratic (the default), 3
  /// cubic (see smoothing_wide_neighbors). Falls back to a lower order where
  /// the ring cannot support it (a one-sided ring at a border, few valid neighbours).
  int smoothing_order = 2;
  /// In the smoothing's weights no fit's sigma counts as less than smoothing_sigma_floor x the
  /// median over the ring (0 = off; 0.5, the default, with the quadratic over 250, which needs
  /// it; the mean over 16 did without, it has smoothing_outlier_cut): a fit that matched a burst of spikes exactly reads
  /// sigma ~ 1e-13 and took over every ring it was in (5k Monge, seed 2, 5 % bursts of 8, over
  /// 250: k_pair 1.06 without the floor, 0.110 with it; 0.097 without the outliers). The issue-3
  /// table moves by < 0.2 %.
  double smoothing_sigma_floor = 0.5;
  /// De-biasing of the quadratic smoothing (0 = off; 1 = the theory's factor): a quadratic
  /// height fit over a disc of radius r reads the shape operator plus r^2 / 16 times its
  /// (component-wise) Laplacian (the quartic terms of the height projected on the quadratic
  /// ones; the osculating-circle correction already removed the sphere's part), so the smoothed
  /// tensor loses smoothing_debias x r^2 / 16 x the Laplacian of the regression's quadratic
  /// terms, r the radius of the refit each of k_max / k_min came from (where the quartic check
  /// replaced it, r^2 counts quartic_debias_max / _min times, 0 past quartic_debias_wrap). Each
  /// component of the Laplacian is shrunk by L^2 / (L^2 + gate^2 var), var its variance as the
  /// regression's weights model it (the fits' errors are correlated, so the gate absorbs a
  /// factor): the sphere's Laplacian is noise. Measured (same cases as above,
  /// quadratic over 200): debias 1 without gate ellipsoid 0.051 / 0.082, Monge 0.071 / 0.118,
  /// sphere 0.052 / 0.060, torus 0.042 / 0.083; gate 2 / 5 / 10: ellipsoid 0.051 / 0.077, 0.050
  /// / 0.073, 0.049 / 0.072, Monge 0.071 / 0.118, 0.071 / 0.118, 0.072 / 0.120, sphere 0.046 /
  /// 0.054, 0.041 / 0.048, 0.039 / 0.045, torus 0.041 / 0.080, 0.037 / 0.073, 0.034 / 0.065;
  /// debias 1.5 lost on the ellipsoid (gate 10: 0.055 / 0.072). Seeds 1 / 2 (ellipsoid, Monge),
  /// quadratic over 200 -> + debias 1 gate 10: 0.051 / 0.070 -> 0.051 / 0.071, 0.095 / 0.133 ->
  /// 0.087 / 0.118; 0.057 / 0.055 -> 0.050 / 0.056, 0.083 / 0.119 -> 0.074 / 0.111; over 250:
  /// 0.043 / 0.065, 0.092 / 0.120; 0.047 / 0.051, 0.079 / 0.116.
  double smoothing_debias = 1.0;
  double smoothing_debias_gate = 10.0;
  /// The smoothing leaves out neighbours whose k_max or k_min is more than smoothing_outlier_cut
  /// x 1.4826 MAD from the median over the smoothed neighbourhood (0 = off): the weights trust
  /// each fit's own sigma, and a fit that latched onto a burst of spikes can be wild with a
  /// small sigma (tests/test_jet_robustness).
  double smoothing_outlier_cut = 12.0;
  /// Lepski-style ring selection of the quadratic smoothing (smoothing_order > 0; 0 = off): the
  /// mean over the nearest smoothing_shrink_min (order 0, the old default smoothing) is the
  /// reference; the regression over the full ring is kept where its centre tensor agrees with
  /// it within smoothing_shrink_sigmas x the ring's rms fit sigma (spatially weighted), else
  /// the nearest half is tried (250, 125, 62, 31), and the reference is kept when none agrees.
  /// It reads neither normals nor k thresholds: where the ring reaches across a sharp edge or a
  /// fillet the tensor field is not quadratic over it and the regression's centre value moves
  /// off the local mean (a face point pulled up by the edge, an edge's peak flattened); where
  /// the surface is smooth the two agree within their noise. Measured with the quadratic opt-in
  /// over 250 (5k, 0.2 x spacing + 2 % outliers, k_max / k_min; part_scan lines, demo test P / R
  /// within 0.02, ridges / valleys):
  /// | shrink test                      | ellipsoid     | Monge         | sphere        | torus         | part_scan |
  /// | off (quadratic opt-in)           | 0.042 / 0.067 | 0.078 / 0.121 | 0.033 / 0.040 | 0.033 / 0.065 | 43 (34 / 9): P 0.992 / 0.997, R 0.947 / 0.923 |
  /// | 5 sigmas                         | 0.042 / 0.067 | 0.078 / 0.121 | same          | same          | 24 (19 / 5) |
  /// | 3                                | 0.043 / 0.067 | 0.077 / 0.121 | same          | same          | 20 (15 / 5) |
  /// | 2.5 (the default)                | 0.043 / 0.067 | 0.077 / 0.122 | same          | same          | 18 (15 / 3): P 0.998 / 1.000, R 0.977 / 0.985 |
  /// | 2                                | 0.044 / 0.067 | 0.077 / 0.123 | same          | 0.033 / 0.065 | 19 (15 / 4) |
  /// (the default mean over 16: 19 lines, 15 / 4, P 0.999 / 0.998, R 0.945 / 0.983.) The rows
  /// above use smoothing_shrink_min 16; there the 20k noisy ellipsoid + 2 % outliers
  /// (tests/test_crest_lines_accuracy) lost precision, P / R 0.855 / 0.989, 7 lines (without the
  /// selection 0.832 / 0.989; the mean over 16: 0.962 / 0.965): the reference over 16 is noisy.
  /// smoothing_shrink_min 24 (the default) / 32: P 0.973 / 0.989, 2 lines, both; table within
  /// 0.0005 of the opt-in (ellipsoid 0.0424 / 0.0666, Monge 0.0776 / 0.1215, sphere and torus
  /// the same); part_scan 17 (13 / 4, length 20.56: P 1.000 / 0.996, R 0.986 / 0.985) / 24
  /// lines. At 32 with 2 sigmas: part_scan 17 but the ellipsoid + outliers P 0.839 (this
  /// precision is sensitive: read it as a margin of one setting). The other 20k crest lines,
  /// mean over 16 -> the default: noisy ellipsoid P / R 0.956 / 0.966 -> 1.000 / 0.994, Monge
  /// 0.920 / 0.817 -> 0.985 / 0.849, + 2 % outliers 0.881 / 0.849 -> 0.981 / 0.877. Cost: 20k
  /// noisy ellipsoid, crest curvature, 1 thread, CPU 5.2 -> 6.3 s (two runs each, load ~12).
  /// Dropped: a
  /// per-row test (shrink while more than a fraction f of the ring's rows, spatially weighted,
  /// lie more than c of their own sigma off the regression): f 0.1, c 3: ellipsoid 0.059 /
  /// 0.073, Monge 0.071 / 0.118, part_scan 18; f 0.2 c 3: 0.053 / 0.070, 27 lines; f 0.1 c 4:
  /// 0.053 / 0.069, 23; f 0.2 c 4: 0.045 / 0.067, 28 (the ellipsoid's tips fail it). Removed
  /// opt-ins this selection superseded: a feature-aware ring (breadth-first, cut at normals
  /// turned > 0.4 rad, Tukey weights at 4 x the fits' sigma: part_scan 16 lines, but ellipsoid
  /// 0.057 / 0.075, torus 0.055 / 0.070) and Tukey reweightings of the regression (2: the table
  /// within 0.002, 5 % spike bursts Monge k_pair 0.110 -> 0.105).
  double smoothing_shrink_sigmas = 2.5;
  int smoothing_shrink_min = 24;
  /// Wide ring for the smoothed s_vv (0 = off; with the ring selection only): after the
  /// reference, a regression of order smoothing_wide_order over the nearest
  /// smoothing_wide_neighbors (cubic: over a ring that wide the field is no longer quadratic;
  /// the torus' 600-ring reaches around the tube) is put to the ring selection's test. Where it
  /// passes, the selected level's s_vv (v = t_min of the point's own fit: s_vv ~ k_min) moves
  /// toward the wide ring's by d t / (t + d^2), d their difference and t smoothing_wide_sigmas^2
  /// x the selected level's variance of its centre value (sandwich, fits independent with
  /// variance s^2 / 2: it under-reads the true variance ~3-4x, so 3 means about one true
  /// sigma). Where the wide ring fails and the top level (smoothing_neighbors) passes, the field
  /// varies over the wide ring: s_vv moves smoothing_wide_step (0 = off) of the way to the next
  /// level's (125), a half step by default. The ellipsoid's k_min
  /// error is variance on its flat sides, where both rings read the same; the Monge's is bias,
  /// which the step trims. Measured (5k, 0.2 x spacing + 2 % box outliers, k_max / k_min, mean
  /// of seeds 7, 1, 2; seed 7 in brackets), off -> 600, order 3, 3 sigmas, half step (the
  /// default): ellipsoid 0.0442 / 0.0611 (0.0424 / 0.0666) -> 0.0442 / 0.0528 (0.0424 / 0.0562),
  /// Monge 0.0832 / 0.1188 (0.0776 / 0.1215) -> 0.0822 / 0.1181 (0.0768 / 0.1204), sphere 0.0317
  /// / 0.0384 -> 0.0308 / 0.0322, torus 0.0345 / 0.0666 (0.0330 / 0.0645) -> 0.0345 / 0.0631
  /// (0.0330 / 0.0648); |e_max| / |e_min| (seed 7) ellipsoid 0.240 / 0.295 -> 0.240 / 0.275,
  /// Monge 0.470 / 0.299 -> 0.476 / 0.296; 20k (seed 7) ellipsoid k_min 0.0687 -> 0.0554, Monge
  /// 0.0829 -> 0.0756. The full step: Monge 0.0811 / 0.1169, the rest the same, but the 20k
  /// noisy ellipsoid + 2 % outliers kept 5 lines, P 0.899 (tests/test_crest_lines_accuracy; 2
  /// lines, P 0.973, with the half step and without the wide ring); no step: Monge 0.0832 /
  /// 0.1205 (worse than off). Others (full step): 500, 2 sigmas: ellipsoid k_min 0.0561, Monge
  /// 0.0813 / 0.1174, torus 0.0632; 500, 3: 0.0543, 0.1184, 0.0627; 600, 4: 0.0513, 0.1181,
  /// 0.0632; 800, 3: 0.0509, 0.1150, but torus 0.0649 (seed 7 0.0676); the step below lower
  /// levels too: the same table, part_scan 19 lines; order 2 for the wide ring (offline, 500):
  /// torus k_min 0.0685. README demo (data/part_scan.ply): 17 lines (13 / 4) -> 16 (13 / 3),
  /// within 0.02 ridges P / R 1.000 / 0.986 -> 1.000 / 0.978, valleys 0.996 / 0.985 -> 1.000 /
  /// 0.987. Cost: 20k noisy ellipsoid / Monge, 1 thread, computeCurvature CPU 6.11 / 6.19 ->
  /// 7.96 / 8.02 s (loaded machine; the 600-ring's gather, median cut and cubic sums). Dropped: a
  /// cubic as the smoothing itself (smoothing_order 3 over 400 / 500: ellipsoid 0.0705 / 0.0595,
  /// 0.0651 / 0.0581, Monge 0.093 / 0.144, 0.100 / 0.159), the quadratic over 400 (ellipsoid
  /// 0.0556 / 0.0535, Monge 0.110 / 0.140), per-component Lepski / estimated-MSE choice among
  /// 500 ... 31 (sandwich variance x 6-48, bias from adjacent levels, also averaged over 30-300
  /// neighbours: Monge k_max 0.073-0.076 but ellipsoid k_max 0.051-0.064), per-component
  /// inverse-variance weights (Monge 0.092 / 0.126), the weights' sigma exponent 0.5 / 1.5
  /// (ellipsoid k_max 0.049, torus k_min 0.076). A per-point, per-component oracle over the
  /// levels 500 ... 31 (quadratic and cubic) reads ellipsoid 0.023 / 0.032, Monge 0.045 / 0.072:
  /// the room is in the choice, which the fits' noise hides.
  int smoothing_wide_neighbors = 600;
  int smoothing_wide_order = 3;
  double smoothing_wide_sigmas = 3.0;
  double smoothing_wide_step = 0.5;
  /// Where the wide ring passes, s_uu and s_uv are pulled toward its values as s_vv is (the
  /// same t; false = s_vv only, the default before). Measured (5k, 0.2 x spacing + 2 % box
  /// outliers, k_max / k_min, mean of seeds 7, 1, 2; seed 7 in brackets), s_vv only -> all three:
  /// ellipsoid 0.0433 / 0.0534 (0.0411 / 0.0561) -> 0.0442 / 0.0533 (0.0415 / 0.0559), Monge
  /// 0.0622 / 0.1067 (0.0567 / 0.1107) -> 0.0599 / 0.1067 (0.0547 / 0.1108), sphere 0.0309 /
  /// 0.0322 -> 0.0236 / 0.0303, torus 0.0347 / 0.0631 -> 0.0324 / 0.0632. s_uu's own sigmas
  /// (s_uv and s_vv at 3) 1 / 2 / 4: ellipsoid k_max 0.0434 / 0.0437 / 0.0448, Monge 0.0617 /
  /// 0.0607 / 0.0593, sphere 0.0284 / 0.0259 / 0.0216, torus 0.0340 / 0.0331 / 0.0319.
  /// |e_max| (3 seeds) Monge 0.422 -> 0.412, torus (rms x R^2 basis) 0.371 -> 0.345. 20k crest
  /// lines (tests/test_crest_lines_accuracy) P / R: noisy ellipsoid 1.000 / 1.000 -> 1.000 /
  /// 0.994, + 2 % outliers 0.972 / 0.985 -> 0.973 / 0.985, noisy Monge 0.984 / 0.844 -> 0.973 /
  /// 0.834, + 2 % outliers 0.962 / 0.880 -> 0.952 / 0.867; README demo 14 lines, unchanged.
  /// Cost: none measurable (the same t, two more shrinks).
  bool smoothing_wide_all_components = true;
  /// Fits whose scaled Vandermonde matrix has a larger condition number are IllConditioned.
  double max_condition = 1e7;

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

const char* toString(JetParams::NoisyScale s);
/// "noise" | "curvature" | "auto"; throws std::invalid_argument otherwise.
JetParams::NoisyScale noisyScaleFromString(const char* name);

/// One point's fit.
struct JetFit {
  // Every float starts NaN: a failed fit never reads as a silent zero.
  Eigen::Vector3f origin = nan3();  ///< projection of p onto the fitted surface (where k, e are taken)
  Eigen::Vector3f normal = nan3();  ///< refined unit normal, on the side of the normal guess
  Eigen::Vector3f t_max = nan3(), t_min = nan3();  ///< unit principal directions, t_max x t_min = normal
  float k_max = nanf(), k_min = nanf();  ///< principal curvatures, k_max >= k_min
  float e_max = nanf(), e_min = nanf();  ///< dk_max/ds along t_max, dk_min/ds along t_min
  float b1 = nanf(), b2 = nanf();  ///< dk_max/ds along t_min, dk_min/ds along t_max (mixed cubic terms)
  float residual = nanf();         ///< robust residual scale (length units, 1.4826 x MAD)
  /// Predicted standard deviation of k_max / k_min (1/length): residual^2 (A^T W A)^-1 of the
  /// final fit carried to the curvature along t_max / t_min (CurvatureField::sigma_k_max says
  /// what it does and does not include).
  float sigma_k_max = nanf(), sigma_k_min = nanf();
  int samples = 0;               ///< samples in the final fit (neighbours kept + p)
  int inliers = 0;               ///< samples with IRLS weight >= 0.5
  int degree = 0;                ///< degree actually fitted
  float condition = nanf();      ///< condition number of the scaled Vandermonde matrix
  float radius = nanf();         ///< neighbourhood radius used (farthest sample from p)
  EstimateQuality quality = EstimateQuality::FitFailed;
  bool ok() const { return quality == EstimateQuality::Ok; }
  static float nanf() { return std::numeric_limits<float>::quiet_NaN(); }
  static Eigen::Vector3f nan3() { return Eigen::Vector3f::Constant(nanf()); }
};

/// Fits one point. `neighbors` (3 x N, p excluded or included: exact copies of p are skipped)
/// are sorted by increasing distance if adaptive scale is wanted; `normal_guess` orients the
/// result (if it is not finite a PCA normal is used, sign arbitrary). `neighbor_normals`
/// (3 x N, optional) feeds the adjacent-normal filter. No adaptive scale here: the fit uses all
/// given neighbours (see estimateJetCurvature for the per-point scale selection).
JetFit fitJet(const Eigen::Vector3f& p, const Eigen::Ref<const Eigen::Matrix3Xf>& neighbors,
              const Eigen::Vector3f& normal_guess, const JetParams& params = {},
              const Eigen::Matrix3Xf* neighbor_normals = nullptr);

/// Per-point jets over a cloud. Neighbourhoods come from `graph` (with adaptive_scale, grown
/// through its rings up to params.max_neighbors points); `normal_guess` (3 x N, NaN allowed)
/// orients and seeds each fit. Parallel over points; the result does not depend on `threads`
/// (<= 0: OpenMP default). Column i of the result belongs to point i.
/// `jet_graph` (optional, same points): a kNN graph with at least params.jet_neighbors
/// neighbours per point; the first jets then take its rows as they are instead of searching the
/// rings of `graph` (exact kNN either way, up to ring-search misses; computeCurvature builds one
/// kNN graph this wide and cuts `graph` from it, which is cheaper than the ring search).
/// `only` (optional, labels of `points`): estimate these points only, each with the numbers the
/// whole cloud gives it (the first jets of their graph neighbours are fitted too, for the
/// refits' local noise median); every other column is NaN with quality FitFailed. The cloud's
/// noise switch (NoisyScale::Auto) then reads the first jets of these points and their
/// neighbours instead of the whole cloud's.
CurvatureField estimateJetCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normal_guess, const JetParams& params = {},
                                    int threads = 0, const ProgressCallback& progress = {},
                                    const NeighborGraph* jet_graph = nullptr, const std::vector<int>* only = nullptr);

}  // namespace crest
