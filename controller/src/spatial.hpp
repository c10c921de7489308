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

// X^T I X: a child-frame inertia expressed in the parent frame.
inline void addInertiaToParent(const Transform& X, const Inertia& I, Inertia& out) {
  const Matrix3d Et = X.E.transpose();
  const Vector3d ht = Et * I.h;
  const Matrix3d Sr = skew(X.r), Sh = skew(ht);
  out.m += I.m;
  out.h += I.m * X.r + ht;
  out.Io.noalias() += Et * I.Io * X.E;
  out.Io -= I.m * Sr * Sr + Sr * Sh + Sh * Sr;
}

}  // namespace chore::spatial
