#include "chore/monitor.hpp"

#include <Eigen/Geometry>
#include <algorithm>

namespace chore::exec {

using Eigen::Vector3d;
using nlohmann::json;

const char* name(Detection d) {
  switch (d) {
    case Detection::LocalMinimum: return "local_minimum";
    case Detection::Conflict: return "conflict";
    case Detection::ContactLost: return "contact_lost";
    case Detection::ForceLimitExceeded: return "force_limit_exceeded";
    case Detection::SelfCollision: return "self_collision";
    case Detection::ControllerSilent: return "controller_silent";
    case Detection::PlantSilent: return "plant_silent";
    case Detection::DriveContact: return "drive_contact";
    case Detection::WorkContact: return "work_contact";
    case Detection::DriveForceLimit: return "drive_force_limit";
    case Detection::DrivePostureForced: return "drive_posture_forced";
    case Detection::PostureLost: return "posture_lost";
    case Detection::ObstacleSensed: return "obstacle_sensed";
    case Detection::CoverageGap: return "coverage_gap";
    case Detection::PlannerFailed: return "planner_failed";
  }
  return "?";
}

int jointAtStop(const RobotInfo& r, const std::vector<double>& q) {
  const int nq = static_cast<int>(r.upper.size());
  if (static_cast<int>(q.size()) != nq || static_cast<int>(r.lower.size()) != nq) return -1;
  for (int k = r.first_joint; k < nq; ++k)
    if (q[k] > r.upper[k] - 0.02 || q[k] < r.lower[k] + 0.02) return k;
  return -1;
}

Vector3d Expectation::normalAt(const Vector3d& p) const {
  if (!toward_axis) return normal;
  const Vector3d d = axis_point - p;
  const Vector3d h(d.x(), d.y(), 0);
  return h.norm() > 1e-6 ? Vector3d(h.normalized()) : normal;
}

Monitor::Monitor(MonitorParams params, RobotInfo robot) : p_(params), robot_(std::move(robot)) {}

void Monitor::status(const chore_msgs::controller_status_t& s, const std::vector<double>& q, double now, const Expectation& e,
                     std::vector<Finding>& out) {
  last_status_t_ = s.utime * 1e-6;
  last_heard_t_ = std::max(last_heard_t_, last_status_t_);
  have_status_ = true;
  if (std::isfinite(s.d_min_self)) d_min_self_ = std::min(d_min_self_, s.d_min_self);
  // the self-collision avoidance lost: two of the robot's volumes overlap (or come nearer than
  // the knowledge base allows); nothing the executive can replan makes that safe to go on with
  if (!self_collided_ && std::isfinite(s.d_min_self) && s.d_min_self < p_.self_collision_min) {
    self_collided_ = true;
    // the pair, by the volumes' names (floor: the floor volume)
    const int nv = static_cast<int>(robot_.volumes.size()), pb = s.self_pair[1];
    auto vol = [&](int i) {
      if (i >= 0 && i < nv) return json(robot_.volumes[i]);
      return i == -1 && pb >= 0 && pb < nv ? json("floor") : json(nullptr);
    };
    out.push_back({Detection::SelfCollision,
                   {{"d_min_m", s.d_min_self}, {"limit_m", p_.self_collision_min}, {"volumes", {vol(s.self_pair[0]), vol(s.self_pair[1])}}}});
  }
  posture(q, now, e, out);
  if (e.cartesian) tool(s, e, out);
}

// While driving, the upper body holds its posture; a joint held at its end stop (the torso
// folded over by an arm dragging along furniture) is reported once a phase: the approach that
// follows would start from there (the driving footprint holds the arms, so it should not happen).
void Monitor::posture(const std::vector<double>& q, double now, const Expectation& e, std::vector<Finding>& out) {
  if (!e.driving || posture_reported_phase_ == e.phase_t0 || q.size() != robot_.upper.size()) {
    if (!e.driving) at_stop_since_ = -1;
    return;
  }
  const int at = jointAtStop(robot_, q);
  if (at < 0) {
    at_stop_since_ = -1;
    return;
  }
  if (at_stop_since_ < 0) at_stop_since_ = now;
  // a joint forced to its end stop while an object the map does not hold presses the body:
  // the drive drags the arm along it (the carrying posture holds otherwise), the protective
  // stop takes over before the arm is wedged (a contact of this drive: one the back-off of
  // the drive before left behind does not count)
  if (p_.drive_posture_stop > 0 && now - at_stop_since_ >= p_.drive_posture_stop && now - unmapped_t_ < 1.0 && unmapped_t_ >= e.phase_t0 &&
      e.drive_stop_armed) {
    json d = unmapped_detail_;
    d["joint"] = robot_.coords[at];
    d["q_rad"] = q[at];
    d["at_stop_for_s"] = now - at_stop_since_;
    out.push_back({Detection::DrivePostureForced, d});
  }
  if (now - at_stop_since_ < 1.0) return;
  posture_reported_phase_ = e.phase_t0;
  const bool up = q[at] > robot_.upper[at] - 0.02;
  out.push_back({Detection::PostureLost, {{"joint", robot_.coords[at]}, {"q_rad", q[at]}, {"limit_rad", up ? robot_.upper[at] : robot_.lower[at]},
                                          {"for_s", now - at_stop_since_}}});
}

void Monitor::tool(const chore_msgs::controller_status_t& s, const Expectation& e, std::vector<Finding>& out) {
  const double t = s.utime * 1e-6;
  // tangential error (the reference sits behind the surface on purpose) and contact force
  Vector3d err_v(s.tcp_pose[0][0] - s.tcp_ref[0][0], s.tcp_pose[0][1] - s.tcp_ref[0][1], s.tcp_pose[0][2] - s.tcp_ref[0][2]);
  const Vector3d n_here = e.normalAt(Vector3d(s.tcp_pose[0][0], s.tcp_pose[0][1], s.tcp_pose[0][2]));
  if (e.in_contact) err_v -= err_v.dot(n_here) * n_here;
  const double err = err_v.norm();
  // the normal contact force: the wrist sensor's force (TCP frame) along the surface normal
  const Eigen::Quaterniond q_tcp(s.tcp_pose[0][3], s.tcp_pose[0][4], s.tcp_pose[0][5], s.tcp_pose[0][6]);
  const Vector3d f_w = q_tcp.normalized() * Vector3d(s.wrench_estimate[0][0], s.wrench_estimate[0][1], s.wrench_estimate[0][2]);
  const double fn = f_w.dot(n_here);
  last_fn_ = fn;
  last_err_ = err;
  if (fn > max_force_) max_force_ = fn, max_force_t_ = t, max_force_phase_ = e.phase;
  // the Cartesian task's level
  int lvl = 0;
  for (int k = 0; k < s.n_tasks; ++k)
    if (s.task_name[k].rfind(e.task, 0) == 0) lvl = s.task_level[k];
  const double S = lvl > 0 && lvl <= s.n_levels ? s.S[lvl - 1] : s.V;
  last_S_ = S;
  // local minimum: error above tolerance, S of the task's level not falling, no motion
  if (err > p_.position_tolerance && s.E_kin < 0.05) {
    if (stall_since_ < 0) stall_since_ = t, S_at_stall_start_ = S;
    if (!stalled_ && t - stall_since_ >= p_.stall_time && S >= 0.98 * S_at_stall_start_) {
      stalled_ = true;
      stall_cause_ = "local_minimum";
      // what holds it: the tasks' torques, the closest distances, contacts the map does not explain
      json tasks = json::object();
      for (int k = 0; k < s.n_tasks; ++k)
        if (s.task_tau[k] > 0.5) tasks[s.task_name[k]] = std::round(s.task_tau[k] * 10) / 10;
      out.push_back({Detection::LocalMinimum,
                     {{"error_m", err}, {"level", lvl}, {"S", S}, {"S_at_start", S_at_stall_start_}, {"E_kin", s.E_kin},
                      {"for_s", t - stall_since_}, {"task_torque_Nm", tasks},
                      {"d_min_self", std::isfinite(s.d_min_self) ? json(s.d_min_self) : json(nullptr)},
                      {"d_min_env", std::isfinite(s.d_min_env) ? json(s.d_min_env) : json(nullptr)},
                      {"unexplained_contacts", recent_.size()}, {"touching", touching(t)}, {"contact_force_N", fn}}});
    }
  } else {
    stall_since_ = -1;
  }
  // conflict: the task's level starved by the levels above
  if (lvl > 1 && lvl <= s.n_levels && s.level_r[lvl - 1] < p_.conflict_ratio && err > p_.position_tolerance) {
    if (conflict_since_ < 0) conflict_since_ = t;
    if (!stalled_ && t - conflict_since_ >= p_.stall_time) {
      stalled_ = true;
      stall_cause_ = "conflict";
      out.push_back({Detection::Conflict, {{"level", lvl}, {"r", s.level_r[lvl - 1]}, {"error_m", err}}});
    }
  } else {
    conflict_since_ = -1;
  }
  if (!e.stroke) {
    no_contact_since_ = -1;
    contact_lost_ = false;
  }
  if (!e.in_contact) return;
  if (e.stroke && fn < p_.contact_force_min) {
    if (no_contact_since_ < 0) no_contact_since_ = t;
    if (!contact_lost_ && t - no_contact_since_ >= p_.contact_loss_time) {
      contact_lost_ = true;
      out.push_back({Detection::ContactLost, {{"force_N", fn}, {"for_s", t - no_contact_since_}}});
    }
  } else {
    no_contact_since_ = -1;
    contact_lost_ = false;
  }
  if (std::isfinite(p_.force_limit) && fn > 1.05 * p_.force_limit) {
    if (over_force_since_ < 0) over_force_since_ = t;
    if (t - over_force_since_ >= p_.force_saturation_time) {
      out.push_back({Detection::ForceLimitExceeded, {{"force_N", fn}, {"limit_N", p_.force_limit}}});
      over_force_since_ = t;
    }
  } else {
    over_force_since_ = -1;
  }
}

// the robot's volumes that touched something in the last second
json Monitor::touching(double t) const {
  json a = json::array();
  for (const auto& [v, tv] : volume_t_)
    if (tv > t - 1.0) a.push_back(v);
  return a;
}

// A volume pressed with more than 10 N, reported once per volume and phase (drive_contact
// while driving, work_contact else) with the point and whether the map explains it, and its
// peak kept for the phase
void Monitor::report(const std::string& volume, const Vector3d& f, const Vector3d& p, const Vector3d& obj, const Expectation& e,
                     const Occupied& occupied, std::vector<Finding>& out) {
  double& peak = peaks_[volume];
  peak = std::max(peak, f.norm());
  double& reported = reported_[volume];
  if (reported == e.phase_t0 + 1.0) return;
  reported = e.phase_t0 + 1.0;  // (+1: a phase starting at t = 0 differs from "never")
  out.push_back({e.driving ? Detection::DriveContact : Detection::WorkContact,
                 {{"volume", volume}, {"force_N", f.norm()}, {"at", {p.x(), p.y(), p.z()}}, {"mapped", occupied(obj)}}});
}

void Monitor::contacts(const chore_msgs::contact_sensor_t& c, const Expectation& e, const Occupied& occupied, std::vector<Finding>& out) {
  const double t = c.utime * 1e-6;
  bool armed = e.drive_stop_armed;
  for (int k = 0; k < c.n; ++k) {
    const Vector3d p(c.point[k][0], c.point[k][1], c.point[k][2]);
    const Vector3d f(c.force[k][0], c.force[k][1], c.force[k][2]);
    if (p.z() < 0.02 || f.norm() < 1e-6) continue;  // the floor
    // the object lies behind the contact point, against the force it exerts on the robot
    const Vector3d obj = p - 0.1 * f.normalized();
    // the tool touches what it works on; while driving it, too, should touch nothing (the
    // stow drive's first step swings the broom from its last stroke to the carrying posture)
    if (c.volume[k].rfind("tool_", 0) == 0) {
      if (e.driving && f.norm() > 10.0) report(c.volume[k], f, p, obj, e, occupied, out);
      continue;
    }
    recent_.push_back({t, obj});
    volume_t_[c.volume[k]] = t;
    // explained by the map: its surface lies between the contact point and 10 cm behind it
    bool mapped = false;
    for (double back : {0.0, 0.05, 0.1}) mapped |= occupied(p - back * f.normalized());
    // pressed by an object the planner did not know of, harder than the limit: the drive stops
    // (a mapped one is the footprint's or the posture's fault: replanning in the same map would
    // meet it again; it is reported below)
    if (e.driving && p_.drive_force_max > 0 && !mapped && armed && f.norm() > p_.drive_force_max) {
      armed = false;
      out.push_back({Detection::DriveForceLimit,
                     {{"volume", c.volume[k]}, {"force_N", f.norm()}, {"limit_N", p_.drive_force_max}, {"at", {p.x(), p.y(), p.z()}}}});
    }
    // the latest unknown object pressing the body, for the posture's protective stop
    if (e.driving && !mapped && f.norm() > 10.0) {
      if (drive_unmapped_.size() < 30) {
        bool dup = false;
        for (const auto& o : drive_unmapped_) dup |= (o - obj).cwiseAbs().maxCoeff() < 0.1;
        if (!dup) drive_unmapped_.push_back(obj);
      }
      unmapped_t_ = t;
      unmapped_detail_ = {{"volume", c.volume[k]}, {"force_N", f.norm()}, {"at", {p.x(), p.y(), p.z()}}};
    }
    // the robot's body should touch nothing, only its tool: while driving the footprint holds
    // the carrying posture, while working the plan checks the arms at their IK postures
    if (f.norm() > 10.0) report(c.volume[k], f, p, obj, e, occupied, out);
    // sensed at once while working: the controller's environment collision avoidance keeps
    // the body off it (a contact at a mapped object is explained)
    if (e.cartesian && !mapped) {
      Finding s{Detection::ObstacleSensed, {{"volume", c.volume[k]}, {"at", {obj.x(), obj.y(), obj.z()}}}};
      s.at = obj;
      out.push_back(s);
    }
  }
  while (!recent_.empty() && recent_.front().first < t - 1.0) recent_.pop_front();
}

std::vector<Vector3d> Monitor::takeDriveUnmapped() {
  std::vector<Vector3d> v;
  v.swap(drive_unmapped_);
  return v;
}

void Monitor::heard(double t) { last_heard_t_ = std::max(last_heard_t_, t); }

void Monitor::clock(double now, double origin, std::vector<Finding>& out) {
  // the watchdog: nothing from the controller (1 kHz commands, status) for its time
  if (have_status_ && now - last_heard_t_ >= p_.watchdog - 1e-9 && !silent_) {
    silent_ = true;
    out.push_back({Detection::ControllerSilent, {{"since_s", last_heard_t_ - origin}, {"last_status_s", last_status_t_ - origin}, {"watchdog_s", p_.watchdog}}});
  }
}

void Monitor::noState(double since_s, double wall_timeout_s, std::vector<Finding>& out) {
  if (plant_silent_) return;
  plant_silent_ = true;
  out.push_back({Detection::PlantSilent, {{"since_s", since_s}, {"wall_timeout_s", wall_timeout_s}}});
}

bool Monitor::planned(const std::string& request, const std::string& reason, std::vector<Finding>& out) {
  if (reason.empty()) return true;
  out.push_back({Detection::PlannerFailed, {{"request", request}, {"reason", reason}}});
  return false;
}

bool Monitor::coverage(double fraction, double need, std::vector<Finding>& out) {
  if (fraction >= need) return true;
  out.push_back({Detection::CoverageGap, {{"coverage_of_planned", fraction}, {"needed", need}}});
  return false;
}

}  // namespace chore::exec
