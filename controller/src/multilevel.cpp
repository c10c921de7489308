#include "chore/multilevel.hpp"
#include "chore/projectors.hpp"

#include <Eigen/Dense>

namespace chore {

namespace {

// Z_i (5.51) and Jbar_i (5.44) for all levels at (J, M). The last level's Z is a basis of the
// remaining null space, which only the levels' coordinates fix up to a change of basis; Kref
// (n x (n - rank), or null) picks it: the null-space projection of Kref's columns,
// orthonormalized (Gram-Schmidt), a basis smooth in q near where Kref was taken, so that
// Jbar-dot by differences sees no jump of the basis (a kernel from a decomposition at q +- h can
// turn within the null space: mu off by 40 % on the full robot).
void hierarchyBases(const std::vector<MatrixX>& J, const MatrixX& M, std::vector<MatrixX>& Z, std::vector<MatrixX>& Jbar,
                    const MatrixX* Kref = nullptr) {
  const size_t r = J.size();
  const Eigen::Index n = M.rows();
  const MatrixX Minv = M.ldlt().solve(MatrixX::Identity(n, n));
  Z.assign(r, MatrixX());
  Jbar.assign(r, MatrixX());
  for (size_t i = 0; i < r; ++i) {
    if (i == 0) {
      const MatrixX L1 = (J[0] * Minv * J[0].transpose()).inverse();
      Z[0] = L1 * J[0] * Minv;  // (J_1^{M+})^T
    } else {
      const MatrixX Ja = stackJacobians(J, i);
      if (i + 1 < r) {
        Z[i] = J[i] * Minv * taskProjector(Ja, M);  // J_i M^-1 N_i, N_i of (4.9) with W = M
      } else {
        // the last level: an orthonormal basis Y of the remaining null space of Ja
        MatrixX K;
        if (Kref) {
          const MatrixX P = MatrixX::Identity(n, n) - Ja.completeOrthogonalDecomposition().pseudoInverse() * Ja;
          K = P * *Kref;
          for (Eigen::Index c = 0; c < K.cols(); ++c) {
            for (Eigen::Index b = 0; b < c; ++b) K.col(c) -= K.col(b).dot(K.col(c)) * K.col(b);
            K.col(c).normalize();
          }
          Z[i] = K.transpose();
        } else {
          Eigen::FullPivLU<MatrixX> lu(Ja);
          K = lu.kernel();  // n x (n - rank)
          Eigen::HouseholderQR<MatrixX> qr(K);
          Z[i] = (qr.householderQ() * MatrixX::Identity(K.rows(), K.cols())).transpose();
        }
      }
    }
    const MatrixX A = Z[i] * M * Z[i].transpose();
    Jbar[i] = A.ldlt().solve(Z[i] * M);
  }
}

MatrixX stackAll(const std::vector<MatrixX>& B) {
  return stackJacobians(B, B.size());
}

}  // namespace

MultiLevelOutput multiLevelCompliance(const std::vector<Level>& levels, const MatrixX& M, const MatrixX& C,
                                      const VectorX& q, const VectorX& qd,
                                      const std::function<void(const VectorX&, std::vector<MatrixX>&, MatrixX&)>& jacobians,
                                      bool with_mu) {
  const size_t r = levels.size();
  const Eigen::Index n = M.rows();
  std::vector<MatrixX> J(r);
  for (size_t i = 0; i < r; ++i) J[i] = levels[i].J;
  std::vector<MatrixX> Z, Jbar;
  hierarchyBases(J, M, Z, Jbar);
  MultiLevelOutput out;
  out.tau = VectorX::Zero(n);
  out.tau_mu = VectorX::Zero(n);
  out.v.resize(r);
  out.Lambda.resize(r);
  out.S.resize(r);
  out.tau_p.resize(r);
  out.w.resize(r);
  for (size_t i = 0; i < r; ++i) {
    out.v[i] = Jbar[i] * qd;
    out.w[i] = levels[i].J * (Z[i].transpose() * out.v[i]);
    out.Lambda[i] = Z[i] * M * Z[i].transpose();  // (5.56)
    out.S[i] = 0.5 * out.v[i].dot(out.Lambda[i] * out.v[i]) + levels[i].V;  // (5.64)
    const VectorX F = levels[i].grad + levels[i].D * (levels[i].J * qd);
    out.tau_p[i] = -Jbar[i].transpose() * (Z[i] * (levels[i].J.transpose() * F));  // (5.59)
    out.tau += out.tau_p[i];
  }
  if (with_mu) {
    // Jbar-dot along qd by central differences, then mu (5.57) and the off-diagonal blocks (5.60)
    const double h = 1e-6;
    std::vector<MatrixX> Jp, Jm, Zp, Zm, Bp, Bm;
    MatrixX Mp, Mm;
    jacobians(q + h * qd, Jp, Mp);
    jacobians(q - h * qd, Jm, Mm);
    const MatrixX Kref = Z.back().transpose();  // the last level's basis at q: kept at q +- h
    hierarchyBases(Jp, Mp, Zp, Bp, &Kref);
    hierarchyBases(Jm, Mm, Zm, Bm, &Kref);
    const MatrixX Jb = stackAll(Jbar), Jbdot = (stackAll(Bp) - stackAll(Bm)) / (2 * h);
    MatrixX Jbinv(n, n);
    Eigen::Index c = 0;
    for (size_t i = 0; i < r; ++i) {
      Jbinv.middleCols(c, Z[i].rows()) = Z[i].transpose();  // (5.52)
      c += Z[i].rows();
    }
    MatrixX Lam = MatrixX::Zero(n, n);
    Eigen::Index o = 0;
    for (size_t i = 0; i < r; ++i) {
      const Eigen::Index m = out.Lambda[i].rows();
      Lam.block(o, o, m, m) = out.Lambda[i];
      o += m;
    }
    const MatrixX mu = Lam * (Jb * M.ldlt().solve(C) - Jbdot) * Jbinv;  // (5.57)
    VectorX v(n);
    o = 0;
    for (size_t i = 0; i < r; ++i) {
      v.segment(o, out.v[i].size()) = out.v[i];
      o += out.v[i].size();
    }
    Eigen::Index oi = 0;
    for (size_t i = 0; i < r; ++i) {
      const Eigen::Index mi = out.v[i].size();
      VectorX s = VectorX::Zero(mi);
      Eigen::Index oj = 0;
      for (size_t j = 0; j < r; ++j) {
        const Eigen::Index mj = out.v[j].size();
        if (j != i) s += mu.block(oi, oj, mi, mj) * v.segment(oj, mj);
        oj += mj;
      }
      out.tau_mu += Jbar[i].transpose() * s;  // (5.60)
      oi += mi;
    }
    out.tau += out.tau_mu;
  }
  return out;
}

}  // namespace chore
