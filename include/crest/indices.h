// Subsets of a cloud given as indices (CurvatureInput::indices, setIndices of the estimator and
// crest-line facades: pcl::Indices is a std::vector<int>).
#pragma once

#include <vector>

namespace crest {
namespace detail {

/// Old -> new label of a subset of 0..n-1 (-1: not in it; new label = position in `indices`).
/// Throws std::invalid_argument ("<who>: index I out of range ..." / "... given twice ...") on
/// an index out of range or given twice.
std::vector<int> subsetLabels(const std::vector<int>& indices, int n, const char* who);

}  // namespace detail
}  // namespace crest
