// Spatial-vector helpers shared by the model algorithms (internal to the controller library).
#pragma once

#include "chore/model.hpp"

namespace chore::spatial {

using Eigen::Matrix3d;
using Eigen::Vector3d;

inline Matrix3d skew(const Vector3d& v) {
  Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// motion vector from parent to child coordinates: X m
inline Vector6d motionToChild(const Transform& X, const Vector6d& m) {
  Vector6d o;
  const Vector3d w = m.head<3>();
  o.head<3>().noalias() = X.E * w;
  o.tail<3>().noalias() = X.E * (m.tail<3>() - X.r.cross(w));
  return o;
}

// force vector from child to parent coordinates: X^T f
inline Vector6d forceToParent(const Transform& X, const Vector6d& f) {
  Vector6d o;
  const Vector3d fl = X.E.transpose() * f.tail<3>();
  o.head<3>().noalias() = X.E.transpose() * f.head<3>();
  o.head<3>() += X.r.cross(fl);
  o.tail<3>() = fl;
  return o;
}

inline Vector6d crossMotion(const Vector6d& v, const Vector6d& m) {
  Vector6d o;
  o.head<3>() = v.head<3>().cross(m.head<3>());
  o.tail<3>() = v.head<3>().cross(m.tail<3>()) + v.tail<3>().cross(m.head<3>());
  return o;
}

inline Vector6d crossForce(const Vector6d& v, const Vector6d& f) {
  Vector6d o;
  o.head<3>() = v.head<3>().cross(f.head<3>()) + v.tail<3>().cross(f.tail<3>());
  o.tail<3>() = v.head<3>().cross(f.tail<3>());
  return o;
}

inline Vector6d inertiaTimes(const Inertia& I, const Vector6d& m) {
  Vector6d o;
  const Vector3d w = m.head<3>(), v = m.tail<3>();
  o.head<3>().noalias() = I.Io * w;
  o.head<3>() += I.h.cross(v);
  o.tail<3>() = I.m * v - I.h.cross(w);
  return o;
}

// X^T I X: a child-frame inertia expressed in the parent frame, added to out.
// With h~ = E^T h: Io' = E^T Io E - [m sk(r)^2 + sk(r) sk(h~) + sk(h~) sk(r)], expanded with
// sk(a) sk(b) = b a^T - (a.b) 1 so that no 3x3 products of skew matrices are needed.
inline void addInertiaToParent(const Transform& X, const Inertia& I, Inertia& out) {
  if (I.m == 0.0 && I.Io.isZero(0.0)) return;
  const Matrix3d Et = X.E.transpose();
  const Vector3d ht = Et * I.h;
  const Vector3d& r = X.r;
  out.m += I.m;
  out.h += I.m * r + ht;
  out.Io.noalias() += Et * I.Io * X.E;
  const double diag = I.m * r.squaredNorm() + 2.0 * r.dot(ht);
  out.Io.diagonal().array() += diag;
  out.Io.noalias() -= I.m * r * r.transpose() + ht * r.transpose() + r * ht.transpose();
}

// The inertia of a body at world pose (R, r) (R = X.E^T, r = X.r: no transposed copies) in world
// coordinates, into out: the operations of addInertiaToParent on a zero out, so the same bits
// (0 + x = x). Written, not added: a packet load of out just after zeroing it in scalar stores
// would stall on the store forwarding; so would the diagonal's scalar update before the packet
// subtraction, hence the identity's multiple (x + 0 = x off the diagonal).
inline void setInertiaToWorld(const Matrix3d& R, const Vector3d& r, const Inertia& I, Inertia& out) {
  if (I.m == 0.0 && I.Io.isZero(0.0)) {
    out = Inertia{};
    return;
  }
  const Vector3d ht = R * I.h;
  out.m = I.m;
  out.h = I.m * r + ht;
  out.Io.noalias() = R * I.Io * R.transpose();
  const double diag = I.m * r.squaredNorm() + 2.0 * r.dot(ht);
  out.Io += diag * Matrix3d::Identity();
  out.Io.noalias() -= I.m * r * r.transpose() + ht * r.transpose() + r * ht.transpose();
}

}  // namespace chore::spatial
