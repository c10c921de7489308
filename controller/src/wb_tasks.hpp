// The whole-body task library (thesis Ch. 3) as small objects for the hierarchy: each task has a
// name, a level, a Jacobian (its rows enter the null-space projectors of the levels below), a
// generalized force with its damping, a potential (for the storage functions) and an activation.
// Internal to the controller library. Construction allocates; update() does not.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "chore/controller.hpp"
#include "chore/self_collision.hpp"
#include "impedance.hpp"

namespace chore::wb {

// What a task sees of the current cycle. yd is the closed-loop velocity (base rows: the
// admittance velocity, upper body: the measured joint velocities).
struct Ctx {
  const Model* m = nullptr;
  Data* d = nullptr;
  double t = 0;
  const VectorX* q = nullptr;
  const VectorX* yd = nullptr;
  int nb = 0, nu = 0;
  bool base = false;
  const Eigen::LLT<MatrixX>* llt_qq = nullptr;
  const MatrixX* minv_qq = nullptr;  // M_qq^-1 (from llt_qq) where the caller has it
  Eigen::Vector3d adm_mass = Eigen::Vector3d::Ones();
  double damping_floor = 1.0;
  const std::vector<BoxObstacle>* obstacles = nullptr;
  const std::array<Vector6d, 2>* wrench = nullptr;  // measured at the wrists (TCP frame), or null
  double dt = 1e-3;                                 // since the previous cycle
  // out = Mbar^-1 x with Mbar = blkdiag(M_adm, M_qq) (5.17); no allocation
  void minv(const Eigen::Ref<const VectorX, 0, Eigen::InnerStride<>>& x, Eigen::Ref<VectorX> out) const;
  double mbarDiag(int k) const;  // diagonal element of Mbar
};

// C1 activation of a unilateral constraint from its activation variable theta (a distance, a
// manipulability): 1 (fully active) below theta1, 0 above theta2, the cubic (4.68) between;
// discontinuous: 1 below theta2, else 0 (4.62).
double unilateralActivation(double theta, double theta1, double theta2, bool discontinuous);

class Task {
 public:
  Task(std::string name, std::string type, int level, int max_rows, int n);
  virtual ~Task() = default;
  // compute J, row_act, tau, V, err for the current cycle
  virtual void update(const Ctx& c) = 0;
  virtual bool unilateral() const { return false; }
  // Mbar^-1 J^T of this cycle's rows (n x rows) where update() computed it, else null
  virtual const MatrixX* minvRows() const { return nullptr; }

  // online activation: C1 ramp from the current value to target over T seconds
  void rampTo(double target, double t, double T);
  void stepActivation(double t);

  std::string name, type;
  int level;
  int max_rows;
  int rows = 0;
  MatrixX J;       // max_rows x n; the first `rows` are valid
  VectorX row_act; // per row activation in [0, 1] (unilateral constraints), before `a`
  // what each row is from cycle to cycle (a collision pair, a joint past its limit; else the
  // row's index), with name_key and level: the hierarchy's rows are matched to the previous
  // cycle's by it for their time derivative (tau_mu (5.60))
  std::vector<int> row_key;
  uint64_t name_key = 0;
  VectorX tau;     // generalized force of the task (n), before activation and projection
  double V = 0, err = 0;
  // the power the task's damping takes out this cycle, the sum of d (row . ydot_err)^2 over its
  // damped rows (the velocity error to a moving reference where it tracks one), before
  // activation and projection [W]; 0 for a task without damping
  double P_diss = 0;
  double a = 1, a0 = 1, a1 = 1, t0 = 0, T = 0;  // task activation and its ramp
  bool fading_out = false;  // removed or moved: delete when a reaches 0
  double d_min = INFINITY;  // collision and workspace tasks: the smallest distance seen [m]
  int d_min_pair[2] = {-1, -1};  // self-collision: its volumes, where d_min is an exact distance
  bool keep_target = false;
  int stage = 4;            // profiling stage (controllerStageNames) // joint tasks configured without a target keep the previous one
  // carry state over from the task of the same name in the previous configuration
  virtual void inherit(const Task& old);
};

class CartesianTask : public Task {
 public:
  CartesianTask(const CartesianTaskConfig& cfg, int frame, int n);
  // from p0, q0 at t; the damping goes over from what the previous task damped (the velocity
  // error to its streamed twist, or the plain velocity) in kDampingBlend
  void start(double t, const Eigen::Vector3d& p0, const Eigen::Quaterniond& q0, bool from_streamed = false,
             const Vector6d& twist_from = Vector6d::Zero());
  // the twist the damping works against at t (zero: it damps the velocity), and whether it does
  bool streamedTwist(double t, Vector6d& v) const;
  static constexpr double kDampingBlend = 0.02;  // [s]
  static constexpr double kStreamGrace = 0.01;   // [s] a streamed segment runs on past its end (reference)
  void reference(double t, Eigen::Vector3d& p, Eigen::Quaterniond& q) const;
  // the reference's twist (linear, angular; world) at t: zero at rest
  Vector6d referenceTwist(double t) const;
  void update(const Ctx& c) override;
  const MatrixX* minvRows() const override { return &X_; }

  CartesianTaskConfig cfg;
  int frame;
  Eigen::Vector3d p0, p1, p, pd;
  Eigen::Quaterniond q0, q1, qdes;
  Eigen::Matrix3d R;
  double t_start = 0, traj_T = 0;
  bool from_streamed = false;
  Vector6d twist_from = Vector6d::Zero();
  SpringWrench sw;
  Eigen::Vector3d f_int = Eigen::Vector3d::Zero();  // force-limit feedback, integral part [N]
  Eigen::Vector3d f_fb = Eigen::Vector3d::Zero();   // the reduction applied this cycle [N]
  double tank = 0;         // the force feedback's energy tank [J] (cfg.force_feedback_tank full)
  bool tank_limited = false;  // this cycle the tank scaled the feedback down

 private:
  MatrixX J6_, X_;
  std::vector<int> moved_;  // the coordinates the frame moves this cycle (J6_'s nonzero columns)
  DdBasis dd_basis_;  // the Double Diagonalization's last eigenvectors (warm start)
};

std::unique_ptr<Task> makeTask(const TaskSpec& spec, const Model& model, const VectorX& q, SelfCollision* sca);
// manipulability of a singularity task (-1 for other tasks)
double taskManipulability(const Task& t);

}  // namespace chore::wb
