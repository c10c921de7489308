// The executive's monitor: the controller's status, the contact sensor and the robot state,
// with what the step in progress expects, turned into typed detections (findings).
//
// A unit of its own: no LCM, plant, controller or planner inside. It is fed decoded messages
// and the time, and asks the map only through the `Occupied` function it is given. The
// executive wires it to the LCM (executive/src/mission.cpp); the tests feed it generated
// status streams (tests/test_monitor.cpp).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "chore_msgs/contact_sensor_t.hpp"
#include "chore_msgs/controller_status_t.hpp"

namespace chore::exec {

enum class Detection {
  LocalMinimum,        // the tool's error above tolerance, at rest, its level's S_i not falling
  Conflict,            // the tool's level starved by the levels above (r_i below the ratio)
  ContactLost,         // on a stroke, the normal force below the minimum for its time
  ForceLimitExceeded,  // the normal force beyond the chore's limit + 5 % for its time
  SelfCollision,       // two of the robot's volumes nearer than monitor.self_collision_min
  ControllerSilent,    // nothing from the controller for the watchdog's time
  PlantSilent,         // no robot state (another process's plant) for its wall-time limit
  DriveContact,        // a body or tool volume pressed with more than 10 N while driving
  WorkContact,         // a body volume pressed with more than 10 N while working
  DriveForceLimit,     // a drive pressed by an object the map does not hold beyond the limit
  DrivePostureForced,  // a drive holding a joint at its end stop while an unknown object presses
  PostureLost,         // while driving, an upper-body joint at its end stop for 1 s
  ObstacleSensed,      // while working, a contact the map does not explain (a candidate: the
                       // learned world keeps it where it is new)
  CoverageGap,         // the surface's measured coverage below the chore's minimum
  PlannerFailed,       // a plan request answered with a failure, or not answered
};
// the event type the executive publishes for it ("local_minimum", ...)
const char* name(Detection d);

struct Finding {
  Detection type;
  nlohmann::json detail;           // the event's detail, as published
  Eigen::Vector3d at = Eigen::Vector3d::Zero();  // ObstacleSensed: the object's point
};

// the chore's monitor.* keys (knowledge base) and its force limit
struct MonitorParams {
  double position_tolerance = 0.02;     // [m]
  double stall_time = 1.0;              // [s]
  double conflict_ratio = 0.1;          // r_i below it starves the level
  double force_saturation_time = 0.5;   // [s]
  double contact_loss_time = 0.5;       // [s]
  double contact_force_min = 2.0;       // [N]
  double force_limit = INFINITY;        // the normal contact force's limit [N]
  double self_collision_min = 0.0;      // [m]
  double watchdog = 0.1;                // [s]
  double drive_force_max = 0.0;         // [N], 0: no protective stop on force
  double drive_posture_stop = 0.0;      // [s], 0: no protective stop on a forced posture
};

// what the monitor knows of the robot: its volumes (the status's self_pair indexes them) and
// the upper body's joints with their end stops (coordinates first_joint.. of the state's q)
struct RobotInfo {
  std::vector<std::string> volumes;
  std::vector<std::string> coords;
  std::vector<double> lower, upper;
  int first_joint = 3;
};
// an upper-body joint within 0.02 rad of its end stop, -1: none (or q of the wrong size)
int jointAtStop(const RobotInfo& robot, const std::vector<double>& q);

// What the step in progress expects; the executive sets it as its steps go.
struct Expectation {
  std::string phase = "init";
  double phase_t0 = 0;          // the phase's start [s]
  bool driving = false;         // fetch_tool, drive, stow_tool: body contacts are drive contacts
  bool cartesian = false;       // the tool follows a Cartesian reference: stall, conflict, force watched
  bool in_contact = false;      // the tool on its surface (the normal error is the press)
  bool stroke = false;          // on a segment that runs on the surface: contact loss watched
  bool drive_stop_armed = false;  // a drive that may be stopped (no stop pending or under way)
  std::string task;             // the Cartesian task's name prefix (the chore)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // the surface's normal
  // a cup's inner wall: the normal points from the tool toward the axis through axis_point
  bool toward_axis = false;
  Eigen::Vector3d axis_point = Eigen::Vector3d::Zero();
  // the surface's normal where the tool is at p
  Eigen::Vector3d normalAt(const Eigen::Vector3d& p) const;
};

// whether the map holds something in the column at p, within 5 cm of p's height
using Occupied = std::function<bool(const Eigen::Vector3d& p)>;

class Monitor {
 public:
  Monitor(MonitorParams params, RobotInfo robot);

  // The controller's status at time now [s] (the mission's clock), with the latest robot
  // state q: findings in the order they are published.
  void status(const chore_msgs::controller_status_t& s, const std::vector<double>& q, double now, const Expectation& e,
              std::vector<Finding>& out);
  // the contact sensor's message; the floor (below 2 cm) does not count
  void contacts(const chore_msgs::contact_sensor_t& c, const Expectation& e, const Occupied& occupied, std::vector<Finding>& out);
  // a joint command stamped with the state it answered [s]: the controller is alive
  void heard(double t);
  // the clock at now [s]: the watchdog (times in its detail from origin [s], the mission's start)
  void clock(double now, double origin, std::vector<Finding>& out);
  // no robot state for since_s of wall time (another process's plant), reported once
  void noState(double since_s, double wall_timeout_s, std::vector<Finding>& out);
  // a plan request's outcome: reason empty when it succeeded
  static bool planned(const std::string& request, const std::string& reason, std::vector<Finding>& out);
  // the coverage of the planned footprint after the path
  static bool coverage(double fraction, double need, std::vector<Finding>& out);

  // ---- the reactions' side: what they re-arm
  void phaseBegin() { peaks_.clear(); }
  void rearmStall() { stalled_ = false, stall_since_ = -1; }
  void stall(const std::string& cause) { stalled_ = true, stall_cause_ = cause; }
  void rearmContactLoss() { no_contact_since_ = -1, contact_lost_ = false; }

  // ---- what it saw
  bool stalled() const { return stalled_; }
  const std::string& stallCause() const { return stall_cause_; }
  bool contactLost() const { return contact_lost_; }
  bool selfCollided() const { return self_collided_; }
  bool silent() const { return silent_; }
  bool plantSilent() const { return plant_silent_; }
  bool heardStatus() const { return have_status_; }
  double lastStatusTime() const { return last_status_t_; }
  double lastForce() const { return last_fn_; }   // the last normal contact force [N]
  double lastError() const { return last_err_; }  // the tool's last (tangential) error [m]
  double lastS() const { return last_S_; }        // the tool level's storage function [J]
  double maxForce() const { return max_force_; }
  double maxForceTime() const { return max_force_t_; }
  const std::string& maxForcePhase() const { return max_force_phase_; }
  double minSelfDistance() const { return d_min_self_; }
  // robot volume -> its largest contact force above 10 N in this phase [N]
  const std::map<std::string, double>& peaks() const { return peaks_; }
  // the body contacts' objects of the last second (time, point)
  const std::deque<std::pair<double, Eigen::Vector3d>>& recentContacts() const { return recent_; }
  // the objects the map does not hold that pressed the body while driving, since the last take
  std::vector<Eigen::Vector3d> takeDriveUnmapped();
  const MonitorParams& params() const { return p_; }

 private:
  void posture(const std::vector<double>& q, double now, const Expectation& e, std::vector<Finding>& out);
  void tool(const chore_msgs::controller_status_t& s, const Expectation& e, std::vector<Finding>& out);
  void report(const std::string& volume, const Eigen::Vector3d& f, const Eigen::Vector3d& p, const Eigen::Vector3d& obj, const Expectation& e,
              const Occupied& occupied, std::vector<Finding>& out);
  nlohmann::json touching(double t) const;

  MonitorParams p_;
  RobotInfo robot_;
  bool have_status_ = false, self_collided_ = false, silent_ = false, plant_silent_ = false;
  double last_status_t_ = 0, last_heard_t_ = 0, d_min_self_ = INFINITY;
  // the tool
  double last_fn_ = 0, last_err_ = 0, last_S_ = 0;
  double max_force_ = 0, max_force_t_ = 0;
  std::string max_force_phase_;
  double stall_since_ = -1, conflict_since_ = -1, no_contact_since_ = -1, over_force_since_ = -1;
  double S_at_stall_start_ = 0;
  bool stalled_ = false, contact_lost_ = false;
  std::string stall_cause_;
  // the posture while driving
  double at_stop_since_ = -1, posture_reported_phase_ = -1;
  // contacts
  std::deque<std::pair<double, Eigen::Vector3d>> recent_;
  std::map<std::string, double> volume_t_;    // robot volume -> last time it touched something (not the floor)
  std::map<std::string, double> reported_;    // robot volume -> 1 + start of the phase it was reported in
  std::map<std::string, double> peaks_;
  std::vector<Eigen::Vector3d> drive_unmapped_;
  double unmapped_t_ = -INFINITY;             // the latest unknown object pressing the body while driving
  nlohmann::json unmapped_detail_;
};

}  // namespace chore::exec
