#include "chore/tasks.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace chore {

double endStopPotential(const VectorX& q, const VectorX& lower, const VectorX& upper, double k, VectorX& grad) {
  grad = VectorX::Zero(q.size());
  double V = 0;
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    if (q[i] <= lower[i]) {
      V += k * (q[i] - lower[i]) * (q[i] - lower[i]);
      grad[i] = 2 * k * (q[i] - lower[i]);
    } else if (q[i] >= upper[i]) {
      V += k * (q[i] - upper[i]) * (q[i] - upper[i]);
      grad[i] = 2 * k * (q[i] - upper[i]);
    }
  }
  return V;
}

double manipulability(const MatrixX& J) { return std::sqrt(std::max(0.0, (J * J.transpose()).determinant())); }

double singularityPotential(const Model& model, Data& data, int frame, const VectorX& q, double m0, double k,
                            VectorX& grad, const std::vector<int>& coords) {
  auto V = [&](const VectorX& x) {
    forwardKinematics(model, data, x);
    MatrixX J(6, model.nq);
    frameJacobian(model, data, frame, J);
    double m;
    if (coords.empty()) {
      m = manipulability(J);
    } else {
      MatrixX Js(6, coords.size());
      for (size_t c = 0; c < coords.size(); ++c) Js.col(c) = J.col(coords[c]);
      m = manipulability(Js);
    }
    return m <= m0 ? k * (m - m0) * (m - m0) : 0.0;
  };
  const double v0 = V(q);
  grad = VectorX::Zero(q.size());
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    VectorX a = q, b = q;
    a[i] += h;
    b[i] -= h;
    grad[i] = (V(a) - V(b)) / (2 * h);
  }
  return v0;
}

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
