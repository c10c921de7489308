#include "chore/projectors.hpp"

#include <Eigen/Dense>

namespace chore {

namespace {

const std::vector<std::pair<ProjectorKind, const char*>>& names() {
  static const std::vector<std::pair<ProjectorKind, const char*>> n = {
      {ProjectorKind::None, "none"},
      {ProjectorKind::SuccessiveStatic, "successive-static"},
      {ProjectorKind::SuccessiveDynamic, "successive-dynamic"},
      {ProjectorKind::AugmentedStatic, "augmented-static"},
      {ProjectorKind::AugmentedDynamic, "augmented-dynamic"},
      {ProjectorKind::AugmentedGeneral, "augmented-general"},
      {ProjectorKind::AugmentedAcceleration, "augmented-acceleration"},
      {ProjectorKind::AugmentedStiffness, "augmented-stiffness"},
  };
  return n;
}

}  // namespace

MatrixX stackJacobians(const std::vector<MatrixX>& J, size_t upto) {
  Eigen::Index rows = 0;
  for (size_t i = 0; i < upto; ++i) rows += J[i].rows();
  MatrixX S(rows, J[0].cols());
  Eigen::Index r = 0;
  for (size_t i = 0; i < upto; ++i) {
    S.middleRows(r, J[i].rows()) = J[i];
    r += J[i].rows();
  }
  return S;
}

namespace {

// Moore-Penrose pseudoinverse of a full-row-rank matrix (4.22).
MatrixX pinv(const MatrixX& A) { return A.transpose() * (A * A.transpose()).ldlt().solve(MatrixX::Identity(A.rows(), A.rows())); }

// The general weighting (4.33) for task J: X spans the task directions (rows of J, orthonormal),
// Y the null space (orthonormal), B_X = I, B_Y = I.
MatrixX generalWeight(const MatrixX& J, const MatrixX& M) {
  const Eigen::Index n = J.cols(), m = J.rows();
  Eigen::HouseholderQR<MatrixX> qr(J.transpose());
  const MatrixX Q = qr.householderQ() * MatrixX::Identity(n, n);
  const MatrixX X = Q.leftCols(m).transpose();   // m x n
  const MatrixX Y = Q.rightCols(n - m).transpose();  // (n - m) x n
  return X.transpose() * X + Y.transpose() * Y * M;
}

}  // namespace

const char* projectorName(ProjectorKind k) {
  for (const auto& [kind, name] : names())
    if (kind == k) return name;
  return "?";
}

bool projectorFromName(const std::string& s, ProjectorKind* k) {
  for (const auto& [kind, name] : names())
    if (s == name) {
      *k = kind;
      return true;
    }
  return false;
}

const std::vector<ProjectorKind>& allProjectorKinds() {
  static std::vector<ProjectorKind> all;
  if (all.empty())
    for (const auto& [kind, name] : names()) all.push_back(kind);
  return all;
}

MatrixX taskProjector(const MatrixX& J, const MatrixX& W) {
  const Eigen::Index n = J.cols();
  const Eigen::PartialPivLU<MatrixX> Wlu(W);
  const MatrixX WinvJt = Wlu.solve(J.transpose());                   // W^-1 J^T
  const MatrixX A = J * WinvJt;                                      // J W^-1 J^T
  const MatrixX JWplus = WinvJt * A.partialPivLu().inverse();        // J^{W+}
  return MatrixX::Identity(n, n) - J.transpose() * JWplus.transpose();
}

std::vector<MatrixX> nullSpaceProjectors(ProjectorKind kind, const std::vector<MatrixX>& J, const MatrixX& M,
                                         const MatrixX& K) {
  const size_t r = J.size();
  const Eigen::Index n = M.rows();
  const MatrixX I = MatrixX::Identity(n, n);
  std::vector<MatrixX> N(r, I);
  if (r == 0) return N;
  switch (kind) {
    case ProjectorKind::None:
      break;
    case ProjectorKind::SuccessiveStatic:
    case ProjectorKind::SuccessiveDynamic: {
      const MatrixX W = kind == ProjectorKind::SuccessiveStatic ? I : M;
      for (size_t i = 1; i < r; ++i) N[i] = N[i - 1] * taskProjector(J[i - 1], W);  // (4.6)
      break;
    }
    case ProjectorKind::AugmentedStatic:
    case ProjectorKind::AugmentedDynamic:
    case ProjectorKind::AugmentedGeneral:
    case ProjectorKind::AugmentedStiffness:
      for (size_t i = 1; i < r; ++i) {
        const MatrixX Ja = stackJacobians(J, i);  // (4.10)
        MatrixX W;
        if (kind == ProjectorKind::AugmentedStatic) W = I;
        else if (kind == ProjectorKind::AugmentedDynamic) W = M;
        else if (kind == ProjectorKind::AugmentedGeneral) W = generalWeight(Ja, M);
        else W = K;
        N[i] = taskProjector(Ja, W);  // (4.9)
      }
      break;
    case ProjectorKind::AugmentedAcceleration: {
      // (4.39)-(4.42): recursion on acceleration level with Moore-Penrose inverses, then
      // upgraded to dynamic consistency by M (.) M^-1
      const Eigen::LDLT<MatrixX> Mldlt(M);
      const MatrixX Minv = Mldlt.solve(I);
      MatrixX Ns = I;
      for (size_t i = 1; i < r; ++i) {
        const MatrixX Jh = J[i - 1] * Ns.transpose();  // (4.40)
        Ns = Ns * (I - pinv(Jh) * Jh);                 // (4.41)
        N[i] = M * Ns * Minv;                          // (4.42)
      }
      break;
    }
  }
  return N;
}

}  // namespace chore
