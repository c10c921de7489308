#include "chore/scan.hpp"

#include "quiet.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <random>

namespace chore::planner {

using Eigen::Vector3d;

namespace {

// Distance along the ray o + t d (d of unit length) to a box rotated by yaw about z, or +inf.
double hitBox(const SceneBox& b, const Vector3d& o, const Vector3d& d) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const Vector3d p = o - b.center;
  const Vector3d lo(c * p.x() + s * p.y(), -s * p.x() + c * p.y(), p.z());
  const Vector3d ld(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  double t0 = 0, t1 = INFINITY;
  for (int k = 0; k < 3; ++k) {
    const double h = b.size[k] / 2;
    if (std::abs(ld[k]) < 1e-12) {
      if (std::abs(lo[k]) > h) return INFINITY;
      continue;
    }
    double a = (-h - lo[k]) / ld[k], e = (h - lo[k]) / ld[k];
    if (a > e) std::swap(a, e);
    t0 = std::max(t0, a);
    t1 = std::min(t1, e);
    if (t0 > t1) return INFINITY;
  }
  return t0 > 0 ? t0 : INFINITY;  // a sensor inside a box sees nothing of it
}

}  // namespace

void scanScene(const SceneDescription& scene, const ScanOptions& opt, const std::string& out_path, ScanReport* report) {
  const double ceiling = scene.max.z();
  auto bad = [](const std::string& w) { throw PlannerError(PlannerError::Input, "scan: " + w); };
  if (opt.poses.empty()) bad("no sensor poses");
  if (!(opt.height > 0 && opt.height < ceiling)) bad("the sensor's height must lie between the floor and the ceiling");
  if (!(opt.range > 0 && opt.range <= 100)) bad("range must be in (0, 100] m");
  if (!(opt.noise >= 0 && opt.noise <= 0.5)) bad("noise must be in [0, 0.5] m");
  if (!(opt.fov_h > 0 && opt.fov_h <= 2 * M_PI + 1e-9) || !(opt.fov_v > 0 && opt.fov_v <= M_PI + 1e-9)) bad("fov must be in (0, 360] x (0, 180] degrees");
  if (!(opt.step >= 0.001 && opt.step <= 0.2)) bad("step must be in [0.001, 0.2] rad");
  if (!(opt.resolution >= 0.01 && opt.resolution <= 0.5)) bad("resolution must be in [0.01, 0.5] m");
  for (const auto& p : opt.poses)
    if (!p.allFinite() || p.x() < scene.min.x() || p.x() > scene.max.x() || p.y() < scene.min.y() || p.y() > scene.max.y())
      bad("a sensor pose lies outside the home's bounds");
  {
    const double per_pose = std::ceil(opt.fov_h / opt.step) * (std::ceil(opt.fov_v / opt.step) + 1);
    const double rays = per_pose * static_cast<double>(opt.poses.size());
    if (rays > 5e7) {
      char b[200];
      std::snprintf(b, sizeof b, "%zu poses of %.0f rays are %.3g rays (at most 50 million): raise the step or scan from fewer poses",
                    opt.poses.size(), per_pose, rays);
      bad(b);
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  octomap::OcTree tree(opt.resolution);
  std::mt19937 rng(opt.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  ScanReport r;
  const int nh = std::max(1, static_cast<int>(std::ceil(opt.fov_h / opt.step)));
  const int nv = std::max(1, static_cast<int>(std::ceil(opt.fov_v / opt.step)));
  const bool full_turn = opt.fov_h >= 2 * M_PI - 1e-9;
  for (const auto& pose : opt.poses) {
    const Vector3d o(pose.x(), pose.y(), opt.height);
    const octomap::point3d so(static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z()));
    octomap::Pointcloud hits;
    std::vector<Vector3d> misses;  // where a ray without a return leaves the bounds or the range
    for (int iv = 0; iv <= nv; ++iv) {
      const double el = -opt.fov_v / 2 + opt.fov_v * iv / nv;
      // fewer rays toward the poles, as many per metre of sphere as at the horizon
      const int nhh = std::max(1, static_cast<int>(std::ceil(nh * std::cos(el))));
      for (int ih = 0; ih < nhh; ++ih) {
        const double az = pose.z() + (full_turn ? 2 * M_PI * ih / nhh : -opt.fov_h / 2 + opt.fov_h * ih / std::max(1, nhh - 1));
        const Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        double t = INFINITY;
        if (d.z() < -1e-12) t = std::min(t, -o.z() / d.z());           // the floor
        if (d.z() > 1e-12) t = std::min(t, (ceiling - o.z()) / d.z());  // the ceiling
        for (const auto& b : scene.boxes) t = std::min(t, hitBox(b, o, d));
        // the bounds' sides: what lies beyond them is not in the home (no return there)
        double tb = INFINITY;
        for (int k = 0; k < 2; ++k) {
          if (d[k] > 1e-12) tb = std::min(tb, (scene.max[k] - o[k]) / d[k]);
          if (d[k] < -1e-12) tb = std::min(tb, (scene.min[k] - o[k]) / d[k]);
        }
        ++r.rays;
        if (t <= opt.range && t <= tb) {
          ++r.returns;
          const Vector3d end = o + std::max(0.0, t + opt.noise * noise(rng)) * d;
          hits.push_back(static_cast<float>(end.x()), static_cast<float>(end.y()), static_cast<float>(end.z()));
        } else {
          misses.push_back(o + std::min(tb, opt.range) * d);
        }
      }
    }
    tree.insertPointCloud(hits, so, opt.range, true, true);
    for (const Vector3d& e : misses) {  // cleared to where they end, nothing marked
      octomap::KeyRay ray;
      if (tree.computeRayKeys(so, octomap::point3d(static_cast<float>(e.x()), static_cast<float>(e.y()), static_cast<float>(e.z())), ray))
        for (const auto& key : ray) tree.updateNode(key, false, true);
    }
    if (opt.progress) opt.progress(static_cast<size_t>(&pose - &opt.poses.front()) + 1, opt.poses.size());
  }
  tree.updateInnerOccupancy();
  // as the binary file keeps it (occupied or free), and pruned: free space in large cubes
  tree.toMaxLikelihood();
  tree.prune();
  for (auto it = tree.begin_leafs(), e = tree.end_leafs(); it != e; ++it) (tree.isNodeOccupied(*it) ? r.occupied : r.free)++;
  r.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = r;
  const std::string tmp = out_path + ".part";
  bool ok;
  {
    const QuietOctomap quiet;
    std::ofstream f(tmp, std::ios::binary);
    ok = f && tree.writeBinary(f) && (f.close(), !f.fail());
  }
  if (!ok || std::rename(tmp.c_str(), out_path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw PlannerError(PlannerError::Input, "scan: cannot write '" + out_path + "'");
  }
}

std::vector<Vector3d> scanPoses(const SceneDescription& scene, double spacing) {
  const Map map = Map::fromScene(scene);
  const CollisionChecker c(map, Footprint::justinDriving(0.0));
  const Vector3d mid = 0.5 * (scene.min + scene.max);
  std::vector<Vector3d> out;
  for (double x = scene.min.x() + spacing / 2; x < scene.max.x(); x += spacing)
    for (double y = scene.min.y() + spacing / 2; y < scene.max.y(); y += spacing)
      if (c.free({x, y, 0.0})) out.push_back({x, y, 0.0});
  std::stable_sort(out.begin(), out.end(), [&](const Vector3d& a, const Vector3d& b) {
    return (a - mid).head<2>().squaredNorm() < (b - mid).head<2>().squaredNorm();
  });
  return out;
}

}  // namespace chore::planner
