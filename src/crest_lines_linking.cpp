// Linking crest points into polylines: a minimum spanning graph per crest type (Pauly, Keiser,
// Gross 2003), long cycles kept, short branches pruned, gaps between end points bridged with
// the paper's angle tests, then split at junctions. Everything runs in a fixed order (edges
// sorted by cost with index tie-breaks), so the result does not depend on the thread count.
#include <crest/crest_lines.h>

#include "detail/crest_spatial_hash.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <tuple>
#include <unordered_map>

namespace crest {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// The crest graph of one type: positions and an adjacency list kept sorted.
struct Graph {
  const Eigen::Matrix3Xf* x;
  std::vector<std::vector<int>> adj;

  int degree(int v) const { return static_cast<int>(adj[v].size()); }
  float len(int a, int b) const { return (x->col(a) - x->col(b)).norm(); }
  void add(int a, int b) {
    adj[a].insert(std::lower_bound(adj[a].begin(), adj[a].end(), b), b);
    adj[b].insert(std::lower_bound(adj[b].begin(), adj[b].end(), a), a);
  }
  void remove(int a, int b) {
    const auto ia = std::lower_bound(adj[a].begin(), adj[a].end(), b);
    if (ia != adj[a].end() && *ia == b) adj[a].erase(ia);
    const auto ib = std::lower_bound(adj[b].begin(), adj[b].end(), a);
    if (ib != adj[b].end() && *ib == a) adj[b].erase(ib);
  }
  // Is there a path from a to b shorter than limit? (bounded Dijkstra)
  bool pathShorterThan(int a, int b, float limit) const {
    std::unordered_map<int, float> dist;  // small: the ball of radius `limit` on a curve
    using Item = std::pair<float, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    pq.push({0.0f, a});
    dist[a] = 0.0f;
    while (!pq.empty()) {
      const auto [d, v] = pq.top();
      pq.pop();
      if (d > dist[v]) continue;
      if (v == b) return true;
      for (const int u : adj[v]) {
        const float du = d + len(v, u);
        if (du >= limit) continue;
        const auto it = dist.find(u);
        if (it != dist.end() && du >= it->second) continue;
        dist[u] = du;
        pq.push({du, u});
      }
      if (dist.size() > 4096) return true;  // dense blob: treat as a short cycle
    }
    return false;
  }
  // Walks from end point v along degree-2 vertices for up to `length`; returns the vertex
  // reached, or v itself.
  int walkBack(int v, float length) const {
    int prev = -1, cur = v;
    float acc = 0.0f;
    while (acc < length) {
      int next = -1;
      for (const int u : adj[cur])
        if (u != prev) {
          next = u;
          break;
        }
      if (next < 0) break;
      acc += len(cur, next);
      prev = cur;
      cur = next;
      if (degree(cur) != 2) break;
    }
    return cur;
  }
};

float median(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// One crest type: local indices 0..m-1.
std::vector<CrestPolyline> linkOneType(const Eigen::Matrix3Xf& x, const Eigen::Matrix3Xf& dir,
                                       const Eigen::VectorXf& spacing, const CrestLineParams& prm) {
  const int m = static_cast<int>(x.cols());
  std::vector<CrestPolyline> out;
  if (m < 2) return out;
  const float h = median(std::vector<float>(spacing.data(), spacing.data() + m));

  // ---- candidate links: kNN among the crest points, cut by radius and direction
  NeighborGraph knn = buildNeighborGraph(x, NeighborhoodParams::knn(std::min(prm.link_k, m - 1)), prm.threads);
  const float min_cos = static_cast<float>(std::cos(prm.max_link_angle_deg * kPi / 180.0));
  struct Link {
    float cost;
    int a, b;
  };
  std::vector<Link> links;
  for (int a = 0; a < m; ++a)
    for (const int* it = knn.begin(a); it != knn.end(a); ++it) {
      const int b = *it;
      if (b == a) continue;
      // each pair once: from the smaller index, or from the larger if the smaller lacks it
      if (b < a && std::find(knn.begin(b), knn.end(b), a) != knn.end(b)) continue;
      const Eigen::Vector3f d = x.col(b) - x.col(a);
      const float l = d.norm();
      if (l > prm.link_radius * 0.5f * (spacing[a] + spacing[b])) continue;
      float c = 1.0f;
      if (l > 0.0f) c = std::min(std::abs(dir.col(a).dot(d)), std::abs(dir.col(b).dot(d))) / l;
      if (c < min_cos) continue;
      links.push_back({l * (1.0f + prm.direction_weight * (1.0f - c)), std::min(a, b), std::max(a, b)});
    }
  std::sort(links.begin(), links.end(),
            [](const Link& p, const Link& q) { return std::tie(p.cost, p.a, p.b) < std::tie(q.cost, q.a, q.b); });

  // ---- Kruskal; a cycle-closing link between two end points survives when the cycle is long
  Graph g{&x, std::vector<std::vector<int>>(m)};
  UnionFind uf(m);
  const float cycle_len = prm.min_cycle_length * h;
  for (const Link& l : links) {
    if (uf.find(l.a) != uf.find(l.b)) {
      uf.unite(l.a, l.b);
      g.add(l.a, l.b);
    } else if (g.degree(l.a) == 1 && g.degree(l.b) == 1 && !g.pathShorterThan(l.a, l.b, cycle_len)) {
      g.add(l.a, l.b);
    }
  }

  // ---- prune branches (leaf .. junction) shorter than prune_length, until none is left
  const float prune_len = prm.prune_length * h;
  for (int round = 0; round < 32; ++round) {
    std::vector<std::pair<int, int>> cut;
    for (int v = 0; v < m; ++v) {
      if (g.degree(v) != 1) continue;
      std::vector<std::pair<int, int>> branch;
      int prev = v, cur = g.adj[v][0];
      float acc = g.len(v, cur);
      branch.push_back({v, cur});
      while (g.degree(cur) == 2 && acc < prune_len) {
        const int next = g.adj[cur][0] == prev ? g.adj[cur][1] : g.adj[cur][0];
        acc += g.len(cur, next);
        branch.push_back({cur, next});
        prev = cur;
        cur = next;
      }
      if (g.degree(cur) >= 3 && acc < prune_len) cut.insert(cut.end(), branch.begin(), branch.end());
    }
    if (cut.empty()) break;
    for (const auto& [a, b] : cut) g.remove(a, b);
  }

  // ---- gap jumping between end points
  if (prm.max_gap > 0.0f) {
    const float gap = prm.max_gap * h;
    // Longer jumps only between collinear ends: both end directions and both crest directions
    // within collinear_gap_deg of the jump, the end directions within collinear_gap_gamma_deg
    // of each other (a curve bending by more cannot be bridged that far without guessing).
    const float reach = std::max(gap, std::max(prm.max_collinear_gap, prm.max_straight_gap) * h);
    const float cc = static_cast<float>(std::cos(prm.collinear_gap_deg * kPi / 180.0));
    const float ccg = static_cast<float>(std::cos(prm.collinear_gap_gamma_deg * kPi / 180.0));
    const float collinear = prm.max_collinear_gap * h, offset = prm.straight_gap_offset * h;
    const float end_len = prm.end_direction_length * h;
    std::vector<int> ends;
    for (int v = 0; v < m; ++v)
      if (g.degree(v) == 1) ends.push_back(v);
    std::vector<Eigen::Vector3f> u(ends.size());
    detail::SpatialHash hash(std::max(reach, 1e-30f));
    for (std::size_t i = 0; i < ends.size(); ++i) {
      const int back = g.walkBack(ends[i], end_len);
      u[i] = (x.col(ends[i]) - x.col(back)).normalized();
      hash.insert(x.col(ends[i]), static_cast<int>(i));
    }
    const float ca = static_cast<float>(std::cos(prm.gap_alpha_deg * kPi / 180.0));
    const float cb = static_cast<float>(std::cos(prm.gap_beta_deg * kPi / 180.0));
    const float cg = static_cast<float>(std::cos(prm.gap_gamma_deg * kPi / 180.0));
    struct Jump {
      float len;
      int i, j;
    };
    std::vector<Jump> jumps;
    for (std::size_t i = 0; i < ends.size(); ++i)
      hash.forEachNear(x.col(ends[i]), reach, [&](int j) {
        if (j <= static_cast<int>(i)) return;
        const Eigen::Vector3f d = x.col(ends[j]) - x.col(ends[i]);
        const float l = d.norm();
        if (!(l > 0.0f) || l > reach) return;
        const Eigen::Vector3f dn = d / l;
        bool ok;
        if (l <= gap) {
          ok = u[i].dot(dn) > ca && u[j].dot(-dn) > cb && u[i].dot(-u[j]) > cg;
        } else {
          // Beyond max_collinear_gap, the farther the jump, the closer to the line: the end and
          // crest directions may point at most straight_gap_offset x spacing to the side of the
          // other end.
          const float co = l <= collinear ? cc : std::max(cc, l / std::sqrt(l * l + offset * offset));
          ok = u[i].dot(dn) > co && u[j].dot(-dn) > co && u[i].dot(-u[j]) > ccg &&
               std::abs(dir.col(ends[i]).dot(dn)) > co && std::abs(dir.col(ends[j]).dot(dn)) > co;
        }
        if (ok) jumps.push_back({l, static_cast<int>(i), j});
      });
    std::sort(jumps.begin(), jumps.end(),
              [](const Jump& p, const Jump& q) { return std::tie(p.len, p.i, p.j) < std::tie(q.len, q.i, q.j); });
    UnionFind comp(m);
    for (int v = 0; v < m; ++v)
      for (const int w : g.adj[v]) comp.unite(v, w);
    for (const Jump& jp : jumps) {
      const int a = ends[jp.i], b = ends[jp.j];
      if (g.degree(a) != 1 || g.degree(b) != 1) continue;
      if (comp.find(a) == comp.find(b) && g.pathShorterThan(a, b, cycle_len)) continue;
      g.add(a, b);
      comp.unite(a, b);
    }
  }

  // ---- split at junctions (degree != 2) into polylines; what is left are pure cycles
  std::vector<std::vector<char>> used(m);
  for (int v = 0; v < m; ++v) used[v].assign(g.adj[v].size(), 0);
  auto mark = [&](int a, int b) {
    const auto ia = std::lower_bound(g.adj[a].begin(), g.adj[a].end(), b) - g.adj[a].begin();
    const auto ib = std::lower_bound(g.adj[b].begin(), g.adj[b].end(), a) - g.adj[b].begin();
    used[a][ia] = used[b][ib] = 1;
  };
  auto trace = [&](int start, int k0) {
    CrestPolyline pl;
    pl.points.push_back(start);
    int prev = start, cur = g.adj[start][k0];
    mark(prev, cur);
    pl.points.push_back(cur);
    while (g.degree(cur) == 2 && cur != start) {
      int k = 0;
      while (k < 2 && used[cur][k]) ++k;
      if (k == 2) break;
      const int next = g.adj[cur][k];
      mark(cur, next);
      pl.points.push_back(next);
      prev = cur;
      cur = next;
    }
    pl.closed = pl.points.front() == pl.points.back();
    return pl;
  };
  for (int v = 0; v < m; ++v) {
    if (g.degree(v) == 2 || g.degree(v) == 0) continue;
    for (int k = 0; k < g.degree(v); ++k)
      if (!used[v][k]) out.push_back(trace(v, k));
  }
  for (int v = 0; v < m; ++v)
    for (int k = 0; k < g.degree(v); ++k)
      if (!used[v][k]) out.push_back(trace(v, k));
  return out;
}

}  // namespace

std::vector<CrestPolyline> linkCrestPoints(const CrestPoints& cp, const CrestLineParams& params) {
  params.validate();
  std::vector<CrestPolyline> all;
  for (const CrestType t : {CrestType::Ridge, CrestType::Valley}) {
    std::vector<int> ids;
    for (int i = 0; i < cp.size(); ++i)
      if (cp.type[i] == t) ids.push_back(i);
    const int m = static_cast<int>(ids.size());
    Eigen::Matrix3Xf x(3, m), dir(3, m);
    Eigen::VectorXf s(m);
    for (int i = 0; i < m; ++i) {
      x.col(i) = cp.position.col(ids[i]);
      dir.col(i) = cp.direction.col(ids[i]);
      s[i] = cp.spacing[ids[i]];
    }
    for (CrestPolyline& pl : linkOneType(x, dir, s, params)) {
      for (int& v : pl.points) v = ids[v];
      all.push_back(std::move(pl));
    }
  }
  return all;
}

}  // namespace crest
