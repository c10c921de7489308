// Simulated wheeled humanoid on simulated time: torque-controlled joints with torque limits and
// mechanical end stops, a velocity-controlled base with a first-order lag (so the admittance
// assumption rdot ~ rdot_des only holds approximately, as on the robot), compliant contact of
// the robot's swept-sphere volumes and tools with scene planes and boxes (spring-damper normal
// force, regularized Coulomb friction), and scripted external pushes. Integrated at a fixed step
// with classic RK4 (or Heun's method, PlantParams::integrator); deterministic: the same inputs
// give the same bits.
#pragma once

#include <cmath>
#include <cstdint>

#include <array>
#include <string>
#include <vector>

#include "chore/model.hpp"

namespace chore {

struct PlantParams {
  double dt = 1e-3;                // integration step [s]
  // time constant of the base velocity loop [s]; 0: ideal. 10 ms, a high-gain velocity loop as
  // the thesis's platform has (Sec. 5.1.4): Table 5.2 without coupling compensation oscillates
  // and settles, the critical set diverges (Fig. 5.5-5.10); with 30 ms both diverged
  double base_lag = 0.01;
  bool base_free = false;          // base coordinates unactuated (energy checks only)
  bool torque_limits = true;
  // a joint torque's commanded change is clipped to this rate and counted; infinite: no limit
  // [Nm/s] (the missions' plant has libfranka's 1 Nm/ms: missionPlantParams)
  double torque_rate_limit = INFINITY;
  // no command for this long: the base's velocity command goes to zero (and it is counted);
  // infinite: never [s]
  double command_timeout = INFINITY;
  bool end_stops = true;
  double end_stop_stiffness = 3000;  // [Nm/rad]
  double end_stop_damping = 30;      // [Nm s/rad]
  double contact_stiffness = 2e4;    // [N/m]
  double contact_damping = 150;      // [N s/m]
  // a tool tip's own compliance (a wiper's rubber lip, bristles); 0: as the robot's volumes
  double tool_contact_stiffness = 0; // [N/m]
  double tool_contact_damping = 0;   // [N s/m]
  double friction = 0.3;             // Coulomb coefficient
  double friction_vreg = 0.01;       // regularization velocity [m/s]
  // 4-wheel steering: each wheel turns toward the direction its contact point moves; with a
  // finite rate limit the base follows only the motion its wheels' actual directions allow
  // (least squares), else the steering is ideal and only reported
  double steer_rate_max = INFINITY;  // [rad/s]
  // the explicit Runge-Kutta method of a step: classic RK4 (four dynamics evaluations, fourth
  // order), or Heun's (explicit trapezoidal rule: two evaluations, second order)
  enum class Integrator { RK4, Heun } integrator = Integrator::RK4;
};

struct Surface {
  // Cup: an open vertical cylinder (a mug), outer radius half.x, height 2 half.z, its wall and
  // bottom `wall` thick: the inner wall pushes toward the axis, the bottom up, the rim up, the
  // outer wall outward (a tool that misses the opening lands on the rim or meets the side)
  enum Type { Plane, Box, Cup } type = Plane;
  std::string name;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // plane: a point; box, cup: centre
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // plane: outward unit normal
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();   // box orientation
  Eigen::Vector3d half = Eigen::Vector3d::Zero();    // box half extents
  double wall = 0.005;                               // cup: wall and bottom thickness [m]
};

// A tool rigidly attached at a TCP: its mass changes the dynamics, its tip is a contact sphere.
struct Tool {
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // in the TCP frame
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();      // contact sphere centre in the TCP frame
  double tip_radius = 0;                              // 0: no contact volume
};

// What the plant's limits did, since it started (PlantParams: torque limits, rate limit,
// command timeout).
struct PlantSafety {
  long tau_limit_count = 0;   // commands with a joint torque clipped at its limit
  long tau_rate_count = 0;    // commands with a joint torque change clipped to the rate limit
  double tau_rate_max = 0;    // the fastest change commanded [Nm/s]
  long command_timeouts = 0;  // gaps without a command longer than the timeout
};

struct ContactInfo {
  int volume = -1;        // index into the plant's contact volumes
  std::string surface;
  Eigen::Vector3d point_w, force_w;  // world contact point and force on the robot
  double depth = 0;
};

class Plant {
 public:
  Plant(const Model& model, const PlantParams& params);
  void attachTool(int side, const Tool& tool);  // between steps (rebuilds the model)
  void detachTool(int side);
  void addSurface(const Surface& s);
  // Which robot volumes touch the scene: by default all but the base's.
  void setContactBodies(const std::vector<std::string>& volume_names);

  void setState(const VectorX& q, const VectorX& qd);
  // Command held until the next one: torques (nq; base rows ignored), base velocity now and its
  // rate (the velocity loop tracks v(t) = base_vel + base_acc (t - t_cmd)).
  void setCommand(const VectorX& tau, const Eigen::Vector3d& base_vel, const Eigen::Vector3d& base_acc);
  // External force [N, world] on a body point (body frame) until time t_end.
  void addPush(int body, const Eigen::Vector3d& point_body, const Eigen::Vector3d& force_w, double t_end);
  void step();

  double time() const { return t_; }
  const VectorX& q() const { return q_; }
  const VectorX& qd() const { return qd_; }
  const VectorX& tauApplied() const { return tau_applied_; }
  const Model& model() const { return model_; }
  const PlantParams& params() const { return params_; }
  const PlantSafety& safety() const { return safety_; }
  // Force and torque the environment exerts on the tool/hand, in the TCP frame (wrist F/T).
  Vector6d tcpWrench(int side) const { return ft_[side]; }
  const std::vector<ContactInfo>& contacts() const { return contacts_; }
  bool hasTool(int side) const { return has_tool_[side]; }
  const std::string& contactVolumeName(int volume) const { return volumes_[volume].name; }
  const std::vector<Surface>& surfaces() const { return surfaces_; }
  size_t contactVolumeCount() const { return volumes_.size(); }
  double energy();  // kinetic + gravitational [J]
  // steering angle (base frame) and rate of wheel k (0..3; 0 without wheels) [rad, rad/s]
  double steerAngle(int k) const { return k < static_cast<int>(steer_.size()) ? steer_[k] : 0.0; }
  double steerRate(int k) const { return k < static_cast<int>(steer_rate_.size()) ? steer_rate_[k] : 0.0; }

 private:
  struct ContactVolume {
    std::string name;
    int body;
    bool capsule;
    double radius;
    Eigen::Vector3d a, b;
    int side;  // TCP side whose wrist sensor sees it, -1 none
  };
  struct Push {
    int body;
    Eigen::Vector3d point, force;
    double t_end;
  };
  void derivative(double t, const VectorX& q, const VectorX& qd, VectorX& qdd, bool record);
  void addContactForces(const VectorX& qd, bool record);

  Model model_, base_model_;
  std::array<Tool, 2> tools_;
  std::array<bool, 2> has_tool_{false, false};
  void rebuildTools();
  PlantParams params_;
  Data data_;
  double t_ = 0;
  VectorX q_, qd_, tau_cmd_, tau_applied_, tau_total_;
  Eigen::Vector3d base_vel_ = Eigen::Vector3d::Zero(), base_acc_ = Eigen::Vector3d::Zero();
  double t_cmd_ = 0;
  bool have_cmd_ = false, timed_out_ = false;
  double t_tau_ = 0;  // the last command's time
  PlantSafety safety_;
  std::vector<Eigen::Vector2d> wheels_;
  std::vector<double> steer_, steer_rate_;
  Eigen::Vector3d base_vel_eff_ = Eigen::Vector3d::Zero();
  bool steer_limited_ = false;
  void updateSteering();
  std::vector<uint64_t> near_;  // per contact volume: surfaces within reach (bit mask)
  double near_travel_ = INFINITY;  // bound on how far any volume moved since near_ [m]
  // the end of the last step: data_'s kinematics and the contact torque at (end_q_, end_qd_),
  // which the next step's first stage reuses when its state is that one (no base impulse)
  VectorX end_q_, end_qd_, end_contact_tau_;
  bool end_valid_ = false;
  void updateNear();
  std::vector<Surface> surfaces_;
  std::vector<ContactVolume> volumes_;
  std::vector<Push> pushes_;
  std::vector<ContactInfo> contacts_;
  std::array<Vector6d, 2> ft_;
  std::array<int, 2> tcp_frame_{-1, -1};
  // RK4 scratch
  VectorX k1q_, k1v_, k2q_, k2v_, k3q_, k3v_, k4q_, k4v_, qs_, vs_, Jrow_;
  MatrixX Jp_;
};

}  // namespace chore
