// Pieces of the task library (thesis Ch. 3, Sec. 4.4) that the tasks of the 1 kHz hierarchy
// (controller/src/wb_tasks.cpp, the one implementation of each task) and the planar benchmarks
// share: the manipulability (3.55), the smooth activation of unilateral constraints (4.68) with
// its slope bound (4.69), the (1 x n) projector (4.72), and the platform singularity avoidance.
#pragma once

#include <vector>

#include "chore/model.hpp"

namespace chore {

// (3.55): m = sqrt(det(J J^T)) of a task Jacobian (m x n, m <= n).
double manipulability(const MatrixX& J);

// (4.68) with Table 4.4: N_des = 0 below theta1 (constraint fully active), 1 above theta2, and
// the cubic 3 s^2 - 2 s^3, s = (theta - theta1) / (theta2 - theta1), between: C^1, its largest
// slope 1.5 / (theta2 - theta1) in the middle of the interval.
struct SmoothActivation {
  double theta1, theta2;
  // the interval from a slope bound (4.69): N'_max = tau_rate_max / |theta_dot tau_2|
  static SmoothActivation fromSlope(double theta1, double n_prime_max);
  double N(double theta) const;
  double dN(double theta) const;
};

// (4.72): N = I - J1^T a J1 with J1 = J / |J| for a (1 x n) constraint J and activation a in [0, 1].
MatrixX rowProjector(const Eigen::Ref<const Eigen::RowVectorXd>& J, double a);

// Platform singularity avoidance (3.25)-(3.36): the ICR of the base motion rdot (world x, y,
// theta) in the base frame (3.25)-(3.27), its distance to the nearest wheel (3.30), and the
// base acceleration (world) that repels the ICR from it with a force of type (3.8),
// F = f_max / d0^2 (d - d0)^2, mapped by gain [m/(N s)] (3.31)-(3.36). The translational speed
// is kept (vdot = 0). wheels: wheel contact points in the base frame.
struct SapResult {
  Eigen::Vector3d rddot = Eigen::Vector3d::Zero();
  Eigen::Vector2d icr = Eigen::Vector2d::Zero();
  double d = INFINITY;  // ICR to the nearest wheel [m]; inf without rotation
  int wheel = -1;
};
SapResult platformSingularityAvoidance(const Eigen::Vector3d& rdot, double theta,
                                       const std::vector<Eigen::Vector2d>& wheels, double f_max, double d0,
                                       double gain);
// The wheel contact points of the model's frames wheel_* in the base frame (x, y).
std::vector<Eigen::Vector2d> wheelPositions(const Model& model);

}  // namespace chore
