#include "chore/controller.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

#include "impedance.hpp"

namespace chore {

const char* sideName(int side) { return side == kLeft ? "left" : "right"; }

namespace {

bool finiteVec(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.allFinite(); }

}  // namespace

std::string validateConfig(const ControllerConfig& c, const Model& model) {
  std::vector<std::string> names;
  int per_side[2] = {0, 0};
  for (size_t i = 0; i < c.cartesian.size(); ++i) {
    const auto& t = c.cartesian[i];
    const std::string tag = "cartesian[" + std::to_string(i) + "] '" + t.name + "': ";
    if (t.name.empty()) return tag + "name must not be empty";
    for (const auto& n : names)
      if (n == t.name) return tag + "duplicate task name";
    names.push_back(t.name);
    if (t.side != kRight && t.side != kLeft) return tag + "frame must be right or left";
    if (model.frameId(std::string(sideName(t.side)) + "_tcp") < 0) return tag + "the model has no TCP frame for this side";
    if (++per_side[t.side] > 1) return tag + "only one Cartesian impedance per TCP";
    if (t.level != 1) return tag + "level must be 1 (one priority level in the controller core)";
    if (!finiteVec(t.k_tra) || (t.k_tra.array() < 0).any()) return tag + "k_tra must be finite and >= 0 [N/m]";
    if (!finiteVec(t.k_rot) || (t.k_rot.array() < 0).any()) return tag + "k_rot must be finite and >= 0 [Nm/rad]";
    if (!std::isfinite(t.damping_ratio) || t.damping_ratio < 0 || t.damping_ratio > 2)
      return tag + "damping_ratio must be in [0, 2]";
    for (int k = 0; k < 6; ++k) {
      if (std::isnan(t.wrench_lower[k]) || std::isnan(t.wrench_upper[k])) return tag + "wrench limits must not be NaN";
      if (t.wrench_lower[k] > 0 || t.wrench_upper[k] < 0)
        return tag + "wrench limits must satisfy lower <= 0 <= upper on every axis";
    }
    if (!finiteVec(t.ref_pos)) return tag + "ref_pos must be finite";
    if (!t.ref_quat.coeffs().allFinite() || std::abs(t.ref_quat.norm() - 1.0) > 1e-3)
      return tag + "ref_quat must be a unit quaternion";
    if (!std::isfinite(t.traj_duration) || t.traj_duration < 0) return tag + "traj_duration must be finite and >= 0 [s]";
  }
  if (!std::isfinite(c.joint_damping) || c.joint_damping < 0) return "joint_damping must be finite and >= 0 [Nm s/rad]";
  if (!std::isfinite(c.damping_floor) || c.damping_floor < 0) return "damping_floor must be finite and >= 0 [1/s^2]";
  if (!finiteVec(c.adm_mass) || (c.adm_mass.array() <= 0).any()) return "adm_mass must be finite and > 0 [kg, kg m^2]";
  if (!finiteVec(c.adm_damping) || (c.adm_damping.array() < 0).any()) return "adm_damping must be finite and >= 0 [kg/s]";
  if (!std::isfinite(c.status_rate_hz) || c.status_rate_hz < 1 || c.status_rate_hz > 1000)
    return "status_rate_hz must be in [1, 1000]";
  for (int s = 0; s < 2; ++s) {
    if (!std::isfinite(c.tool_mass[s]) || c.tool_mass[s] < 0) return "tool_mass must be finite and >= 0 [kg]";
    if (!finiteVec(c.tool_com[s])) return "tool_com must be finite [m]";
    if (!finiteVec(c.tool_tip[s]) || c.tool_tip[s].norm() > 2.0) return "tool_tip must be finite and within 2 m of the TCP";
  }
  if (model.n_base != 3 && c.base_active) return "base_active needs a model with a planar base";
  return "";
}

struct TaskState {
  CartesianTaskConfig cfg;
  int frame = -1;
  Eigen::Vector3d p0, p1;
  Eigen::Quaterniond q0, q1;
  double t0 = 0, T = 0;
  MatrixX J, X;  // 6 x n Jacobian, n x 6 M^-1 J^T

  void reference(double t, Eigen::Vector3d& p, Eigen::Quaterniond& q) const {
    if (T <= 0 || t >= t0 + T) {
      p = p1;
      q = q1;
      return;
    }
    const double s = quinticProgress(std::max(0.0, (t - t0) / T));
    p = p0 + s * (p1 - p0);
    q = q0.slerp(s, q1);
  }
};

struct WholeBodyController::Impl {
  Model base_model, model;
  Data data;
  ControllerConfig cfg;
  bool configured = false;
  std::vector<TaskState> tasks;
  int nb = 0, nu = 0;  // base coordinates, upper-body coordinates
  MatrixX Mqq;
  Eigen::LLT<MatrixX> llt_qq;
  VectorX tau, yb, cvec, tmp_u;
  int tcp_frame[2] = {-1, -1};
  Eigen::Vector3d rdot_des = Eigen::Vector3d::Zero(), rddot_prev = Eigen::Vector3d::Zero();
  double t_prev = 0, V_prev = 0;
  bool have_prev = false;
  ControllerOutput out;

  explicit Impl(const Model& m) : base_model(m), model(m), data(m) { resize(); }

  void resize() {
    nb = model.n_base;
    nu = model.nq - nb;
    Mqq.resize(nu, nu);
    Mqq.setIdentity();
    llt_qq.compute(Mqq);
    tau = VectorX::Zero(model.nq);
    yb = VectorX::Zero(model.nq);
    cvec = VectorX::Zero(model.nq);
    tmp_u = VectorX::Zero(nu);
    for (int s = 0; s < 2; ++s) {
      tcp_frame[s] = model.frameId(std::string(sideName(s)) + "_tool");
      if (tcp_frame[s] < 0) tcp_frame[s] = model.frameId(std::string(sideName(s)) + "_tcp");
    }
    out.tau = VectorX::Zero(model.nq);
    for (auto& p : out.tcp_pose) p.setZero();
    for (auto& p : out.tcp_ref) p.setZero();
    for (auto& w : out.wrench_spring) w.setZero();
  }
};

WholeBodyController::WholeBodyController(const Model& model) : impl_(std::make_unique<Impl>(model)) {}
WholeBodyController::~WholeBodyController() = default;
bool WholeBodyController::configured() const { return impl_->configured; }
const ControllerConfig& WholeBodyController::config() const { return impl_->cfg; }
const ControllerOutput& WholeBodyController::output() const { return impl_->out; }
const Model& WholeBodyController::model() const { return impl_->model; }

bool WholeBodyController::configure(const ControllerConfig& cfg, double t, const VectorX& q, std::string* why) {
  Impl& I = *impl_;
  const std::string err = validateConfig(cfg, I.base_model);
  if (!err.empty()) {
    if (why) *why = err;
    return false;
  }
  if (q.size() != I.base_model.nq || !q.allFinite()) {
    if (why) *why = "configure: state has the wrong size or is not finite";
    return false;
  }
  // Current references of the tasks that run now, to start trajectories from.
  std::vector<std::pair<int, std::pair<Eigen::Vector3d, Eigen::Quaterniond>>> current;
  for (const auto& ts : I.tasks) {
    Eigen::Vector3d p;
    Eigen::Quaterniond qq;
    ts.reference(t, p, qq);
    current.push_back({ts.cfg.side, {p, qq}});
  }
  const bool tools_changed = !I.configured || cfg.tool_mass != I.cfg.tool_mass || cfg.tool_com != I.cfg.tool_com ||
                             cfg.tool_tip != I.cfg.tool_tip;
  if (tools_changed) {
    I.model = I.base_model;
    for (int s = 0; s < 2; ++s) {
      const int tcp = I.model.frameId(std::string(sideName(s)) + "_tcp");
      if (cfg.tool_mass[s] > 0) attachPayload(I.model, tcp, cfg.tool_mass[s], cfg.tool_com[s]);
      Frame tool = I.model.frames[tcp];
      tool.name = std::string(sideName(s)) + "_tool";
      tool.placement.r += tool.placement.E.transpose() * cfg.tool_tip[s];
      I.model.frames.push_back(tool);
    }
    I.data = Data(I.model);
    I.resize();
  }
  forwardKinematics(I.model, I.data, q);
  std::vector<TaskState> tasks;
  for (const auto& tc : cfg.cartesian) {
    if (!tc.active) continue;
    TaskState ts;
    ts.cfg = tc;
    ts.frame = I.model.frameId(std::string(sideName(tc.side)) + "_tool");
    ts.p1 = tc.ref_pos;
    ts.q1 = tc.ref_quat.normalized();
    ts.T = tc.traj_duration;
    ts.t0 = t;
    bool found = false;
    for (const auto& c : current)
      if (c.first == tc.side) {
        ts.p0 = c.second.first;
        ts.q0 = c.second.second;
        found = true;
      }
    if (!found) {
      Eigen::Matrix3d R;
      framePose(I.model, I.data, ts.frame, R, ts.p0);
      ts.q0 = Eigen::Quaterniond(R);
    }
    if (ts.q0.dot(ts.q1) < 0) ts.q1.coeffs() *= -1.0;  // shortest way
    ts.J = MatrixX::Zero(6, I.model.nq);
    ts.X = MatrixX::Zero(I.model.nq, 6);
    tasks.push_back(std::move(ts));
  }
  if (!cfg.base_active) I.rdot_des.setZero(), I.rddot_prev.setZero();
  I.tasks = std::move(tasks);
  I.cfg = cfg;
  I.configured = true;
  return true;
}

const ControllerOutput& WholeBodyController::update(double t, const VectorX& q, const VectorX& qd) {
  Impl& I = *impl_;
  const Model& m = I.model;
  Data& d = I.data;
  ControllerOutput& o = I.out;
  const int nb = I.nb, nu = I.nu;
  const ControllerConfig& c = I.cfg;
  const bool base = I.configured && c.base_active && nb == 3;

  double dt = I.have_prev ? t - I.t_prev : 1e-3;
  if (!(dt > 0)) dt = 1e-3;
  if (dt > 0.01) dt = 0.01;
  // admittance (5.1), integrated with the acceleration of the previous cycle over the real period
  if (base && I.have_prev) I.rdot_des += dt * I.rddot_prev;
  if (!base) I.rdot_des.setZero();

  crba(m, d, q);  // also forward kinematics
  I.Mqq = d.M.bottomRightCorner(nu, nu);
  I.llt_qq.compute(I.Mqq);
  I.tau.setZero();
  double V_imp = 0, P_diss = 0;

  for (int s = 0; s < 2; ++s) {
    o.pos_err[s] = o.rot_err[s] = 0;
    o.wrench_spring[s].setZero();
  }
  const auto qd_u = qd.tail(nu);
  for (auto& ts : I.tasks) {
    const int s = ts.cfg.side;
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, ts.frame, R, p);
    frameJacobian(m, d, ts.frame, ts.J);
    if (!base && nb > 0) ts.J.leftCols(nb).setZero();
    Eigen::Vector3d pd;
    Eigen::Quaterniond qdes;
    ts.reference(t, pd, qdes);
    const Eigen::Matrix3d Rd = qdes.toRotationMatrix();

    SpringWrench sw = cartesianSpring(Rd, pd, R, p, ts.cfg);
    V_imp += sw.potential;
    Vector6d W;
    W.head<3>() = Rd * sw.force_ref;
    W.tail<3>() = R * sw.torque_tool;
    I.tau.noalias() += ts.J.transpose() * W;

    // reflected inertia of the closed loop, Mbar = blkdiag(M_adm, M_qq) (5.17)
    ts.X.topRows(nb).setZero();
    if (base)
      for (int k = 0; k < nb; ++k) ts.X.row(k) = ts.J.col(k).transpose() / c.adm_mass[k];
    auto Xq = ts.X.bottomRows(nu);
    Xq = ts.J.rightCols(nu).transpose();
    I.llt_qq.solveInPlace(Xq);
    Matrix6d Linv = ts.J * ts.X;
    Matrix6d Kw = Matrix6d::Zero();
    Kw.topLeftCorner<3, 3>() = Rd * ts.cfg.k_tra.asDiagonal() * Rd.transpose();
    Kw.bottomRightCorner<3, 3>() = Rd * ts.cfg.k_rot.asDiagonal() * Rd.transpose();
    const Matrix6d D = doubleDiagonalizationDamping(Linv, Kw, ts.cfg.damping_ratio, c.damping_floor);
    // (5.11): the damping acts on the upper body only, tau_damp = -(0; D_qq qd) with
    // D_qq = J_q^T D J_q; the platform is damped by its admittance D_adm alone.
    const Vector6d xd = ts.J.rightCols(nu) * qd_u;
    const Vector6d Fd = -D * xd;
    I.tau.tail(nu).noalias() += ts.J.rightCols(nu).transpose() * Fd;
    P_diss += xd.dot(D * xd);

    o.tcp_pose[s] << p, Eigen::Quaterniond(R).w(), Eigen::Quaterniond(R).vec();
    o.tcp_ref[s] << pd, qdes.w(), qdes.vec();
    o.pos_err[s] = (p - pd).norm();
    o.rot_err[s] = sw.angle;
    o.wrench_spring[s] << sw.force_ref, sw.torque_tool;
  }
  // TCP poses of sides without a task, for the status
  for (int s = 0; s < 2; ++s) {
    bool has = false;
    for (const auto& ts : I.tasks) has |= ts.cfg.side == s;
    const int f = I.tcp_frame[s];
    if (has || f < 0) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, f, R, p);
    const Eigen::Quaterniond qq(R);
    o.tcp_pose[s] << p, qq.w(), qq.vec();
    o.tcp_ref[s] = o.tcp_pose[s];
  }

  // upper-body joint damping (5.11)
  I.tau.tail(nu).noalias() -= c.joint_damping * qd_u;
  P_diss += c.joint_damping * qd_u.squaredNorm();

  // platform admittance (5.1): tau_r,vir drives the simulated base, tau_r,ext = 0 (no sensors)
  Eigen::Vector3d rddot = Eigen::Vector3d::Zero();
  if (base) {
    const Eigen::Vector3d tau_r = I.tau.head(3);
    rddot = (tau_r - c.adm_damping.cwiseProduct(I.rdot_des)).cwiseQuotient(c.adm_mass);
    P_diss += I.rdot_des.dot(c.adm_damping.cwiseProduct(I.rdot_des));
    // coupling compensation (5.14) with the admittance acceleration (5.15)
    if (c.coupling_compensation) {
      I.tau.tail(nu).noalias() += d.M.bottomLeftCorner(nu, nb) * rddot;
      I.yb.setZero();
      I.yb.head(nb) = qd.head(nb);
      coriolisTimes(m, d, q, qd, I.yb, I.cvec);  // C(y, ydot) [rdot; 0]
      I.tau.tail(nu) += I.cvec.tail(nu);
    }
  }
  if (c.gravity_compensation) {
    computeGravity(m, d, q);
    I.tau.tail(nu) += d.g.tail(nu);
  }
  I.tau.head(nb).setZero();

  // storage function (5.21) with the admittance inertia for the base
  I.tmp_u.noalias() = I.Mqq * qd_u;
  const double E_kin = 0.5 * I.rdot_des.dot(c.adm_mass.cwiseProduct(I.rdot_des)) + 0.5 * qd_u.dot(I.tmp_u);
  o.E_kin = E_kin;
  o.V_imp = V_imp;
  o.V = E_kin + V_imp;
  o.Vdot = I.have_prev ? (o.V - I.V_prev) / dt : 0.0;
  o.P_diss = P_diss;
  o.base_vel = I.rdot_des;
  o.base_acc = rddot;
  o.base_vel_des = I.rdot_des;
  o.finite = I.tau.allFinite() && rddot.allFinite();
  if (o.finite) {
    o.tau = I.tau;
  } else {  // hold: gravity compensation only, base stopped
    computeGravity(m, d, q);
    o.tau.setZero();
    if (d.g.allFinite()) o.tau.tail(nu) = d.g.tail(nu);
    o.base_vel.setZero();
    o.base_acc.setZero();
    I.rdot_des.setZero();
    rddot.setZero();
  }
  I.rddot_prev = rddot;
  I.V_prev = o.V;
  I.t_prev = t;
  I.have_prev = true;
  return o;
}

}  // namespace chore
