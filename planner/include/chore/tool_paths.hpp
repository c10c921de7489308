// Tool paths for the chores (thesis Ch. 7): a meander over a window, pull strokes toward a
// collection point over the free floor, circles inside a mug; coverage metrics; and the base
// placement from which a whole tool path is reachable (damped least-squares IK on the robot
// model from the URDF).
#pragma once

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "chore/model.hpp"
#include "chore/planner.hpp"

namespace chore::planner {

// A target surface of the knowledge base, in world coordinates.
struct Surface {
  Eigen::Vector3d center, normal, size;  // size: width, height (or length), thickness
  double yaw = 0;
};

struct PatternParams {
  double lane_spacing = 0.1, overlap = 0.2, speed = 0.1;
  double acceleration = 0.2;               // along the path, into and out of corners [m/s^2]
  double reference_offset = 0.05;          // reference behind the surface [m]
  Eigen::Vector2d footprint{0.1, 0.02};    // tool contact patch: width (across lanes), length
  double tool_reach = 0.78;                // floor: working point ahead of the hand along the stroke [m]
  double head_clearance = 0.0;             // floor: a lifted head kept this far from the map sideways [m]
};

struct ToolPose {
  double t = 0;
  Eigen::Vector3d contact;     // working point on the surface
  Eigen::Vector3d reference;   // controller reference: reference_offset behind the surface
  Eigen::Quaterniond q;        // tool orientation (tool x into the surface)
  bool in_contact = true;      // false while the tool moves lifted between strokes
  Eigen::Vector3d base = Eigen::Vector3d::Zero();  // base pose (x, y, theta) while this pose is executed
  int lane = -1;
  int panel = 0;  // a window wider than one placement reaches: the panel (placement) it belongs to
};

struct ToolPath {
  std::string pattern;
  std::vector<ToolPose> poses;
  double length = 0;     // contact path length [m]
  double duration = 0;   // at the pattern speed [s]
  double coverage = 0;   // fraction of the surface (floor: free floor) swept by the footprint
  double overlap = 0;    // fraction of the covered area swept by two or more lanes
  double area = 0;       // area the coverage refers to [m^2]
  // finite: the path's orientations are those for a robot facing this heading [rad], and turn
  // with the side it stands on (a mug is the same from every side; placeBase chooses the side and
  // turns them); NaN: fixed in the world (a window, a floor)
  double facing = NAN;
};

// Vertical surface: horizontal lanes, top to bottom, alternating direction.
ToolPath windowMeander(const Surface& window, const PatternParams& p);
// The same in n panels side by side (each a meander of its own, the next overlapping it by the
// footprint's overlap share of its width, at least 5 cm), for a window wider than the arm reaches
// from one placement: poses carry their panel; coverage is the whole window's.
ToolPath windowPanels(const Surface& window, const PatternParams& p, int n);
// Floor: lanes along x, pull strokes toward the collection point (the area's centre), split
// where furniture or walls are (from the map), executed with the base behind the stroke; base
// poses must be free for the robot's platform.
// accept(base, pose) may veto a base pose for a tool pose (reachability, arm collisions); the
// next candidate base pose is tried then.
// start_ok(base) may veto the path's first base pose (one the drive there cannot reach); the path
// then begins at the first stroke pose it takes.
ToolPath floorStrokes(const Surface& floor, const PatternParams& p, const Map& map, const CollisionChecker& platform,
                      const std::function<bool(const Eigen::Vector3d& base, const ToolPose& pose)>& accept = {},
                      const std::function<bool(const Eigen::Vector3d& base)>& start_ok = {});
// Mug: a helix of circles inside the mug, rim to bottom.
ToolPath mugCircles(const Surface& mug, const PatternParams& p);

// Inverse kinematics of the right arm and torso with the base fixed.
struct IkResult {
  bool ok = false;
  double pos_err = 0, rot_err = 0, limit_margin = 0;  // [m], [rad], smallest distance to a limit [rad]
  VectorX q;
};
class ArmIk {
 public:
  // tool_tip: working point in the right TCP frame; tool_rot: the controlled frame's axes in it
  ArmIk(const Model& model, const Eigen::Vector3d& tool_tip,
        const Eigen::Quaterniond& tool_rot = Eigen::Quaterniond::Identity());
  IkResult solve(const Eigen::Vector3d& base, const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                 const VectorX& seed) const;
  VectorX home() const;
  // a copy with a workspace of its own (one per thread; copies otherwise share it)
  ArmIk clone() const;
  // the left arm in its home posture in home() (the volume checks see it where the executive
  // holds it); off: at zero, inside the body's volumes (what the window placements were tuned on)
  void setLeftArmHome(bool on) { left_home_ = on; }
  // the posture solve() drifts toward in the task's null space (torso and right arm of q; by
  // default home())
  void setRest(const VectorX& q);
  // the torso held where the seed has it: solve() moves the right arm only
  void setTorsoFixed(bool on) { torso_fixed_ = on; }
  // world position of the tool's working point for a base pose and configuration
  Eigen::Vector3d toolPoint(const Eigen::Vector3d& base, const VectorX& q) const;
  // world position of the hand's grip (the right TCP frame's origin, where the tool's shaft
  // starts) for a base pose and configuration
  Eigen::Vector3d gripPoint(const Eigen::Vector3d& base, const VectorX& q) const;
  const Model& model() const { return model_; }

 private:
  Eigen::Vector3d framePoint(int frame, const Eigen::Vector3d& base, const VectorX& q) const;
  Model model_;
  mutable std::shared_ptr<Data> data_;  // workspace of solve() and toolPoint() (one thread)
  int frame_, tcp_ = -1;
  std::vector<int> path_;    // the bodies from the root to the tool's
  int t2_ = -1, t3_ = -1;    // torso_2, torso_3
  std::vector<int> coords_;  // torso + right arm
  double home_[10];
  bool left_home_ = false;
  bool torso_fixed_ = false;
};

// Whether a tool's shaft, the straight segment from the grip a to the working point b, is clear
// of the map with a radius, leaving out its last end_free metres at b (the head, which touches
// the surface it works on and is checked by the pattern).
bool shaftFree(const Map& map, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, double end_free);

// The robot's own swept-sphere volumes (arms, torso, head; not the platform) at a configuration
// against the map: FCL spheres and capsules vs the octree, behind the column broadphase.
class VolumeChecker {
 public:
  struct Options {
    double hand_pad = 0.0;  // extra radius of the right hand's and wrist's volumes [m]
    double body_pad = 0.0;  // extra radius of every volume [m] (the hand's and wrist's: both)
    bool left_arm = true;   // false: the left arm's moving volumes are not checked
    bool right_arm = true;  // false: the right arm's (shoulder to hand) are not checked
  };
  VolumeChecker(const Model& model, const Map& map) : VolumeChecker(model, map, Options{}) {}
  VolumeChecker(const Model& model, const Map& map, const Options& options);
  ~VolumeChecker();
  bool free(const VectorX& q) const;
  std::string lastHit() const;  // the volume that collided in the last failed check

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct Placement {
  bool success = false;
  std::string reason;  // why this pose, or why none
  std::string reason_prefix;
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  int candidates = 0, reachable = 0, poses = 0;
  double min_limit_margin = 0, max_pos_err = 0;
  double max_gravity_share = 0;  // largest |g_i(q)| / effort_i over the verified postures
  double turn = 0;  // [rad] about z: the path's orientations turned so (ToolPath::facing); 0 else
};

// Static feasibility of a placement's postures: the gravity torque of every joint within this
// share of its effort limit (the rest is for the motion and the contact force). The torso's
// 230 Nm (Table 3.2) is what binds: a re-placement 1 m beside the kitchen window needed 101 %
// of torso_2's for its outer poses, and the torso folded onto its end stop.
constexpr double kMaxGravityShare = 0.85;
double gravityShare(const Model& model, Data& data, const VectorX& q);

// Sample base poses in front of the surface (a deterministic grid of stand-off, lateral offset
// and heading), keep the free ones, score by the fraction of tool poses the IK reaches with
// joint-limit margin, then verify the best on every pose.
// With volumes, every verified pose must also leave the arm and torso volumes free. Every
// scored and verified posture must hold its gravity torques within kMaxGravityShare.
// avoid: base poses that failed before (a stalled mission re-places the base): candidates
// within 0.25 m of one are skipped.
Placement placeBase(const ToolPath& path, const Surface& surface, const ArmIk& ik, const CollisionChecker& platform,
                    double min_margin = 0.05, const VolumeChecker* volumes = nullptr,
                    const std::vector<Eigen::Vector3d>& avoid = {});

// A collision-free motion of the tool's working point (approach or retreat), planned with OMPL
// (RRTConnect in R^3, deterministic simplification) against the map: a sphere of the given
// radius around the point must stay free (FCL sphere vs octree) and `reachable` must accept
// every checked point. RRTConnect stops at its first solution; one that finds none stops after
// 100000 iterations, the time limit is a safety net only (10 s: a mug retreat takes ~50 ms, and
// at 1 s one slowed down by the machine's load could fail where it succeeds otherwise).
struct ToolMotion {
  bool success = false;
  std::string reason;
  std::vector<Eigen::Vector3d> points;
  double length = 0;
};
ToolMotion planToolMotion(const Map& map, const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius,
                          const std::function<bool(const Eigen::Vector3d&)>& reachable, unsigned seed,
                          double time_limit = 10.0);

// Carrying a tool: the right hand's pose (base frame, the base at the origin) in which a tool
// whose working point lies at tool_offset (right TCP frame) points along dir (base frame): the
// hand where q_home holds it, turned by the smallest rotation. False when q_home's hand points
// the tool along dir already (within 0.05 rad: nothing to turn).
bool carryHandPose(const Model& model, const VectorX& q_home, const Eigen::Vector3d& tool_offset, const Eigen::Vector3d& dir,
                   Eigen::Matrix3d* R, Eigen::Vector3d* p);

// The posture the tool is carried in: q_home with the right hand turned where it is
// (carryHandPose) by the right arm alone (the IK resting at q_home); torso, left arm and neck as
// in q_home. The executive commands this posture as a joint target, and the driving footprint
// holds the arm's volumes in it (carrying with a Cartesian target instead, or an IK free to
// move the torso, it twisted by 0.15 rad and swung the left elbow 10 cm out into a shelf). False: the home
// orientation carries the tool, or no IK solution (*q = q_home).
bool carryPosture(const Model& model, const VectorX& q_home, const Eigen::Vector3d& tool_offset, const Eigen::Vector3d& dir, VectorX* q);

// Adds to f a box (base frame, margin m) around each volume of the bodies whose name contains
// part at configuration q (its base coordinates ignored): an arm held in a posture the
// footprint's own boxes do not hold.
void addVolumeBoxes(Footprint& f, const Model& model, const VectorX& q, const std::string& part, double m);

}  // namespace chore::planner
