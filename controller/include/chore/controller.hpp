// Whole-body impedance controller (thesis Sec. 2.2, 3.4.1, 5.1): Cartesian impedance at one or
// both TCPs on the whole kinematic chain (platform + torso + arm), damping by Double
// Diagonalization, platform admittance (5.1) with coupling compensation (5.13)-(5.15), and the
// storage function V (5.21) every cycle.
//
// configure() runs at configuration time and may allocate; update() is the 1 kHz cycle and
// neither allocates nor throws.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "chore/model.hpp"

namespace chore {

enum Side { kRight = 0, kLeft = 1 };
const char* sideName(int side);

struct CartesianTaskConfig {
  std::string name = "cartesian_right";
  int side = kRight;
  bool active = true;
  int level = 1;
  Eigen::Vector3d k_tra{500, 500, 500};   // [N/m], tool frame
  Eigen::Vector3d k_rot{100, 100, 100};   // [Nm/rad], tool frame
  double damping_ratio = 0.7;
  Vector6d wrench_lower = Vector6d::Constant(-INFINITY);  // [N, Nm], tool frame
  Vector6d wrench_upper = Vector6d::Constant(INFINITY);
  Eigen::Vector3d ref_pos = Eigen::Vector3d::Zero();
  Eigen::Quaterniond ref_quat = Eigen::Quaterniond::Identity();
  double traj_duration = 0.0;  // 0: step; > 0: quintic from the current reference
};

struct ControllerConfig {
  long config_id = 0;
  std::vector<CartesianTaskConfig> cartesian;
  double joint_damping = 2.0;     // [Nm s/rad]
  double damping_floor = 1.0;     // minimum modal stiffness in the damping design [1/s^2]
  bool base_active = true;
  Eigen::Vector3d adm_mass{7.5, 7.5, 2.5};   // Table 5.2
  Eigen::Vector3d adm_damping{24, 24, 8};
  bool coupling_compensation = true;
  bool gravity_compensation = true;
  double status_rate_hz = 100.0;
  std::array<double, 2> tool_mass{0.0, 0.0};
  std::array<Eigen::Vector3d, 2> tool_com{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  // working point of the tool in the TCP frame: the controlled frame ("<side>_tool", TCP axes)
  std::array<Eigen::Vector3d, 2> tool_tip{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

// Empty when valid, else a one-line reason naming the field and the rule.
std::string validateConfig(const ControllerConfig& cfg, const Model& model);

// What one cycle produced; read after update().
struct ControllerOutput {
  VectorX tau;                  // nq; base rows are zero (the base is velocity-controlled)
  Eigen::Vector3d base_vel = Eigen::Vector3d::Zero(), base_acc = Eigen::Vector3d::Zero();
  double V = 0, Vdot = 0, P_diss = 0, E_kin = 0, V_imp = 0;
  // pose of the controlled frame (TCP + tool tip) and its reference: p, quat (w x y z)
  std::array<Eigen::Matrix<double, 7, 1>, 2> tcp_pose, tcp_ref;
  std::array<double, 2> pos_err{0, 0}, rot_err{0, 0};
  std::array<Vector6d, 2> wrench_spring;
  Eigen::Vector3d base_vel_des = Eigen::Vector3d::Zero();
  bool finite = true;
};

class WholeBodyController {
 public:
  explicit WholeBodyController(const Model& model);
  ~WholeBodyController();
  WholeBodyController(const WholeBodyController&) = delete;
  WholeBodyController& operator=(const WholeBodyController&) = delete;

  // Validate and apply; on failure keeps the previous configuration and returns false.
  // t is the current time, used to start reference trajectories.
  bool configure(const ControllerConfig& cfg, double t, const VectorX& q, std::string* why);
  bool configured() const;
  const ControllerConfig& config() const;

  // One control cycle at time t [s] for the measured state.
  const ControllerOutput& update(double t, const VectorX& q, const VectorX& qd);
  const ControllerOutput& output() const;
  const Model& model() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chore
