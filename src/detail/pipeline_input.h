// What computeCurvature does with the inputs the PCL-style classes bring (crest/curvature.h,
// CurvatureInput::normal_use and ::indices): given normals used as the normal guesses (holes
// filled), and the jets plus the extremality post-pass on a subset with the whole cloud's numbers.
#pragma once

#include <crest/curvature.h>

#include <Eigen/Core>

#include <vector>

namespace crest::detail {

/// NormalUse::Guesses: the given normals where they are usable (finite, non-zero); elsewhere
/// (at a finite point) the PCA normal (estimateNormals with `params`), signed like the given
/// normals of its graph neighbours, or with none like the majority of the cloud. Returns the
/// given normals unchanged when none is missing.
Eigen::Matrix3Xf normalGuessesFromGiven(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                        const Eigen::Matrix3Xf& given, const NormalParams& params);

/// computeCurvature's jet stage and extremality hook on a subset `only` (labels of `points`,
/// each once): the jets are fitted at `only` and at what their refits read (estimateJetCurvature's
/// `only`); if the post-pass runs (params.extremality_mode On, or Auto when the subset's jets
/// read noisy) also at the union of their post-pass rings (extremalityRings), so that every
/// point of `only` gets the whole cloud's numbers. The cloud-level switches (JetParams::noisy_scale
/// Auto, ExtremalityMode::Auto) read the points fitted instead of the whole cloud. Columns
/// outside `only` are not to be read.
CurvatureField estimateJetsOnSubset(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normals, const NeighborGraph* wide,
                                    const std::vector<int>& only, const CurvatureParams& params);

/// The points whose k the extremality post-pass reads when it estimates `only`, `only` included
/// (estimateExtremalities' ring rule from the graph alone: breadth-first through the graph,
/// expanding from points within radius_factor x the local spacing; a superset of the rings it
/// keeps, which also drop invalid, obtuse-normal and over-bent samples). Increasing labels.
std::vector<int> extremalityRings(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                  const std::vector<int>& only, const ExtremalityParams& params, int threads);

}  // namespace crest::detail
