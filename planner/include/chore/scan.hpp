// A simulated depth scan of a scene: rays from each sensor pose through the scene's boxes, a floor
// at z = 0 and a ceiling at the bounds' top, inserted into an OctoMap as a sensor's returns are
// (OctoMap's insertPointCloud: free space along each ray, the voxel it ends in occupied, space no
// ray reaches unknown), with Gaussian range noise. It makes scanned maps of any home for the
// planner and its tests: floor, ceiling, unknown space behind furniture, noise.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "chore/planner.hpp"

namespace chore::planner {

struct ScanOptions {
  std::vector<Eigen::Vector3d> poses;  // sensor x, y [m] and heading [rad] (the fov's centre)
  double height = 1.5;                 // [m] the sensor above the floor
  double range = 8.0;                  // [m] returns farther away are not returns: free to the range
  double noise = 0.01;                 // [m] range noise, standard deviation
  double fov_h = 2 * M_PI, fov_v = M_PI;  // [rad] horizontal and vertical field of view
  double step = 0.01;                  // [rad] between rays
  unsigned seed = 1;                   // of the noise
  double resolution = 0.05;            // [m] the map's voxels
  // called after each pose with how many are done (progress for a person; may be empty)
  std::function<void(size_t done, size_t total)> progress;
};

struct ScanReport {
  long rays = 0, returns = 0;  // rays cast; of them, ending on a surface within the range
  size_t occupied = 0, free = 0;  // the map's leaves
  double time_ms = 0;
};

// Scans and writes the map (.bt, atomically: a temporary file renamed over out_path).
// PlannerError(Input) for an empty pose list, a pose outside the scene's bounds, options out of
// range (height in (0, ceiling), range in (0, 100], noise in [0, 0.5], fov in (0, 2 pi] x
// (0, pi], step in [0.001, 0.2], resolution in [0.01, 0.5]), more than 50 million rays in all
// (a raise of step or a sparser walk then), or a file it cannot write.
void scanScene(const SceneDescription& scene, const ScanOptions& opt, const std::string& out_path, ScanReport* report = nullptr);

// Where a walk through a scene stands to scan it: a grid of `spacing` over the bounds, the points
// where the robot (the driving footprint) fits in the scene's map, nearest the bounds' centre first.
std::vector<Eigen::Vector3d> scanPoses(const SceneDescription& scene, double spacing = 1.5);

}  // namespace chore::planner
