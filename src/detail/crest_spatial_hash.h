// A uniform-grid hash for the incremental neighbour queries of crest-point merging (a k-d tree
// cannot grow one point at a time). Iteration order is deterministic: cells in fixed order,
// ids in insertion order.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace crest {
namespace detail {

class SpatialHash {
 public:
  explicit SpatialHash(float cell) : inv_(1.0f / cell) {}

  void insert(const Eigen::Vector3f& x, int id) { cells_[key(coord(x))].push_back(id); }

  /// Calls f(id) for every id whose cell intersects the cube of half-width r around x
  /// (a superset of the ball; f filters by distance). r is capped at 4 cells.
  template <typename F>
  void forEachNear(const Eigen::Vector3f& x, float r, F&& f) const {
    const Eigen::Vector3i c = coord(x);
    const int R = std::min(4, std::max(1, static_cast<int>(std::ceil(r * inv_))));
    for (int dx = -R; dx <= R; ++dx)
      for (int dy = -R; dy <= R; ++dy)
        for (int dz = -R; dz <= R; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const int id : it->second) f(id);
        }
  }

 private:
  Eigen::Vector3i coord(const Eigen::Vector3f& x) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(x.x() * inv_)), static_cast<int>(std::floor(x.y() * inv_)),
                           static_cast<int>(std::floor(x.z() * inv_)));
  }
  static std::uint64_t key(const Eigen::Vector3i& c) {
    const auto u = [](int v) { return static_cast<std::uint64_t>(static_cast<std::uint32_t>(v) & 0x1fffffu); };
    return u(c.x()) | (u(c.y()) << 21) | (u(c.z()) << 42);
  }
  float inv_;
  std::unordered_map<std::uint64_t, std::vector<int>> cells_;
};

}  // namespace detail
}  // namespace crest
