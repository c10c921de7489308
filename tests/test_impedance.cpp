// The Cartesian spring is the exact gradient of its potential, Double Diagonalization gives the
// requested modal damping, and the controller's torque is the negative gradient of V_imp.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "chore/controller.hpp"
#include "impedance.hpp"

using namespace chore;

namespace {

Eigen::Matrix3d rotExp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

CartesianTaskConfig taskWithLimits(bool limited) {
  CartesianTaskConfig c;
  c.k_tra = Eigen::Vector3d(100, 500, 1000);
  c.k_rot = Eigen::Vector3d(500, 10, 30);
  if (limited) {
    c.wrench_lower << -INFINITY, -5, -20, -2, -INFINITY, -1;
    c.wrench_upper << 10, 5, INFINITY, 2, 0.5, INFINITY;
  }
  return c;
}

}  // namespace

TEST(Impedance, QuinticEndsAtRest) {
  EXPECT_DOUBLE_EQ(quinticProgress(0), 0);
  EXPECT_DOUBLE_EQ(quinticProgress(1), 1);
  EXPECT_DOUBLE_EQ(quinticProgress(0.5), 0.5);
  const double h = 1e-6;
  EXPECT_NEAR((quinticProgress(h) - quinticProgress(0)) / h, 0, 1e-6);
  EXPECT_NEAR((quinticProgress(1) - quinticProgress(1 - h)) / h, 0, 1e-6);
}

// The wrench must be -dV/dx (translation) and -dV/dtheta (rotation, tool frame) for saturated
// and unsaturated springs alike: that is what makes V (5.21) a storage function.
TEST(Impedance, SpringWrenchIsNegativeGradientOfPotential) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (bool limited : {false, true}) {
    const CartesianTaskConfig cfg = taskWithLimits(limited);
    for (int k = 0; k < 50; ++k) {
      const Eigen::Matrix3d Rd = rotExp(Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const Eigen::Vector3d pd(u(rng), u(rng), u(rng));
      const Eigen::Matrix3d R = Rd * rotExp(0.8 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
      const Eigen::Vector3d p = pd + 0.1 * Eigen::Vector3d(u(rng), u(rng), u(rng));
      const SpringWrench w = cartesianSpring(Rd, pd, R, p, cfg);
      const double h = 1e-6;
      const Eigen::Vector3d Fw = Rd * w.force_ref;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector3d dp = Eigen::Vector3d::Zero();
        dp[i] = h;
        const double dV = (cartesianSpring(Rd, pd, R, p + dp, cfg).potential - cartesianSpring(Rd, pd, R, p - dp, cfg).potential) / (2 * h);
        EXPECT_NEAR(-dV, Fw[i], 1e-5 * (1 + std::abs(Fw[i])));
        // rotation about the tool axis i (body-frame perturbation)
        Eigen::Vector3d dw = Eigen::Vector3d::Zero();
        dw[i] = h;
        const double dVr = (cartesianSpring(Rd, pd, R * rotExp(dw), p, cfg).potential -
                            cartesianSpring(Rd, pd, R * rotExp(-dw), p, cfg).potential) / (2 * h);
        EXPECT_NEAR(-dVr, w.torque_tool[i], 1e-5 * (1 + std::abs(w.torque_tool[i])));
      }
      EXPECT_GE(w.potential, 0.0);
    }
  }
}

TEST(Impedance, ForceLimitsBoundTheSpring) {
  const CartesianTaskConfig cfg = taskWithLimits(true);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  // 30 cm behind the reference along x: unlimited the spring would give +30 N, the limit is 10
  const SpringWrench w = cartesianSpring(I, Eigen::Vector3d(0.3, 0, 0), I, Eigen::Vector3d::Zero(), cfg);
  EXPECT_DOUBLE_EQ(w.force_ref.x(), 10.0);
  // lower limit -inf on x: pulled the other way it is linear
  const SpringWrench w2 = cartesianSpring(I, Eigen::Vector3d(-0.3, 0, 0), I, Eigen::Vector3d::Zero(), cfg);
  EXPECT_NEAR(w2.force_ref.x(), -30.0, 1e-12);
  // small rotation: torque ~ -k theta inside the limits
  const SpringWrench w3 = cartesianSpring(I, Eigen::Vector3d::Zero(), rotExp(Eigen::Vector3d(0, 0, 0.01)),
                                          Eigen::Vector3d::Zero(), cfg);
  EXPECT_NEAR(w3.torque_tool.z(), -30 * 0.01, 1e-4);
  EXPECT_NEAR(w3.angle, 0.01, 1e-9);
}

// Double Diagonalization: with Lambda = Q Q^T and K = Q K0 Q^T, D = 2 Q diag(xi sqrt(k0)) Q^T,
// i.e. each mode of (Lambda, D, K) has damping ratio xi.
TEST(Impedance, DoubleDiagonalizationGivesModalDampingRatio) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 20; ++k) {
    Matrix6d A, B;
    for (int i = 0; i < 36; ++i) A(i) = u(rng), B(i) = u(rng);
    const Matrix6d Lambda = A * A.transpose() + 0.5 * Matrix6d::Identity();
    const Matrix6d K = 100 * (B * B.transpose() + 0.1 * Matrix6d::Identity());
    const double xi = 0.7;
    const Matrix6d D = doubleDiagonalizationDamping(Lambda.inverse(), K, xi, 0.0);
    EXPECT_LT((D - D.transpose()).norm(), 1e-9 * D.norm());
    // generalized eigenproblem K v = w^2 Lambda v; in those coordinates D is diag(2 xi w)
    Eigen::GeneralizedSelfAdjointEigenSolver<Matrix6d> ges(K, Lambda);
    const Matrix6d V = ges.eigenvectors();  // V^T Lambda V = I
    const Matrix6d Dm = V.transpose() * D * V;
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(Dm(i, i), 2 * xi * std::sqrt(ges.eigenvalues()[i]), 1e-6 * (1 + Dm(i, i)));
      for (int j = 0; j < 6; ++j)
        if (i != j) {
          EXPECT_NEAR(Dm(i, j), 0.0, 1e-6 * (1 + Dm.norm()));
        }
    }
  }
}

// The controller's call starts Jacobi from the last cycle's eigenvectors. Along a moving
// sequence (a rotating reference, an inertia that changes, a stiffness of zero along one axis,
// repeated ones) the warm-started damping is the cold one's to rounding, and the basis it
// carries stays orthogonal over many calls; a jump (the basis of an unrelated problem) costs
// sweeps, not accuracy.
TEST(Impedance, DoubleDiagonalizationWarmStartMatchesColdStart) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  Matrix6d A0, A1;
  for (int i = 0; i < 36; ++i) A0(i) = u(rng), A1(i) = u(rng);
  DdBasis basis;
  double worst = 0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * 1e-3;
    const Matrix6d A = A0 + std::sin(3 * t) * A1;
    const Matrix6d Lambda_inv = A * A.transpose() + 0.1 * Matrix6d::Identity();
    const Eigen::Matrix3d Rd = rotExp(Eigen::Vector3d(0.3, 0.6, 0.9) * t);
    Matrix6d K = Matrix6d::Zero();
    K.topLeftCorner<3, 3>() = Rd * Eigen::Vector3d(800, 800, 0).asDiagonal() * Rd.transpose();
    K.bottomRightCorner<3, 3>() = Rd * Eigen::Vector3d(60, 60, 60).asDiagonal() * Rd.transpose();
    if (k == 2500) {  // an unrelated start
      for (int i = 0; i < 36; ++i) basis.V(i) = u(rng);
      basis.V = Eigen::HouseholderQR<Matrix6d>(basis.V).householderQ();
    }
    const Matrix6d cold = doubleDiagonalizationDamping(Lambda_inv, K, 0.7, 4.0);
    const Matrix6d warm = doubleDiagonalizationDamping(Lambda_inv, K, 0.7, 4.0, &basis);
    worst = std::max(worst, (warm - cold).norm() / cold.norm());
    ASSERT_LT((warm - cold).norm(), 1e-12 * cold.norm()) << "call " << k;
    ASSERT_LT((basis.V.transpose() * basis.V - Matrix6d::Identity()).norm(), 1e-13) << "call " << k;
  }
  EXPECT_GT(worst, 0.0);  // they are computed differently (else this test would test nothing)
}

TEST(Impedance, DampingFloorCoversZeroStiffness) {
  const Matrix6d Lambda = Matrix6d::Identity() * 2.0;
  Matrix6d K = Matrix6d::Zero();
  K(0, 0) = 100;
  const Matrix6d D = doubleDiagonalizationDamping(Lambda.inverse(), K, 0.7, 4.0);
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(D);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);  // every direction damped
  EXPECT_NEAR(D(1, 1), 2 * 0.7 * std::sqrt(4.0) * 2.0, 1e-7);  // 1e-9 regularization of Lambda^-1
}
