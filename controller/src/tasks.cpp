#include "chore/tasks.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace chore {

double manipulability(const MatrixX& J) { return std::sqrt(std::max(0.0, (J * J.transpose()).determinant())); }


SmoothActivation SmoothActivation::fromSlope(double theta1, double n_prime_max) {
  return {theta1, theta1 + 1.5 / n_prime_max};
}

double SmoothActivation::N(double theta) const {
  if (theta <= theta1) return 0;
  if (theta >= theta2) return 1;
  const double s = (theta - theta1) / (theta2 - theta1);
  return s * s * (3 - 2 * s);
}

double SmoothActivation::dN(double theta) const {
  if (theta <= theta1 || theta >= theta2) return 0;
  const double s = (theta - theta1) / (theta2 - theta1);
  return 6 * s * (1 - s) / (theta2 - theta1);
}

MatrixX rowProjector(const Eigen::Ref<const Eigen::RowVectorXd>& J, double a) {
  const double nrm = J.norm();
  const Eigen::Index n = J.size();
  if (nrm <= 0) return MatrixX::Identity(n, n);
  const Eigen::RowVectorXd J1 = J / nrm;
  return MatrixX::Identity(n, n) - a * J1.transpose() * J1;
}

}  // namespace chore
