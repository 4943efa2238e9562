// Extremality coefficients from the gradient of the fitted curvature field: a post-pass over
// any estimator's output that re-estimates e_max = d k_max / ds along t_max and
// e_min = d k_min / ds along t_min as first derivatives of the per-point k over a ring wider
// than the estimator's neighbourhood, instead of the estimator's own third-order coefficient.
//
// Why: a jet's cubic coefficients are far noisier than its curvature (their error grows like
// (noise / spacing)^2 and falls only like 1 / K^2 with the sample count; research notes §2.6),
// while k from the same jets is an order of magnitude better. Differentiating the k field once
// more over a wider ring trades that for the (smaller, spatially correlated) noise of k
// (research notes §2.6: "a second-stage fit of e from k over a larger stencil").
//
// Per point p (frame t_max, t_min, n of p):
//  1. The ring: the samples within radius = radius_factor x the local spacing of p, gathered
//     through the graph (breadth-first through points inside the radius, so a thin sheet's
//     other side is not reached), whose normals are not obtuse to p's.
//  2. Weighted least squares of k_max(u, v) and k_min(u, v) of the ring, (u, v) = tangent
//     coordinates along (t_max, t_min), by a polynomial of degree 1 or 2; weight = Gaussian
//     spatial kernel x 1 / sigma_k^2 (the fit's predicted variance of each neighbour's k,
//     CurvatureField::sigma_k_max / sigma_k_min, floored), then a few IRLS steps with Tukey's
//     biweight on the k residuals (an outlier's k is anything).
//  3. e_max = d k_max / du at p, e_min = d k_min / dv at p: the sign follows p's stored t.
//  4. (ExtremalityParams::shape_neighbors) e_max moved towards the slope of a cubic regression of
//     the shape-operator field over the ring's nearest samples where the two differ, and the
//     ring's e_max stands out, beyond that slope's noise (the plane's bias on steep flanks).
// k_max of a neighbour is its larger principal curvature whatever the orientation of its t, so
// no alignment of directions is needed; the field is smooth away from umbilics. Near-umbilic
// points (k_max - k_min below umbilic_ratio (|k_max| + |k_min|) or below umbilic_sigmas x its
// predicted noise), points with too few ring samples and failed solves keep their input e
// and say so in ExtremalityResult::source: never a silent zero.
//
// \note Conventions (DESIGN.md): outward normals, convex positive, k_max >= k_min,
//       t_max x t_min = normal, e = dk/ds along the stored t (flip t, flip e).
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace crest {

// Measured (lab probe, defaults elsewhere; noise 0.2 x spacing + 2 % outliers, relative L2 of
// |e_max| / |e_min|; "R" = radius_factor): ellipsoid 5k, jet e 0.58 / 0.71, R 8 0.29 / 0.47,
// R 16 0.27 / 0.35, R 24 0.27 / 0.34; Monge bumps 5k, jet 0.78 / 0.29, R 11 0.56 / 0.38,
// R 16 0.59 / 0.47, R 24 0.69 / 0.63; Monge 20k, jet 1.81 / 0.26, R 16 0.68 / 0.24, R 24
// 0.48 / 0.31; ellipsoid 20k, jet 0.36 / 1.06, R 16 0.25 / 0.45, R 24 0.27 / 0.28. With exact
// k and t the same fits read 0.18 / 0.21 (ellipsoid 5k, R 16): the rest is the bias of a plane
// over a ring on which k is not linear. 20k crest lines (tests/test_crest_lines_accuracy),
// noisy Monge P / R: jet e 0.73 / 0.27; R 12 0.63 / 0.28, R 14-18 0.78-0.92 / 0.44-0.64,
// R 20 0.98 / 0.23, R 24 0.85 / 0.16; noisy ellipsoid 0.97 / 0.97 at R 16 (jet e 0.99 / 0.99).
// Per-point rings, measured and dropped (5k |e| ellipsoid / Monge, 20k noisy Monge crest P / R,
// all with the feature cut of normal_limit 0.6): nested rings R, R / sqrt 2, ... with an
// intersection of confidence intervals (Lepski / ICI) bring Monge |e_min| to 0.36-0.40 and
// part_scan to 26-35 lines, but the crest lines fall (4 rings, residual sandwich errors x 5:
// 0.758 / 0.701; 3 rings, errors sigma_k / ring size: 0.835 / 0.659; 2 rings: 0.848 / 0.732;
// bar 0.75 / 0.75) and cost 1.5-3x. A cubic fit of k taken where its slope departs from the
// plane's by more than 4 sigma_k: ellipsoid 0.26 / 0.36, Monge 0.52 / 0.35 (|e_min| bar met,
// |e_max| not), but part_scan 62 lines (the cubic follows the blurred steps at fillets) and
// 2-3x the cost. The Monge |e_max| error is mostly the plane's bias at R 16 (with the exact k
// the same fit reads 0.52 / 0.35; R 8 0.32 / 0.16), but a smaller ring pays in the noise of the
// jets' k (R 8: 0.68 / 0.34), whose errors are smooth over the jets' wide neighbourhoods.
// Bias against noise, split on 5k Monge (jets of ac9a956, umbilic 0 / 0, no IRLS, exact t;
// bias = the fit on the exact k against the exact e, noise = the fit on the jets' k minus the
// fit on the exact k, |e_max| relative L2): plane R 12 bias 0.42, noise 0.32; R 16 0.54 / 0.26;
// R 24 0.74 / 0.39; R 32 0.87 / 0.48. The noise grows with the ring: the jets' k error is not
// noise that averages out but a smooth, systematic one (their own blur), so a better Monge
// |e_max| needs a better k field. Higher-order slopes, measured and dropped (5k |e| ellipsoid /
// Monge; exact k in parentheses): Richardson over R and R / sqrt 2 (2 g(R / sqrt 2) - g(R)):
// Monge R 16 0.71 / 0.29 (0.32 / 0.17; R / 2: 0.83 / 0.28 (0.27 / 0.12)); R 24 0.34 / 0.45,
// 0.62 / 0.33, with umbilic 0 / 0 and one IRLS step 0.33 / 0.43, 0.55 / 0.33 (the ellipsoid's
// rim points fall to NearFeature, 156 -> 374); a cubic fit's slope: Monge R 16 0.66 / 0.25
// (0.22 / 0.08), ellipsoid R 20 0.30 / 0.50, R 24-32 no better; the plane de-biased by the
// cubic part of a fit over 1.5 R / 2 R: Monge 0.68 / 0.27, 0.69 / 0.28 (0.38 / 0.15, 0.44 /
// 0.17) at 3-4x the cost;
// kernel_sigma 0.35: 0.25 / 0.37, 0.57 / 0.35 but 20k noisy Monge crest recall 0.796 -> 0.715.
// Ellipsoid rim (5k: R 16 ~ 0.41 against a rim radius of 0.24, so the ring of a point at
// |z| ~ 0.3 runs over the rim, whose normals pass normal_limit: 156 NearFeature points carry
// 0.16 / 0.21 of the 0.31 / 0.40): measuring the normal cut against the normal p's own quadric
// predicts gives 0.25 / 0.35, and retrying a cut ring at R / sqrt 2 and R / 2 gives 0.245 /
// 0.339 (Richardson R 24 on top: 0.26 / 0.39, Monge 0.55 / 0.33), but both move
// data/part_scan.ply from 18 lines (14 / 4) to 16-21 (fillet-side points take a gradient).
// Measured and dropped on 2026-12-17 (jets of 5e237ed, 5k |e| ellipsoid / Monge, default 0.293 /
// 0.383, 0.587 / 0.397; exact k and t in parentheses, Monge 0.513 / 0.307):
// - Anisotropic kernels per fit, (along t, across) in units of the radius: e_max (0.3, 0.6) and
//   e_min (0.5, 0.25) give 0.287 / 0.378, 0.550 / 0.358, but the noisy sphere's rms |e| 0.072 /
//   0.066 -> 0.111 / 0.083 (max 0.36 -> 0.50); (0.4, 0.6) / (0.5, 0.35): 0.290 / 0.380, 0.567 /
//   0.377, sphere 0.083 / 0.073 (max 0.41). A narrow along-t kernel trades the plane's bias for
//   noise on near-umbilic points; the Monge |e_max| gain is 0.02-0.04 against a bar 0.19 away.
// - A quadratic or cubic in the along-t coordinate (k = a + b x + c x^2 (+ d x^3) + f y): Monge
//   0.595 / 0.393 (quadratic); cubic 0.604 / 0.303 (0.370 / 0.190), with across 0.25 0.628 /
//   0.248 (0.281 / 0.108), R 20-32 no better (0.60-0.70), and the ellipsoid e_min 0.486 with
//   the cubic: the bias goes, the jets' k_max error is differentiated once more.
// - The jets' own e averaged over the ring (Gaussian, 1-3 spacings, aligned by t, Tukey-robust
//   or not) and mixed with the gradient: 5k Monge 0.49-0.51 / 0.32-0.34 at weight 0.5-0.7,
//   ellipsoid e_min past 0.4 from weight 0.5, and at 20k the jets' Monge e_max (1.81 there)
//   turns weight 0.2 into 0.63 -> 0.72-0.76.
// Where the 5k Monge |e_max| error sits: 65 % of the squared error at |e| 2-8 (the bump flanks,
// 328 of 3570 points), 24 % at |e| < 0.5. With exact k the plane at R 8 reads 0.295: the limit
// is the jets' k_max field, whose error is smooth and differentiated here.
// Measured on 2026-12-25 (jets of 5349a40, 5k, 0.2 x spacing + 2 % box outliers, |e_max| /
// |e_min| relative L2, mean of seeds 7, 1, 2; sphere: rms |e|; default 24 + 8 here: Monge 0.538 /
// 0.308, ellipsoid 0.264 / 0.302, sphere 0.053 / 0.047, torus 0.588 / 0.141):
// - What the Monge |e_max| error is made of: exact k, t and normals through this pass 0.391 /
//   0.183; exact k with the jets' t 0.432 / 0.193; the jets' k with exact t 0.511 / 0.300. The
//   jets' k error scaled by 0.5 (sigma_k with it): 0.432, best ring 16 + 5.66 0.413; by 0.25:
//   0.382. The bar 0.4 needs the k error at ~1 / 3 of today's. Per |e| bin (seed 7): the flanks
//   (|e| > 2, 328 points) carry 54 % of the squared error at 0.65 x the exact |e| (with the
//   exact k 0.68 x: the pass's own bias), |e| < 0.5 (2691 points) 28 % at 1.95 x (noise).
//   Single rings, jets' k / exact k: R 4 0.844 / 0.198, 8 0.647 / 0.266, 11.3 0.560 / 0.348,
//   16 0.579 / 0.480, 24 0.698 / 0.659; the flank ratio at R 4 is 0.81 with the jets' k against
//   0.92 with the exact k (the jets' own blur). Choosing per point the ring (4-24) nearest the
//   exact |e| (an oracle) reads 0.318; using R 8 / 0.8 on the exact flank points only, 0.459.
// - Mixes of the rings, all within +-0.02 of the default on Monge and worse elsewhere: the
//   largest significant slope of rings 5.66-11.3 (tau 6): 0.517 / 0.272, torus 0.617; additive
//   Richardson of 8 and 24 at half weight 0.514 / 0.276, ellipsoid 0.271, sphere 0.062; the
//   multiplicative one g_8 (g_8 / g_R)^a, R 11.3-16, a 0.5-1, clamped 1.25-2: 0.521-0.572;
//   a Wiener shrink of the result by the ring's significance (R 11.3-24, c 0.25-2: Monge 0.535-
//   0.575; sphere 0.006-0.046 and torus |e_max| 0.35-0.57, but ellipsoid |e_min| up to 0.47);
//   fine_sigmas 2 / 3 0.545 / 0.533; kernel_sigma 0.35 / 0.7 / uniform with fine 8 or 11.3:
//   0.528-0.565; a fine ring elongated across t (semi-axes 1 x 2 or 0.7 x 1.4 of R_f):
//   0.524-0.566; a Gaussian average of the result over the graph neighbours (t-aligned, 1-4
//   spacings): 0.531-0.541, ellipsoid |e_max| 0.29-0.33; the fine ring grown to 0.3-0.8 / max
//   |k| of p (at most 0.7 R): 0.575-0.605 / 0.33-0.43 (sphere 0.047-0.041).
// - Other data: the jets' normals as the gradient of a cubic potential over the ring (e = 6 c_30):
//   with exact normals R 16 0.256 / 0.223 (the k plane: 0.480), with the jets' normals R 11.3 /
//   16 / 24 0.610 / 0.558 / 0.588, ellipsoid 0.41-0.42; averaged with the k slope (weight
//   0.25-0.75) 0.512-0.556 (torus 0.44-0.52, ellipsoid 0.29-0.38). A cubic or quartic height
//   fit of the raw positions over the ring (IRLS 1-6 steps): Monge 1.7 (R 24) to 40 (R 8),
//   sphere 0.32 to 20.
struct ExtremalityParams {
  /// Ring radius in units of the local sample spacing (mean nearest-neighbour distance over the
  /// point and its graph neighbours): 24 with the fine ring of 8 (fine_radius_factor; alone, 16
  /// was the crest-line optimum above and between the |e| optima of 5k (11-24) and 20k (16-30)
  /// samples).
  double radius_factor = 24.0;
  /// Bending limit: the ring is cut to the ellipse (u |k_max| / bend)^2 + (v |k_min| / bend)^2
  /// <= 1 in the tangent frame, i.e. to where the normal turns by less than ~bend radians
  /// along each principal direction (farther out the tangent coordinates fold over a tight
  /// rim, such as the ellipsoid's); 0 = off. 0.5: ellipsoid 5k |e_max| 0.49 -> 0.27 at R 16
  /// (0.8: 0.40); the Monge bumps do not change.
  double bend_limit = 0.5;
  /// Polynomial degree of k(u, v): 1 (plane; unbiased for quadratic k on a symmetric ring) or 2
  /// (the same error within +-0.03 on the cases above).
  int degree = 1;
  /// Gaussian spatial weight exp(-(d / (kernel_sigma x radius))^2 / 2); 0 = uniform.
  double kernel_sigma = 0.5;
  /// Weight each neighbour's k by 1 / max(sigma_k, sigma_floor x median sigma_k of the ring)^2
  /// (NaN sigma_k, e.g. the tensor and focal estimators: uniform).
  bool sigma_weights = true;
  double sigma_floor = 0.5;
  /// IRLS steps with Tukey's biweight (c = 4.685 MAD scales) on the k residuals; 0 = plain LS.
  /// 1 (measured on the jets of ac9a956 with umbilic 0 / 0, R 16; 5k |e| ellipsoid / Monge,
  /// 20k noisy crest lines P / R Monge, ellipsoid, data/part_scan.ply lines): 3 steps 0.30 /
  /// 0.40, 0.59 / 0.40, 0.880 / 0.796, 0.937 / 0.947, 18 (14 / 4); 1 step 0.29 / 0.39, 0.59 /
  /// 0.40, 0.935 / 0.821, 0.956 / 0.966, 18 (14 / 4), about 0.6-0.7x the pass's time; 0 steps
  /// 0.29 / 0.37, 0.59 / 0.404 (past the issue-3 bar 0.4), 0.971 / 0.839, 0.985 / 0.989, but
  /// part_scan 21 (17 / 4). Jets of 441068b, 1 step: 0.293 / 0.383, 0.587 / 0.397, 0.920 /
  /// 0.817, 0.956 / 0.966, part_scan 15 (12 / 3; 3 steps: 15, 11 / 4).
  int robust_iterations = 1;
  /// Near-umbilic points keep their input e (ExtremalitySource::NearUmbilic): k_max - k_min <=
  /// umbilic_ratio (|k_max| + |k_min|) or <= umbilic_sigmas x hypot(sigma_k_max, sigma_k_min)
  /// (t is then a coin toss). 0 / 0: only exact umbilics (k_max == k_min) keep it. On noisy
  /// clouds the gradient along whatever t the point has is the better guess even there: the
  /// jets' e of the near-umbilic points was the larger error (5k noisy Monge, 0.02 / 1: 204
  /// points, the flat part and the bump tops, carried 0.30 of the |e_max| relative L2 0.64 in
  /// quadrature; 0.02 / 0: 31 points, 0.26 of 0.62; 0 / 0: 0.59; ellipsoid 0.305 / 0.397 ->
  /// 0.299 / 0.399; noisy sphere rms |e| 0.19 -> 0.07, its points all near-umbilic; 20k noisy
  /// crest lines unchanged, data/part_scan.ply 18 lines (14 / 4), length 20.01 -> 20.14; jets of
  /// ac9a956).
  /// Before: 0.05 / 2 ellipsoid 5k |e_min| 0.50, none 0.47.
  double umbilic_ratio = 0.0;
  double umbilic_sigmas = 0.0;
  /// Weight of the input e (the estimator's own) in the result: e = (1 - w) e_gradient +
  /// w e_input where both are finite. 0: a mix of 0.2 lowers the ellipsoid |e| (5k 0.27 / 0.35
  /// -> 0.17 / 0.31) but costs the crest lines (20k noisy Monge recall 0.61 -> 0.39) and, where
  /// the jet e is bad, |e| (20k Monge |e_max| 0.68 -> 0.83). Again with robust_iterations 1 and
  /// umbilic 0 / 0: w_max 0.2 gives 5k ellipsoid |e_max| 0.29 -> 0.15, Monge 0.59 -> 0.55 (0.3:
  /// 0.14, 0.55), w_min 0.2 |e_min| 0.39 -> 0.31 and 0.40 -> 0.37; the 20k crest lines hold
  /// (Monge P / R 0.931 / 0.807, ellipsoid 0.978 / 0.981 with w_max 0.2) but data/part_scan.ply
  /// falls from 18 lines (14 / 4) to 14 (10 / 4; both 0.2: 15, 10 / 5) and the 20k Monge jets'
  /// e_max (1.81) makes any fixed w a per-sample-count bet.
  double input_weight_max = 0.0;
  double input_weight_min = 0.0;
  /// ExtremalityMode::Auto runs the post-pass where the cloud's noise ratio (isNoisyCloud:
  /// ~ noise sigma / spacing) exceeds this. Below, the jets' e is kept: at low noise the
  /// gradient's bias costs more than the jets' noise on narrow features (5k Monge bumps |e_min|:
  /// noise 0.01 x spacing jet 0.14, gradient 0.32; 0.05: 0.22 / 0.35 but |e_max| 0.67 / 0.57;
  /// ellipsoid 0.05: jet 0.36 / 0.48, gradient 0.27 / 0.25; 0.1: 0.45 / 0.60 and 0.26 / 0.29).
  /// The ratio reads 0.056 at noise 0.05 x spacing, 0.10 at 0.1, ~0.17 at 0.2.
  double auto_noise_threshold = 0.05;
  /// Fewer ring samples than this keep the input e (TooFewSamples).
  int min_samples = 12;
  /// At most this many ring samples, the nearest.
  int max_samples = 1500;
  /// Feature cut (radians; 0 = off): ring samples whose normal turns from p's by more than this
  /// are dropped and not walked through. The bending ellipse uses p's own k, which is ~0 on a
  /// flat face next to a fillet or a sharp edge: without this cut the ring runs over the edge
  /// onto the next face, whose samples fold onto the tangent plane (data/part_scan.ply, 60k,
  /// noise 0.15 x spacing: 56 lines, 47 ridges / 9 valleys, length 21.8, many short pieces and
  /// a doubled slot line; with the cut at 0.6: 30 lines, 26 / 4; --extremality off: 22, 18 / 4,
  /// length 20.3). On smooth surfaces the ellipse binds first: 0.4-1.0 leave the 20k noisy
  /// Monge crest lines (P / R 0.884 / 0.788) and the 5k |e| below (+-0.01) unchanged.
  double normal_limit = 0.6;
  /// Points whose ring loses more than this fraction of its size to normal_limit inside the
  /// bending ellipse keep their input e (NearFeature; 0 = off): next to an edge k is far from
  /// linear over the ring (a blurred step), the slope of a one-sided ring is an extrapolation,
  /// and the jets' own e gave the clean part_scan lines. part_scan with normal_limit 0.6:
  /// fraction 0.1 22 lines (18 / 4, length 20.1), 0.2 23 (18 / 5, 19.7), 0.3 31 (26 / 5),
  /// off 30. Smooth surfaces lose a few rim points to it: 5k noisy ellipsoid |e| 0.28 / 0.35
  /// (off) -> 0.32 / 0.39 at 0.2 (0.1: 0.41 / 0.52, past the issue-3 bar 0.4; 0.3: 0.28 / 0.35);
  /// Monge 5k and the 20k crest lines (Monge 0.884 / 0.788, ellipsoid 0.973 / 0.970) do not
  /// move. normal_limit 0.8 or 1.0 with 0.2 keep the ellipsoid at 0.28 / 0.35 but part_scan
  /// at 29-31 lines.
  double feature_fraction = 0.2;
  /// Fine ring (0 = off; default 8, with the ring of 24 and sigmas 4): the slopes are also fitted on the ring's samples within
  /// fine_radius_factor x the local spacing and mixed in by their significance,
  ///   e = (1 - w) g + w g_f,   w = g_f^2 / (g_f^2 + (fine_sigmas x sigma_f / R_f)^2),
  /// g / g_f the ring's / the fine ring's slope, sigma_f the median sigma_k of the fine ring
  /// (the fits' own noise; without sigma_k, or with sigma_weights off, the ring's slope alone),
  /// R_f its radius. Where the ring is cut by a feature (feature_fraction) but its fine part is
  /// not, the fine slope alone. Why: on noisy clouds the |e| error splits into the plane's bias
  /// where k bends over the ring (the Monge bumps' flanks, where |e| is large; k_max also kinks
  /// where it crosses k_min) and the jets' k noise differentiated (the flat parts, the sphere),
  /// and the two want opposite rings: with the exact k the ring of 16 reads 0.513 / 0.307 on the
  /// 5k Monge patch, 8 reads 0.295 / 0.143; with the jets' k a ring of 8 doubles the sphere's
  /// rms |e|. A large ring with a fine one taken where its slope stands out of the noise gets
  /// both. Measured (5k, 0.2 x spacing + 2 % box outliers, seed 7, |e_max| / |e_min| relative
  /// L2; sphere, torus: rms |e|; ring 16 alone -> ring 24 + fine 8, sigmas 4), default jets:
  /// Monge 0.587 / 0.397 -> 0.535 / 0.310, ellipsoid 0.292 / 0.382 -> 0.246 / 0.322, sphere
  /// 0.072 / 0.066 -> 0.053 / 0.047, torus 0.542 / 0.127 -> 0.552 / 0.126; 20k (seed 1)
  /// Monge 0.533 / 0.221 -> 0.428 / 0.215, ellipsoid 0.217 / 0.437 -> 0.217 / 0.342, crest lines
  /// (tests/test_crest_lines_accuracy) noisy Monge P / R 0.920 / 0.817 -> 0.966 / 0.852,
  /// ellipsoid 0.956 / 0.966 -> 0.981 / 0.984; data/part_scan.ply 27 lines (23 / 4, length 19.9)
  /// -> 23 (19 / 4, 19.5). With the opt-in quadratic smoothing of the jets (JetParams::
  /// smoothing_order 2 over 250, smoothing_debias 1, smoothing_sigma_floor 0.5): Monge 0.552 /
  /// 0.383 -> 0.470 / 0.298, ellipsoid 0.297 / 0.372 -> 0.240 / 0.296, sphere 0.061 / 0.057 ->
  /// 0.040 / 0.037, torus 0.368 / 0.111 -> 0.357 / 0.103 (sigmas 3: Monge 0.445 / 0.289; ring 16
  /// + fine 8, sigmas 2: 0.428 / 0.277 but sphere 0.074 and, at 20k, Monge 0.506 -> 0.636).
  /// Fine 8-10 and sigmas 3-4 are within +-0.03 on these; the ring 24 alone is worse than 16
  /// (Monge 0.62).
  /// Measured and dropped (same cases, smoothing on): a fixed threshold on |g_f| instead of
  /// sigma_f (not scale-free; 0.45-0.50 on Monge); the fine slope's sandwich standard error as the
  /// scale (it misses the fits' correlated errors: sphere 0.15); weighting by the fine-minus-ring
  /// difference (a Lepski-style test: 0.45-0.47); the slope of the shape operators carried into
  /// p's frame (s_uu, s_vv: no kink where k_max crosses k_min; with the exact k a cubic of them
  /// over the ring of 16 reads 0.115 / 0.063, with the jets' k 0.58; as the fine ring 0.452 /
  /// 0.267, sphere 0.074); a full cubic of k (rings 16-28: Monge 0.46-0.59); Richardson over two
  /// rings (0.47-0.61). The rest of the Monge |e_max| error is the shrinkage on the flanks (|e|
  /// 2-8: the estimate ~0.77 x the exact), as large with the exact k (ring 16 + fine 8: 0.335).
  /// Cost: the ring of 24 holds ~2.25x the samples of 16; the post-pass took 3.6 -> 6.1 s (1
  /// thread) on 30k noisy Monge samples against 16.3 s for the rest of computeCurvature (2
  /// threads, loaded machine); only noisy clouds run it (extremality_mode Auto). 30k noisy Monge
  /// |e_max| / |e_min|: ring 16 0.785 / 0.226, 24 + 8 0.597 / 0.218 (24 alone 0.447 / 0.262:
  /// at that density the fine ring is too small; at 5k the ring of 24 alone reads 0.62).
  double fine_radius_factor = 8.0;
  double fine_sigmas = 4.0;
  /// Shape-operator slope (0 = off; default 1000): the ring's e_max moved towards the slope of a
  /// cubic regression of the shape-operator field over the ring's nearest shape_neighbors,
  ///   e = e_r + w (e_s - e_r),  w = d^2 / (d^2 + (shape_sigmas sd)^2) x e_r^4 / (e_r^4 + (shape_level sd)^4),
  /// e_r the ring's e (above), e_s = d s_uu / du at p (Hellmann-Feynman: d k_max / ds along t_max
  /// where t_max diagonalises the tensor), s_uu the tangent tensor k1 a a^T + k2 b b^T of each
  /// neighbour carried into p's tangent plane as the smoothing carries it, d = e_s - e_r, sd the
  /// slope's standard error from the regression's normal equations (weights exp(-2 d^2 / h^2) /
  /// max(sigma, 0.5 median sigma)^2, sigma = hypot(sigma_k); without sigma_k, or with
  /// sigma_weights off: not used). The first factor takes e_s where it departs from e_r by more
  /// than its noise (the plane's bias on the flanks), the second only where e_r itself stands out
  /// of that noise (on flat parts and near-umbilic points e_s is noise: the noisy sphere's rms
  /// |e| 0.040 -> 0.045 without it). shape_min: the same for e_min (off: the e_min bars are met
  /// and on noisier jets it costs, see below).
  /// Why: the Monge flanks' |e_max| under-estimate (0.66 x the exact |e| on |e| > 2) is the
  /// plane's own bias over the fine ring, not the smoothing's flattening of k: the same cubic on
  /// the jets' unsmoothed tensors (a kd-tree probe, the nearest 500, tau 6) read 5k Monge 0.416
  /// and on the smoothed ones 0.404 (flank ratio 0.876 / 0.886), so nothing needs exporting from
  /// the smoothing stage. A cubic's slope is unbiased by the third-order terms the plane's picks
  /// up; its noise is what the two weights hold back.
  /// Measured (5k, 0.2 x spacing + 2 % box, default jets with the quadratic smoothing and
  /// smoothing_shrink_min 24; mean of seeds 7, 1, 2, |e_max| / |e_min| relative L2; sphere and
  /// torus rms |e|; off -> default): Monge 0.480 / 0.304 -> 0.411 / 0.304 (seed 7 0.4695 ->
  /// 0.4041), ellipsoid 0.240 / 0.272 -> 0.233 / 0.272, sphere 0.040 / 0.037 unchanged (seed 7
  /// 0.0402 -> 0.0402), torus 0.369 / 0.115 unchanged; 20k (seeds 1, 7) Monge 0.415 -> 0.410,
  /// ellipsoid 0.178 -> 0.170, sphere 0.092 -> 0.093. (With the level weight squared, e_r^2 /
  /// (e_r^2 + (10 sd)^2), the first landed form: 0.423 (seed 7 0.4113) and 20k 0.413 / 0.172 / 0.094.)
  /// noisy_scale Noise opt-out (seed 7): ellipsoid 0.467 / 0.388 -> 0.503 / 0.388, Monge 0.609 ->
  /// 0.597. 20k crest lines (tests/test_crest_lines_accuracy) P / R: noisy Monge 0.985 / 0.849,
  /// ellipsoid 1.000 / 0.994 and ellipsoid + 2 % outliers 0.973 / 0.989 unchanged, Monge + 2 %
  /// outliers 0.981 / 0.877 -> 0.981 / 0.859; data/part_scan.ply 17 lines (13 / 4, length 20.56)
  /// -> 16 (12 / 4, 20.39), README-demo P / R within 0.02 ridges 1.000 / 0.986 -> 1.000 / 0.979,
  /// valleys 0.996 / 0.985 unchanged. Cost: 20k noisy ellipsoid crest curvature, 1 thread, CPU
  /// 5.9 -> 7.1 s (the post-pass ~1.8x).
  /// Measured and dropped (5k 3-seed Monge |e_max| / 20k seeds 1, 7; default 0.480 / 0.415):
  /// - the difference weight alone (shape_level 0): shape_sigmas 6 0.392 / 0.46 (20k seed 7 0.528:
  ///   on the flat parts, |e| < 0.5, the 20k squared error grew 0.114 -> 0.175 of the total), 10
  ///   0.398, 15 0.415 / 0.422, 20 0.430, and the noisy sphere 0.045 / 0.042 at 10 (max 0.24 on
  ///   seed 7, the test's limit 0.17); a gap weight gap^2 / (gap^2 + (c hypot(sigma_k))^2) instead
  ///   of the level weight: c 2, sigmas 6: 0.391 / 0.460, sphere 0.041;
  /// - the level weight squared (e_r^2 / (e_r^2 + (L sd)^2)): L 10 0.423 / 0.413, 7 / 5 (sigmas 4)
  ///   0.415 / 0.418, 0.409 / 0.427; sigmas 2 / 3 / 6 with L 5-7: 0.411-0.414 / 0.418-0.429 (the 5k
  ///   gain and the 20k loss trade ~1 : 1), L 20: 0.444; to the fourth: L 5 0.406 / 0.420, 10
  ///   0.421, sigmas 3 with L 7 0.409 / 0.413 (seed 7 0.4023);
  /// - with the shape slope on, fine ring 5.66 with fine_sigmas 3: 0.412 (seed 7 0.413), sphere
  ///   0.042 / 0.040; fine ring 11.3: 0.443; ring 20: 0.423 (seed 7 0.405), sphere 0.046 / 0.043;
  /// - shape_neighbors 500 / 700 / 1500: 0.427 / 0.420, - / 0.415, 0.423 / 0.413 (at 5k the
  ///   bending ellipse and the ring cap the fit near 1000);
  /// - a quadratic instead of the cubic (250, sigmas 6, difference weight): 0.411, |e_min| 0.36;
  /// - the weight from the plane's predicted bias on the cubic's field (its second- and third-order
  ///   part fitted by the fine ring's plane) instead of d: 0.436-0.526 on seed 7;
  /// - the variance from the fit's weighted residuals (chi^2 per unit weight) instead of sigma_k:
  ///   sigmas 20-30 seed 7 0.444-0.451 with the sphere at 0.065-0.083; with level 25-50 0.464-0.468;
  ///   20k 0.467-0.541 (its calibration on the sphere, rms e_s / predicted sd: 11.2 at 5k, 9.7 at
  ///   20k; with sigma_k 1.9 / 2.5: neither tracks the density);
  /// - e_min too (shape_min): 3-seed Monge / ellipsoid |e_min| 0.304 / 0.272 -> 0.291 / 0.262, but
  ///   the noisy_scale Noise opt-out's ellipsoid |e_min| 0.388 -> 0.406 (its test's limit 0.40).
  int shape_neighbors = 1000;
  double shape_sigmas = 4.0;
  double shape_level = 7.0;
  bool shape_min = false;
  /// Default 2 (0 = off, the default before JetParams::refit_outlier_cut): a second way through the level gate of
  /// e_max's shape slope. The level factor above is replaced by the larger of it and
  ///   b = D^2 / (D^2 + (shape_bias_sigmas sigma_f / R_f)^2) x gap^2 / (gap^2 + (shape_bias_gap
  ///       hypot(sigma_k))^2) x clamp((e_s - e_ring) / (e_fine - e_ring), 0, 1)^3,
  /// D = e_ring - e_fine the ring's e_max slope minus the fine ring's (before their mix), sigma_f /
  /// R_f the fine slope's noise scale (fine_sigmas' scale), gap = k_max - k_min of p; only where
  /// the bending ellipse does not cut the ring along t_max (|k_max| R <= bend_limit). Where the two
  /// rings' slopes differ beyond the fine slope's noise the ring's plane is biased (k bends over
  /// it); if p is also away from an umbilic and e_s sides with the fine slope, e_s is taken by the
  /// difference weight alone. Why: on the 5k Monge bumps (seed 7) the feet (1.6-2.2 bump widths
  /// from the centres) read 0.14 x the exact |e_max| on the ring of 24, 0.68 on the fine ring, 0.90
  /// from e_s and 0.79 in the result (1.2-1.6: 0.42 / 0.85 / 0.88 / 0.81): the level factor, on the
  /// shrunk e_ring, holds e_s back exactly where the ring is worst. The flat parts and the tops,
  /// where e_s is noise (its error there 2.4-2.7 x its predicted sd at 5k and at 20k), fail b's
  /// gap and split factors and keep the level gate.
  /// Where the error sat (5k Monge, seed 7, share of the squared relative error 0.165, by distance
  /// from the nearest bump centre in bump widths): < 0.4 0.039, 0.4-0.8 0.025, 0.8-1.2 0.026,
  /// 1.2-1.6 0.038, 1.6-2.2 0.033, beyond 0.004; e_s alone would read 0.196 / 0.094 / 0.037 /
  /// 0.033 / 0.025 / 0.007 there.
  /// Measured with 2 (5k, 0.2 x spacing + 2 % box outliers; |e_max| relative L2, mean of seeds 7, 1,
  /// 2 [seed 7]; off -> 2): Monge 0.422 [0.406] -> 0.394 [0.386] (seeds 3, 4, 5: 0.425 -> 0.401),
  /// ellipsoid 0.205 / 0.249, sphere rms |e| 0.035 and torus 0.371 / 0.271 unchanged (to 0.001);
  /// 20k (seeds 1, 7) Monge 0.411 -> 0.413, ellipsoid 0.163, sphere 0.090 -> 0.091. Crest lines:
  /// data/part_scan.ply 14 lines (11 / 3, length 20.13) unchanged, 20k noisy ellipsoid 1.000 /
  /// 1.000, Monge 0.984 / 0.844 and Monge + 2 % outliers 0.962 / 0.880 unchanged, but the 20k
  /// ellipsoid + 2 % outliers P / R 0.972 / 0.985 -> 0.869 / 0.985 (3 -> 6 lines; the test asserts
  /// P 0.9): three short ridges through outliers ~0.4 off the surface, near (1.3, -1.1, 0.25). That
  /// case is on a knife edge: adding uniform noise of +-0.01 to the default's e_max of the surface
  /// samples (the fields' own |e| error is ~0.2-0.5) gives the same 6 lines in 2 of 3 draws
  /// (+-0.03: 3 of 3), and the quartic blend (JetParams::quartic_blend_variance) made the same
  /// lines (P 0.869); none of the changed samples lies within 1.0 of them. Those lines ran along
  /// edges between two box outliers; with JetParams::refit_outlier_cut (outliers invalidated by
  /// their own refit) the case reads 1 line, P / R 1.000 / 1.000 with and without the gate on seeds
  /// 1, 2, 3, so the gate became the default.
  /// Measured and dropped on the way (same cases; 5k 3-seed Monge [seed 7] / 20k Monge; without the
  /// bending condition): b as above 0.396 [0.388] / 0.415 but part_scan 17 lines (14 / 3; with
  /// shape_bias_gap 4: 14, length 19.80; shape_bias_sigmas 3-4: 15); the condition "no normal_limit
  /// cut in the ring" in place of the bending one 0.395 [0.387], part_scan 13 (10 / 3); b without
  /// the agreement factor 0.397 / 0.422 (squared 0.396 / 0.416); without it and the gap factor
  /// 0.393 / 0.426, the 20k sphere 0.090 -> 0.101; in place of the level, b's split on the ring's
  /// bias estimate (1 - the fine weight) D against e_s's sd: 0.388-0.395 / 0.443-0.489; that alone
  /// as the weight, without the difference weight: 0.399-0.418 / 0.42-0.65.
  /// The noise model (the brief's lead: neighbouring fits' errors are correlated, so the slopes'
  /// predicted noise is low): measured on flat samples (exact |e| < 0.3), e_s's error is 2.4-2.7 x
  /// its predicted sd on the Monge at 5k and 2.4 at 20k, 1.6-1.7 / 2.3-2.4 on the sphere, 1.0-2.1 /
  /// 2.5-3.0 on the ellipsoid; the fine slope's 0.9-1.1 / 0.75-0.85 x sigma_f / R_f on the Monge,
  /// 0.5 / 0.55 on the sphere. On the Monge the factor does not move with the density, so a
  /// calibrated sd rescales shape_sigmas and shape_level and no more: a factor from the cloud's
  /// median |e_s - e_ring| / sd (2.3 at 5k, 2.1 at 20k, wrong way) read 0.461 / 0.413. What moves
  /// is the ring's bias (the ring of 24 is a bump wide at 5k, 0.66 of one at 20k): the weights'
  /// grid (shape_sigmas 2-8, shape_level 0-10) stays at >= 0.399 [>= 0.404] at 5k, and fine_sigmas
  /// 3 / 6 trade 5k 0.414 / 0.442 against 20k 0.452 / 0.382.
  double shape_bias_sigmas = 2.0;
  double shape_bias_gap = 1.0;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// When computeCurvature runs the post-pass (CurvatureParams::extremality_mode).
enum class ExtremalityMode {
  Off,   ///< the estimator's e
  On,    ///< always (any estimator; without sigma_k the weights are spatial only)
  Auto,  ///< jets on a noisy cloud (see CurvatureParams::extremality_mode)
};
const char* toString(ExtremalityMode m);
/// "off" | "on" | "auto"; throws std::invalid_argument otherwise.
ExtremalityMode extremalityModeFromString(const char* name);

/// Where each point's e came from.
enum class ExtremalitySource : std::uint8_t {
  Gradient = 0,       ///< re-estimated from the gradient of k
  Invalid = 1,        ///< the point has no estimate (field quality not Ok): e stays NaN
  NearUmbilic = 2,    ///< t (and e) undefined: the input e kept
  TooFewSamples = 3,  ///< ring too small: the input e kept
  FitFailed = 4,      ///< singular ring (e.g. all samples on a line): the input e kept
  NearFeature = 5,    ///< a sharp edge or fillet cuts the ring (feature_fraction): the input e kept
};
const char* toString(ExtremalitySource s);

struct ExtremalityResult {
  Eigen::VectorXf e_max, e_min;               ///< per point, in the stored orientation of t
  std::vector<std::uint8_t> source;           ///< ExtremalitySource per point
  int countFrom(ExtremalitySource s) const;   ///< how many points have source s
};

/// e from the gradient of the k field. `points` (3 x N) and `graph` as the field was estimated
/// on; `field` supplies k, t, normals, sigma_k and the input e kept where the gradient is not
/// defined. Parallel over points; independent of `threads` (<= 0: OpenMP default).
ExtremalityResult estimateExtremalities(const Eigen::Matrix3Xf& points, const CurvatureField& field,
                                        const NeighborGraph& graph, const ExtremalityParams& params = {},
                                        int threads = 0);

/// Auto's test: the field's median fit residual over twice the mean nearest-neighbour distance
/// of `graph` (~ noise sigma / spacing) above `noise_threshold`.
bool isNoisyCloud(const CurvatureField& field, const NeighborGraph& graph, double noise_threshold);

/// The pipeline's post-pass (computeCurvature and the PCL jet facade run this one call): if
/// mode is On, or Auto with `jets` (the field came from the jet estimator) and
/// isNoisyCloud(field, graph, params.auto_noise_threshold), estimateExtremalities is written
/// into field. Returns whether it ran.
bool applyExtremalityPostPass(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, CurvatureField& field,
                              ExtremalityMode mode, bool jets, const ExtremalityParams& params = {},
                              int threads = 0);

/// estimateExtremalities written into field.e_max / e_min (every point; kept ones unchanged).
void applyExtremalities(CurvatureField& field, const ExtremalityResult& r);

}  // namespace crest
