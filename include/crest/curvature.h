// The curvature pipeline in one call: neighbour graph -> oriented normals -> estimator. This is
// what `crest curvature`, the crest-line stage and the PCL-style classes
// (crest/curvature_estimation.h) run; each stage can also be called alone (buildNeighborGraph,
// estimateNormals, estimateJetCurvature).
#pragma once

#include <crest/curvature_field.h>
#include <crest/extremality.h>
#include <crest/focal_curvature.h>
#include <crest/jet_fit.h>
#include <crest/neighbor_graph.h>
#include <crest/normals.h>
#include <crest/progress.h>
#include <crest/tensor_curvature.h>

#include <Eigen/Core>

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace crest {

enum class CurvatureMethod {
  Jet,     ///< robust osculating jets (default, most accurate)
  Tensor,  ///< curvature tensor from normal differences
  Focal,   ///< focal surfaces on the kNN-graph Laplacian (fastest)
};
const char* toString(CurvatureMethod m);
/// "jet" | "tensor" | "focal"; throws std::invalid_argument otherwise.
CurvatureMethod curvatureMethodFromString(const char* name);

struct CurvatureParams {
  CurvatureMethod method = CurvatureMethod::Jet;
  /// The graph every stage reads. 20 nearest neighbours: enough for PCA normals and the first
  /// jet scale; the jet estimator grows larger neighbourhoods through the graph rings itself.
  NeighborhoodParams neighborhood = NeighborhoodParams::knn(20);
  JetParams jet;         ///< used when method == Jet
  TensorParams tensor;   ///< used when method == Tensor
  FocalParams focal;     ///< used when method == Focal
  NormalParams normals;  ///< orientation of the normal guesses (viewpoint taken from the input)
  /// e from the gradient of the fitted k over a wider ring (crest/extremality.h) after the
  /// estimator. Auto: on for jets on a noisy cloud (noise ratio of the fit residuals, as the
  /// jets' own noisy_scale Auto reads it, > extremality.auto_noise_threshold 0.05, i.e. noise
  /// above ~0.05 x spacing), off otherwise, so clean and slightly noisy clouds keep the jets' e
  /// bit for bit.
  ExtremalityMode extremality_mode = ExtremalityMode::Auto;
  ExtremalityParams extremality;
  int threads = 0;       ///< <= 0: OpenMP default; results do not depend on it
  /// Run the stages on a copy of the cloud sorted along a Morton curve and scatter the results
  /// back to input order (organized clouds are never reordered: the pixel grid is local
  /// already). On a randomly ordered cloud every stage then reads its neighbours from nearby
  /// memory. Speed only: the output is the same up to the order of exactly tied neighbour
  /// distances (tests/test_pipeline_order.cpp measures how many points that changes).
  bool reorder = true;
  /// Fill CurvatureResult::graph and ::normals. Off, both are left empty and the pipeline skips
  /// moving them back to input order (on a 1M-point random-order cloud that restore, a
  /// relabelled copy of the 20-NN graph, cost ~10% of the run); crest curvature, which writes the
  /// field only, turns it off. The field is the same either way.
  bool keep_graph = true;
  ProgressCallback progress;  ///< stage names "neighbors", "normals", "curvature"
};

/// What the pipeline reads. Only `points` is required.
struct CurvatureInput {
  const Eigen::Matrix3Xf* points = nullptr;
  /// Organized cloud (depth image, row-major) if height > 1 and width x height == points:
  /// neighbours come from the pixel grid (buildOrganizedNeighborGraph).
  int width = 0, height = 1;
  bool has_viewpoint = false;           ///< sensor origin known: orient normals towards it
  Eigen::Vector3f viewpoint{0, 0, 0};
  const std::vector<std::array<int, 3>>* triangles = nullptr;  ///< faces of a soup (orientation)
  const Eigen::Matrix3Xf* normals = nullptr;  ///< normals from the file (see normal_use)
  /// How `normals` are read. Orientation: they decide the sign of the PCA normals (a file's
  /// normals). Guesses: they are the normal guesses themselves (the PCL classes' input normals);
  /// where one is NaN or zero at a finite point, the PCA normal signed like the given normals of
  /// its graph neighbours (or, with none, like the majority of the cloud).
  enum class NormalUse { Orientation, Guesses };
  NormalUse normal_use = NormalUse::Orientation;
  /// A neighbour graph over `points` (input numbering) used instead of building one
  /// (CurvatureParams::neighborhood is then not read, and the jets get no wider first-scale
  /// graph). reorder_graph: the pipeline may run it on the Morton-sorted copy (its visit_order,
  /// if it has one for every point, as the order: e.g. a graph the caller searched in Morton
  /// order); off, the stages run in the input numbering (the caller's own graph).
  const NeighborGraph* graph = nullptr;
  bool reorder_graph = false;
  /// Estimate only these points (labels of `points`, each once; null: every point), each with the
  /// numbers the whole cloud gives it: the graph and the normals stay whole-cloud, the jets run
  /// where the subset's results read them (detail/pipeline_input.h; the cloud-level noise switches
  /// then read those points). Other points of CurvatureResult::field are not meaningful. The
  /// tensor and focal estimators estimate every point.
  const std::vector<int>* indices = nullptr;
};

struct CurvatureResult {
  NeighborGraph graph;    ///< input order (its visit_order is the Morton order); empty unless keep_graph
  NormalResult normals;   ///< the oriented PCA normals the estimator started from; empty unless keep_graph
  CurvatureField field;   ///< per point, input order
  std::vector<std::pair<std::string, double>> stage_seconds;  ///< wall time per stage
};

/// Runs the pipeline. Throws std::invalid_argument on bad parameters or a missing input.
CurvatureResult computeCurvature(const CurvatureInput& in, const CurvatureParams& params = {});

}  // namespace crest
