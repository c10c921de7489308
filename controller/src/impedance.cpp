#include "impedance.hpp"

#include <Eigen/Cholesky>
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

namespace {

// Cyclic Jacobi on the symmetric B (Golub & Van Loan, Alg. 8.5.3), its rotations accumulated in
// V: B becomes diagonal, V^T (old V B old V^T) V. A pair is rotated while its off-diagonal entry
// is above 1e-15 of its diagonal ones (relative accuracy: Demmel & Veselic 1992). Convergence is
// quadratic: a sweep that met no entry above 1e-8 of its diagonal leaves them ~1e-16, and is the
// last. Bounded: at most max_sweeps sweeps of the 15 pairs.
void jacobiDiagonalize(Matrix6d& B, Matrix6d& V, int max_sweeps) {
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    double worst = 0.0;  // the largest off-diagonal entry met, relative to its diagonal ones
    for (int p = 0; p < 5; ++p)
      for (int q = p + 1; q < 6; ++q) {
        const double bpq = B(p, q), scale = std::abs(B(p, p)) + std::abs(B(q, q));
        if (!(std::abs(bpq) > 1e-15 * scale)) continue;
        worst = std::max(worst, scale > 0 ? std::abs(bpq) / scale : 1.0);
        // the rotation that zeroes B(p, q): t = tan(phi), cot(2 phi) = theta = (B_qq - B_pp) / (2 B_pq)
        const double gap = B(q, q) - B(p, p);
        double t, c;
        if (std::abs(gap) > 2e4 * std::abs(bpq)) {
          // a small angle (|t| < 5e-5): t = tau - tau^3 + O(tau^5), tau = 1 / (2 theta), and
          // c = 1 - t^2 / 2 + O(t^4), both exact to below 1e-17
          const double tau = bpq / gap;
          t = tau - tau * tau * tau;
          c = 1.0 - 0.5 * t * t;
        } else {
          const double theta = gap / (2.0 * bpq);
          t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
          c = 1.0 / std::sqrt(t * t + 1.0);
        }
        const double s = t * c;
        for (int r = 0; r < 6; ++r) {
          if (r == p || r == q) continue;
          const double brp = B(r, p), brq = B(r, q);
          B(r, p) = B(p, r) = c * brp - s * brq;
          B(r, q) = B(q, r) = s * brp + c * brq;
        }
        B(p, p) -= t * bpq;
        B(q, q) += t * bpq;
        B(p, q) = B(q, p) = 0.0;
        for (int r = 0; r < 6; ++r) {
          const double vrp = V(r, p), vrq = V(r, q);
          V(r, p) = c * vrp - s * vrq;
          V(r, q) = s * vrp + c * vrq;
        }
      }
    if (worst < 1e-8) return;
  }
}

}  // namespace

Matrix6d doubleDiagonalizationDamping(const Matrix6d& Lambda_inv, const Matrix6d& K, double xi, double k0_floor,
                                      DdBasis* basis) {
  // Lambda = (J Mbar^-1 J^T)^-1; near singular configurations regularize its inverse. With
  // Lambda^-1 = R R^T (Cholesky, R lower), L = R^-T is a factor of Lambda (L L^T = Lambda), so
  // C = L^-1 K L^-T = R^T K R needs no inverse of Lambda^-1. With C = V diag(k0) V^T (V
  // orthogonal), Q = L V = R^-T V: Lambda = Q Q^T, K = Q diag(k0) Q^T.
  Eigen::LLT<Matrix6d> llt(0.5 * (Lambda_inv + Lambda_inv.transpose()) + 1e-9 * Matrix6d::Identity());
  const Matrix6d R = llt.matrixL();
  // V from the last cycle's (C moves little in a millisecond, so V^T C V is nearly diagonal and
  // a sweep or two of Jacobi finish it), else from the identity. The rotations keep V orthogonal
  // to rounding; every 64 calls Gram-Schmidt removes what rounding accumulated (~1 ulp a call).
  Matrix6d V = Matrix6d::Identity();
  if (basis) {
    if (++basis->calls % 64 == 0)
      for (int j = 0; j < 6; ++j) {
        for (int i = 0; i < j; ++i) basis->V.col(j) -= basis->V.col(i).dot(basis->V.col(j)) * basis->V.col(i);
        basis->V.col(j).normalize();
      }
    V = basis->V;
  }
  // B = V^T C V = W^T K W, W = R V
  Matrix6d W, KW, B;
  W.noalias() = R * V;
  KW.noalias() = K * W;
  B.noalias() = W.transpose() * KW;
  B = 0.5 * (B + B.transpose()).eval();
  jacobiDiagonalize(B, V, 12);
  if (basis) basis->V = V;
  // Q = R^-T V by back substitution (R^T upper triangular)
  Vector6d rinv;
  for (int i = 0; i < 6; ++i) rinv[i] = 1.0 / R(i, i);
  Matrix6d Q;
  for (int j = 0; j < 6; ++j)
    for (int i = 5; i >= 0; --i) {
      double s = V(i, j);
      for (int k = i + 1; k < 6; ++k) s -= R(k, i) * Q(k, j);
      Q(i, j) = s * rinv[i];
    }
  Vector6d dk;
  for (int i = 0; i < 6; ++i) dk[i] = 2.0 * xi * std::sqrt(std::max(B(i, i), k0_floor));
  const Matrix6d Qd = Q * dk.asDiagonal();
  Matrix6d D;
  D.noalias() = Qd * Q.transpose();
  return D;
}

}  // namespace chore
