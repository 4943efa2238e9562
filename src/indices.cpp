#include <crest/indices.h>

#include <stdexcept>
#include <string>

namespace crest::detail {

std::vector<int> subsetLabels(const std::vector<int>& indices, int n, const char* who) {
  std::vector<int> labels(n, -1);
  for (std::size_t r = 0; r < indices.size(); ++r) {
    const auto i = indices[r];
    if (i < 0 || i >= n)
      throw std::invalid_argument(std::string(who) + ": index " + std::to_string(i) + " out of range (the cloud has " +
                                  std::to_string(n) + " points)");
    if (labels[i] >= 0)
      throw std::invalid_argument(std::string(who) + ": index " + std::to_string(i) + " given twice (at " +
                                  std::to_string(labels[i]) + " and " + std::to_string(r) + ")");
    labels[i] = static_cast<int>(r);
  }
  return labels;
}

}  // namespace crest::detail
