// Coverage of the surface a chore works on (a unit of the executive: no LCM, plant or planner).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <cstdint>
#include <unordered_set>
#include <utility>

namespace chore::exec {

// Coverage on a surface raster (1 cm): the cells the planned contact path sweeps with the
// tool's footprint (a disk of the footprint's width), and those swept while the wrist sensor
// measured contact.
struct Coverage {
  using Vector3d = Eigen::Vector3d;
  Vector3d c = Vector3d::Zero(), u = Vector3d::UnitX(), v = Vector3d::UnitY(), n = Vector3d::UnitZ();
  double cell = 0.01, radius = 0.05;
  double cyl_radius = 0;  // > 0: the inner wall of a cup about n through c, unrolled (arc length, height)
  std::unordered_set<long> planned, done;
  static long key(int i, int j) {  // (i's bits shifted as unsigned: a negative i shifted is undefined)
    return static_cast<long>((static_cast<unsigned long>(static_cast<unsigned>(i)) << 32) ^ static_cast<unsigned>(j));
  }
  // the cell (i, j) of a key
  static std::pair<int, int> cellOf(long k) { return {static_cast<int>(k >> 32), static_cast<int>(static_cast<int32_t>(k & 0xffffffffL))}; }
  // the footprint's cells depend only on the cell of p: a stamp into `done` from the cell of the
  // previous one (most of them at 100 Hz) adds nothing and is skipped
  // and of the footprint at the previous one, only the cells it did not hold are new: the
  // others are in `done` already (a broom's footprint is ~700 cells, a step moves it by one)
  long last_done = std::numeric_limits<long>::min();
  int last_i = 0, last_j = 0;
  bool inDisk(int i, int j) const { return (i * i + j * j) * cell * cell <= radius * radius; }
  void stamp(std::unordered_set<long>& s, const Vector3d& p) {
    const Vector3d d = p - c;
    const double a = cyl_radius > 0 ? cyl_radius * std::atan2(d.dot(v), d.dot(u)) : d.dot(u);
    const double b = cyl_radius > 0 ? d.dot(n) : d.dot(v);
    const int r = static_cast<int>(std::ceil(radius / cell));
    const int i0 = static_cast<int>(std::floor(a / cell)), j0 = static_cast<int>(std::floor(b / cell));
    const bool into_done = &s == &done;
    const bool had = into_done && last_done != std::numeric_limits<long>::min();
    if (into_done) {
      if (key(i0, j0) == last_done) return;
      last_done = key(i0, j0);
    }
    const int di = i0 - last_i, dj = j0 - last_j;
    for (int i = -r; i <= r; ++i)
      for (int j = -r; j <= r; ++j)
        if (inDisk(i, j) && !(had && inDisk(i + di, j + dj))) {
          const long k = key(i0 + i, j0 + j);
          if (s.insert(k).second && into_done && planned.count(k)) ++hit;  // a new cell, counted as it comes
        }
    if (into_done) last_i = i0, last_j = j0;
  }
  void plannedSegment(const Vector3d& a, const Vector3d& b) {
    const int n = std::max(1, static_cast<int>((b - a).norm() / cell));
    for (int k = 0; k <= n; ++k) stamp(planned, a + (b - a) * (double(k) / n));
  }
  // the sets only grow: `done` counts its planned cells as they come (stamp), all of them are
  // counted again only when `planned` grew
  mutable size_t counted_planned = 0, hit = 0;
  double fraction() const {
    if (planned.empty()) return 0;
    if (planned.size() != counted_planned) {
      hit = 0;
      for (long k : done) hit += planned.count(k);
      counted_planned = planned.size();
    }
    return double(hit) / planned.size();
  }
};

}  // namespace chore::exec
