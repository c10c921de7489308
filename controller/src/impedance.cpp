#include "impedance.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace chore {

double quinticProgress(double tau) {
  if (tau <= 0) return 0;
  if (tau >= 1) return 1;
  const double t3 = tau * tau * tau;
  return t3 * (10 - 15 * tau + 6 * tau * tau);
}

namespace {

// One axis of a saturated linear spring in the "generalized force" u = -k e, clamped to
// [lo, hi]. Returns the force and adds its potential.
double saturatedSpring(double k, double e, double lo, double hi, double* V) {
  if (k <= 0) return 0.0;
  const double f = -k * e;
  if (f > hi) {  // e < -hi/k
    const double e0 = -hi / k;
    *V += 0.5 * k * e0 * e0 + hi * (e0 - e);
    return hi;
  }
  if (f < lo) {  // e > -lo/k
    const double e0 = -lo / k;
    *V += 0.5 * k * e0 * e0 + lo * (e0 - e);
    return lo;
  }
  *V += 0.5 * k * e * e;
  return f;
}

}  // namespace

SpringWrench cartesianSpring(const Eigen::Matrix3d& Rd, const Eigen::Vector3d& pd, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& p, const CartesianTaskConfig& cfg) {
  SpringWrench w;
  const Eigen::Vector3d e = Rd.transpose() * (p - pd);
  for (int i = 0; i < 3; ++i)
    w.force_ref[i] = saturatedSpring(cfg.k_tra[i], e[i], cfg.wrench_lower[i], cfg.wrench_upper[i], &w.potential);
  Eigen::Quaterniond qe(Rd.transpose() * R);
  if (qe.w() < 0) qe.coeffs() *= -1.0;
  const double eta = qe.w();
  const Eigen::Vector3d eps = qe.vec();
  // phi_i(eps) with dphi/deps = 2 u_i, u_i = clamp(2 k eps, -hi, -lo) so that for small angles
  // the torque -u_i lies in [lo, hi]. saturatedSpring works on -u: pass e = eps, k = 2k, and the
  // potential in these units is half of phi, hence the factor 2.
  Eigen::Vector3d g;
  double Vr = 0;
  for (int i = 0; i < 3; ++i) {
    const double f = saturatedSpring(2 * cfg.k_rot[i], eps[i], cfg.wrench_lower[3 + i], cfg.wrench_upper[3 + i], &Vr);
    g[i] = -2.0 * f;  // dphi/deps_i
  }
  w.potential += 2.0 * Vr;
  Eigen::Matrix3d S;
  S << 0, -eps.z(), eps.y(), eps.z(), 0, -eps.x(), -eps.y(), eps.x(), 0;
  w.torque_tool = -0.5 * (eta * Eigen::Matrix3d::Identity() - S) * g;
  w.angle = 2.0 * std::atan2(eps.norm(), eta);
  return w;
}

Matrix6d doubleDiagonalizationDamping(const Matrix6d& Lambda_inv, const Matrix6d& K, double xi, double k0_floor) {
  // Lambda = (J Mbar^-1 J^T)^-1; near singular configurations regularize its inverse. With
  // Lambda^-1 = R R^T (Cholesky, R lower), L = R^-T is a factor of Lambda (L L^T = Lambda), so
  // C = L^-1 K L^-T = R^T K R needs no inverse of Lambda^-1, and Q = L V = R^-T V is one
  // triangular solve: Lambda = Q Q^T, K = Q diag(k0) Q^T.
  Eigen::LLT<Matrix6d> llt(0.5 * (Lambda_inv + Lambda_inv.transpose()) + 1e-9 * Matrix6d::Identity());
  const Matrix6d R = llt.matrixL();
  Matrix6d KR;
  KR.noalias() = K * R;
  Matrix6d C;
  C.noalias() = R.transpose() * KR;
  C = 0.5 * (C + C.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(C);
  const Matrix6d Q = R.transpose().triangularView<Eigen::Upper>().solve(es.eigenvectors());
  Vector6d dk;
  for (int i = 0; i < 6; ++i) dk[i] = 2.0 * xi * std::sqrt(std::max(es.eigenvalues()[i], k0_floor));
  return Q * dk.asDiagonal() * Q.transpose();
}

}  // namespace chore
