// Crest lines (ridges and valleys) on point clouds: zero crossings of the extremalities on the
// edges of the neighbour graph, linked into polylines by a minimum spanning graph, scored by
// scale-independent strengths and filtered by an automatic saliency threshold.
//
// Papers: Ohtake, Belyaev, Seidel, "Ridge-valley lines on meshes via implicit surface fitting",
// SIGGRAPH 2004 (crest definition, edge test, integral of |k| ds); Pauly, Keiser, Gross,
// "Multi-scale feature extraction on point-sampled surfaces", Eurographics 2003 (minimum
// spanning graph, branch pruning, hysteresis); Yoshizawa, Belyaev, Seidel 2005 (T1, T2);
// the saliency / sorted-curve knee threshold and regional re-extraction of the feature-line
// seed papers (see /work/shared/research/algorithms.md sections 4, 6, 7).
//
// \note Sign conventions (DESIGN.md): outward normals, convex positive. A ridge point has
// e_max = 0, k_max maximal along t_max and k_max > |k_min|; a valley point has e_min = 0,
// k_min minimal along t_min and k_min < -|k_max|. Ridges run along t_min, valleys along t_max.
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>
#include <crest/progress.h>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace crest {

enum class CrestType : std::uint8_t { Ridge = 0, Valley = 1 };
const char* toString(CrestType t);

/// How lines are filtered after linking.
enum class CrestThresholdMode {
  Auto,    ///< saliency knee + strong/weak hysteresis (default; picks everything itself)
  None,    ///< keep every linked line
  T1,      ///< keep lines with T1 >= threshold_value
  T2,      ///< keep lines with T2 >= threshold_value
  Length,  ///< keep lines with length >= threshold_value (input units)
};
const char* toString(CrestThresholdMode m);

/// Parameters of extractCrestLines. Lengths marked "x spacing" are multiples of the local
/// sample spacing (mean nearest-neighbour distance around the point), so defaults work at any
/// scale and density.
struct CrestLineParams {
  // ---- crest points (zero crossings on graph edges)
  float dominance = 1.0f;       ///< ridge: k_max > dominance |k_min| at both ends (valley mirrored); >= 1
  float min_edge_cos = 0.2f;    ///< skip edges with |cos(edge, t_p)| below this (nearly orthogonal to t)
  float umbilic_ratio = 0.1f;   ///< skip ends with |k_max - k_min| < ratio (|k_max| + |k_min|):
                                ///< near umbilics t and e are undefined
  int e_from_k_rings = 0;       ///< > 0: e re-estimated as the least-squares gradient of k along t
                                ///< over this many graph rings (for estimators whose e is poor);
                                ///< 0: the estimator's e (default)
  float e_noise_tolerance = 0.5f; ///< where float32 rounding of the coordinates makes e noisy enough to
                                ///< move a zero crossing by more than this x spacing (local plane fit
                                ///< of e: residual / gradient across), e is replaced by the plane over
                                ///< the fewest rings that bring it within (0 = off). 1M ellipsoid:
                                ///< rim 189 pieces -> 2; 20k accuracy figures unchanged
  int e_noise_max_rings = 3;    ///< largest neighbourhood of that fit, in graph rings
  int smooth_e_passes = 0;      ///< passes of direction-aligned neighbour averaging of e before the
                                ///< zero crossings (Hildebrandt et al. 2005). Off: one pass lifts
                                ///< smooth-surface precision but blurs the narrow e sign change at
                                ///< sharp edges (20k sharp box edge recall 0.91 -> 0.68)
  float merge_fraction = 0.5f;  ///< merge crossings of one type closer than this x spacing (0 = off)
  float suppress_radius = 3.0f; ///< of parallel crest points of one type side by side across the
                                ///< crest within this x spacing, only the largest |k| is kept (0 = off)
  // ---- linking (minimum spanning graph per type)
  int link_k = 10;                   ///< candidate partners per crest point (kNN among crest points)
  float link_radius = 3.0f;          ///< longest candidate link, x spacing
  float direction_weight = 2.0f;     ///< cost = length (1 + w (1 - |cos(link, crest direction)|))
  float max_link_angle_deg = 60.0f;  ///< links deviating more from the crest direction are dropped
  float min_cycle_length = 12.0f;    ///< a link closing a cycle is kept if the cycle is this long, x spacing
  float prune_length = 6.0f;         ///< branches shorter than this are pruned, x spacing
  int smooth_line_passes = 3;        ///< passes of (1 2 1)/4 smoothing of interior line vertices
                                     ///< (damps the zigzag between side-by-side crest points; 0 = off)
  // ---- gap jumping between line end points (Pauly et al. angle tests)
  float max_gap = 8.0f;                ///< longest jump, x spacing (0 = no gap jumping)
  float gap_alpha_deg = 60.0f;         ///< angle(end direction of a, jump) < alpha  (< 60 deg)
  float gap_beta_deg = 60.0f;          ///< angle(end direction of b, -jump) < beta  (< 60 deg)
  float gap_gamma_deg = 90.0f;         ///< angle(end direction of a, -end direction of b) < gamma (< 90 deg)
  float end_direction_length = 3.0f;   ///< end directions measured over this length, x spacing
  float max_collinear_gap = 12.0f;     ///< beyond max_gap, jumps up to this (x spacing) between collinear
                                       ///< ends only (0 or <= max_gap: off). 1M ellipsoid: the rim's two
                                       ///< 8.15-spacing gaps close (one closed rim) while the 20k Monge
                                       ///< figures stay (max_gap 9 instead: clean P 0.948 -> 0.920)
  float collinear_gap_deg = 15.0f;     ///< for those: both end directions and both crest directions within
                                       ///< this angle of the jump
  float collinear_gap_gamma_deg = 20.0f; ///< and the two end directions within this angle of each other
  float max_straight_gap = 24.0f;      ///< beyond max_collinear_gap, jumps up to this (x spacing) between
                                       ///< ends aligned within atan(straight_gap_offset / length) (<=
                                       ///< max_collinear_gap: off). 1M ellipsoid: the rim's last gap, 20
                                       ///< spacings (alpha 4, beta 5 deg), closes
  float straight_gap_offset = 2.0f;    ///< x spacing: 9.5 deg at 12 spacings, 5.7 deg at 20
  // ---- filtering
  CrestThresholdMode threshold_mode = CrestThresholdMode::Auto;
  double threshold_value = 0.0;      ///< for T1 / T2 / Length modes
  float saliency_curv_weight = 0.4f; ///< S = w_c Curv + w_v Var
  float saliency_var_weight = 0.6f;
  int saliency_scales = 3;           ///< Var sums |G(K+1) - G(K)| for K = 1..scales (3 or 4)
  float saliency_lambda = 2.0f;      ///< Gaussian sigma at scale K is K lambda x mean spacing
  bool saliency_smoothed_curv = true; ///< Curv = G(1) (the finest Gaussian average), not the raw max |k|:
                                     ///< single noisy estimates do not make a point salient
  float knee_slope_ratio = 1.3f;     ///< knee: first slope ratio above this in the upper half
  float knee_min_slope = 1.0f;       ///< and a slope of at least this (S units per unit rank);
                                     ///< no such knee: nothing is salient
  float weak_fraction = 0.8f;        ///< points in [weak T, T) are weak: kept only on lines with strong points
  float min_line_length = 6.0f;      ///< Auto: kept pieces shorter than this are dropped, x spacing
  // ---- absolute significance (Auto): before the knee, a line must stand out of the noise
  float significance_min = 2.5f;     ///< Auto keeps only lines whose significance z (crestSignificance,
                                     ///< length-weighted mean over the line, best of the scales) reaches
                                     ///< this; 0 = off. 20k samples with 0.2-spacing noise: of the
                                     ///< sphere / cylinder / torus lines < 1 % of the length passes
  float significance_radius = 16.0f; ///< smallest across-crest window radius R at the first scale, x spacing
  float significance_curvature_radii = 2.0f; ///< R grows to this many radii of curvature of the crest
                                     ///< (c / |k|, k the median crest curvature within the smallest window's
                                     ///< on-line band), so the flanks leave a broad rounded crest (a fillet of
                                     ///< radius r spans |s| <= 0.79 r; the flanks start at R / 2); 0 = fixed R
  float significance_max_radius = 48.0f; ///< largest R, x spacing (>= significance_radius)
  float significance_plateau = 0.25f; ///< R grows only where the smallest window sees a plateau: the crest
                                     ///< stands less than this x |k| above or below each flank
  float significance_rise = 0.5f;    ///< and the wide window's z replaces the small one's only where the
                                     ///< crest stands at least this x |k| above both wide flanks
  float significance_centring = 0.05f; ///< a crest point whose centroid of raised k (above the higher flank,
                                     ///< within |s| < R / 2) lies farther than this x R off it gets z <= 0:
                                     ///< of the parallel lines on a plateau of k only the middle one counts
                                     ///< (0 = off)
  float significance_predicted_noise = 1.0f; ///< the noise unit is the larger of the local spread of k and this
                                     ///< x the median predicted std of k (CurvatureField::sigma_k_*, jets) of
                                     ///< the flank points; where the estimator gives none (NaN: tensor, focal)
                                     ///< or 0: the local spread alone. With JetParams::curvature_scale the
                                     ///< local spread alone let 24 % / 6.6 % of the noisy sphere / cylinder
                                     ///< lines through (now 0 %)
  float significance_length_floor = 1.0f; ///< a line of length L whose fits have radius rho (inferred from
                                     ///< sigma_k; neighbouring fits are correlated, so a line holds about
                                     ///< L / rho independent estimates) needs mean z >= significance_min /
                                     ///< sqrt(max(1, L / rho)), but at least this x significance_min (1 = no
                                     ///< length allowance)
  int significance_scales = 2;       ///< windows R, 2R, 4R (1-3), the line takes its best scale. The
                                     ///< wider windows hold a subsample (1 in 4 points at 2R), so each
                                     ///< costs about what R does. 2: the broad valleys of the 20k noisy
                                     ///< Monge bumps (z ~ 1-2 at R, 3-6 at 2R) pass
  bool significance_wide_ends = true; ///< at the wider scales a line must also stand above the higher
                                     ///< flank at both ends of its band along the line (|l| >= R / 2),
                                     ///< else z <= 0 there: a dome is not a crest (without it the second
                                     ///< scale passes the radial pseudo-ridges of the bumps' caps: 20k
                                     ///< clean Monge precision 0.95 -> 0.89)
  float significance_wide_rise = 0.05f; ///< the wider scales count only a rise of at least this x |k|
                                     ///< above both flanks, and are consulted only where such a rise could
                                     ///< hide in the noise at R (significance_min x the first window's
                                     ///< noise unit exceeds it); elsewhere they repeat the first z
  // ---- regional re-extraction (off unless region_radius > 0)
  Eigen::Vector3f region_center{0.0f, 0.0f, 0.0f};
  float region_radius = 0.0f;        ///< sphere radius in input units; 0 = no region
  float region_top_fraction = 0.3f;  ///< inside the region, the top fraction by curvature is strong
  // ---- execution
  int threads = 0;  ///< <= 0: OpenMP default. The output does not depend on it.

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// One polyline. Closed loops repeat their first vertex at the end.
struct CrestLine {
  CrestType type = CrestType::Ridge;
  std::vector<int> vertices;  ///< indices into CrestLines::vertices, in order
  bool closed = false;
  double length = 0.0;      ///< input units
  double T1 = 0.0;          ///< integral of sqrt(|e_max| + |e_min|) ds (dimensionless)
  double T2 = 0.0;          ///< length x integral of sqrt(e_max^2 + e_min^2) ds (dimensionless)
  double integral_k = 0.0;  ///< integral of |k| ds (Ohtake's strength, dimensionless)
  double saliency = 0.0;    ///< length-weighted mean of the vertex saliency
  bool salient = false;     ///< passed the filter (every line in CrestLines::lines has it set)
};

/// The result. `lines` holds the kept lines only; `vertices` and the per-vertex arrays hold
/// exactly the vertices those lines use. Unfiltered totals are in the report.
struct CrestLines {
  Eigen::Matrix3Xf vertices;           ///< 3 x V positions
  std::vector<CrestType> vertex_type;  ///< per vertex
  std::vector<int> vertex_line;        ///< per vertex: index of its line in `lines`
  Eigen::VectorXf k;         ///< interpolated crest curvature (k_max for ridges, k_min for valleys)
  Eigen::VectorXf e;         ///< |e| of the other principal curvature along the line (e_min for
                             ///< ridges, e_max for valleys); the own e is zero on the crest
  Eigen::VectorXf strength;  ///< per vertex: integral_k of its line
  Eigen::VectorXf saliency;  ///< per vertex saliency S
  std::vector<CrestLine> lines;

  struct Report {
    int crest_points = 0, ridge_points = 0, valley_points = 0;  ///< after merging
    int crossings = 0;                                          ///< before merging
    int lines_before = 0, lines_after = 0;
    double length_before = 0.0, length_after = 0.0;  ///< total line length, input units
    double threshold_T1 = 0.0, threshold_T2 = 0.0;   ///< user thresholds (0 if unused)
    double threshold_length = 0.0;
    double saliency_threshold = 0.0;  ///< Auto: the knee T (inf: no knee, nothing salient)
    double saliency_curvature_scale = 0.0;  ///< the |k| m that normalises Curv and Var (1/length)
    double region_threshold = 0.0;    ///< regional strong threshold on S (0 if no region)
    double significance_min = 0.0;    ///< Auto: the significance bar z used (0: off)
    double noise_k = 0.0;             ///< median over crest points of the local noise of k (1/length)
    int lines_significant = 0;        ///< Auto: linked lines passing the significance bar
    double mean_spacing = 0.0;
    std::string mode;
    std::vector<std::pair<std::string, double>> stage_seconds;
    std::vector<std::pair<std::string, double>> parameters;  ///< every numeric parameter used
  } report;

  int size() const { return static_cast<int>(lines.size()); }
  double totalLength() const;
};

/// Extracts crest lines from per-point curvature fields.
/// \param[in] points 3 x N positions.
/// \param[in] graph  neighbour graph over `points` (symmetrized internally).
/// \param[in] field  per-point curvature fields of any estimator (size N); invalid points are
///                   ignored.
/// \throws std::invalid_argument on size mismatch or invalid parameters.
/// Deterministic: the output does not depend on params.threads.
CrestLines extractCrestLines(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const CurvatureField& field, const CrestLineParams& params = {},
                             const ProgressCallback& progress = {});

// ---------------------------------------------------------------------------------------------
// The stages, exposed so tests and tools can run them one by one.

/// Crest points (zero crossings) of both types. Fields interpolated along the crossed edge.
struct CrestPoints {
  Eigen::Matrix3Xf position;   ///< 3 x C
  Eigen::Matrix3Xf direction;  ///< unit crest tangent (t_min for ridges, t_max for valleys)
  Eigen::Matrix3Xf normal;
  std::vector<CrestType> type;
  Eigen::VectorXf k;         ///< crest curvature (k_max ridges, k_min valleys)
  Eigen::VectorXf k_other;   ///< the other principal curvature
  Eigen::VectorXf e;         ///< own extremality, interpolated (zero at the crossing up to rounding)
  Eigen::VectorXf e_other;   ///< the other extremality, interpolated, along `direction`
  Eigen::VectorXf sharpness; ///< |d e / ds| across the crest on the crossed edge (1/length^3)
  Eigen::VectorXf spacing;   ///< local sample spacing
  Eigen::VectorXf saliency;  ///< interpolated point saliency (0 if none given)
  std::vector<std::array<int, 2>> edge;  ///< the crossed graph edge (p < q) of the first crossing
  int crossings = 0;                     ///< before merging

  int size() const { return static_cast<int>(type.size()); }
};

/// Per point: mean nearest-neighbour distance over the point and its graph neighbours.
Eigen::VectorXf localSpacing(const NeighborGraph& graph);

/// Zero crossings of e on every edge of `graph` (which must be symmetric), then merging.
/// `saliency` (size N, optional) is interpolated onto the crest points.
CrestPoints findCrestPoints(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                            const CurvatureField& field, const CrestLineParams& params = {},
                            const Eigen::VectorXf* saliency = nullptr);

/// Polylines over crest points: index lists into the CrestPoints, closed loops repeat the first.
struct CrestPolyline {
  std::vector<int> points;
  bool closed = false;
};

/// Minimum spanning graph per type, long cycles kept, short branches pruned, gap jumping, split
/// at junctions.
std::vector<CrestPolyline> linkCrestPoints(const CrestPoints& cp, const CrestLineParams& params = {});

/// Per-point saliency S = w_c Curv + w_v Var with Curv = max(|k_max|, |k_min|) / m and
/// Var = sum_K |G(K+1) - G(K)| / m, m the mean of max |k| over valid points without the top
/// 1 % (so S is dimensionless). G(K) is a Gaussian average of max |k| at sigma = K lambda x spacing,
/// realised by repeated neighbour averaging on the graph (deterministic). Invalid points: 0.
/// `curvature_scale` (optional) receives m.
Eigen::VectorXf crestSaliency(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                              const CurvatureField& field, const CrestLineParams& params = {},
                              double* curvature_scale = nullptr);

/// Absolute significance of each crest point against the estimation noise of the fields, for
/// any estimator (it reads only k). Around crest point c, with s the coordinate across the crest
/// (the tangent-plane direction orthogonal to the crest direction) and R = radius x local spacing
/// (clamped to [0.5, 2] x radius x median spacing), over the surface points within R: k_on is
/// the median crest curvature k (k_max for ridges, -k_min for valleys) of those with |s| <= R / 4,
/// m_side the median k on each side (R / 2 <= |s| <= R), where a plane k ~ a + b s + c l (l along
/// the crest) is also fitted; the noise sigma is 1.4826 x the median absolute residual of the two
/// side fits (the local spread of k that the fit does not explain: estimation noise), or, if
/// larger, significance_predicted_noise x the median predicted std of k of the flank points
/// (CurvatureField::sigma_k_*, where finite: jets; correlated errors of neighbouring fits that
/// vary smoothly over the window do not show in the local spread). Then
/// z = min over the sides (k_on - m_side) / sigma: how many noise units the crest stands above
/// BOTH flanks. On a Dupin cyclide (every point a ridge, none salient) k is constant across any
/// line and z is noise; on a genuine crest it grows with the feature. Rounded crests wider than
/// R (a fillet, where both flanks of the R window are level with the line: a plateau of k): the
/// window grows to significance_curvature_radii / |k_on| (at most significance_max_radius x
/// spacing); its z replaces (if larger) the small window's where the crest stands at least
/// significance_rise x |k_on| above both wide flanks and above them at both ends along the line
/// (a dome falls off along the line too); a point whose centroid of raised k lies more than
/// significance_centring x R beside it (and whose small window z is below the bar) gets -inf,
/// which drops it from the kept lines. Rows: scales 1..n at radius R, 2R, 4R (the wider windows
/// on a subsample of 1 in 4^(scale - 1) points, chosen by position). The wider windows are
/// consulted only where a rise of significance_wide_rise x |k_on| could hide in the noise at R
/// (elsewhere their rows repeat the first); there the band's ends along the line must stand above
/// the higher flank (significance_wide_ends: a dome is not a crest) and the rise must reach
/// significance_wide_rise x |k_on|, else z <= 0. A side with fewer than 3 points is skipped
/// (boundaries), none: NaN.
/// Returns n x C; `noise_k` (optional) receives the median sigma at the first scale;
/// `fit_radius` (optional, size C) the radius of the estimator's fits around each crest point,
/// inferred from sigma_k and the fit residual (NaN without sigma_k).
Eigen::MatrixXf crestSignificance(const Eigen::Matrix3Xf& points, const CurvatureField& field, const CrestPoints& cp,
                                  const CrestLineParams& params = {}, double* noise_k = nullptr,
                                  Eigen::VectorXf* fit_radius = nullptr);

/// The sorted-curve knee: values sorted ascending against rank in [0, 1]; in the upper half, a
/// coarse-to-fine search for the first segment whose slope exceeds `slope_ratio` times the
/// previous one and `min_slope`. Returns +inf when there is no such knee.
double kneeThreshold(std::vector<float> values, float slope_ratio, float min_slope);

}  // namespace crest
