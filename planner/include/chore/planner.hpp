// Geometric planning for the wheeled humanoid: a home as an OctoMap, robot-vs-map collision with
// FCL behind a 2-D broadphase, and OMPL platform paths in SE(2) with a time parameterization.
// Composed like OMPL itself: map + robot footprint + checker + planner, each replaceable.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace octomap {
class OcTree;
}

namespace chore::planner {

class PlannerError : public std::runtime_error {
 public:
  enum Kind { Input, Failed };
  PlannerError(Kind k, const std::string& w) : std::runtime_error(w), kind(k) {}
  Kind kind;
};

// A scene description: axis-aligned boxes (optionally rotated about z) in a bounded home.
struct SceneBox {
  std::string name;
  Eigen::Vector3d center, size;
  double yaw = 0;
};
struct SceneDescription {
  std::string name;
  Eigen::Vector3d min, max;
  double resolution = 0.05;
  std::vector<SceneBox> boxes;
};
SceneDescription loadSceneDescription(const std::string& path);  // JSON
std::string defaultScenePath();                                    // data/homes/home.json (its boxes)

// How a map file is read into the home (a scanned map lives in its own frame, holds a floor, a
// ceiling, unknown space and speckles). The stages, in order:
//   1. the floor's level in the map's frame: floor_z, else estimated (the lowest horizontal layer
//      of occupied voxels that covers at least 40 % of the map's x-y extent; noise split over two
//      voxel layers counts as one), else none (a map drawn from boxes has no floor);
//   2. noise: clusters of fewer than speckle_voxels occupied voxels (26-connected) surrounded
//      by space seen free (a return in mid-air) are cleared;
//   3. the frame: a map point p lands in the home at R(yaw) p + (x, y, z); z absent: -floor
//      level (the floor at the home's z = 0, where the robot stands), 0 without a floor;
//   4. the floor band: with a floor, occupied voxels whose top lies at most floor_clearance above
//      it are the floor (its surface, its noise, what the wheels roll over) and are cleared;
//   5. unknown space (no node in the octree) inside the map's bounds, above the floor band:
//      free (the default) or occupied, for base planning, placement, tool paths and the approach
//      alike (all of them ask this map).
struct MapOptions {
  double occupancy_threshold = 0.5;  // probability above which a voxel is occupied (OctoMap's, FCL's)
  double x = 0, y = 0, yaw = 0;      // the map's frame in the home [m, rad]
  std::optional<double> z;           // [m] absent: from the floor's level
  std::optional<double> floor_z;     // [m] the floor's level in the map's frame; absent: estimated
  std::optional<double> floor_clearance;  // [m] absent: one voxel + 4 cm (a voxel holding the
                                          // floor's surface, range noise up to 1 cm at 4 sigma)
  bool unknown_occupied = false;
  int speckle_voxels = 3;  // 0 or 1: no filter
};
// What reading a map did (stage by stage, as above).
struct MapReport {
  bool file = false;           // read from a file (else built from boxes: nothing of this applied)
  std::string floor = "none";  // "given", "estimated", "none"
  double floor_z = 0;          // [m] in the map's frame
  double floor_share = 0;      // of the map's x-y extent the floor's layers cover (estimated)
  double floor_clearance = 0;  // [m] the band above the floor that was cleared
  double x = 0, y = 0, z = 0, yaw = 0;  // the frame applied
  size_t floor_voxels = 0;     // occupied voxels cleared as the floor
  size_t speckle_clusters = 0, speckle_voxels = 0;  // clusters (their voxels) cleared as noise
  std::string unknown = "free";
  size_t unknown_voxels = 0;   // unknown voxels counted occupied
  std::vector<std::pair<std::string, double>> stage_ms;  // wall time of each stage (read, floor, ...)
};

// The map the planner works in: an OctoMap plus its bounds and a 2-D column summary (for each
// x-y cell its occupied z intervals), which is the broadphase of the checker.
class Map {
 public:
  // occupancy_threshold: probability above which a voxel counts as occupied (OctoMap's and FCL's)
  static Map fromScene(const SceneDescription& scene, double occupancy_threshold = 0.5);
  // .bt (binary) or .ot, read into the home as the options say; PlannerError(Input) for a
  // missing, corrupt or empty file, invalid options, or unknown space counted occupied in a map
  // that records no free space (one drawn from boxes: all of it would be solid)
  static Map load(const std::string& path, const MapOptions& options);
  static Map load(const std::string& path, double occupancy_threshold = 0.5);
  const MapReport& report() const;
  void save(const std::string& path) const;  // .bt
  // boxes marked occupied (what a client learned, from contact): every voxel whose centre lies
  // inside one; PlannerError(Input) for a box that is not finite or not of positive size
  void addBoxes(const std::vector<SceneBox>& boxes);
  // a copy with every occupied voxel whose centre lies inside one of the boxes cleared (free);
  // PlannerError(Input) for a box that is not finite or not of positive size
  Map withCleared(const std::vector<SceneBox>& boxes) const;
  ~Map();
  Map(Map&&) noexcept;
  Map& operator=(Map&&) noexcept;

  const octomap::OcTree& octree() const;
  std::shared_ptr<const octomap::OcTree> sharedOctree() const;
  double resolution() const;
  Eigen::Vector3d min() const;
  Eigen::Vector3d max() const;
  size_t occupiedLeaves() const;
  // broadphase: is any occupied voxel in the column of (x, y) between z0 and z1?
  bool columnOccupied(double x, double y, double z0, double z1) const;
  // whether the floor at (x, y) was seen: a map with a floor (MapOptions) holds a node there at
  // the floor's level, free or occupied; a map without one (drawn from boxes) knows it everywhere.
  // (Inside a solid piece of furniture, or behind one from every sensor pose, it was not.)
  bool floorKnown(double x, double y) const;
  // the same for any column whose cell meets the rectangle [x0, x1] x [y0, y1]
  bool columnsOccupied(double x0, double y0, double x1, double y1, double z0, double z1) const;
  // The same for every column of the x-y grid at once, as a summed-area table: any() answers
  // whether columnOccupied holds at some cell of a rectangle [x0, x1] x [y0, y1], in O(1).
  class ColumnTable {
   public:
    bool any(double x0, double y0, double x1, double y1) const;

   private:
    friend class Map;
    double lox = 0, loy = 0, res = 1;
    int nx = 0, ny = 0;
    std::vector<int> sat;  // (nx + 1) x (ny + 1), row j major
  };
  ColumnTable columnTable(double z0, double z1) const;
  // The occupied voxels within `radius` (square, x-y) of `center` merged into few axis-aligned
  // boxes (z runs per column, then greedily along x and y): exactly the occupied space there,
  // for the controller's environment-collision task.
  std::vector<SceneBox> obstacleBoxes(const Eigen::Vector2d& center, double radius) const;
  // what a top view shows of the column of (x, y): the top of its highest occupied interval that
  // starts below `below` (a ceiling above the robot's 2 m is not drawn); -inf: none, or outside
  float columnTop(double x, double y, double below = 2.0) const;

 private:
  Map();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The robot for base planning: boxes in the base frame (x forward, z up) covering the platform
// with its legs and the upper body in the driving posture, grown by a clearance margin.
struct Footprint {
  struct Box {
    Eigen::Vector3d center, size;
  };
  std::vector<Box> boxes;
  static Footprint justinDriving(double margin);
  // with a tool carried in the right hand (home posture: the hand 0.65 m ahead, 0.35 m to the
  // right, 1.25 m up), pointing along dir (base frame) for length to its working point, whose
  // head is head wide (across the robot): the handle's and the head's boxes added
  Footprint& carrying(const Eigen::Vector3d& dir, double length, double head, double margin);
};

// Collision of the footprint at a base pose (x, y, theta) against the map: a 2-D column test
// rejects poses far from anything; near obstacles FCL decides (box vs fcl::OcTree).
class CollisionChecker {
 public:
  CollisionChecker(const Map& map, const Footprint& footprint);
  ~CollisionChecker();
  bool inBounds(const Eigen::Vector3d& pose) const;
  bool free(const Eigen::Vector3d& pose) const;
  // distance from the footprint to the nearest occupied voxel (FCL distance, box vs octree),
  // capped at max_distance: voxels farther than that from the footprint are not considered
  double clearance(const Eigen::Vector3d& pose, double max_distance = 1.0) const;
  long fclCalls() const;
  const Map& map() const;
  const Footprint& footprint() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct BasePlanRequest {
  Eigen::Vector3d start, goal;  // x [m], y [m], theta [rad]
  std::string planner = "rrtconnect";  // rrtconnect, prmstar, bitstar, informedrrtstar
  double time_limit = 2.0;             // [s] wall-clock cap: a solve never hangs
  long max_iterations = 200000;        // deterministic termination for anytime planners
  // The short-way search. In SE(2) a path turns whichever way round its samples led (a
  // 90 deg goal from heading 0 took 270 deg), and the simplifier cannot change that. So the
  // planner first searches a space whose heading is a real number within the short way's turn
  // widened by a quarter turn each side, where no path turns the long way; RRT-Connect's paths
  // there are feasible, not short: of short_way_solves solves the cheapest (|dp| + r |dtheta|,
  // r the footprint's radius) is kept. Only when none is found within short_way_iterations
  // (per solve) does it search SE(2), any way round. 0 iterations: SE(2) alone, the default
  // for now: with 20000 the sweep's last strokes end elsewhere and the broom's swing into the
  // carrying posture there meets the furniture (the built-in coffee table, 10.7 N) or, swung
  // from where the joints are, the floor; the campaign's sweep fell from 31 to 26 of 33.
  long short_way_iterations = 0;
  int short_way_solves = 3;
  // [m] the farthest footprint point moves between checks; with a clearance margin >= half of
  // it, the swept robot without margin is collision-free (no obstacle is thinner than 0)
  double check_resolution = 0.05;
  double v_max = 0.5, w_max = 1.0, a_max = 0.5, alpha_max = 1.0;  // base limits
};

struct TrajectoryPoint {
  double t;
  Eigen::Vector3d pose, vel;
};

struct BasePlan {
  bool success = false;
  std::string reason;
  std::vector<Eigen::Vector3d> path;  // simplified waypoints
  double length = 0;                  // translational length [m]
  double rotation = 0;                // total |dtheta| [rad]
  double time_ms = 0;                 // planning + simplification, wall clock
  std::vector<TrajectoryPoint> trajectory;  // time-parameterized at 10 Hz
  double duration = 0;
};

// Plans with OMPL; seed makes the result reproducible (OMPL's RNG is seeded once, before any
// planner exists, from the first seed a process uses; later plans draw on from that sequence).
BasePlan planBase(const CollisionChecker& checker, const BasePlanRequest& req, unsigned seed);
// Restarts the random sequence every OMPL planner of this process draws from, as if the process
// were fresh and its first plan had this seed: a long-lived service calls it when a new mission
// starts, so that each mission plans what the same mission in its own process would.
void restartRandomSequence(unsigned seed);
// OMPL's Benchmark over one query and several planners, saved in OMPL's benchmark log format
// (ompl_benchmark_statistics.py reads it).
void writeOmplBenchmark(const CollisionChecker& checker, const BasePlanRequest& req,
                        const std::vector<std::string>& planners, unsigned runs, double max_time, unsigned seed,
                        const std::string& path);
// Interpolate a waypoint path so that no footprint point moves more than step between samples.
std::vector<Eigen::Vector3d> densify(const std::vector<Eigen::Vector3d>& path, double step, double radius);
// Largest distance of a footprint point from the base origin in the x-y plane.
double footprintRadius(const Footprint& f);

}  // namespace chore::planner
