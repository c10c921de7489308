#include <algorithm>
#include <functional>
#include <map>
#include <unordered_set>
#include <tuple>
#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <nlohmann/json.hpp>

#include "chore/planner.hpp"
#include "quiet.hpp"

#ifndef CHORE_SOURCE_DIR
#define CHORE_SOURCE_DIR "."
#endif

namespace chore::planner {

using Eigen::Vector3d;
using nlohmann::json;


// ---- checking an OctoMap file before OctoMap reads it -------------------------------------
// OctoMap 1.9's readers trust the stream: past its end readBinaryNode goes on with whatever its
// uninitialized bytes hold (a 18 KB file grew 1.3 GB of nodes in 16 s under the fuzzer), neither
// reader bounds the depth (a full .ot of children bytes 0x01 recurses once per 5 bytes), and an
// unknown tree id is read as that tree's node type. So the header is parsed as OctoMap parses it
// and the node stream walked (an explicit stack, nothing allocated per node) first: the tree
// ends inside the file, within OctoMap's 16 levels, with as many nodes as the header says.
namespace {
constexpr int kTreeDepth = 16;
bool checkOctomapBytes(const std::string& b, bool full, std::string* why) {
  const std::string first = full ? "# Octomap OcTree file" : "# Octomap OcTree binary file";
  if (b.compare(0, first.size(), first) != 0) return *why = "does not begin with '" + first + "'", false;
  size_t p = b.find('\n');
  if (p == std::string::npos) return *why = "has no header", false;
  ++p;
  auto isSpace = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; };
  auto token = [&]() {
    while (p < b.size() && isSpace(b[p])) ++p;
    const size_t a = p;
    while (p < b.size() && !isSpace(b[p])) ++p;
    return b.substr(a, p - a);
  };
  auto skipLine = [&]() {
    while (p < b.size() && b[p] != '\n') ++p;
    if (p < b.size()) ++p;
  };
  std::string id;
  long long size = -1;
  double res = 0;
  bool data = false;
  for (int lines = 0; p < b.size() && !data && lines < 1000; ++lines) {
    const std::string t = token();
    if (t == "data") {
      skipLine();
      data = true;
    } else if (t == "id") {
      id = token();
    } else if (t == "size") {
      const std::string v = token();
      char* end = nullptr;
      size = std::strtoll(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || size < 0) return *why = "has a size that is not a count", false;
    } else if (t == "res") {
      const std::string v = token();
      char* end = nullptr;
      res = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0') return *why = "has a resolution that is not a number", false;
    } else {
      skipLine();  // a comment or a keyword OctoMap skips
    }
  }
  if (!data) return *why = "has no 'data' line ending its header", false;
  if (id != "OcTree") {
    bool plain = id.size() <= 40;
    for (char c : id) plain = plain && std::isalnum(static_cast<unsigned char>(c));
    return *why = "holds a tree of type '" + (plain ? id : std::string("?")) + "', not an OcTree", false;
  }
  if (!(res >= 0.001 && res <= 10)) return *why = "has a resolution outside [0.001, 10] m", false;
  if (size < 0) return *why = "gives no tree size", false;
  // the node stream: .bt two bytes per inner node (2 bits a child: 01 occupied leaf, 10 free
  // leaf, 11 inner), .ot a 4-byte value and a children byte per node
  struct Todo {
    int depth;
  };
  std::vector<Todo> stack = {{0}};
  long long nodes = 1;
  while (!stack.empty()) {
    const int depth = stack.back().depth;
    stack.pop_back();
    if (full) {
      if (p + 5 > b.size()) return *why = "ends inside its tree (node " + std::to_string(nodes) + ")", false;
      const unsigned char children = static_cast<unsigned char>(b[p + 4]);
      p += 5;
      if (children && depth >= kTreeDepth) return *why = "has nodes deeper than OctoMap's 16 levels", false;
      // (read depth first, child 0 first: the stack takes them in reverse)
      for (int i = 7; i >= 0; --i)
        if (children & (1u << i)) stack.push_back({depth + 1}), ++nodes;
    } else {
      if (p + 2 > b.size()) return *why = "ends inside its tree (node " + std::to_string(nodes) + ")", false;
      const unsigned bits = static_cast<unsigned char>(b[p]) | (static_cast<unsigned>(static_cast<unsigned char>(b[p + 1])) << 8);
      p += 2;
      for (int i = 7; i >= 0; --i) {
        const unsigned c = (bits >> (2 * i)) & 3u;
        if (c == 0) continue;
        ++nodes;
        if (c == 3) {
          if (depth + 1 >= kTreeDepth) return *why = "has nodes deeper than OctoMap's 16 levels", false;
          stack.push_back({depth + 1});
        }
      }
    }
    if (nodes > size) return *why = "holds more nodes than its header's size " + std::to_string(size), false;
  }
  if (nodes != size) return *why = "holds " + std::to_string(nodes) + " nodes, its header says " + std::to_string(size), false;
  return true;
}
}  // namespace

std::string defaultScenePath() { return std::string(CHORE_SOURCE_DIR) + "/data/homes/home.json"; }

SceneDescription loadSceneDescription(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw PlannerError(PlannerError::Input, "cannot read scene description '" + path + "'");
  json j;
  try {
    j = json::parse(f);
  } catch (const json::exception& e) {
    throw PlannerError(PlannerError::Input, "scene description '" + path + "' is not valid JSON");
  }
  auto v3 = [&](const json& a, const std::string& what) {
    if (!a.is_array() || a.size() != 3) throw PlannerError(PlannerError::Input, "scene '" + path + "': " + what + " must be [x, y, z]");
    Vector3d v(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
    if (!v.allFinite()) throw PlannerError(PlannerError::Input, "scene '" + path + "': " + what + " must be finite");
    return v;
  };
  try {
    SceneDescription s;
    s.name = j.value("name", "scene");
    s.min = v3(j.at("bounds").at("min"), "bounds.min");
    s.max = v3(j.at("bounds").at("max"), "bounds.max");
    s.resolution = j.value("resolution", 0.05);
    if (!(s.resolution >= 0.01 && s.resolution <= 0.5)) throw PlannerError(PlannerError::Input, "scene: resolution must be in [0.01, 0.5] m");
    if (!((s.max - s.min).array() > 0).all()) throw PlannerError(PlannerError::Input, "scene: bounds.max must exceed bounds.min");
    for (const auto& b : j.at("boxes")) {
      SceneBox x{b.at("name").get<std::string>(), v3(b.at("center"), "center"), v3(b.at("size"), "size"), b.value("yaw", 0.0)};
      if ((x.size.array() <= 0).any()) throw PlannerError(PlannerError::Input, "scene: box '" + x.name + "' needs a positive size");
      s.boxes.push_back(x);
    }
    return s;
  } catch (const json::exception& e) {
    throw PlannerError(PlannerError::Input, "scene description '" + path + "': " + e.what());
  }
}

namespace {
// The leaves in a metric box. OctoMap 1.9's leaf_bbx_iterator from metric bounds, when a bound
// lies outside the tree's key range, sets its tree to null but keeps the root on its stack, so
// it compares unequal to end and the first getSize() is a member call on null (SIGSEGV: a
// 151-byte .bt whose metric maximum is the key range's edge, found by fuzz_map). The bounds as
// keys clamped to the range, with the key constructor, which has no such path; inside the range
// they are the keys the metric constructor takes.
octomap::OcTreeKey clampedKey(const octomap::OcTree& t, const octomap::point3d& p) {
  const double f = 1.0 / t.getResolution();
  const double top = static_cast<double>((1u << t.getTreeDepth()) - 1), half = static_cast<double>(1u << (t.getTreeDepth() - 1));
  octomap::OcTreeKey k;
  for (unsigned i = 0; i < 3; ++i) {
    const double v = std::floor(f * p(i)) + half;  // OcTreeBaseImpl::coordToKey before its cast
    k[i] = static_cast<octomap::key_type>(v >= 0 ? (v <= top ? v : top) : 0.0);  // NaN: 0
  }
  return k;
}
octomap::OcTree::leaf_bbx_iterator leafsIn(const octomap::OcTree& t, const octomap::point3d& lo, const octomap::point3d& hi) {
  return t.begin_leafs_bbx(clampedKey(t, lo), clampedKey(t, hi));
}

// Calls f(key, depth, size, x, y, z) for every occupied leaf, descending only into nodes whose
// value (OctoMap keeps the largest of the children's in an inner node) is occupied: most leaves
// of a scan are free space, and this visits none of them.
template <class F>
void forEachOccupiedLeaf(const octomap::OcTree& t, F&& f) {
  const octomap::OcTreeNode* root = t.getRoot();
  if (!root || !t.isNodeOccupied(root)) return;
  const unsigned depth_max = t.getTreeDepth();
  const auto max_val = static_cast<octomap::key_type>(1u << (depth_max - 1));
  struct E {
    const octomap::OcTreeNode* n;
    octomap::OcTreeKey k;
    unsigned d;
  };
  std::vector<E> st{{root, octomap::OcTreeKey(max_val, max_val, max_val), 0}};
  while (!st.empty()) {
    const E e = st.back();
    st.pop_back();
    if (!t.nodeHasChildren(e.n) || e.d == depth_max) {
      const double size = t.getNodeSize(e.d);
      f(e.k, e.d, size, t.keyToCoord(e.k[0], e.d), t.keyToCoord(e.k[1], e.d), t.keyToCoord(e.k[2], e.d));
      continue;
    }
    const auto off = static_cast<octomap::key_type>(max_val >> (e.d + 1));
    for (int i = 7; i >= 0; --i) {
      if (!t.nodeChildExists(e.n, i)) continue;
      const octomap::OcTreeNode* c = t.getNodeChild(e.n, i);
      if (!t.isNodeOccupied(c)) continue;
      E ch{c, octomap::OcTreeKey(), e.d + 1};
      octomap::computeChildKey(i, off, e.k, ch.k);
      st.push_back(ch);
    }
  }
}
}  // namespace

struct Map::Impl {
  std::shared_ptr<octomap::OcTree> tree;
  Vector3d lo, hi;
  double res = 0.05;
  // column summary on the map's x-y grid: each column's occupied z intervals, merged and in
  // ascending order (CSR: column k's are iv[begin[k] .. begin[k + 1])). Not one hull from the
  // lowest to the highest voxel: a scanned map's column with a floor and a ceiling is free
  // between them, and the space under a table top is free below it.
  int nx = 0, ny = 0;
  std::vector<uint32_t> begin;
  std::vector<std::pair<float, float>> iv;
  size_t leaves = 0;
  MapReport report;
  // a map with a floor: the columns where the floor was seen (a node, free or occupied, in the
  // band [band_lo, band_hi] around it)
  bool has_floor = false;
  double band_lo = 0, band_hi = 0;
  std::vector<uint8_t> floor_known;

  bool occupied(size_t k, double z0, double z1) const {
    for (uint32_t a = begin[k]; a < begin[k + 1]; ++a)
      if (iv[a].first <= z1 && iv[a].second >= z0) return true;
    return false;
  }
  // the top of the column's highest occupied interval that starts below z (-inf: none): what a
  // top view shows of it; above the robot's height (a ceiling) nothing blocks the robot
  float top(size_t k, float z = 2.0f) const {
    for (uint32_t a = begin[k + 1]; a > begin[k]; --a)
      if (iv[a - 1].first < z) return iv[a - 1].second;
    return -INFINITY;
  }

  void buildColumns() {
    // at most 10 million columns (150 m square at 5 cm): the grid and each checker's tables of it
    // are allocated whole
    const double ncells = std::ceil((hi.x() - lo.x()) / res) * std::ceil((hi.y() - lo.y()) / res);
    if (!(ncells <= 1e7)) {
      char b[200];
      std::snprintf(b, sizeof b, "the map spans %.0f x %.0f m: %.3g columns at %.3g m (at most 10 million)", hi.x() - lo.x(), hi.y() - lo.y(),
                    ncells, res);
      throw PlannerError(PlannerError::Input, b);
    }
    nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / res));
    ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / res));
    const size_t n = static_cast<size_t>(nx) * ny;
    leaves = 0;
    floor_known.assign(has_floor ? n : 0, 0);
    auto cells = [&](double x, double y, double s, int& i0, int& i1, int& j0, int& j1) {
      i0 = std::max(0, static_cast<int>(std::floor((x - s - lo.x()) / res + 1e-9)));
      i1 = std::min(nx - 1, static_cast<int>(std::ceil((x + s - lo.x()) / res - 1e-9)) - 1);
      j0 = std::max(0, static_cast<int>(std::floor((y - s - lo.y()) / res + 1e-9)));
      j1 = std::min(ny - 1, static_cast<int>(std::ceil((y + s - lo.y()) / res - 1e-9)) - 1);
    };
    // each occupied leaf's z interval in every column it covers, bucketed by column: counted first
    // (and bounded, before anything is allocated for them: a few hundred bytes of large leaves
    // stacked high cover tens of millions of columns), then placed (a counting sort, linear in the
    // pieces; one sort of them all took seconds for a map of large leaves), then each column's few
    // by height
    constexpr size_t kMaxPieces = 40'000'000;  // 320 MB; a 150 m square flat at 5 cm with floor and ceiling is 20 M
    std::vector<uint32_t> at(n + 1, 0);
    size_t total = 0;
    forEachOccupiedLeaf(*tree, [&](const octomap::OcTreeKey&, unsigned, double size, double x, double y, double) {
      ++leaves;
      int i0, i1, j0, j1;
      cells(x, y, size / 2, i0, i1, j0, j1);
      if (i1 < i0 || j1 < j0 || total > kMaxPieces) return;
      total += static_cast<size_t>(i1 - i0 + 1) * (j1 - j0 + 1);
      if (total > kMaxPieces) return;
      for (int jj = j0; jj <= j1; ++jj)
        for (int i = i0; i <= i1; ++i) ++at[static_cast<size_t>(jj) * nx + i + 1];
    });
    if (total > kMaxPieces) {
      char b[200];
      std::snprintf(b, sizeof b, "the map's %zu occupied leaves cover more than %zu column pieces at %.3g m (its leaves stack too high)", leaves,
                    kMaxPieces, res);
      throw PlannerError(PlannerError::Input, b);
    }
    for (size_t k = 0; k < n; ++k) at[k + 1] += at[k];
    std::vector<std::pair<float, float>> byk(total);
    {
      std::vector<uint32_t> next(at.begin(), at.end() - 1);
      forEachOccupiedLeaf(*tree, [&](const octomap::OcTreeKey&, unsigned, double size, double x, double y, double z) {
        const double s = size / 2;
        int i0, i1, j0, j1;
        cells(x, y, s, i0, i1, j0, j1);
        for (int jj = j0; jj <= j1; ++jj)
          for (int i = i0; i <= i1; ++i) byk[next[static_cast<size_t>(jj) * nx + i]++] = {static_cast<float>(z - s), static_cast<float>(z + s)};
      });
    }
    if (has_floor) {  // a node at the floor's level, free or occupied: the floor seen there
      const octomap::point3d bmin(static_cast<float>(lo.x()), static_cast<float>(lo.y()), static_cast<float>(band_lo));
      const octomap::point3d bmax(static_cast<float>(hi.x()), static_cast<float>(hi.y()), static_cast<float>(band_hi));
      for (auto it = leafsIn(*tree, bmin, bmax), end = tree->end_leafs_bbx(); it != end; ++it) {
        const double s = it.getSize() / 2, z = it.getZ();
        if (!(z - s < band_hi && z + s > band_lo)) continue;
        int i0, i1, j0, j1;
        cells(it.getX(), it.getY(), s, i0, i1, j0, j1);
        for (int i = i0; i <= i1; ++i)
          for (int jj = j0; jj <= j1; ++jj) floor_known[static_cast<size_t>(jj) * nx + i] = 1;
      }
    }
    begin.assign(n + 1, 0);
    iv.clear();
    // voxels that touch (within a thousandth of the resolution) make one interval
    const float touch = static_cast<float>(1e-3 * res);
    for (size_t k = 0; k < n; ++k) {
      begin[k] = static_cast<uint32_t>(iv.size());
      if (at[k + 1] - at[k] > 1) std::sort(byk.begin() + at[k], byk.begin() + at[k + 1]);
      for (uint32_t p = at[k]; p < at[k + 1]; ++p) {
        if (static_cast<uint32_t>(iv.size()) > begin[k] && byk[p].first <= iv.back().second + touch)
          iv.back().second = std::max(iv.back().second, byk[p].second);
        else
          iv.emplace_back(byk[p].first, byk[p].second);
      }
    }
    begin[n] = static_cast<uint32_t>(iv.size());
  }
};

std::vector<SceneBox> Map::obstacleBoxes(const Eigen::Vector2d& center, double radius) const {
  const Impl& I = *impl_;
  const double r = I.res;
  // voxel grid of the region at the map's resolution
  // on the map's voxel grid
  auto snap = [&](double v, double o) { return o + std::floor((v - o) / r + 1e-9) * r; };
  const double x0 = std::max(I.lo.x(), snap(center.x() - radius, I.lo.x())), x1 = std::min(I.hi.x(), center.x() + radius);
  const double y0 = std::max(I.lo.y(), snap(center.y() - radius, I.lo.y())), y1 = std::min(I.hi.y(), center.y() + radius);
  const int nx = std::max(0, static_cast<int>(std::ceil((x1 - x0) / r))), ny = std::max(0, static_cast<int>(std::ceil((y1 - y0) / r)));
  const int nz = std::max(1, static_cast<int>(std::ceil((I.hi.z() - I.lo.z()) / r)));
  std::vector<char> occ(static_cast<size_t>(nx) * ny * nz, 0);
  auto idx = [&](int i, int j, int k) { return (static_cast<size_t>(k) * ny + j) * nx + i; };
  const octomap::point3d bmin(static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(I.lo.z()));
  const octomap::point3d bmax(static_cast<float>(x1), static_cast<float>(y1), static_cast<float>(I.hi.z()));
  for (auto it = leafsIn(*I.tree, bmin, bmax), end = I.tree->end_leafs_bbx(); it != end; ++it) {
    if (!I.tree->isNodeOccupied(*it)) continue;
    const double h = it.getSize() / 2;
    const int i0 = std::max(0, static_cast<int>(std::floor((it.getX() - h - x0) / r + 1e-6)));
    const int i1 = std::min(nx, static_cast<int>(std::ceil((it.getX() + h - x0) / r - 1e-6)));
    const int j0 = std::max(0, static_cast<int>(std::floor((it.getY() - h - y0) / r + 1e-6)));
    const int j1 = std::min(ny, static_cast<int>(std::ceil((it.getY() + h - y0) / r - 1e-6)));
    const int k0 = std::max(0, static_cast<int>(std::floor((it.getZ() - h - I.lo.z()) / r + 1e-6)));
    const int k1 = std::min(nz, static_cast<int>(std::ceil((it.getZ() + h - I.lo.z()) / r - 1e-6)));
    for (int k = k0; k < k1; ++k)
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) occ[idx(i, j, k)] = 1;
  }
  // z runs per column
  struct Run {
    int i0, i1, j0, j1, k0, k1;
  };
  std::vector<Run> runs;
  std::vector<std::vector<std::pair<int, int>>> col(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      for (int k = 0; k < nz;) {
        if (!occ[idx(i, j, k)]) {
          ++k;
          continue;
        }
        int e = k;
        while (e < nz && occ[idx(i, j, e)]) ++e;
        col[static_cast<size_t>(j) * nx + i].push_back({k, e});
        k = e;
      }
  // merge along x, then along y, runs with the same z extent
  std::vector<Run> rows;
  for (int j = 0; j < ny; ++j) {
    std::vector<Run> open;
    for (int i = 0; i <= nx; ++i) {
      std::vector<Run> next;
      const auto* c = i < nx ? &col[static_cast<size_t>(j) * nx + i] : nullptr;
      std::vector<char> used(c ? c->size() : 0, 0);
      for (auto& o : open) {
        bool cont = false;
        if (c)
          for (size_t q = 0; q < c->size(); ++q)
            if (!used[q] && (*c)[q].first == o.k0 && (*c)[q].second == o.k1) {
              used[q] = 1;
              o.i1 = i + 1;
              next.push_back(o);
              cont = true;
              break;
            }
        if (!cont) rows.push_back(o);
      }
      if (c)
        for (size_t q = 0; q < c->size(); ++q)
          if (!used[q]) next.push_back({i, i + 1, j, j + 1, (*c)[q].first, (*c)[q].second});
      open = next;
    }
  }
  std::sort(rows.begin(), rows.end(), [](const Run& a, const Run& b) {
    return std::tie(a.i0, a.i1, a.k0, a.k1, a.j0) < std::tie(b.i0, b.i1, b.k0, b.k1, b.j0);
  });
  for (const auto& rw : rows) {
    if (!runs.empty()) {
      Run& l = runs.back();
      if (l.i0 == rw.i0 && l.i1 == rw.i1 && l.k0 == rw.k0 && l.k1 == rw.k1 && l.j1 == rw.j0) {
        l.j1 = rw.j1;
        continue;
      }
    }
    runs.push_back(rw);
  }
  std::vector<SceneBox> out;
  for (const auto& b : runs) {
    SceneBox sb;
    sb.name = "voxels";
    const Vector3d lo(x0 + b.i0 * r, y0 + b.j0 * r, I.lo.z() + b.k0 * r), hi(x0 + b.i1 * r, y0 + b.j1 * r, I.lo.z() + b.k1 * r);
    sb.center = 0.5 * (lo + hi);
    sb.size = hi - lo;
    out.push_back(sb);
  }
  return out;
}

Map::Map() : impl_(std::make_unique<Impl>()) {}
Map::~Map() = default;
Map::Map(Map&&) noexcept = default;
Map& Map::operator=(Map&&) noexcept = default;

namespace {
void checkThreshold(double t) {
  if (!(t > 0.0 && t < 1.0)) throw PlannerError(PlannerError::Input, "occupancy threshold must be in (0, 1)");
}
}  // namespace

namespace {
// every voxel whose centre lies inside the (yawed) box marked occupied (lazily: the caller
// updates the inner nodes)
void markBox(octomap::OcTree& tree, double res, const SceneBox& b, bool occupied = true) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const double ex = 0.5 * (std::abs(c) * b.size.x() + std::abs(s) * b.size.y());
  const double ey = 0.5 * (std::abs(s) * b.size.x() + std::abs(c) * b.size.y());
  const Vector3d lo(b.center.x() - ex, b.center.y() - ey, b.center.z() - b.size.z() / 2);
  const Vector3d hi(b.center.x() + ex, b.center.y() + ey, b.center.z() + b.size.z() / 2);
  for (double x = std::floor(lo.x() / res) * res + res / 2; x < hi.x(); x += res)
    for (double y = std::floor(lo.y() / res) * res + res / 2; y < hi.y(); y += res)
      for (double z = std::floor(lo.z() / res) * res + res / 2; z < hi.z(); z += res) {
        const double dx = x - b.center.x(), dy = y - b.center.y();
        const double lx = c * dx + s * dy, ly = -s * dx + c * dy;
        if (std::abs(lx) > b.size.x() / 2 + 1e-9 || std::abs(ly) > b.size.y() / 2 + 1e-9) continue;
        if (occupied)
          tree.updateNode(octomap::point3d(x, y, z), true, true);
        else if (const octomap::OcTreeNode* n = tree.search(x, y, z); n && tree.isNodeOccupied(n))
          tree.setNodeValue(octomap::point3d(x, y, z), tree.getClampingThresMinLog(), true);
      }
}
}  // namespace

Map Map::fromScene(const SceneDescription& scene, double occupancy_threshold) {
  checkThreshold(occupancy_threshold);
  Map m;
  Impl& I = *m.impl_;
  I.res = scene.resolution;
  I.lo = scene.min;
  I.hi = scene.max;
  I.tree = std::make_shared<octomap::OcTree>(I.res);
  I.tree->setOccupancyThres(occupancy_threshold);
  for (const auto& b : scene.boxes) markBox(*I.tree, I.res, b);
  I.tree->updateInnerOccupancy();
  I.tree->prune();
  I.buildColumns();
  return m;
}

void Map::addBoxes(const std::vector<SceneBox>& boxes) {
  for (const auto& b : boxes)
    if (!b.center.allFinite() || !b.size.allFinite() || !(b.size.minCoeff() > 0) || !std::isfinite(b.yaw) || b.size.maxCoeff() > 100)
      throw PlannerError(PlannerError::Input, "box '" + b.name + "': centre, size and yaw must be finite, the size in (0, 100] m");
  if (boxes.empty()) return;
  Impl& I = *impl_;
  if (I.tree.use_count() > 1) I.tree = std::make_shared<octomap::OcTree>(*I.tree);  // others keep theirs
  for (const auto& b : boxes) markBox(*I.tree, I.res, b);
  I.tree->updateInnerOccupancy();
  I.tree->prune();
  I.buildColumns();
}

namespace {

using TreePtr = std::shared_ptr<octomap::OcTree>;
using KeySet = std::unordered_set<octomap::OcTreeKey, octomap::OcTreeKey::KeyHash>;

constexpr double kMaxUnknownVoxels = 1e8;

void checkOptions(const MapOptions& o) {
  checkThreshold(o.occupancy_threshold);
  auto finite = [](double v, double lim) { return std::isfinite(v) && std::abs(v) <= lim; };
  if (!finite(o.x, 1e4) || !finite(o.y, 1e4) || !finite(o.yaw, 100) || (o.z && !finite(*o.z, 1e4)))
    throw PlannerError(PlannerError::Input, "map origin: x, y, z must be finite and within 10 km, yaw finite [rad]");
  if (o.floor_z && !finite(*o.floor_z, 1e4)) throw PlannerError(PlannerError::Input, "floor z must be finite and within 10 km");
  if (o.floor_clearance && !(*o.floor_clearance >= 0 && *o.floor_clearance <= 0.5))
    throw PlannerError(PlannerError::Input, "floor clearance must be in [0, 0.5] m");
  if (o.speckle_voxels < 0 || o.speckle_voxels > 1000) throw PlannerError(PlannerError::Input, "speckle size must be in [0, 1000] voxels");
}

// Stage 1: the floor's level. Per layer of voxels (the tree's z keys), the share of the x-y extent
// its occupied voxels cover; the lowest pair of adjacent layers that together cover >= 40 % is the
// floor (a noisy floor splits over two), its level their coverage-weighted mean centre.
bool estimateFloor(const octomap::OcTree& t, double& z, double& share) {
  double x0, y0, z0, x1, y1, z1;
  t.getMetricMin(x0, y0, z0);
  t.getMetricMax(x1, y1, z1);
  const double res = t.getResolution();
  const double extent = std::max(1.0, (x1 - x0) * (y1 - y0) / (res * res));
  std::vector<double> cover(65537, 0.0);  // z key -> voxels (x-y cells) in that layer
  forEachOccupiedLeaf(t, [&](const octomap::OcTreeKey&, unsigned, double size, double, double, double z) {
    const int n = static_cast<int>(std::lround(size / res));
    const int k0 = static_cast<int>(t.coordToKey(z - size / 2 + res / 2));
    for (int k = 0; k < n && k0 + k < 65536; ++k) cover[k0 + k] += double(n) * n;
  });
  for (size_t k = 0; k + 1 < cover.size(); ++k) {
    const double here = cover[k], up = cover[k + 1];
    if (here == 0 || (here + up) / extent < 0.4) continue;
    const double c0 = t.keyToCoord(static_cast<octomap::key_type>(k)), c1 = c0 + res;
    z = (here * c0 + up * c1) / (here + up);
    share = std::min(1.0, (here + up) / extent);
    return true;
  }
  return false;
}

bool hasFree(const octomap::OcTree& t) {
  for (auto it = t.begin_leafs(), e = t.end_leafs(); it != e; ++it)
    if (!t.isNodeOccupied(*it)) return true;
  return false;
}

// Child i of a node whose children are w keys wide from key0: its first keys (c0), and whether
// it meets the key box [a, b] (inclusive; *inside: it lies in it whole).
bool childInBox(const unsigned* key0, unsigned w, unsigned i, const octomap::OcTreeKey& a, const octomap::OcTreeKey& b, unsigned* c0,
                bool* inside) {
  bool apart = false;
  *inside = true;
  for (int ax = 0; ax < 3; ++ax) {
    c0[ax] = key0[ax] + ((i >> ax) & 1u) * w;
    const unsigned c1 = c0[ax] + w - 1;
    apart |= c0[ax] > b[ax] || c1 < a[ax];
    *inside &= c0[ax] >= a[ax] && c1 <= b[ax];
  }
  return !apart;
}

// Every voxel of the key box [a, b] (inclusive) set to value, as the largest nodes the box holds
// whole (what was there overwritten, what lies outside kept); the tree must have a root.
void setBox(octomap::OcTree& t, const octomap::OcTreeKey& a, const octomap::OcTreeKey& b, float value) {
  const unsigned depth_max = t.getTreeDepth();
  auto set = [&](auto& self, octomap::OcTreeNode* node, unsigned d, const unsigned* key0) -> void {
    const unsigned w = 1u << (depth_max - d - 1);  // the children's width in keys
    for (unsigned i = 0; i < 8; ++i) {
      unsigned c0[3];
      bool inside;
      if (!childInBox(key0, w, i, a, b, c0, &inside)) continue;
      if (inside) {
        if (!t.nodeChildExists(node, i)) {
          t.createNodeChild(node, i)->setLogOdds(value);
        } else if (octomap::OcTreeNode* c = t.getNodeChild(node, i); !t.nodeHasChildren(c)) {
          c->setLogOdds(value);
        } else {  // its subtree set throughout, then merged into one leaf (OctoMap deletes no subtree)
          self(self, c, d + 1, c0);
          t.pruneNode(c);
        }
        continue;
      }
      octomap::OcTreeNode* c;
      if (!t.nodeChildExists(node, i)) {
        c = t.createNodeChild(node, i);  // unknown space: its children outside the box stay unknown
      } else {
        c = t.getNodeChild(node, i);
        if (!t.nodeHasChildren(c)) t.expandNode(c);  // a leaf: its value stays outside the box
      }
      self(self, c, d + 1, c0);
      t.pruneNode(c);
    }
  };
  const unsigned root0[3] = {0, 0, 0};
  set(set, t.getRoot(), 0, root0);
}

// Stage 3: the tree moved into the home's frame. A quarter turn and a move by whole voxels take
// each leaf to a box of voxels, set as the largest nodes it holds whole (its faces cost, not its
// volume); else each occupied voxel (a larger leaf: each voxel it holds) is re-inserted at its
// moved centre, with 8 samples of it when the yaw is not a quarter turn (a rotated wall keeps no
// gaps). Free voxels only when unknown space counts occupied (then what was seen free must stay
// free).
// (At most kMaxMovedVoxels voxels set: a few bytes of a file can hold a leaf of billions.)
constexpr double kMaxMovedVoxels = 1e7;
TreePtr moved(const octomap::OcTree& t, double x, double y, double z, double yaw, bool with_free, const std::string& path) {
  const double res = t.getResolution();
  const double q = yaw / (M_PI / 2);
  const bool quarter = std::abs(q - std::round(q)) < 1e-9;
  const double off[3] = {x / res, y / res, z / res};
  bool whole = quarter;
  for (double o : off) whole &= std::abs(o - std::round(o)) < 1e-6 && std::abs(o) < 65536;
  // whole: the move's alignment, the largest power of two dividing every offset (a box's faces lie
  // on that grid: its nodes there and coarser)
  long align = 1L << 16;
  if (whole)
    for (double o : off)
      if (const long k = std::lround(o); k != 0) align = std::min(align, k & -k);
  auto samples = [&](bool occupied) { return quarter || !occupied ? 1 : 2; };  // an axis, per voxel
  {
    double voxels = 0;
    for (auto it = t.begin_leafs(), e = t.end_leafs(); it != e && voxels <= kMaxMovedVoxels; ++it) {
      const bool o = t.isNodeOccupied(*it);
      if (!o && !with_free) continue;
      const double n = std::round(it.getSize() / res);
      if (whole) {
        const double f = n / std::min<double>(n, static_cast<double>(align));  // the box's width in its face nodes
        voxels += f <= 1 ? 1 : 6 * f * f;
      } else {
        voxels += std::pow(n * samples(o), 3);
      }
    }
    if (voxels > kMaxMovedVoxels)
      throw PlannerError(PlannerError::Input, "map file '" + path + "': moving it into the home's frame sets more than " +
                                                  std::to_string(static_cast<long long>(kMaxMovedVoxels)) +
                                                  " voxels: give its floor and origin so that it needs no move (--floor-z, --map-origin), or crop it");
  }
  auto out = std::make_shared<octomap::OcTree>(res);
  out->setOccupancyThres(t.getOccupancyThres());
  const double c = std::cos(yaw), s = std::sin(yaw);
  const float occ = out->getClampingThresMaxLog(), fr = out->getClampingThresMinLog();
  const int turns = ((static_cast<int>(std::lround(q)) % 4) + 4) % 4;
  for (int pass = 0; pass < 2; ++pass)  // free first, occupied over it
    for (auto it = t.begin_leafs(), e = t.end_leafs(); it != e; ++it) {
      const bool o = t.isNodeOccupied(*it);
      if ((pass == 0) == o || (!o && !with_free)) continue;
      const int n = static_cast<int>(std::lround(it.getSize() / res));
      const double h = it.getSize() / 2;
      if (whole) {
        // the leaf's voxel indices (floor(coordinate / res)) turned a quarter at a time,
        // (i, j) -> (-j - 1, i), and moved
        long lo[3], hi[3];
        for (int ax = 0; ax < 3; ++ax) {
          const double cen = ax == 0 ? it.getX() : ax == 1 ? it.getY() : it.getZ();
          lo[ax] = std::lround((cen - h) / res), hi[ax] = lo[ax] + n - 1;
        }
        for (int k = 0; k < turns; ++k) {
          const long l0 = lo[0], h0 = hi[0];
          lo[0] = -hi[1] - 1, hi[0] = -lo[1] - 1;
          lo[1] = l0, hi[1] = h0;
        }
        octomap::OcTreeKey ka, kb;
        bool inside = true;
        for (int ax = 0; ax < 3; ++ax) {
          const long k = std::lround(off[ax]);
          const long a = std::max(0L, lo[ax] + k + 32768), b = std::min(65535L, hi[ax] + k + 32768);
          inside &= a <= b;
          ka[ax] = static_cast<octomap::key_type>(std::min(a, 65535L)), kb[ax] = static_cast<octomap::key_type>(std::max(b, 0L));
        }
        if (!inside) continue;
        // (a voxel, and the first box's first voxel, which makes the root: set as OctoMap does)
        if (!out->getRoot() || ka == kb) out->setNodeValue(ka, o ? occ : fr, true);
        if (!(ka == kb)) setBox(*out, ka, kb, o ? occ : fr);
        continue;
      }
      const int sub = samples(o);
      for (int i = 0; i < n * sub; ++i)
        for (int j = 0; j < n * sub; ++j)
          for (int k = 0; k < n * sub; ++k) {
            const double d = res / sub;
            const double px = it.getX() - h + (i + 0.5) * d, py = it.getY() - h + (j + 0.5) * d, pz = it.getZ() - h + (k + 0.5) * d;
            const octomap::point3d p(static_cast<float>(x + c * px - s * py), static_cast<float>(y + s * px + c * py), static_cast<float>(z + pz));
            out->setNodeValue(p, o ? occ : fr, true);
          }
    }
  out->updateInnerOccupancy();
  return out;
}

// Stage 2: occupied clusters (26-connected, at the finest level) of fewer than n voxels, each
// surrounded by space seen free, cleared: a return in mid-air. A cluster that reaches a larger
// occupied leaf (a pruned solid) or unknown space is no speckle (a surface seen sparsely, far from
// every sensor pose, is dots with unknown space between them; a map drawn from boxes records no
// free space at all).
void clearSpeckles(octomap::OcTree& t, int n, MapReport& r) {
  if (n <= 1) return;
  // the finest occupied voxels: a bit per voxel of their bounding box (a hash set where that box
  // would take more than 64 MB)
  std::vector<octomap::OcTreeKey> keys;
  forEachOccupiedLeaf(t, [&](const octomap::OcTreeKey& k, unsigned d, double, double, double, double) {
    if (d == t.getTreeDepth()) keys.push_back(k);
  });
  if (keys.empty()) return;
  octomap::OcTreeKey kmin = keys.front(), kmax = keys.front();
  for (const auto& k : keys)
    for (int a = 0; a < 3; ++a) kmin[a] = std::min(kmin[a], k[a]), kmax[a] = std::max(kmax[a], k[a]);
  const size_t nx = kmax[0] - kmin[0] + 3, ny = kmax[1] - kmin[1] + 3, nz = kmax[2] - kmin[2] + 3;  // a voxel of border
  const bool dense = nx * ny * nz <= (size_t(64) << 23);
  std::vector<uint64_t> bits(dense ? (nx * ny * nz + 63) / 64 : 0);
  auto bit = [&](const octomap::OcTreeKey& k) { return ((k[2] - kmin[2] + 1) * ny + (k[1] - kmin[1] + 1)) * nx + (k[0] - kmin[0] + 1); };
  KeySet sparse;
  for (const auto& k : keys)
    if (dense) bits[bit(k) / 64] |= uint64_t(1) << (bit(k) % 64);
    else sparse.insert(k);
  auto isFine = [&](const octomap::OcTreeKey& k) {
    if (!dense) return sparse.count(k) > 0;
    for (int a = 0; a < 3; ++a)
      if (k[a] + 1 < kmin[a] || k[a] > kmax[a] + 1) return false;
    const size_t b = bit(k);
    return ((bits[b / 64] >> (b % 64)) & 1) != 0;
  };
  auto notFree = [&](const octomap::OcTreeKey& k) {  // occupied (a larger leaf) or unknown
    const octomap::OcTreeNode* nd = t.search(k);
    return !nd || t.isNodeOccupied(nd);
  };
  auto neighbour = [](const octomap::OcTreeKey& k, int dx, int dy, int dz) {
    return octomap::OcTreeKey(static_cast<octomap::key_type>(k[0] + dx), static_cast<octomap::key_type>(k[1] + dy),
                              static_cast<octomap::key_type>(k[2] + dz));
  };
  std::vector<octomap::OcTreeKey> clear, cluster;
  KeySet cleared;
  for (const auto& k0 : keys) {
    // most voxels lie on a surface: n - 1 occupied neighbours make the cluster large enough
    int occ = 0;
    for (int dz = -1; dz <= 1 && occ < n - 1; ++dz)
      for (int dy = -1; dy <= 1 && occ < n - 1; ++dy)
        for (int dx = -1; dx <= 1 && occ < n - 1; ++dx)
          if ((dx || dy || dz) && isFine(neighbour(k0, dx, dy, dz))) ++occ;
    if (occ >= n - 1) continue;
    // else its cluster, breadth first, until it is large enough or touches unknown space or a
    // larger occupied leaf (then no speckle either)
    cluster.assign(1, k0);
    bool keep = false;
    for (size_t q = 0; q < cluster.size() && !keep; ++q)
      for (int dz = -1; dz <= 1 && !keep; ++dz)
        for (int dy = -1; dy <= 1 && !keep; ++dy)
          for (int dx = -1; dx <= 1 && !keep; ++dx) {
            if (!dx && !dy && !dz) continue;
            const octomap::OcTreeKey m = neighbour(cluster[q], dx, dy, dz);
            if (std::find(cluster.begin(), cluster.end(), m) != cluster.end()) continue;
            if (isFine(m)) {
              cluster.push_back(m);
              if (static_cast<int>(cluster.size()) >= n) keep = true;
            } else if (notFree(m)) {
              keep = true;
            }
          }
    // (each of its voxels finds the same cluster: counted and cleared once)
    if (keep || cleared.count(k0)) continue;
    cleared.insert(cluster.begin(), cluster.end());
    clear.insert(clear.end(), cluster.begin(), cluster.end());
    ++r.speckle_clusters;
  }
  const float fr = t.getClampingThresMinLog();
  for (const auto& k : clear) t.setNodeValue(k, fr, true);
  r.speckle_voxels = clear.size();
  if (!clear.empty()) t.updateInnerOccupancy();
}

// Stage 4: the occupied voxels whose top lies at most `top` (the floor plus its clearance) cleared.
// A leaf clears the layers of its voxels below `top`, counted first and bounded (at most
// kMaxMovedVoxels; a few bytes of a file can hold a leaf of billions of voxels reaching down
// there), and only those layers are visited (the loop over a leaf's whole cube ran for minutes
// on a 151-byte .bt).
size_t clearFloor(octomap::OcTree& t, double top, const std::string& path) {
  double x0, y0, z0, x1, y1, z1;
  t.getMetricMin(x0, y0, z0);
  t.getMetricMax(x1, y1, z1);
  if (z0 >= top) return 0;
  const double res = t.getResolution();
  struct Part {
    double x, y, z, h;  // the leaf's centre and half size
    long n, layers;     // voxels an axis, layers below top
  };
  std::vector<Part> parts;
  double voxels = 0;
  const octomap::point3d bmin(static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(z0));
  const octomap::point3d bmax(static_cast<float>(x1), static_cast<float>(y1), static_cast<float>(top));
  for (auto it = leafsIn(t, bmin, bmax), e = t.end_leafs_bbx(); it != e; ++it) {
    if (!t.isNodeOccupied(*it)) continue;
    const long n = std::lround(it.getSize() / res);
    const double h = it.getSize() / 2;
    long layers = 0;  // the voxel centres zc rise with k: the first one above top ends them
    while (layers < n && !(it.getZ() - h + (layers + 0.5) * res + res / 2 > top + 1e-6)) ++layers;
    if (layers == 0) continue;
    voxels += static_cast<double>(n) * static_cast<double>(n) * static_cast<double>(layers);
    if (voxels > kMaxMovedVoxels) {
      char b[200];
      std::snprintf(b, sizeof b, "clearing its floor band (up to z = %.3g m) sets more than %lld voxels", top,
                    static_cast<long long>(kMaxMovedVoxels));
      throw PlannerError(PlannerError::Input, "map file '" + path + "': " + b +
                                                  " (the map's leaves at the floor hold that many); give the floor's height (--floor-z) or crop the map");
    }
    parts.push_back({it.getX(), it.getY(), it.getZ(), h, n, layers});
  }
  std::vector<octomap::OcTreeKey> clear;
  clear.reserve(static_cast<size_t>(voxels));
  for (const Part& p : parts)
    for (long i = 0; i < p.n; ++i)
      for (long j = 0; j < p.n; ++j)
        for (long k = 0; k < p.layers; ++k)
          clear.push_back(t.coordToKey(p.x - p.h + (i + 0.5) * res, p.y - p.h + (j + 0.5) * res, p.z - p.h + (k + 0.5) * res));
  const float fr = t.getClampingThresMinLog();
  for (const auto& k : clear) t.setNodeValue(k, fr, true);
  if (!clear.empty()) t.updateInnerOccupancy();
  return clear.size();
}

// Stage 5: the box's unknown space (where the tree has no node) set occupied, as whole cubes:
// a missing child that lies inside the box becomes one occupied leaf of its size, one that
// straddles the box's side is made and filled below. The nodes made grow with the box's
// surface and with the known space's, not with the box's volume (a voxel at a time, a 5 KB
// file declaring a large box took 8 s and 1.4 GB). Returns the voxels filled.
size_t fillUnknown(octomap::OcTree& t, const Vector3d& lo, const Vector3d& hi) {
  const double res = t.getResolution();
  const float occ = t.getClampingThresMaxLog();
  const octomap::OcTreeKey a = t.coordToKey(lo.x() + res / 2, lo.y() + res / 2, lo.z() + res / 2);
  const octomap::OcTreeKey b = t.coordToKey(hi.x() - res / 2, hi.y() - res / 2, hi.z() - res / 2);
  const unsigned depth_max = t.getTreeDepth();
  size_t filled = 0;
  // a node at depth d covers 2^(depth_max - d) keys an axis from key0
  auto fill = [&](auto& self, octomap::OcTreeNode* node, unsigned d, const unsigned* key0) -> void {
    const unsigned w = 1u << (depth_max - d - 1);  // the children's width in keys
    for (unsigned i = 0; i < 8; ++i) {
      unsigned c0[3];
      bool inside;
      if (!childInBox(key0, w, i, a, b, c0, &inside)) continue;
      if (!t.nodeChildExists(node, i)) {
        octomap::OcTreeNode* c = t.createNodeChild(node, i);
        if (inside) {
          c->setLogOdds(occ);
          filled += static_cast<size_t>(w) * w * w;
        } else {
          self(self, c, d + 1, c0);
          t.pruneNode(c);
        }
      } else if (octomap::OcTreeNode* c = t.getNodeChild(node, i); t.nodeHasChildren(c)) {
        self(self, c, d + 1, c0);
        t.pruneNode(c);  // eight equal leaves into one, bottom up (OctoMap's prune() stops at
                         // the first depth where nothing merges: the cubes filled merge higher)
      }  // (a leaf: known space, whatever its size)
    }
  };
  const unsigned root0[3] = {0, 0, 0};
  if (t.getRoot() && a[0] <= b[0] && a[1] <= b[1] && a[2] <= b[2]) fill(fill, t.getRoot(), 0, root0);
  if (filled) t.updateInnerOccupancy();
  return filled;
}

}  // namespace

Map Map::withCleared(const std::vector<SceneBox>& boxes) const {
  for (const auto& b : boxes)
    if (!b.center.allFinite() || !b.size.allFinite() || !(b.size.minCoeff() > 0) || !std::isfinite(b.yaw) || b.size.maxCoeff() > 100)
      throw PlannerError(PlannerError::Input, "box '" + b.name + "': centre, size and yaw must be finite, the size in (0, 100] m");
  Map m;
  Impl& I = *m.impl_;
  const Impl& S = *impl_;
  I.tree = std::make_shared<octomap::OcTree>(*S.tree);
  I.lo = S.lo, I.hi = S.hi, I.res = S.res, I.report = S.report;
  I.has_floor = S.has_floor, I.band_lo = S.band_lo, I.band_hi = S.band_hi;
  for (const auto& b : boxes) markBox(*I.tree, I.res, b, false);
  I.tree->updateInnerOccupancy();
  I.tree->prune();
  I.buildColumns();
  return m;
}

Map Map::load(const std::string& path, double occupancy_threshold) {
  MapOptions o;
  o.occupancy_threshold = occupancy_threshold;
  return load(path, o);
}

namespace {
// the file's bytes, checked (checkOctomapBytes); PlannerError(Input) naming what is wrong
std::string checkedOctomap(const std::string& path, bool full) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw PlannerError(PlannerError::Input, "cannot read map file '" + path + "'");
  std::ostringstream ss;
  ss << f.rdbuf();
  std::string why;
  std::string b = ss.str();
  if (!checkOctomapBytes(b, full, &why))
    throw PlannerError(PlannerError::Input, "map file '" + path + "' is not a readable OctoMap (" + (full ? ".ot" : ".bt") + "): it " + why);
  return b;
}
}  // namespace

Map Map::load(const std::string& path, const MapOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  checkOptions(opt);
  if (!std::filesystem::exists(path)) throw PlannerError(PlannerError::Input, "map file '" + path + "' does not exist");
  if (std::filesystem::file_size(path) == 0) throw PlannerError(PlannerError::Input, "map file '" + path + "' is empty");
  Map m;
  Impl& I = *m.impl_;
  MapReport& r = I.report;
  auto lap = [&r, t = t_start](const char* stage) mutable {
    const auto now = std::chrono::steady_clock::now();
    r.stage_ms.emplace_back(stage, std::chrono::duration<double, std::milli>(now - t).count());
    t = now;
  };
  const std::string ext = std::filesystem::path(path).extension();
  if (ext == ".bt") {
    auto t = std::make_shared<octomap::OcTree>(0.05);
    std::istringstream f(checkedOctomap(path, false));
    // octomap reports on std::cout; keep stdout for our output (JSON may go there)
    std::ostringstream sink;
    std::streambuf* old = std::cout.rdbuf(sink.rdbuf());
    std::streambuf* old_err = std::cerr.rdbuf(sink.rdbuf());
    const bool ok = t->readBinary(f);
    std::cout.rdbuf(old);
    std::cerr.rdbuf(old_err);
    if (!ok) throw PlannerError(PlannerError::Input, "map file '" + path + "' is not a readable OctoMap (.bt)");
    I.tree = t;
  } else if (ext == ".ot") {
    std::istringstream in(checkedOctomap(path, true));
    std::ostringstream sink;
    std::streambuf* old = std::cout.rdbuf(sink.rdbuf());
    std::streambuf* old_err = std::cerr.rdbuf(sink.rdbuf());
    std::unique_ptr<octomap::AbstractOcTree> a(octomap::AbstractOcTree::read(in));
    std::cout.rdbuf(old);
    std::cerr.rdbuf(old_err);
    auto* t = dynamic_cast<octomap::OcTree*>(a.get());
    if (!t) throw PlannerError(PlannerError::Input, "map file '" + path + "' is not a readable OcTree (.ot)");
    a.release();
    I.tree.reset(t);
  } else {
    throw PlannerError(PlannerError::Input, "map file '" + path + "': expected .bt or .ot");
  }
  if (I.tree->size() == 0) throw PlannerError(PlannerError::Input, "map file '" + path + "' holds an empty octree");
  I.tree->setOccupancyThres(opt.occupancy_threshold);
  lap("read");
  I.tree->prune();  // a binary map may come unpruned: free space as millions of leaves
  I.res = I.tree->getResolution();
  {  // unknown space as occupied over a map's whole box is bounded work only for a bounded box
    double x0, y0, z0, x1, y1, z1;
    I.tree->getMetricMin(x0, y0, z0);
    I.tree->getMetricMax(x1, y1, z1);
    const double voxels = std::ceil((x1 - x0) / I.res) * std::ceil((y1 - y0) / I.res) * std::ceil((z1 - z0) / I.res);
    if (opt.unknown_occupied && !(voxels <= kMaxUnknownVoxels))
      throw PlannerError(PlannerError::Input, "map file '" + path + "': unknown space as occupied over " +
                                                  std::to_string(static_cast<long long>(voxels)) + " voxels (at most 100 million): crop the map");
  }
  r.file = true;
  lap("prune");
  // 1. the floor
  bool floor = false;
  if (opt.floor_z) {
    floor = true;
    r.floor = "given";
    r.floor_z = *opt.floor_z;
  } else if (estimateFloor(*I.tree, r.floor_z, r.floor_share)) {
    floor = true;
    r.floor = "estimated";
  }
  // 2. the frame
  r.x = opt.x, r.y = opt.y, r.yaw = opt.yaw;
  // (without a given z the floor moves to 0 by whole voxels: a voxel's key shifts exactly, and
  // the half voxel or less left over is within the floor band)
  r.z = opt.z ? *opt.z : (floor ? -std::round(r.floor_z / I.res) * I.res : 0.0);
  if (r.z == 0) r.z = 0;  // not -0
  lap("floor");
  const bool free_recorded = hasFree(*I.tree);
  if (opt.unknown_occupied && !free_recorded)
    throw PlannerError(PlannerError::Input, "map file '" + path + "' records no free space (a map drawn from boxes): unknown space cannot count as occupied");
  // 3. speckles (in the map's frame: moving it keeps the free space only when it is needed)
  clearSpeckles(*I.tree, opt.speckle_voxels, r);
  lap("speckle");
  if (r.x != 0 || r.y != 0 || r.z != 0 || r.yaw != 0) I.tree = moved(*I.tree, r.x, r.y, r.z, r.yaw, opt.unknown_occupied, path);
  lap("frame");
  // 4. the floor band
  r.floor_clearance = opt.floor_clearance ? *opt.floor_clearance : I.res + 0.04;
  const double floor_home = r.floor_z + r.z;
  if (floor) {
    r.floor_voxels = clearFloor(*I.tree, floor_home + r.floor_clearance, path);
    I.has_floor = true;
    I.band_lo = floor_home - I.res, I.band_hi = floor_home + r.floor_clearance;
  }
  lap("floor band");
  double x0, y0, z0, x1, y1, z1;
  I.tree->getMetricMin(x0, y0, z0);
  I.tree->getMetricMax(x1, y1, z1);
  I.lo = Vector3d(x0, y0, std::min(0.0, z0));
  I.hi = Vector3d(x1, y1, z1);
  // 5. unknown space
  if (opt.unknown_occupied) {
    r.unknown = "occupied";
    const double band = floor ? floor_home + r.floor_clearance : I.lo.z();
    r.unknown_voxels = fillUnknown(*I.tree, Vector3d(I.lo.x(), I.lo.y(), std::max(band, I.lo.z())), I.hi);
  }
  lap("unknown");
  I.tree->prune();
  try {
    I.buildColumns();
  } catch (const PlannerError& e) {
    throw PlannerError(PlannerError::Input, "map file '" + path + "': " + e.what());
  }
  lap("columns");
  if (I.leaves == 0) throw PlannerError(PlannerError::Input, "map file '" + path + "' has no occupied cells");
  return m;
}

const MapReport& Map::report() const { return impl_->report; }

void Map::save(const std::string& path) const {
  bool ok;
  {
    const QuietOctomap quiet;
    std::ofstream f(path, std::ios::binary);
    ok = f && impl_->tree->writeBinary(f) && (f.close(), !f.fail());
  }
  if (!ok) throw PlannerError(PlannerError::Input, "cannot write map '" + path + "'");
}

const octomap::OcTree& Map::octree() const { return *impl_->tree; }
std::shared_ptr<const octomap::OcTree> Map::sharedOctree() const { return impl_->tree; }
double Map::resolution() const { return impl_->res; }
Vector3d Map::min() const { return impl_->lo; }
Vector3d Map::max() const { return impl_->hi; }
size_t Map::occupiedLeaves() const { return impl_->leaves; }

bool Map::columnOccupied(double x, double y, double z0, double z1) const {
  const Impl& I = *impl_;
  const int i = static_cast<int>(std::floor((x - I.lo.x()) / I.res)), j = static_cast<int>(std::floor((y - I.lo.y()) / I.res));
  if (i < 0 || j < 0 || i >= I.nx || j >= I.ny) return false;
  return I.occupied(static_cast<size_t>(j) * I.nx + i, z0, z1);
}

bool Map::floorKnown(double x, double y) const {
  const Impl& I = *impl_;
  if (!I.has_floor) return true;
  const int i = static_cast<int>(std::floor((x - I.lo.x()) / I.res)), j = static_cast<int>(std::floor((y - I.lo.y()) / I.res));
  if (i < 0 || j < 0 || i >= I.nx || j >= I.ny) return false;
  return I.floor_known[static_cast<size_t>(j) * I.nx + i] != 0;
}

bool Map::columnsOccupied(double x0, double y0, double x1, double y1, double z0, double z1) const {
  const Impl& I = *impl_;
  const int i0 = std::max(0, static_cast<int>(std::floor((x0 - I.lo.x()) / I.res)));
  const int j0 = std::max(0, static_cast<int>(std::floor((y0 - I.lo.y()) / I.res)));
  const int i1 = std::min(I.nx - 1, static_cast<int>(std::floor((x1 - I.lo.x()) / I.res)));
  const int j1 = std::min(I.ny - 1, static_cast<int>(std::floor((y1 - I.lo.y()) / I.res)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      if (I.occupied(static_cast<size_t>(j) * I.nx + i, z0, z1)) return true;
    }
  return false;
}

Map::ColumnTable Map::columnTable(double z0, double z1) const {
  const Impl& I = *impl_;
  ColumnTable t;
  t.lox = I.lo.x(), t.loy = I.lo.y(), t.res = I.res, t.nx = I.nx, t.ny = I.ny;
  t.sat.assign(static_cast<size_t>(I.nx + 1) * (I.ny + 1), 0);
  const size_t w = static_cast<size_t>(I.nx) + 1;
  for (int j = 0; j < I.ny; ++j)
    for (int i = 0; i < I.nx; ++i) {
      const size_t k = static_cast<size_t>(j) * I.nx + i;
      const int occ = I.occupied(k, z0, z1) ? 1 : 0;  // as columnOccupied
      t.sat[(j + 1) * w + i + 1] = occ + t.sat[j * w + i + 1] + t.sat[(j + 1) * w + i] - t.sat[j * w + i];
    }
  return t;
}

bool Map::ColumnTable::any(double x0, double y0, double x1, double y1) const {
  // the cells columnOccupied maps these corners to, clipped to the grid (outside: free)
  const int i0 = std::max(0, static_cast<int>(std::floor((x0 - lox) / res))), j0 = std::max(0, static_cast<int>(std::floor((y0 - loy) / res)));
  const int i1 = std::min(nx - 1, static_cast<int>(std::floor((x1 - lox) / res))), j1 = std::min(ny - 1, static_cast<int>(std::floor((y1 - loy) / res)));
  if (i0 > i1 || j0 > j1) return false;
  const size_t w = static_cast<size_t>(nx) + 1;
  const int n = sat[(j1 + 1) * w + i1 + 1] - sat[j0 * w + i1 + 1] - sat[(j1 + 1) * w + i0] + sat[j0 * w + i0];
  return n > 0;
}

float Map::columnTop(double x, double y, double below) const {
  const Impl& I = *impl_;
  const int i = static_cast<int>(std::floor((x - I.lo.x()) / I.res)), j = static_cast<int>(std::floor((y - I.lo.y()) / I.res));
  if (i < 0 || j < 0 || i >= I.nx || j >= I.ny) return -INFINITY;
  return I.top(static_cast<size_t>(j) * I.nx + i, static_cast<float>(below));
}

}  // namespace chore::planner
