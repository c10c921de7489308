#include "chore/plant.hpp"
#include "chore/tasks.hpp"

#include <array>
#include <cmath>

namespace chore {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Plant::Plant(const Model& model, const PlantParams& params)
    : model_(model), base_model_(model), params_(params), data_(model) {
  const int n = model_.nq;
  q_ = qd_ = tau_cmd_ = tau_applied_ = tau_total_ = VectorX::Zero(n);
  for (VectorX* v : {&k1q_, &k1v_, &k2q_, &k2v_, &k3q_, &k3v_, &k4q_, &k4v_, &qs_, &vs_, &Jrow_}) *v = VectorX::Zero(n);
  Jp_ = MatrixX::Zero(3, n);
  for (auto& w : ft_) w.setZero();
  for (int s = 0; s < 2; ++s) tcp_frame_[s] = model_.frameId(s == 0 ? "right_tcp" : "left_tcp");
  std::vector<std::string> names;
  for (const auto& v : model_.volumes)
    if (v.body >= 0 && model_.body_name[v.body] != "base_link") names.push_back(v.name);
  setContactBodies(names);
  volumes_.reserve(model_.volumes.size() + 2);
  contacts_.reserve(64);
  pushes_.reserve(16);
  wheels_ = wheelPositions(model_);
  if (wheels_.size() > 4) wheels_.resize(4);
  steer_.assign(wheels_.size(), 0.0);
  steer_rate_.assign(wheels_.size(), 0.0);
  steer_limited_ = std::isfinite(params_.steer_rate_max) && wheels_.size() == 4 && model_.n_base == 3;
}

void Plant::setContactBodies(const std::vector<std::string>& names) {
  // keep tool tips, replace the robot's own volumes
  std::vector<ContactVolume> keep;
  for (const auto& cv : volumes_)
    if (cv.name.rfind("tool_", 0) == 0) keep.push_back(cv);
  volumes_ = keep;
  near_travel_ = INFINITY;
  end_valid_ = false;
  for (const auto& n : names)
    for (const auto& v : model_.volumes)
      if (v.name == n) {
        int side = -1;
        for (int s = 0; s < 2; ++s)
          if (tcp_frame_[s] >= 0 && model_.frames[tcp_frame_[s]].body == v.body) side = s;
        volumes_.push_back({v.name, v.body, v.type == VolumeType::Capsule, v.radius, v.a, v.b, side});
      }
}

void Plant::attachTool(int side, const Tool& tool) {
  if (tcp_frame_[side] < 0) throw ModelError("attachTool: the model has no TCP frame for this side");
  tools_[side] = tool;
  has_tool_[side] = true;
  rebuildTools();
}

void Plant::detachTool(int side) {
  has_tool_[side] = false;
  rebuildTools();
}

void Plant::rebuildTools() {
  model_ = base_model_;
  for (int s = 0; s < 2; ++s)
    if (has_tool_[s] && tools_[s].mass > 0) attachPayload(model_, tcp_frame_[s], tools_[s].mass, tools_[s].com);
  data_ = Data(model_);
  std::vector<ContactVolume> keep;
  for (const auto& cv : volumes_)
    if (cv.name.rfind("tool_", 0) != 0) keep.push_back(cv);
  volumes_ = keep;
  near_travel_ = INFINITY;
  end_valid_ = false;
  for (int s = 0; s < 2; ++s) {
    if (!has_tool_[s] || tools_[s].tip_radius <= 0) continue;
    const Frame& fr = model_.frames[tcp_frame_[s]];
    const Vector3d c = fr.placement.r + fr.placement.E.transpose() * tools_[s].tip;
    volumes_.push_back({std::string("tool_") + (s == 0 ? "right" : "left"), fr.body, false, tools_[s].tip_radius, c, c, s});
  }
}

void Plant::addSurface(const Surface& s) {
  surfaces_.push_back(s);
  near_travel_ = INFINITY;
  end_valid_ = false;
}

void Plant::setState(const VectorX& q, const VectorX& qd) {
  near_travel_ = INFINITY;
  end_valid_ = false;
  q_ = q;
  qd_ = qd;
  base_vel_ = model_.n_base == 3 ? Vector3d(qd.head<3>()) : Vector3d::Zero();
  base_acc_.setZero();
  t_cmd_ = t_;
}

void Plant::setCommand(const VectorX& tau, const Vector3d& base_vel, const Vector3d& base_acc) {
  tau_cmd_ = tau;
  // the rate over the time since the last command (at least a step): a command after a gap may
  // change more
  const double since = have_cmd_ ? std::max(t_ - t_tau_, params_.dt) : INFINITY;
  bool clipped = false, rated = false;
  for (int i = 0; i < model_.nq; ++i) {
    double t = (i < model_.n_base && !params_.base_free) ? 0.0 : tau[i];
    if (!std::isfinite(t)) t = 0.0;
    if (params_.torque_limits && std::isfinite(model_.effort[i]) && std::abs(t) > model_.effort[i]) {
      t = std::clamp(t, -model_.effort[i], model_.effort[i]);
      clipped = true;
    }
    if (std::isfinite(since) && i >= model_.n_base) {
      const double rate = std::abs(t - tau_applied_[i]) / since;
      safety_.tau_rate_max = std::max(safety_.tau_rate_max, rate);
      const double step = params_.torque_rate_limit * since;
      if (rate > params_.torque_rate_limit * (1 + 1e-9)) {
        t = std::clamp(t, tau_applied_[i] - step, tau_applied_[i] + step);
        rated = true;
      }
    }
    tau_applied_[i] = t;
  }
  safety_.tau_limit_count += clipped;
  safety_.tau_rate_count += rated;
  have_cmd_ = true;
  timed_out_ = false;
  t_tau_ = t_;
  base_vel_ = base_vel.allFinite() ? base_vel : Vector3d::Zero();
  base_acc_ = base_acc.allFinite() ? base_acc : Vector3d::Zero();
  t_cmd_ = t_;
}

void Plant::addPush(int body, const Vector3d& point_body, const Vector3d& force_w, double t_end) {
  if (pushes_.size() < pushes_.capacity()) pushes_.push_back({body, point_body, force_w, t_end});
}

namespace {

// Closest point on a box to x, and the outward normal there (for x inside: the nearest face).
void boxClosest(const Surface& s, const Vector3d& x, Vector3d& closest, Vector3d& normal, double& dist) {
  const Vector3d l = s.R.transpose() * (x - s.point);
  const Vector3d c = l.cwiseMax(-s.half).cwiseMin(s.half);
  if ((l - c).squaredNorm() > 0) {
    const Vector3d d = l - c;
    dist = d.norm();
    closest = s.point + s.R * c;
    normal = s.R * (d / dist);
    return;
  }
  // inside: push out through the nearest face
  int axis = 0;
  double best = INFINITY, sign = 1;
  for (int i = 0; i < 3; ++i) {
    const double dp = s.half[i] - l[i], dm = l[i] + s.half[i];
    if (dp < best) best = dp, axis = i, sign = 1;
    if (dm < best) best = dm, axis = i, sign = -1;
  }
  Vector3d cl = l;
  cl[axis] = sign * s.half[axis];
  closest = s.point + s.R * cl;
  normal = s.R.col(axis) * sign;
  dist = -best;
}

}  // namespace

void Plant::addContactForces(const VectorX& qd, bool record) {
  if (record) contacts_.clear();
  const size_t ns = surfaces_.size();
  auto surfaceContact = [&](int vi, const ContactVolume& cv, const Vector3d& c, size_t si) {
    {
      const Surface& s = surfaces_[si];
      Vector3d n, closest;
      double dist;
      if (s.type == Surface::Plane) {
        n = s.normal;
        dist = n.dot(c - s.point);
        closest = c - dist * n;
      } else if (s.type == Surface::Cup) {
        // a solid of revolution: in the (r, z) half-plane the wall [R - w, R] x [-h, h] and the
        // bottom [0, R] x [-h, -h + w]; the nearer of the two (signed distance)
        const Vector3d d = c - s.point;
        const double r = std::hypot(d.x(), d.y()), R = s.half.x(), h = s.half.z(), w = s.wall;
        if (r > R + cv.radius || d.z() > h + cv.radius || d.z() < -h - cv.radius) return;
        const Vector3d radial = r > 1e-9 ? Vector3d(d.x() / r, d.y() / r, 0) : Vector3d::UnitX();
        dist = INFINITY;
        for (const auto& [r0, r1, z0, z1] : {std::array<double, 4>{R - w, R, -h, h}, std::array<double, 4>{0, R, -h, -h + w}}) {
          const double qr = r - 0.5 * (r0 + r1), qz = d.z() - 0.5 * (z0 + z1);
          const double ar = std::abs(qr) - 0.5 * (r1 - r0), az = std::abs(qz) - 0.5 * (z1 - z0);
          double sd, nr, nz;
          if (ar > 0 || az > 0) {
            const double vr = std::max(ar, 0.0), vz = std::max(az, 0.0);
            sd = std::hypot(vr, vz);
            nr = std::copysign(vr, qr) / sd, nz = std::copysign(vz, qz) / sd;
          } else if (ar > az) {
            sd = ar, nr = std::copysign(1.0, qr), nz = 0;
          } else {
            sd = az, nr = 0, nz = std::copysign(1.0, qz);
          }
          if (sd < dist) dist = sd, n = nr * radial + nz * Vector3d::UnitZ();
        }
        closest = c - dist * n;
      } else {
        // broadphase: the box's bounding sphere
        const double reach = cv.radius + s.half.norm();
        if ((c - s.point).squaredNorm() > reach * reach) return;
        boxClosest(s, c, closest, n, dist);
      }
      const double depth = cv.radius - dist;
      if (depth <= 0) return;
      const Vector3d p = c - cv.radius * n;  // deepest point of the robot volume
      const Vector3d v = pointVelocity(model_, data_, cv.body, p, qd);
      const double vn = n.dot(v);
      const bool soft = params_.tool_contact_stiffness > 0 && cv.name.rfind("tool_", 0) == 0;
      const double k = soft ? params_.tool_contact_stiffness : params_.contact_stiffness;
      const double dmp = soft ? params_.tool_contact_damping : params_.contact_damping;
      const double fn = std::max(0.0, k * depth - dmp * vn);
      const Vector3d vt = v - vn * n;
      const Vector3d ft = -params_.friction * fn * vt / std::sqrt(vt.squaredNorm() + params_.friction_vreg * params_.friction_vreg);
      const Vector3d F = fn * n + ft;
      addPointForce(model_, data_, cv.body, p, F, tau_total_);
      if (record && contacts_.size() < contacts_.capacity()) contacts_.push_back({vi, s.name, p, F, depth});
    }
  };
  // the near surfaces only (set bits of the broadphase mask, in order), then any beyond 64
  auto sphereContact = [&](int vi, const ContactVolume& cv, const Vector3d& c) {
    const uint64_t mask = vi < static_cast<int>(near_.size()) ? near_[vi] : ~uint64_t(0);
    for (uint64_t m = mask; m; m &= m - 1) {
      const size_t si = static_cast<size_t>(__builtin_ctzll(m));
      if (si >= ns) break;
      surfaceContact(vi, cv, c, si);
    }
    for (size_t si = 64; si < ns; ++si) surfaceContact(vi, cv, c, si);
  };
  for (int vi = 0; vi < static_cast<int>(volumes_.size()); ++vi) {
    const auto& cv = volumes_[vi];
    if (vi < static_cast<int>(near_.size()) && near_[vi] == 0 && ns <= 64) continue;  // nothing near
    const Matrix3d& R = data_.oR[cv.body];
    const Vector3d& o = data_.op[cv.body];
    const Vector3d a = o + R * cv.a;
    if (!cv.capsule) {
      sphereContact(vi, cv, a);
    } else {
      // capsule: its two end spheres and the middle one (swept-sphere approximation)
      const Vector3d b = o + R * cv.b;
      sphereContact(vi, cv, a);
      sphereContact(vi, cv, 0.5 * (a + b));
      sphereContact(vi, cv, b);
    }
  }
}

void Plant::derivative(double t, const VectorX& q, const VectorX& qd, VectorX& qdd, bool record) {
  const int nb = params_.base_free ? 0 : model_.n_base;
  tau_total_ = tau_applied_;
  if (params_.end_stops)
    for (int i = model_.n_base; i < model_.nq; ++i) {
      if (q[i] > model_.upper[i])
        tau_total_[i] -= params_.end_stop_stiffness * (q[i] - model_.upper[i]) + params_.end_stop_damping * std::max(0.0, qd[i]);
      else if (q[i] < model_.lower[i])
        tau_total_[i] -= params_.end_stop_stiffness * (q[i] - model_.lower[i]) + params_.end_stop_damping * std::min(0.0, qd[i]);
    }
  if (!record && end_valid_ && q == end_q_ && qd == end_qd_) {
    tau_total_ += end_contact_tau_;  // data_ holds the kinematics at q already
  } else {
    end_valid_ = false;
    forwardKinematics(model_, data_, q);
    if (!volumes_.empty() && !surfaces_.empty()) addContactForces(qd, record);
  }
  if (!pushes_.empty()) {
    for (const auto& p : pushes_)
      if (t < p.t_end) addPointForce(model_, data_, p.body, data_.op[p.body] + data_.oR[p.body] * p.point, p.force, tau_total_);
  }
  if (nb == 0) {
    qdd = forwardDynamics(model_, data_, q, qd, tau_total_, true);
    return;
  }
  Vector3d a;
  if (params_.base_lag > 0) {
    const Vector3d vcmd = steer_limited_ ? base_vel_eff_ : Vector3d(base_vel_ + base_acc_ * (t - t_cmd_));
    a = (vcmd - qd.head<3>()) / params_.base_lag;
  } else {
    a = base_acc_;
  }
  qdd = forwardDynamicsPrescribed(model_, data_, q, qd, tau_total_, nb, a, true);
}

// Steering of the four wheels toward the velocity of their contact points (base frame): a wheel
// may also roll backwards, so it turns to the nearer of the two directions.
void Plant::updateSteering() {
  if (wheels_.empty() || model_.n_base != 3) return;
  const double h = params_.dt;
  const Vector3d v = base_vel_ + base_acc_ * (t_ - t_cmd_);
  const double c = std::cos(q_[2]), s = std::sin(q_[2]);
  const double vx = c * v.x() + s * v.y(), vy = -s * v.x() + c * v.y(), w = v.z();
  Eigen::Matrix<double, 8, 3> A;
  Eigen::Matrix<double, 8, 1> b;
  for (size_t k = 0; k < wheels_.size() && k < 4; ++k) {
    const Eigen::Vector2d wv(vx - w * wheels_[k].y(), vy + w * wheels_[k].x());
    double rate = 0;
    if (wv.norm() > 1e-4) {
      double target = std::atan2(wv.y(), wv.x());
      double diff = std::remainder(target - steer_[k], 2 * M_PI);
      if (diff > M_PI / 2) diff -= M_PI;
      if (diff < -M_PI / 2) diff += M_PI;
      rate = diff / h;
      if (std::isfinite(params_.steer_rate_max)) rate = std::clamp(rate, -params_.steer_rate_max, params_.steer_rate_max);
    }
    steer_[k] += rate * h;
    steer_rate_[k] = rate;
    const Eigen::Vector2d u(std::cos(steer_[k]), std::sin(steer_[k]));
    // the wheel rolls along u only: the contact point's velocity along u is what it delivers
    A.row(2 * k) << u.x() * u.x(), u.x() * u.y(), u.x() * (-wheels_[k].y() * u.x() + wheels_[k].x() * u.y());
    A.row(2 * k + 1) << u.y() * u.x(), u.y() * u.y(), u.y() * (-wheels_[k].y() * u.x() + wheels_[k].x() * u.y());
    const double along = u.dot(wv);
    b.segment<2>(2 * k) = along * u;
  }
  if (steer_limited_) {
    // twist whose wheel velocities best match what the wheels deliver, A0 x ~ delivered
    Eigen::Matrix<double, 8, 3> A0;
    for (size_t k = 0; k < 4; ++k) A0.row(2 * k) << 1, 0, -wheels_[k].y(), A0.row(2 * k + 1) << 0, 1, wheels_[k].x();
    const Vector3d tb = (A0.transpose() * A0).ldlt().solve(A0.transpose() * b);
    base_vel_eff_ = Vector3d(c * tb.x() - s * tb.y(), s * tb.x() + c * tb.y(), tb.z());
  }
  (void)A;
}

// The contact broadphase: for every contact volume the surfaces within 5 cm plus a travel
// margin of its bounding sphere, recomputed once the volumes may have moved that margin. The
// bound on any volume point's speed: the prismatic joints' speeds plus every revolute joint's
// times 3 m (farther than any volume, a held broom's head included, is from any axis).
void Plant::updateNear() {
  constexpr double kTravel = 0.10, kLever = 3.0;
  double v = 0;
  for (int i = 0; i < model_.nu; ++i) {
    double w = 0;
    for (const auto& t : model_.terms[i]) w += t.coeff * qd_[t.coord];
    v += std::abs(w) * (model_.joint_type[i] == JointType::Revolute ? kLever : 1.0);
  }
  near_travel_ += 1.5 * v * params_.dt;  // 1.5: the velocity changes within a step
  if (near_travel_ < kTravel && near_.size() == volumes_.size()) return;
  near_travel_ = 1.5 * v * params_.dt;  // this step's own motion
  near_.assign(volumes_.size(), ~uint64_t(0));
  if (surfaces_.empty() || volumes_.empty()) return;
  forwardKinematics(model_, data_, q_);
  for (size_t vi = 0; vi < volumes_.size(); ++vi) {
    const auto& cv = volumes_[vi];
    const Vector3d a = data_.op[cv.body] + data_.oR[cv.body] * cv.a, b = data_.op[cv.body] + data_.oR[cv.body] * cv.b;
    const Vector3d c = 0.5 * (a + b);
    const double rad = 0.5 * (b - a).norm() + cv.radius + 0.05 + kTravel;
    uint64_t m = 0;
    for (size_t si = 0; si < surfaces_.size() && si < 64; ++si) {
      const Surface& s = surfaces_[si];
      double dist;
      if (s.type == Surface::Plane) {
        dist = s.normal.dot(c - s.point);
      } else if (s.type == Surface::Cup) {
        dist = (c - s.point).norm() - s.half.norm();
      } else {
        Vector3d n, closest;
        boxClosest(s, c, closest, n, dist);
      }
      if (dist < rad) m |= uint64_t(1) << si;
    }
    if (surfaces_.size() > 64) m |= ~((uint64_t(1) << 63) - 1);  // beyond 64: always checked
    near_[vi] = m;
  }
}

void Plant::step() {
  const double h = params_.dt;
  const int nb = params_.base_free ? 0 : model_.n_base;
  // the drives' watchdog: without commands the base does not drive on (its velocity loop would
  // follow the last command's velocity and acceleration); the joints hold the last torques
  if (have_cmd_ && !timed_out_ && t_ - t_tau_ > params_.command_timeout) {
    timed_out_ = true;
    ++safety_.command_timeouts;
    base_vel_.setZero();
    base_acc_.setZero();
    t_cmd_ = t_;
  }
  updateSteering();
  updateNear();
  if (nb == 3 && params_.base_lag <= 0) {
    // ideal velocity loop: the base velocity jumps to the command; the upper body feels the
    // impulse M_ub dv (momentum of the upper body is continuous in its own coordinates)
    const Vector3d dv = (steer_limited_ ? base_vel_eff_ : Vector3d(base_vel_ + base_acc_ * (t_ - t_cmd_))) - qd_.head<3>();
    if (dv.squaredNorm() > 0) {
      crba(model_, data_, q_);
      const int nf = model_.nq - nb;
      auto rhs = data_.rhs_sub.head(nf);
      rhs.noalias() = data_.M.bottomLeftCorner(nf, nb) * dv;
      solveTrailingBlock(data_, nb, rhs);
      qd_.tail(nf) -= rhs;
      qd_.head<3>() += dv;
    }
  }
  derivative(t_, q_, qd_, k1v_, false);
  k1q_ = qd_;
  if (params_.integrator == PlantParams::Integrator::Heun) {
    // Euler predictor to t + h, then the trapezoid of the two slopes
    qs_ = q_ + h * k1q_;
    vs_ = qd_ + h * k1v_;
    derivative(t_ + h, qs_, vs_, k2v_, false);
    q_ += (0.5 * h) * (k1q_ + vs_);
    qd_ += (0.5 * h) * (k1v_ + k2v_);
  } else {
    qs_ = q_ + 0.5 * h * k1q_;
    vs_ = qd_ + 0.5 * h * k1v_;
    derivative(t_ + 0.5 * h, qs_, vs_, k2v_, false);
    k2q_ = vs_;
    qs_ = q_ + 0.5 * h * k2q_;
    vs_ = qd_ + 0.5 * h * k2v_;
    derivative(t_ + 0.5 * h, qs_, vs_, k3v_, false);
    k3q_ = vs_;
    qs_ = q_ + h * k3q_;
    vs_ = qd_ + h * k3v_;
    derivative(t_ + h, qs_, vs_, k4v_, false);
    k4q_ = vs_;
    q_ += (h / 6.0) * (k1q_ + 2.0 * k2q_ + 2.0 * k3q_ + k4q_);
    qd_ += (h / 6.0) * (k1v_ + 2.0 * k2v_ + 2.0 * k3v_ + k4v_);
  }
  t_ += h;
  // contacts and wrist wrenches at the new state
  for (auto& w : ft_) w.setZero();
  contacts_.clear();
  if (!volumes_.empty() && !surfaces_.empty()) {
    forwardKinematics(model_, data_, q_);
    tau_total_.setZero();
    addContactForces(qd_, true);
    end_contact_tau_ = tau_total_;
    end_q_ = q_;
    end_qd_ = qd_;
    end_valid_ = true;
    for (const auto& c : contacts_) {
      const int s = volumes_[c.volume].side;
      if (s < 0) continue;
      Matrix3d R;
      Vector3d p;
      framePose(model_, data_, tcp_frame_[s], R, p);
      ft_[s].head<3>() += R.transpose() * c.force_w;
      ft_[s].tail<3>() += R.transpose() * (c.point_w - p).cross(c.force_w);
    }
  }
  for (size_t i = 0; i < pushes_.size();) {
    if (pushes_[i].t_end <= t_) {
      pushes_[i] = pushes_.back();
      pushes_.pop_back();
    } else {
      ++i;
    }
  }
}

double Plant::energy() { return kineticEnergy(model_, data_, q_, qd_) + potentialEnergy(model_, data_, q_); }

}  // namespace chore
