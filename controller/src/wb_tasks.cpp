#include "wb_tasks.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>

#include "chore/tasks.hpp"

namespace chore {

using Eigen::Vector3d;

const std::vector<std::string>& knownTaskTypes() {
  static const std::vector<std::string> t = {"cartesian",       "joint_impedance", "torso_impedance",
                                             "joint_damping",   "end_stops",       "singularity",
                                             "self_collision",  "env_collision",   "torso_workspace",
                                             "platform_singularity"};
  return t;
}

std::map<std::string, double> taskParamDefaults(const std::string& type) {
  if (type == "joint_impedance") return {{"stiffness", 50}, {"damping_ratio", 0.7}, {"traj_duration", 0}};
  if (type == "torso_impedance") return {{"stiffness", 300}, {"damping_ratio", 0.7}, {"traj_duration", 0}};
  if (type == "joint_damping") return {{"damping", 2.0}};
  if (type == "end_stops") return {{"stiffness", 400}, {"margin", 0.15}, {"damping_ratio", 0.7}, {"discontinuous", 0}};
  if (type == "singularity")
    return {{"m0", 0.02}, {"stiffness", 2e5}, {"n_prime_max", 300}, {"damping_ratio", 0.7}, {"discontinuous", 0}};
  if (type == "self_collision" || type == "env_collision")
    return {{"f_max", 25}, {"d0", 0.15}, {"d1", 0.075}, {"damping_ratio", 0.7}, {"max_rows", 6}, {"discontinuous", 0}};
  if (type == "torso_workspace")
    return {{"stiffness", 1000}, {"d0", 0.1}, {"damping_ratio", 0.3}, {"f_load", 0}, {"alpha", M_PI / 2},
            {"tau_limit", 140}, {"discontinuous", 0}};
  if (type == "platform_singularity") return {{"f_max", 40}, {"d0", 0.12}, {"gain", 0.25}};
  return {};
}

std::vector<int> groupCoords(const Model& m, const std::string& g) {
  std::vector<int> c;
  auto prefix = [&](const std::string& p) {
    for (int k = 0; k < m.nq; ++k)
      if (m.coord_name[k].rfind(p, 0) == 0) c.push_back(k);
  };
  if (g == "base") {
    for (int k = 0; k < m.n_base; ++k) c.push_back(k);
  } else if (g == "torso") {
    prefix("torso_");
  } else if (g == "right_arm" || g == "left_arm" || g == "neck") {
    prefix(g + "_");
  } else if (g == "arms") {
    prefix("right_arm_");
    prefix("left_arm_");
  } else if (g == "upper") {
    for (int k = m.n_base; k < m.nq; ++k) c.push_back(k);
  } else if (g == "all") {
    for (int k = 0; k < m.nq; ++k) c.push_back(k);
  }
  return c;
}

std::vector<Eigen::Vector2d> wheelPositions(const Model& m) {
  std::vector<Eigen::Vector2d> w;
  // wheel frames hang off the base body, whose origin moves with (x, y, theta): their
  // placement in the base body frame is the wheel position in the base frame
  for (const auto& f : m.frames)
    if (f.name.rfind("wheel_", 0) == 0) {
      // frame placement: body frame -> frame; origin in body coordinates
      w.emplace_back(f.placement.r.x(), f.placement.r.y());
    }
  return w;
}

SapResult platformSingularityAvoidance(const Vector3d& rdot, double theta, const std::vector<Eigen::Vector2d>& wheels,
                                       double f_max, double d0, double gain) {
  SapResult r;
  const double c = std::cos(theta), s = std::sin(theta);
  const double xb = c * rdot.x() + s * rdot.y(), yb = -s * rdot.x() + c * rdot.y(), w = rdot.z();
  if (std::abs(w) < 0.05) return r;  // (3.25) is only used near the steering axes
  r.icr = Eigen::Vector2d(-yb / w, xb / w);  // (3.25), (3.27)
  for (size_t k = 0; k < wheels.size(); ++k) {
    const double d = (r.icr - wheels[k]).norm();  // (3.30)
    if (d < r.d) r.d = d, r.wheel = static_cast<int>(k);
  }
  const double v = std::hypot(xb, yb);
  if (r.wheel < 0 || r.d >= d0 || v < 1e-3 || r.d < 1e-9) return r;
  const double F = f_max / (d0 * d0) * (r.d - d0) * (r.d - d0);
  const Eigen::Vector2d eta = (r.icr - wheels[r.wheel]) / r.d;
  const Eigen::Vector2d picr_dot = eta * F * gain;  // (3.31)
  const double sg = w > 0 ? 1.0 : -1.0;
  const double gamma = std::atan2(sg * xb, -sg * yb);
  const double rad = v / std::abs(w);
  Eigen::Matrix2d Jsap;  // (3.28)
  Jsap << -rad * std::sin(gamma), -sg * v / (w * w) * std::cos(gamma), rad * std::cos(gamma),
      -sg * v / (w * w) * std::sin(gamma);
  if (std::abs(Jsap.determinant()) < 1e-9) return r;
  // fade in over |omega| in [0.05, 0.2] rad/s and v in [0.01, 0.05] m/s: (3.25) and (3.29) are
  // singular at rest, and the avoidance must not switch on as a step
  auto ramp = [](double x, double a, double b) {
    const double s = std::clamp((x - a) / (b - a), 0.0, 1.0);
    return s * s * (3 - 2 * s);
  };
  const double fade = ramp(std::abs(w), 0.05, 0.2) * ramp(v, 0.01, 0.05);
  const Eigen::Vector2d u = fade * (Jsap.inverse() * picr_dot);  // (3.32): gamma_dot, theta_ddot
  Eigen::Vector2d ab(-yb * u.x(), xb * u.x());                   // (3.36)
  double thdd = u.y();
  // bounded: the admittance and the wheels cannot follow more
  const double amax = 20.0, thmax = 40.0;
  if (ab.norm() > amax) ab *= amax / ab.norm();
  thdd = std::clamp(thdd, -thmax, thmax);
  r.rddot = Vector3d(c * ab.x() - s * ab.y(), s * ab.x() + c * ab.y(), thdd);
  return r;
}

namespace wb {

void Ctx::minv(const Eigen::Ref<const VectorX, 0, Eigen::InnerStride<>>& x, Eigen::Ref<VectorX> out) const {
  for (int k = 0; k < nb; ++k) out[k] = x[k] / adm_mass[k];
  if (minv_qq)
    out.tail(nu).noalias() = *minv_qq * x.tail(nu);
  else
    out.tail(nu) = llt_qq->solve(x.tail(nu));
}

double Ctx::mbarDiag(int k) const {
  if (k < nb) return adm_mass[k];
  return llt_qq->matrixLLT().row(k - nb).head(k - nb + 1).squaredNorm();  // (L L^T)_kk
}

double unilateralActivation(double theta, double theta1, double theta2, bool discontinuous) {
  if (discontinuous) return theta < theta2 ? 1.0 : 0.0;
  return 1.0 - SmoothActivation{theta1, theta2}.N(theta);  // a = 1 - N_des (4.65), (4.68)
}

Task::Task(std::string n, std::string ty, int lvl, int mr, int nq)
    : name(std::move(n)), type(std::move(ty)), level(lvl), max_rows(mr), J(MatrixX::Zero(std::max(mr, 1), nq)),
      row_act(VectorX::Ones(std::max(mr, 1))), row_key(std::max(mr, 1)), name_key(std::hash<std::string>{}(name)),
      tau(VectorX::Zero(nq)) {
  for (size_t r = 0; r < row_key.size(); ++r) row_key[r] = static_cast<int>(r);
}

void Task::rampTo(double target, double t, double dur) {
  a0 = a;
  a1 = target;
  t0 = t;
  T = dur;
  if (dur <= 0) a = a1;
}

void Task::inherit(const Task& o) {
  a = o.a, a0 = o.a0, a1 = o.a1, t0 = o.t0, T = o.T;
}

void Task::stepActivation(double t) {
  if (T <= 0 || t >= t0 + T) {
    a = a1;
    return;
  }
  const double s = std::max(0.0, (t - t0) / T);
  a = a0 + (a1 - a0) * s * s * (3 - 2 * s);
}

// ---- Cartesian impedance (3.54), (5.9), damping by Double Diagonalization, (5.11) ----------
CartesianTask::CartesianTask(const CartesianTaskConfig& c, int f, int n)
    : Task(c.name, "cartesian", c.level, 6, n), cfg(c), frame(f), J6_(6, n), X_(n, 6), moved_(n) {
  tank = c.force_feedback_tank;
  p1 = c.ref_pos;
  q1 = c.ref_quat.normalized();
  traj_T = c.traj_duration;
}

void CartesianTask::start(double t, const Vector3d& p_start, const Eigen::Quaterniond& q_start, bool streamed_before,
                          const Vector6d& twist_before) {
  t_start = t;
  from_streamed = streamed_before;
  twist_from = twist_before;
  p0 = p_start;
  q0 = q_start;
  if (q0.dot(q1) < 0) q1.coeffs() *= -1.0;
}

void CartesianTask::reference(double t, Vector3d& p_out, Eigen::Quaterniond& q_out) const {
  // a streamed (linear) segment runs on at its velocity for up to kStreamGrace past its end: the
  // next segment's configuration may come a few cycles late (states delayed, lost or bunched
  // give the executive's clock steps), and a reference that stopped for those cycles braked the
  // tool by the damping and restarted it at the next segment (under 2-5 ms delays the window's
  // force swung by 4 N at every segment change, to 10.5 N). After it, the reference rests there.
  if (traj_T > 0 && cfg.traj_linear && t > t_start + traj_T) {
    const double s = 1.0 + std::min(t - t_start - traj_T, kStreamGrace) / traj_T;
    p_out = p0 + s * (p1 - p0);
    q_out = q0.slerp(s, q1);
    return;
  }
  if (traj_T <= 0 || t >= t_start + traj_T) {
    p_out = p1;
    q_out = q1;
    return;
  }
  const double tau = std::max(0.0, (t - t_start) / traj_T);
  const double s = cfg.traj_linear ? tau : quinticProgress(tau);
  p_out = p0 + s * (p1 - p0);
  q_out = q0.slerp(s, q1);
}

bool CartesianTask::streamedTwist(double t, Vector6d& v) const {
  v = cfg.traj_linear ? referenceTwist(t) : Vector6d::Zero();
  return !v.isZero(0.0);
}

Vector6d CartesianTask::referenceTwist(double t) const {
  Vector6d v = Vector6d::Zero();
  // at the end itself still the segment's twist: a streamed path's next segment starts then (a
  // zero twist for the one cycle stepped the damping force at every waypoint)
  if (traj_T <= 0 || t < t_start || t > t_start + traj_T + (cfg.traj_linear ? kStreamGrace : 0.0) + 1e-9) return v;
  const double tau = std::min(1.0, (t - t_start) / traj_T);
  const double sdot = (cfg.traj_linear ? 1.0 : 30 * tau * tau * (1 - tau) * (1 - tau)) / traj_T;
  v.head<3>() = sdot * (p1 - p0);
  const Eigen::AngleAxisd aa(q0.conjugate() * q1);  // slerp turns about this body axis
  v.tail<3>() = sdot * aa.angle() * (q0 * aa.axis());
  return v;
}

void CartesianTask::update(const Ctx& c) {
  const Model& m = *c.m;
  framePose(m, *c.d, frame, R, p);
  frameJacobian(m, *c.d, frame, J6_);
  if (!c.base && c.nb > 0) J6_.leftCols(c.nb).setZero();
  rows = 6;
  J.topRows(6) = J6_;
  row_act.setOnes();
  reference(c.t, pd, qdes);
  const Eigen::Matrix3d Rd = qdes.toRotationMatrix();
  sw = cartesianSpring(Rd, pd, R, p, cfg);
  V = sw.potential;
  f_fb.setZero();
  tank_limited = false;
  if ((cfg.force_feedback > 0 || cfg.force_feedback_i > 0) && c.wrench) {
    // the force the tool applies (minus the contact force on the robot), in the reference frame
    const Vector3d a = -(Rd.transpose() * (R * (*c.wrench)[cfg.side].head<3>()));
    for (int i = 0; i < 3; ++i) {
      const double hi = cfg.wrench_upper[i], lo = cfg.wrench_lower[i];
      const double excess = a[i] > hi ? a[i] - hi : (a[i] < lo ? a[i] - lo : 0.0);  // > 0 above, < 0 below
      if (excess != 0.0) {
        f_int[i] += cfg.force_feedback_i * excess * c.dt;
      } else if (f_int[i] != 0.0) {  // inside the limits: wind down by the margin, toward 0
        const double margin = f_int[i] > 0 ? std::min(hi - a[i], 1e3) : std::min(a[i] - lo, 1e3);
        const double dec = std::max(1e-3, cfg.force_feedback_i * margin * c.dt);
        f_int[i] = f_int[i] > 0 ? std::max(0.0, f_int[i] - dec) : std::min(0.0, f_int[i] + dec);
      }
      // at most cancelling the limit it holds (100 N where only one side is limited)
      f_int[i] = std::clamp(f_int[i], std::isfinite(lo) ? lo : -100.0, std::isfinite(hi) ? hi : 100.0);
      f_fb[i] = cfg.force_feedback * excess + f_int[i];
    }
    // the energy tank: the power the feedback puts in, -(Rd f_fb) . v at the TCP
    const Vector3d v_tcp = J6_.topRows<3>() * *c.yd;
    const double P_fb = -(Rd * f_fb).dot(v_tcp);
    double g = 1.0;
    if (P_fb * c.dt > tank) g = tank > 0 ? tank / (P_fb * c.dt) : 0.0, tank_limited = true;
    tank = std::min(cfg.force_feedback_tank, tank - g * P_fb * c.dt);
    for (int i = 0; i < 3; ++i) {
      f_fb[i] *= g;
      sw.force_ref[i] -= f_fb[i];
    }
  }
  Vector6d W;
  W.head<3>() = Rd * sw.force_ref;
  W.tail<3>() = R * sw.torque_tool;
  tau.noalias() = J6_.transpose() * W;
  // reflected inertia of the closed loop, Mbar = blkdiag(M_adm, M_qq) (5.17)
  for (int k = 0; k < c.nb; ++k) X_.row(k) = J6_.col(k).transpose() / c.adm_mass[k];
  // the coordinates the frame moves (J6_'s other columns are zeros: the other arm, the neck)
  int n_moved = 0;
  for (int k = 0; k < c.nb + c.nu; ++k)
    if (!J6_.col(k).isZero(0.0)) moved_[n_moved++] = k;
  if (c.minv_qq) {
    // as sums of M_qq^-1's columns, six independent ones (the lazy product's one chain of adds per
    // packet was bound by their latency), over the coordinates moved only
    auto X = X_.bottomRows(c.nu);
    X.setZero();
    for (int i = 0; i < n_moved; ++i) {
      const int k = moved_[i] - c.nb;
      if (k < 0) continue;
      const auto mk = c.minv_qq->col(k);
      for (int j = 0; j < 6; ++j) X.col(j) += J6_(j, c.nb + k) * mk;
    }
  } else {
    X_.bottomRows(c.nu) = J6_.rightCols(c.nu).transpose();
    c.llt_qq->solveInPlace(X_.bottomRows(c.nu));
  }
  // Lambda^-1 = J X, over the same coordinates
  Matrix6d Linv = Matrix6d::Zero();
  for (int i = 0; i < n_moved; ++i) {
    const int k = moved_[i];
    for (int j = 0; j < 6; ++j) Linv.col(j) += X_(k, j) * J6_.col(k);
  }
  Matrix6d Kw = Matrix6d::Zero();
  Kw.topLeftCorner<3, 3>() = Rd * cfg.k_tra.asDiagonal() * Rd.transpose();
  Kw.bottomRightCorner<3, 3>() = Rd * cfg.k_rot.asDiagonal() * Rd.transpose();
  const Matrix6d D = doubleDiagonalizationDamping(Linv, Kw, cfg.damping_ratio, c.damping_floor, &dd_basis_);
  // (5.11): damping on the upper body only; the platform is damped by its admittance. While a
  // streamed (constant-velocity) reference moves, on the velocity error (the base's share of
  // the TCP velocity included): a path at 0.15 m/s otherwise drags the tool with D v, and the
  // coupled D of the Double Diagonalization turns part of that drag into force along the
  // force-limited axis. A quintic move keeps damping the velocity: pressing the reference into
  // a surface at speed must not add D v to the contact force.
  // At a new segment the damping goes over from the previous one's in kDampingBlend (a corner
  // of a streamed path, or its start from rest, stepped the damping force by D dv in a cycle).
  const Vector6d xd_u = J6_.rightCols(c.nu) * c.yd->tail(c.nu);
  Vector6d xd_b = Vector6d::Zero();
  if (c.nb > 0) xd_b.noalias() = J6_.leftCols(c.nb) * c.yd->head(c.nb);
  Vector6d vref;
  const bool streamed = streamedTwist(c.t, vref);
  Vector6d xd = streamed ? Vector6d(xd_u + xd_b - vref) : xd_u;
  const double w = 1.0 - (c.t - t_start) / kDampingBlend;
  if (w > 0) xd = (1 - w) * xd + w * (from_streamed ? Vector6d(xd_u + xd_b - twist_from) : xd_u);
  const Vector6d Fd = -D * xd;
  tau.tail(c.nu).noalias() += J6_.rightCols(c.nu).transpose() * Fd;
  P_diss = xd.dot(D * xd);
  tank = std::min(cfg.force_feedback_tank, tank + P_diss * c.dt);  // what the damping takes out
  err = (p - pd).norm();
}

namespace {

double param(const TaskSpec& s, const std::string& k) {
  auto it = s.params.find(k);
  if (it != s.params.end()) return it->second;
  return taskParamDefaults(s.type).at(k);
}

// ---- joint impedance / torso impedance / joint damping -------------------------------------
class JointTask : public Task {
 public:
  JointTask(const TaskSpec& s, const Model& m, const VectorX& q, std::vector<int> coords, bool spring)
      : Task(s.name, s.type, s.level, static_cast<int>(coords.size()), m.nq), coords_(std::move(coords)),
        spring_(spring) {
    rows = max_rows;
    for (int r = 0; r < rows; ++r) J(r, coords_[r]) = 1.0;
    target1_.resize(rows);
    for (int r = 0; r < rows; ++r) target1_[r] = s.target.empty() ? q[coords_[r]] : s.target[r];
    vel1_ = VectorX::Zero(rows);
    if (static_cast<int>(s.target.size()) == 2 * rows)
      for (int r = 0; r < rows; ++r) vel1_[r] = s.target[rows + r];
    target0_ = cur_ = target1_;
    vel_ = vel0_ = VectorX::Zero(rows);
    seg_.p0 = seg_.p1 = target1_, seg_.v0 = seg_.v1 = vel1_;
    keep_target = s.target.empty();
    if (spring) {
      k_ = param(s, "stiffness");
      xi_ = param(s, "damping_ratio");
      T_ = param(s, "traj_duration");
    } else {
      d_ = param(s, "damping");
    }
  }
  // A new target is reached in traj_duration on a cubic Hermite from where the previous task's
  // reference is at this task's first cycle, at the velocity it has there, to the target at the
  // end velocity: a streamed path's reference is C1 from segment to segment, so the damping
  // force, the base's admittance acceleration and the torques that compensate it have no steps
  // (straight lines at constant velocity stepped the torso's torque by 88 Nm in a cycle, and a
  // segment started from the last one's reference of a cycle before by 8.6 Nm).
  void inherit(const Task& o) override {
    Task::inherit(o);
    auto* j = dynamic_cast<const JointTask*>(&o);
    if (!j || j->coords_ != coords_) return;
    prev_ = j->seg_;
    if (!(prev_.t0 >= 0)) prev_.t0 = j->t_last_;  // it never ran: from its target
    have_prev_ = true;
    if (keep_target) target1_ = j->cur_;
    target0_ = cur_ = j->cur_;
  }
  void update(const Ctx& c) override {
    if (seg_.t0 < 0) {  // the first cycle
      seg_.t0 = c.t;
      if (have_prev_) {
        prev_.at(c.t, c.dt, target0_, vel0_);
        if (keep_target) target1_ = target0_;
      }
      seg_.p0 = target0_, seg_.v0 = vel0_, seg_.p1 = target1_, seg_.v1 = vel1_;
      seg_.T = T_;
    }
    t_last_ = c.t;
    seg_.at(c.t, 0.0, cur_, vel_);
    tau.setZero();
    P_diss = 0;
    V = 0;
    double e2 = 0, v2 = 0;
    for (int r = 0; r < rows; ++r) {
      const int k = coords_[r];
      if (k < c.nb && !c.base) continue;
      const double qd = (*c.yd)[k];
      if (spring_) {
        const double e = (*c.q)[k] - cur_[r];
        const double d = 2 * xi_ * std::sqrt(k_ * c.mbarDiag(k));
        tau[k] = -k_ * e - d * (qd - vel_[r]);
        P_diss += d * (qd - vel_[r]) * (qd - vel_[r]);
        V += 0.5 * k_ * e * e;
        e2 += e * e;
      } else {
        tau[k] = -d_ * qd;
        P_diss += d_ * qd * qd;
        v2 += qd * qd;
      }
    }
    err = spring_ ? std::sqrt(e2) : std::sqrt(v2);
  }

 private:
  // p0 at t0 with velocity v0 to p1 at t0 + T with v1; at rest at p1 after (T = 0: at p1)
  struct Segment {
    double t0 = -1, T = 0;
    VectorX p0, v0, p1, v1;
    // the reference and its velocity at t; within `grace` after the end the end velocity
    // (the next segment's first cycle comes then)
    void at(double t, double grace, VectorX& p, VectorX& v) const {
      if (!(T > 0) || p0.size() != p1.size()) {
        p = p1, v.setZero();
        return;
      }
      const double u = (t - t0) / T, s = std::clamp(u, 0.0, 1.0);
      const double s2 = s * s, s3 = s2 * s;
      const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
      const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -d00, d11 = 3 * s2 - 2 * s;
      const bool moving = u < 1.0 || (t - t0 - T) <= grace + 1e-9;
      for (int r = 0; r < p1.size(); ++r) {
        p[r] = u >= 1.0 ? p1[r] : h00 * p0[r] + h10 * T * v0[r] + h01 * p1[r] + h11 * T * v1[r];
        v[r] = !moving ? 0.0 : u >= 1.0 ? v1[r] : (d00 * p0[r] + d10 * T * v0[r] + d01 * p1[r] + d11 * T * v1[r]) / T;
      }
    }
  };
  std::vector<int> coords_;
  bool spring_;
  VectorX target0_, target1_, cur_, vel_, vel0_, vel1_;  // vel0_: the reference velocity at the start (zero: rest); vel1_ at the end
  double k_ = 0, xi_ = 0, d_ = 0, T_ = 0, t_last_ = -1;
  Segment seg_, prev_;  // this task's reference; the previous task's (inherit)
  bool have_prev_ = false;
};

// ---- mechanical end stops (3.58), (3.59) ----------------------------------------------------
class EndStopTask : public Task {
 public:
  EndStopTask(const TaskSpec& s, const Model& m, std::vector<int> coords)
      : Task(s.name, s.type, s.level, static_cast<int>(coords.size()), m.nq), coords_(std::move(coords)) {
    k_ = param(s, "stiffness");
    margin_ = param(s, "margin");
    xi_ = param(s, "damping_ratio");
    disc_ = param(s, "discontinuous") != 0;
    lo_.resize(max_rows);
    hi_.resize(max_rows);
    for (int r = 0; r < max_rows; ++r) {
      lo_[r] = m.lower[coords_[r]] + margin_;
      hi_[r] = m.upper[coords_[r]] - margin_;
    }
  }
  bool unilateral() const override { return true; }
  void update(const Ctx& c) override {
    tau.setZero();
    P_diss = 0;
    V = 0;
    err = 0;
    rows = 0;
    for (int r = 0; r < max_rows; ++r) {
      const int k = coords_[r];
      const double qk = (*c.q)[k], qd = (*c.yd)[k];
      double e = 0;  // signed excursion beyond the activation limit
      if (qk < lo_[r]) e = qk - lo_[r];
      else if (qk > hi_[r]) e = qk - hi_[r];
      if (e == 0) continue;
      const double depth = std::abs(e);
      V += k_ * e * e;  // (3.58)
      const double kk = 2 * k_;
      // the damping fades in with the field (the quadratic potential has a constant stiffness,
      // so a plain damping ratio would switch on as a step at the activation limit)
      const double fade = unilateralActivation(margin_ - depth, 0.5 * margin_, margin_, false);
      const double d = fade * 2 * xi_ * std::sqrt(kk * c.mbarDiag(k));
      tau[k] = -2 * k_ * e - d * qd;  // (3.59) with damping
      P_diss += d * qd * qd;
      err = std::max(err, depth);
      J.row(rows).setZero();
      J(rows, k) = 1.0;
      // activation variable: the distance to the hard limit, fully active in the outer half
      row_act[rows] = unilateralActivation(margin_ - depth, 0.5 * margin_, margin_, disc_);
      row_key[rows] = r;
      ++rows;
    }
  }

 private:
  std::vector<int> coords_;
  VectorX lo_, hi_;
  double k_, margin_, xi_;
  bool disc_;
};

// ---- manipulator singularity avoidance (3.55)-(3.57) ----------------------------------------
// m = sqrt(det(J J^T)) of the arm's 6 x 7 Jacobian and its exact gradient from the derivatives
// of the geometric Jacobian's columns; V = k (m - m0)^2 below m0.
}  // namespace

class SingularityTask : public Task {
 public:
  SingularityTask(const TaskSpec& s, const Model& m) : Task(s.name, s.type, s.level, 1, m.nq) {
    m0_ = param(s, "m0");
    k_ = param(s, "stiffness");
    xi_ = param(s, "damping_ratio");
    disc_ = param(s, "discontinuous") != 0;
    n_prime_ = param(s, "n_prime_max");
    const std::string side = sideName(s.side);
    frame_ = m.frameId(side + "_tcp");
    coords_ = groupCoords(m, side + "_arm");
    // the bodies the arm coordinates move (one URDF joint per arm coordinate)
    for (int k : coords_) body_.push_back(m.urdf_of_coord[k].front().coord);
    J6_ = MatrixX::Zero(6, m.nq);
    grad_ = VectorX::Zero(m.nq);
    y_ = VectorX::Zero(m.nq);
  }
  bool unilateral() const override { return true; }
  double manip = 0;
  void update(const Ctx& c) override {
    const Model& m = *c.m;
    const Data& d = *c.d;
    frameJacobian(m, d, frame_, J6_);
    const int na = static_cast<int>(coords_.size());
    Eigen::Matrix<double, 6, 7> Ja;
    for (int j = 0; j < na && j < 7; ++j) Ja.col(j) = J6_.col(coords_[j]);
    const Eigen::Matrix<double, 6, 6> G = Ja * Ja.transpose();
    // G = L L^T (no pivoting: G is positive definite away from a singularity, and at one the
    // factor fails and m counts as 0): m = sqrt(det G) = prod(L_ii)
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(G);
    manip = llt.info() == Eigen::Success ? std::abs(llt.matrixLLT().diagonal().prod()) : 0.0;
    tau.setZero();
    P_diss = 0;
    V = 0;
    rows = 0;
    err = std::max(0.0, m0_ - manip);
    if (manip >= m0_ || manip <= 1e-12) return;
    // dm/dq_k = m tr(G^-1 Ja dJa/dq_k^T) for the arm joints
    Eigen::Matrix<double, 7, 6> B = llt.solve(Ja).transpose();  // Ja^T G^-1 (7 x 6)
    Vector3d pe;
    Eigen::Matrix3d Re;
    framePose(m, d, frame_, Re, pe);
    Vector3d z[7], pj[7];
    for (int j = 0; j < 7; ++j) {
      z[j] = d.oR[body_[j]] * m.axis[body_[j]];
      pj[j] = d.op[body_[j]];
    }
    grad_.setZero();
    for (int k = 0; k < 7; ++k) {
      double tr = 0;
      for (int j = 0; j < 7; ++j) {
        Vector3d dl, da;
        if (k <= j) {
          // z_j and p_e - p_j rotate about z_k
          da = z[k].cross(z[j]);
          dl = da.cross(pe - pj[j]) + z[j].cross(z[k].cross(pe - pj[j]));
        } else {
          da.setZero();
          dl = z[j].cross(z[k].cross(pe - pj[k]));
        }
        // tr(G^-1 Ja dJa^T) = sum_j B_j . dJa_j
        tr += B.row(j).head<3>().dot(dl) + B.row(j).tail<3>().dot(da);
      }
      grad_[coords_[k]] = manip * tr;  // dm/dq
    }
    const double e = manip - m0_;
    V = k_ * e * e;                  // (3.56)
    const double gn = grad_.norm();
    if (gn < 1e-12) return;
    // force -dV/dq = -2 k (m - m0) dm/dq, along the unit gradient direction
    tau = -2 * k_ * e * grad_;
    J.row(0) = grad_.transpose() / gn;
    c.minv(J.row(0).transpose(), y_);
    const double minv = J.row(0).dot(y_);
    const double kk = 2 * k_ * gn * gn;  // local stiffness along the direction
    const double fade = unilateralActivation(manip, m0_ - 1.5 / n_prime_, m0_, false);  // see EndStopTask
    const double dmp = fade * 2 * xi_ * std::sqrt(kk / std::max(minv, 1e-9));
    const double xd = J.row(0).dot(*c.yd);
    tau -= dmp * xd * J.row(0).transpose();
    P_diss = dmp * xd * xd;
    rows = 1;
    // activation from the manipulability: full below m0 - 1.5 / N'_max (4.69)
    row_act[0] = unilateralActivation(manip, m0_ - 1.5 / n_prime_, m0_, disc_);
  }

 private:
  double m0_, k_, xi_, n_prime_;
  bool disc_;
  int frame_;
  std::vector<int> coords_, body_;
  MatrixX J6_;
  VectorX grad_, y_;
};

namespace {

// Shared by self and environment collision: a pair's distance, closest points and normal.
struct Contact {
  double d;
  int body_a, body_b;  // body_b = -2: environment
  Vector3d pa, pb, e;  // e: unit normal from a toward b (b is pushed along +e, a along -e)
  int id = 0;          // pair identity: rows are ordered by it, not by distance
};

// Potential field (3.8)/(3.10) with damping by ratio on the pair's reflected inertia along the
// distance direction, rows for the K most critical pairs.
class CollisionTaskBase : public Task {
 public:
  CollisionTaskBase(const TaskSpec& s, const Model& m, int max_rows)
      : Task(s.name, s.type, s.level, max_rows, m.nq), row_(m.nq), y_(m.nq), Yb_(MatrixX::Zero(m.nq, std::max(max_rows, 1))) {
    f_ = param(s, "f_max");
    d0_ = param(s, "d0");
    d1_ = param(s, "d1");
    xi_ = param(s, "damping_ratio");
    disc_ = param(s, "discontinuous") != 0;
    best_.assign(max_rows, {});
  }
  bool unilateral() const override { return true; }
  const MatrixX* minvRows() const override { return &Yb_; }

 protected:
  // one pair: add its force and damping to tau, keep it if it is among the K closest
  void addPair(const Ctx& c, const Contact& p) {
    const Model& m = *c.m;
    const Data& d = *c.d;
    d_min = std::min(d_min, p.d);
    if (p.d >= d0_) return;
    // d(distance)/dq = (J_b - J_a)^T e: the generalized forces of +e at b and -e at a, one row
    // along each chain instead of two 3 x n point Jacobians
    row_.setZero();
    if (p.body_b >= 0) addPointForce(m, d, p.body_b, p.pb, p.e, row_);
    if (p.body_a >= 0) addPointForce(m, d, p.body_a, p.pa, -p.e, row_);
    if (!c.base && c.nb > 0) row_.head(c.nb).setZero();
    const double F = f_ / (d0_ * d0_) * (p.d - d0_) * (p.d - d0_);  // (3.10)
    V += f_ / (3 * d0_ * d0_) * std::pow(d0_ - p.d, 3);             // (3.8)
    tau.noalias() += F * row_;
    c.minv(row_, y_);
    const double minv = row_.dot(y_);
    if (minv > 1e-12) {
      // damping ratio on the local stiffness of (3.10); sqrt(k) rises with infinite slope at d0,
      // so the damping fades in over the outer quarter of the activation interval (no
      // torque-rate spike at the border)
      const double k = 2 * f_ / (d0_ * d0_) * (d0_ - p.d);
      const double fade = unilateralActivation(p.d, d0_ - 0.25 * (d0_ - d1_), d0_, false);  // outer quarter
      const double dmp = fade * 2 * xi_ * std::sqrt(k / minv);
      const double xd = row_.dot(*c.yd);
      tau.noalias() -= dmp * xd * row_;
      P_diss += dmp * xd * xd;
    }
    err = std::max(err, d0_ - p.d);
    // keep the K closest pairs as rows (insertion into a sorted fixed array)
    const double nrm = row_.norm();
    if (nrm < 1e-9) return;
    int pos = nbest_;
    while (pos > 0 && best_[pos - 1].d > p.d) --pos;
    if (pos >= max_rows) return;
    const int last = std::min(nbest_, max_rows - 1);
    for (int k = last; k > pos; --k) {
      best_[k] = best_[k - 1];
      J.row(k) = J.row(k - 1);
      Yb_.col(k) = Yb_.col(k - 1);
    }
    best_[pos] = p;
    J.row(pos) = row_.transpose() / nrm;
    Yb_.col(pos) = y_ / nrm;  // Mbar^-1 of the row, for the projector basis
    nbest_ = std::min(nbest_ + 1, max_rows);
  }
  void begin() {
    tau.setZero();
    P_diss = 0;
    V = 0;
    err = 0;
    d_min = INFINITY;
    nbest_ = 0;
  }
  // The K closest pairs become rows, ordered by pair identity: two partially active rows that
  // swapped places whenever their distances cross would change the projector by a step.
  void finish() {
    rows = nbest_;
    for (int i = 1; i < rows; ++i)
      for (int k = i; k > 0 && best_[k - 1].id > best_[k].id; --k) {
        std::swap(best_[k - 1], best_[k]);
        row_.noalias() = J.row(k - 1).transpose();
        J.row(k - 1) = J.row(k);
        J.row(k) = row_.transpose();
        Yb_.col(k - 1).swap(Yb_.col(k));
      }
    for (int k = 0; k < rows; ++k) {
      row_act[k] = unilateralActivation(best_[k].d, d1_, d0_, disc_);
      row_key[k] = best_[k].id;
    }
  }
  double f_, d0_, d1_, xi_;
  bool disc_;
  VectorX row_, y_;
  MatrixX Yb_;  // Mbar^-1 J^T of the kept rows
  std::vector<Contact> best_;
  int nbest_ = 0;
};

class SelfCollisionTask : public CollisionTaskBase {
 public:
  SelfCollisionTask(const TaskSpec& s, const Model& m, SelfCollision* sca)
      : CollisionTaskBase(s, m, static_cast<int>(param(s, "max_rows"))), sca_(sca) {}
  void update(const Ctx& c) override {
    begin();
    // pairs far outside the field only need a bound (d_min stays exact below d0 + 0.2 m): the
    // smallest one, not a list of them; and of the pairs outside the field only those that
    // may be the closest
    double far_min;
    const auto& dist = sca_->nearDistances(*c.d, d0_ + 0.2, &far_min, d0_);
    d_min = std::min(d_min, far_min);
    d_min_pair[0] = d_min_pair[1] = -1;
    double closest = INFINITY;
    for (const auto& pd : dist) {
      if (pd.d < closest && !pd.bound) closest = pd.d, d_min_pair[0] = pd.a, d_min_pair[1] = pd.b;
      if (pd.d >= d0_) {
        d_min = std::min(d_min, pd.d);
        continue;
      }
      addPair(c, {pd.d, pd.a >= 0 ? c.m->volumes[pd.a].body : -1, c.m->volumes[pd.b].body, pd.pa, pd.pb, pd.e, pd.index + 1});
    }
    finish();
  }

 private:
  SelfCollision* sca_;
};

// Signed distance of a point to a box in the box frame (negative inside) and the closest
// surface point / outward normal.
double boxSdf(const Vector3d& p, const Vector3d& h) {
  const Vector3d q = p.cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

void boxClosest(const Vector3d& p, const Vector3d& h, Vector3d& s, Vector3d& n) {
  const Vector3d q = p.cwiseAbs() - h;
  if (q.maxCoeff() > 0) {
    s = p.cwiseMax(-h).cwiseMin(h);
    n = (p - s);
    const double l = n.norm();
    n = l > 1e-12 ? Vector3d(n / l) : Vector3d::UnitZ();
  } else {  // inside: the nearest face
    int k;
    q.maxCoeff(&k);
    s = p;
    s[k] = p[k] >= 0 ? h[k] : -h[k];
    n.setZero();
    n[k] = p[k] >= 0 ? 1 : -1;
  }
}

// Where the minimum over a segment of the box's signed distance lies inside the box (al: the
// segment's start, u: its direction, box frame; t, ft: the golden section's minimizer and value):
// inside, the distance is the largest of the faces' |p_k| - h_k, linear along the segment, so
// its minimum is typically where two faces tie (the medial plane between them). The golden
// section finds that kink only to 1.5e-6 of the segment, and the error is first order in V
// there; and the gradient is not either face's normal but the blend l_i n_i + l_j n_j whose
// derivative along the segment vanishes, l_i = b_j / (b_j - b_i) from the faces' slopes b
// (one face's normal, boxClosest's, is wrong there by up to the whole force). So the tie is
// solved exactly, t and ft set to it, and g is the gradient; false where one face is the
// largest or the slopes do not bracket a tie (boxClosest's normal is right there).
bool insideKink(const Vector3d& al, const Vector3d& u, const Vector3d& h, double& t, double& ft, Vector3d& g) {
  const Vector3d pl = al + t * u;
  const Vector3d q = pl.cwiseAbs() - h;
  int i;
  const double top = q.maxCoeff(&i);
  const double tol = 1e-5 * std::max(u.norm(), 1e-3);  // faces this close to the top tie
  int j = -1;
  for (int k = 0; k < 3; ++k)
    if (k != i && top - q[k] <= tol && (j < 0 || q[k] > q[j])) j = k;
  if (j < 0) return false;
  const double si = pl[i] >= 0 ? 1 : -1, sj = pl[j] >= 0 ? 1 : -1;
  const double bi = si * u[i], bj = sj * u[j];
  if (!(bi * bj < 0)) return false;
  const double tk = t + (q[i] - q[j]) / (bj - bi);  // where the two lines meet
  if (!(tk > 0 && tk < 1)) return false;
  t = tk;
  ft = boxSdf(al + t * u, h);
  g.setZero();
  g[i] = si * bj / (bj - bi);
  g[j] = -sj * bi / (bj - bi);
  return true;
}

class EnvCollisionTask : public CollisionTaskBase {
 public:
  EnvCollisionTask(const TaskSpec& s, const Model& m) : CollisionTaskBase(s, m, static_cast<int>(param(s, "max_rows"))) {
    // the platform's own volumes take part, except those touching the floor (wheels)
    for (size_t v = 0; v < m.volumes.size(); ++v)
      if (m.volumes[v].body >= 0 && m.volumes[v].name.find("wheel") == std::string::npos) vols_.push_back(static_cast<int>(v));
  }
  void update(const Ctx& c) override {
    begin();
    const Model& m = *c.m;
    const Data& d = *c.d;
    if (c.obstacles)
      for (size_t oi = 0; oi < c.obstacles->size(); ++oi) {
        const BoxObstacle& ob = (*c.obstacles)[oi];
        const double cy = std::cos(ob.yaw), sy = std::sin(ob.yaw);
        Eigen::Matrix3d R;
        R << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
        const double rb = ob.half.norm();
        for (int vi : vols_) {
          const Volume& v = m.volumes[vi];
          const Vector3d a = d.op[v.body] + d.oR[v.body] * v.a, b = d.op[v.body] + d.oR[v.body] * v.b;
          // broadphase: bounding spheres, then the box's distance to the segment's centre (the
          // signed distance is 1-Lipschitz: the segment is no closer than that minus its half
          // length). Beyond d0 + 0.2 m the bound stands for the distance (d_min exact below).
          const double cut = d0_ + 0.2;
          const Vector3d mid = 0.5 * (a + b);
          const double reach = 0.5 * (b - a).norm() + v.radius;
          const double dc = (mid - ob.center).norm();
          if (dc - reach - rb > cut) {
            d_min = std::min(d_min, dc - reach - rb);
            continue;
          }
          const Vector3d al = R.transpose() * (a - ob.center), bl = R.transpose() * (b - ob.center);
          const double lb = boxSdf(0.5 * (al + bl), ob.half) - reach;
          if (lb > cut) {
            d_min = std::min(d_min, lb);
            continue;
          }
          double t = 0, ft = boxSdf(al, ob.half);
          if (!(al == bl)) {  // a sphere has nothing to search
            // the signed distance of a convex set is convex along the segment: golden section
            double lo = 0, hi = 1;
            const double g = 0.6180339887498949;
            double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
            double f1 = boxSdf(al + x1 * (bl - al), ob.half), f2 = boxSdf(al + x2 * (bl - al), ob.half);
            for (int it = 0; it < 28; ++it) {
              if (f1 < f2) {
                hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo), f1 = boxSdf(al + x1 * (bl - al), ob.half);
              } else {
                lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo), f2 = boxSdf(al + x2 * (bl - al), ob.half);
              }
            }
            const double f0 = ft, fe = boxSdf(bl, ob.half);
            t = 0.5 * (lo + hi);
            ft = boxSdf(al + t * (bl - al), ob.half);
            if (f0 < ft) t = 0, ft = f0;
            if (fe < ft) t = 1, ft = fe;
          }
          Vector3d g;
          const bool kink = ft < 0 && t > 0 && t < 1 && insideKink(al, bl - al, ob.half, t, ft, g);
          const double dist = ft - v.radius;
          if (dist >= d0_) {
            d_min = std::min(d_min, dist);
            continue;
          }
          Vector3d s, n;
          const Vector3d pl = al + t * (bl - al);
          boxClosest(pl, ob.half, s, n);
          if (kink) n = g;
          const Vector3d nw = R * n, sw = R * s + ob.center;
          const Vector3d core = a + t * (b - a);
          // a: the obstacle (fixed), b: the robot volume, pushed along +e = the distance's
          // gradient (the outward normal, or inside the box a blend of two); the point on the
          // surface of the volume along it
          addPair(c, {dist, -2, v.body, sw, core - v.radius * nw.normalized(), nw, static_cast<int>(oi * 1000 + vi)});
        }
      }
    finish();
  }

 private:
  std::vector<int> vols_;
};

// ---- torso workspace (3.42)-(3.53) ----------------------------------------------------------
// The torso centre point p_t in the sagittal plane of torso_1 (3.42); constraints as signed
// distances (positive inside): the joint ranges of Table 3.2 as arcs (angle x lever), the
// torque-limit lines of joint 2 (3.48) and the angle bounds of joint 3 (3.49) under the load
// F_load at angle alpha (3.44). The repulsion (3.53) is a linear spring k (d0 - d) below d0.
class TorsoWorkspaceTask : public Task {
 public:
  TorsoWorkspaceTask(const TaskSpec& s, const Model& m) : Task(s.name, s.type, s.level, 2, m.nq), y_(m.nq), row_(m.nq) {
    k_ = param(s, "stiffness");
    d0_ = param(s, "d0");
    xi_ = param(s, "damping_ratio");
    F_ = param(s, "f_load");
    alpha_ = param(s, "alpha");
    tl_ = param(s, "tau_limit");
    disc_ = param(s, "discontinuous") != 0;
    c2_ = m.coordId("torso_2");
    c3_ = m.coordId("torso_3");
    const int b3 = m.urdf_of_coord[c3_].front().coord;
    l2_ = m.X_tree[b3].r.norm();  // torso_2 axis to torso_3 axis
    // F_load 0: the weight joint 3 carries, from the model (its subtree, the tools in hand
    // included: the controller's model carries their payloads), all of it taken at p_t, which
    // overestimates the lever of torso_3's own link (on the safe side). The thesis's experiment
    // specified 470 N (Sec. 3.3.5); this model's upper body weighs 387 N.
    if (!(F_ > 0)) {
      double mass = 0;
      std::vector<char> in(m.nu, 0);
      for (int b = 0; b < m.nu; ++b) {
        in[b] = b == b3 || (m.parent[b] >= 0 && in[m.parent[b]]);
        if (in[b]) mass += m.inertia[b].m;
      }
      F_ = mass * m.gravity.norm();
    }
    for (int b = 0; b < m.nu; ++b)
      if (m.joint_name[b] == "torso_4") l3_ = m.X_tree[b].r.norm();
    lo2_ = m.lower[c2_];
    hi2_ = m.upper[c2_];
    hi3_ = m.upper[c3_];
  }
  bool unilateral() const override { return true; }
  Eigen::Vector2d pt = Eigen::Vector2d::Zero();
  void update(const Ctx& c) override {
    const double q2 = (*c.q)[c2_], q3 = (*c.q)[c3_], phi = q2 + q3;
    pt = Eigen::Vector2d(l2_ * std::sin(q2) + l3_ * std::sin(phi), l2_ * std::cos(q2) + l3_ * std::cos(phi));
    Eigen::Matrix2d Jt;  // (3.43), columns q2, q3
    Jt << l2_ * std::cos(q2) + l3_ * std::cos(phi), l3_ * std::cos(phi), -l2_ * std::sin(q2) - l3_ * std::sin(phi),
        -l3_ * std::sin(phi);
    // candidate constraints: value d and its gradient (d/dq2, d/dq3)
    struct Cn {
      double d;
      Eigen::Vector2d g;
    } cn[8];
    int nc = 0;
    const double L = l3_;  // lever for the joint-range arcs [m/rad]
    cn[nc++] = {(q2 - lo2_) * L, {L, 0}};
    cn[nc++] = {(hi2_ - q2) * L, {-L, 0}};
    cn[nc++] = {q3 * L, {0, L}};                 // q3 >= 0
    cn[nc++] = {phi * L, {L, L}};                // q3 >= -q2
    cn[nc++] = {(hi3_ - q3) * L, {0, -L}};       // q3 <= 135 deg
    cn[nc++] = {(hi3_ - phi) * L, {-L, -L}};     // q3 <= 135 deg - q2
    // torque of joint 2 (3.48): tau2 / F = -x sin(alpha) - z cos(alpha), |tau2| <= tau_limit
    const Eigen::Vector2d nrm(-std::sin(alpha_), -std::cos(alpha_));
    const double t2 = nrm.dot(pt), b = tl_ / F_;
    cn[nc++] = {b - t2, -(Jt.transpose() * nrm)};
    cn[nc++] = {b + t2, Jt.transpose() * nrm};
    // joint 3 (3.49): |cos(phi - alpha)| <= tau_limit / (F l3), as an angle margin x l3
    double d3 = INFINITY;
    Eigen::Vector2d g3(0, 0);
    const double ratio = tl_ / (F_ * l3_);
    if (ratio < 1) {
      const double ac = std::acos(ratio);  // feasible: |phi - alpha| in [ac, pi - ac] (mod the branch)
      const double x = std::remainder(phi - alpha_, 2 * M_PI);
      const double ax = std::abs(x), sg = x >= 0 ? 1 : -1;
      const double m1 = ax - ac, m2 = (M_PI - ac) - ax;
      if (m1 < m2) d3 = m1 * l3_, g3 = Eigen::Vector2d(sg * l3_, sg * l3_);
      else d3 = m2 * l3_, g3 = Eigen::Vector2d(-sg * l3_, -sg * l3_);
    }
    tau.setZero();
    P_diss = 0;
    V = 0;
    err = 0;
    rows = 0;
    d_min = INFINITY;
    auto add = [&](double d, const Eigen::Vector2d& g, int key) {
      d_min = std::min(d_min, d);
      if (d >= d0_) return;
      row_.setZero();
      row_[c2_] = g.x();
      row_[c3_] = g.y();
      const double F = k_ * (d0_ - d);  // (3.53)
      V += 0.5 * k_ * (d0_ - d) * (d0_ - d);
      tau.noalias() += F * row_;
      c.minv(row_, y_);
      const double minv = row_.dot(y_);
      const double fade = unilateralActivation(d, 0.5 * d0_, d0_, false);  // see EndStopTask
      if (minv > 1e-12) {
        const double dmp = fade * 2 * xi_ * std::sqrt(k_ / minv), xd = row_.dot(*c.yd);
        tau.noalias() -= dmp * xd * row_;
        P_diss += dmp * xd * xd;
      }
      err = std::max(err, d0_ - d);
      if (rows < max_rows && row_.norm() > 1e-9) {
        J.row(rows) = row_.transpose() / row_.norm();
        row_act[rows] = unilateralActivation(d, 0.5 * d0_, d0_, disc_);
        row_key[rows] = key;
        ++rows;
      }
    };
    for (int i = 0; i < nc; ++i) add(cn[i].d, cn[i].g, i);
    if (std::isfinite(d3)) add(d3, g3, 1000);
  }

 private:
  double k_, d0_, xi_, F_, alpha_, tl_, l2_ = 0.4, l3_ = 0.4, lo2_, hi2_, hi3_;
  bool disc_;
  int c2_, c3_;
  VectorX y_, row_;
};

// The platform singularity avoidance has no rows: it shapes the admittance (see controller.cpp).
class PlatformSingularityTask : public Task {
 public:
  PlatformSingularityTask(const TaskSpec& s, const Model& m) : Task(s.name, s.type, s.level, 0, m.nq) {
    rows = 0;
  }
  void update(const Ctx&) override {
    tau.setZero();
    P_diss = 0;
    V = 0;
  }
};

}  // namespace

std::unique_ptr<Task> makeTask(const TaskSpec& s, const Model& m, const VectorX& q, SelfCollision* sca) {
  if (s.type == "joint_impedance" || s.type == "torso_impedance") {
    const std::string g = s.group.empty() ? (s.type == "torso_impedance" ? "torso" : "upper") : s.group;
    return std::make_unique<JointTask>(s, m, q, groupCoords(m, g), true);
  }
  if (s.type == "joint_damping") return std::make_unique<JointTask>(s, m, q, groupCoords(m, s.group.empty() ? "upper" : s.group), false);
  if (s.type == "end_stops") return std::make_unique<EndStopTask>(s, m, groupCoords(m, s.group.empty() ? "upper" : s.group));
  if (s.type == "singularity") return std::make_unique<SingularityTask>(s, m);
  if (s.type == "self_collision") return std::make_unique<SelfCollisionTask>(s, m, sca);
  if (s.type == "env_collision") return std::make_unique<EnvCollisionTask>(s, m);
  if (s.type == "torso_workspace") return std::make_unique<TorsoWorkspaceTask>(s, m);
  if (s.type == "platform_singularity") return std::make_unique<PlatformSingularityTask>(s, m);
  return nullptr;
}

double taskManipulability(const Task& t) {
  auto* s = dynamic_cast<const SingularityTask*>(&t);
  return s ? s->manip : -1;
}

}  // namespace wb
}  // namespace chore
