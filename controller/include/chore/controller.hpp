// Whole-body impedance controller (thesis Sec. 2.2, 3.4.1, 5.1): Cartesian impedance at one or
// both TCPs on the whole kinematic chain (platform + torso + arm), damping by Double
// Diagonalization, platform admittance (5.1) with coupling compensation (5.13)-(5.15), and the
// storage function V (5.21) every cycle.
//
// configure() runs at configuration time and may allocate; update() is the 1 kHz cycle and
// neither allocates nor throws.
#pragma once

#include <array>
#include <map>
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
  double traj_duration = 0.0;  // 0: step; > 0: a trajectory from the current reference
  // false: quintic (at rest at both ends), damping on the velocity; true: constant velocity, for
  // streamed paths, and while it moves the damping acts on the velocity error (tracking).
  bool traj_linear = false;
  // Holding the measured contact force at the force limits (wrist F/T sensor,
  // setMeasuredWrench): where the force the tool applies along a translational axis of the
  // reference frame exceeds its limit, the spring force is reduced by gain * excess plus the
  // integral of gain_i * excess (reset toward 0 below the limit). 0, 0: the spring's saturation
  // alone, which bounds the force only quasi-statically (inertia and damping add to it).
  double force_feedback = 0.0;    // proportional gain [-]
  double force_feedback_i = 0.0;  // integral gain [1/s]
  // The feedback lowers the spring's force after V is taken from the spring, so what it does is
  // not in V: an energy tank bounds it. The tank starts full at force_feedback_tank [J], takes in
  // the power the task's damping dissipates (up to full) and what the feedback takes out, and
  // pays what it puts in (the feedback's force times the TCP's velocity); where a cycle would
  // take more than the tank holds, the feedback is scaled down to what is left. V + the tank
  // then never rises by the feedback.
  double force_feedback_tank = 1.0;
};

// One task of the hierarchy other than a Cartesian impedance (those are CartesianTaskConfig).
// Types and their parameters (defaults in taskParamDefaults()):
//   joint_impedance, torso_impedance  group; stiffness [Nm/rad], damping_ratio; target (rad, one
//                                     per joint of the group; empty: the posture at configuration
//                                     or the previous task's target; then optionally one end
//                                     velocity per joint [rad/s, m/s], 0 without); traj_duration
//                                     [s]: reach a new target from the previous one on a cubic
//                                     that starts at the previous task's reference velocity and
//                                     ends at the end velocity (a streamed path is C1)
//   joint_damping                     group; damping [Nm s/rad]
//   end_stops                         group; stiffness, margin [rad], damping_ratio   (3.58)-(3.59)
//   singularity                       side; m0, stiffness                             (3.55)-(3.57)
//   self_collision                    f_max [N], d0, d1 [m], damping_ratio, max_rows  (3.8)-(3.24)
//   env_collision                     the same, against ControllerConfig::obstacles
//   torso_workspace                   stiffness [N/m], d0 [m], damping_ratio, f_load [N] (0: the
//                                     weight the model's torso_3 carries), alpha [rad],
//                                     tau_limit [Nm]                                   (3.42)-(3.53)
//   platform_singularity              f_max, d0 [m], gain [m/(N s)]: repels the ICR from the wheels
//                                     in the admittance (3.25)-(3.36); no rows in the hierarchy
// Unilateral tasks (end_stops, singularity, *_collision, torso_workspace) take `discontinuous`
// (0/1): 1 switches their projector rows on and off at the activation border (4.62) instead of
// the C1 transition (4.68).
struct TaskSpec {
  std::string name, type;
  int level = 1;
  bool active = true;
  std::string group;  // joint tasks: base, torso, right_arm, left_arm, arms, neck, upper, all
  int side = kRight;  // singularity
  std::map<std::string, double> params;
  std::vector<double> target;
};

// An oriented box obstacle for env_collision: centre, half extents, rotation about z [rad].
struct BoxObstacle {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Constant(0.1);
  double yaw = 0;
};

const std::vector<std::string>& knownTaskTypes();
// default parameters of a task type (empty map for an unknown type)
std::map<std::string, double> taskParamDefaults(const std::string& type);
// coordinates of a joint group, empty for an unknown group
std::vector<int> groupCoords(const Model& model, const std::string& group);

constexpr int kMaxLevels = 16;

struct ControllerConfig {
  long config_id = 0;
  std::vector<CartesianTaskConfig> cartesian;
  std::vector<TaskSpec> tasks;
  std::vector<BoxObstacle> obstacles;
  // null-space projector of the hierarchy: none, successive-static, successive-dynamic,
  // augmented-static, augmented-dynamic (W = Mbar, the closed-loop inertia (5.17))
  std::string projector = "augmented-dynamic";
  // online changes: tasks added, removed or moved to another level fade over this time [s]
  double transition_time = 0.5;
  double joint_damping = 2.0;     // [Nm s/rad]
  double damping_floor = 1.0;     // minimum modal stiffness in the damping design [1/s^2]
  bool base_active = true;
  Eigen::Vector3d adm_mass{7.5, 7.5, 2.5};   // Table 5.2
  Eigen::Vector3d adm_damping{24, 24, 8};
  bool coupling_compensation = true;
  // tau_mu (5.60): cancels the Coriolis/centrifugal coupling between the priority levels
  // (power-conserving; the augmented dynamically consistent projector only; scenario tau-mu is
  // the thesis's Fig. 5.23 comparison, off against on)
  bool tau_mu = true;
  // its largest norm [Nm]: a bound for fast-turning rows (collision pairs passing close). The
  // built-in home's missions stay below 2.7 Nm and the thesis's experiment at 1.8 Nm; in the
  // campaign it was reached in 48 of 558 missions (every self-colliding sweep among them)
  double tau_mu_max = 10.0;
  bool gravity_compensation = true;
  // The gravity model's errors identified at rest (controller_config_t.gravity_identification):
  // at each new posture where the robot rests (every joint slower than 0.01 rad/s and the base
  // than 0.01 m/s for 0.3 s, both wrists below 1 N, no joint at an end stop), the torque that holds
  // it minus the model's gravity and its inertial torque M qdd (a slow swing) is a sample of
  // Y(q) dpi, the bodies' mass and first-moment errors
  // (gravityRegressorAfterCrba); dpi is the regularized least-squares fit of all samples (a prior of
  // 20 % on each mass, 2 cm on each centre of mass), and the gravity compensation adds Y(q) dpi,
  // reached over 1 s after each new fit. A sample more than 5 Nm and 30 % of a joint's gravity off
  // is dropped (something holds the robot). Off: the nominal model (the fit is kept).
  bool gravity_identification = false;
  double status_rate_hz = 100.0;
  std::array<double, 2> tool_mass{0.0, 0.0};
  std::array<Eigen::Vector3d, 2> tool_com{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  // working point of the tool in the TCP frame: the controlled frame ("<side>_tool")
  std::array<Eigen::Vector3d, 2> tool_tip{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  // orientation of the controlled frame in the TCP frame (the tool's axes, Table 7.1)
  std::array<Eigen::Quaterniond, 2> tool_rot{Eigen::Quaterniond::Identity(), Eigen::Quaterniond::Identity()};
};

// Empty when valid, else a one-line reason naming the field and the rule.
std::string validateConfig(const ControllerConfig& cfg, const Model& model);

// Fig. 6.3's default whole-body hierarchy around the given Cartesian tasks (which go to level 1):
// 1 strong, tight collision fields with the tasks; 2 weak, wide collision fields; 3 torso
// workspace; 4 singularity avoidance; 5 end stops; 6 torso impedance; 7 joint damping.
ControllerConfig defaultHierarchy(const Model& model, std::vector<CartesianTaskConfig> cartesian);

struct LevelStatus {
  double S = 0, Sdot = 0;     // storage function of the level (5.64) and its rate
  double V = 0, T = 0;        // its potential and kinetic part
  double err = 0;             // largest task error on the level (units of its tasks)
  double r = 1;               // |tau_i^p| / |tau_i| (Fig. 4.17): how much of the level gets through
  double activation = 0;      // largest task activation on the level
  double tau_norm = 0;        // |tau_i^p|
};

struct TaskStatus {
  const std::string* name = nullptr;
  int level = 0;
  double activation = 0, err = 0, V = 0, tau_norm = 0;  // tau_norm: |activation * tau_t| before projection
  int rows = 0;
};

// What one cycle produced; read after update().
struct ControllerOutput {
  VectorX tau;                  // nq; base rows are zero (the base is velocity-controlled)
  Eigen::Vector3d base_vel = Eigen::Vector3d::Zero(), base_acc = Eigen::Vector3d::Zero();
  double V = 0, Vdot = 0, P_diss = 0, E_kin = 0, V_imp = 0;
  // V = E_kin + V_imp: without projections the closed loop's storage function (5.21); with
  // them the sum of the levels' S_i (5.64), which is not one (thesis Sec. 5.2.4)
  bool V_is_level_sum = false;
  double tau_mu_norm = 0, P_mu = 0;  // |tau_mu| (5.60) [Nm] and its power tau_mu^T ydot [W]
  // the force feedback's energy tank per side (CartesianTaskConfig::force_feedback_tank) [J]
  // (NaN: no Cartesian task), and the cycles so far in which an empty tank scaled it down
  std::array<double, 2> ff_tank{NAN, NAN};
  long ff_tank_limited = 0;
  // pose of the controlled frame (TCP + tool tip) and its reference: p, quat (w x y z)
  std::array<Eigen::Matrix<double, 7, 1>, 2> tcp_pose, tcp_ref;
  std::array<double, 2> pos_err{0, 0}, rot_err{0, 0};
  std::array<Vector6d, 2> wrench_spring;
  Eigen::Vector3d base_vel_des = Eigen::Vector3d::Zero();
  bool finite = true;
  int n_levels = 0;
  std::array<LevelStatus, kMaxLevels> levels;
  std::vector<TaskStatus> tasks;      // sized at configuration
  double d_min_self = INFINITY, d_min_env = INFINITY;  // [m], of the pairs the tasks looked at
  int gravity_id_samples = 0;        // postures in the gravity identification's fit
  double gravity_id_correction = 0;  // its correction of the gravity torque here, the largest joint's [Nm]
  int self_pair[2] = {-1, -1};  // the volumes (model.volumes indices) of d_min_self, -1: none
  std::array<double, 2> manipulability{0, 0};
  Eigen::Vector2d icr = Eigen::Vector2d::Zero();       // ICR in the base frame [m] (0 when not rotating)
  double d_icr = INFINITY;                             // ICR to the nearest wheel [m]
  // with setProfiling(true): wall time of each stage of the last cycle [us]
  std::array<double, 7> stage_us{};
};

// names of ControllerOutput::stage_us
const std::array<const char*, 7>& controllerStageNames();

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
  // The wrist F/T sensor of a side (the contact wrench on the robot in the TCP frame), for the
  // force-limit feedback of that side's Cartesian task; used by the next update().
  void setMeasuredWrench(int side, const Vector6d& w);
  const ControllerOutput& output() const;
  const Model& model() const;
  // The gravity identification's fit (ControllerConfig::gravity_identification): the bodies' mass
  // and first-moment errors, 4 a body as gravityRegressorAfterCrba lays them out (zero: none yet).
  const VectorX& gravityEstimate() const;
  // time the stages of each cycle (steady_clock reads; no allocation)
  void setProfiling(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chore
