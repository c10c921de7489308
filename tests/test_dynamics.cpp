// Rigid-body dynamics of the robot model, checked against identities that must hold.
#include <gtest/gtest.h>

#include <random>

#include <Eigen/Eigenvalues>

#include "chore/model.hpp"
#include "chore/plant.hpp"

using namespace chore;

namespace {

const Model& robot() {
  static Model m = loadUrdf(defaultUrdfPath());
  return m;
}

VectorX randomQ(const Model& m, std::mt19937& rng) {
  VectorX q(m.nq);
  for (int i = 0; i < m.nq; ++i) {
    double lo = std::isfinite(m.lower[i]) ? m.lower[i] : -3.0;
    double hi = std::isfinite(m.upper[i]) ? m.upper[i] : 3.0;
    lo = std::max(lo, -3.0);
    hi = std::min(hi, 3.0);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

VectorX randomV(int n, std::mt19937& rng, double s = 1.0) {
  VectorX v(n);
  for (int i = 0; i < n; ++i) v[i] = std::uniform_real_distribution<double>(-s, s)(rng);
  return v;
}

}  // namespace

TEST(Model, StructureOfTheRobot) {
  const Model& m = robot();
  EXPECT_EQ(m.nu, 23);  // 3 base + 4 torso + 14 arm + 2 neck URDF joints
  EXPECT_EQ(m.nq, 22);  // torso_4 is coupled
  EXPECT_EQ(m.n_base, 3);
  EXPECT_EQ(m.volumes.size(), 27u);
  EXPECT_GE(m.frameId("right_tcp"), 0);
  EXPECT_GE(m.frameId("left_tcp"), 0);
  EXPECT_NEAR(m.totalMass(), 150.0 + 45.0, 5.0);
}

TEST(Dynamics, TorsoCouplingHolds) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(1);
  const int t2 = m.coordId("torso_2"), t3 = m.coordId("torso_3");
  int u4 = -1;
  for (int i = 0; i < m.nu; ++i)
    if (m.joint_name[i] == "torso_4") u4 = i;
  ASSERT_GE(u4, 0);
  for (int k = 0; k < 20; ++k) {
    VectorX q = randomQ(m, rng);
    forwardKinematics(m, d, q);
    EXPECT_DOUBLE_EQ(d.qu[u4], -(q[t2] + q[t3]));
    // the chest stays upright: its z axis is the base's z axis
    int chest = -1, base = -1;
    for (int i = 0; i < m.nu; ++i) {
      if (m.body_name[i] == "torso_4_link") chest = i;
      if (m.body_name[i] == "base_link") base = i;
    }
    EXPECT_NEAR((d.oR[chest].col(2) - d.oR[base].col(2)).norm(), 0.0, 1e-12);
  }
}

TEST(Dynamics, MassMatrixSymmetricPositiveDefinite) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(2);
  for (int k = 0; k < 20; ++k) {
    crba(m, d, randomQ(m, rng));
    EXPECT_LT((d.M - d.M.transpose()).norm(), 1e-12);
    Eigen::SelfAdjointEigenSolver<MatrixX> es(d.M);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  }
}

// RNEA = M qdd + c + g; the Coriolis matrix; the controller's shortcuts after crba()
TEST(Dynamics, RneaEqualsMqddPlusCPlusG) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(3);
  for (int k = 0; k < 20; ++k) {
    const VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 2.0), qdd = randomV(m.nq, rng, 5.0);
    const VectorX tau = rnea(m, d, q, qd, qdd, true);
    const MatrixX M = crba(m, d, q);
    const VectorX c = computeCoriolis(m, d, q, qd);
    const VectorX g = computeGravity(m, d, q);
    EXPECT_LT((tau - (M * qdd + c + g)).norm(), 1e-9 * (1.0 + tau.norm()));
    // the Coriolis matrix reproduces the Coriolis vector
    MatrixX C;
    coriolisMatrix(m, d, q, qd, C);
    EXPECT_LT((C * qd - c).norm(), 1e-9 * (1.0 + c.norm()));
    // the controller's shortcuts after crba(): gravity from the composite inertias, C(q, qd) b
    // in world-frame passes, both equal to the body-frame RNEA's
    const VectorX b = randomV(m.nq, rng, 1.0);
    VectorX cb(m.nq), cb2(m.nq);
    coriolisTimes(m, d, q, qd, b, cb);
    crba(m, d, q);
    EXPECT_LT((computeGravityAfterCrba(m, d) - g).norm(), 1e-10 * (1.0 + g.norm())) << "sample " << k;
    coriolisTimesAfterCrba(m, d, qd, b, cb2);
    EXPECT_LT((cb2 - cb).norm(), 1e-10 * (1.0 + cb.norm())) << "sample " << k;
    EXPECT_GT(g.norm(), 1.0);  // not trivially zero
  }
}

// The gravity regressor: g(q) = Y(q) pi with every body's mass and first moment in pi, at random
// postures; and the gravity of a parameter change, without Y, is the change of g between two
// models (a perturbed one: masses +-10 %, centres of mass shifted 3 cm), and leaves what crba
// computed for the Coriolis terms as it was.
TEST(Dynamics, GravityIsLinearInTheBodiesMassesAndFirstMoments) {
  const Model& m = robot();
  Model p = m;
  perturbModel(p, 7, 0.1, 0.03);
  Data d(m), dp(p);
  std::mt19937 rng(11);
  VectorX pi(4 * m.nu), dpi(4 * m.nu);
  for (int i = 0; i < m.nu; ++i) {
    pi[4 * i] = m.inertia[i].m, pi.segment<3>(4 * i + 1) = m.inertia[i].h;
    dpi[4 * i] = p.inertia[i].m - m.inertia[i].m, dpi.segment<3>(4 * i + 1) = p.inertia[i].h - m.inertia[i].h;
  }
  MatrixX Y(m.nq, 4 * m.nu);
  VectorX dg(m.nq), cb(m.nq), cb2(m.nq);
  for (int k = 0; k < 20; ++k) {
    const VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 1.0), b = randomV(m.nq, rng, 1.0);
    const VectorX g = computeGravity(m, d, q), gp = computeGravity(p, dp, q);
    crba(m, d, q);
    coriolisTimesAfterCrba(m, d, qd, b, cb);
    gravityRegressorAfterCrba(m, d, Y);
    EXPECT_LT((Y * pi - g).norm(), 1e-10 * (1.0 + g.norm())) << "sample " << k;
    EXPECT_LT((Y * (pi + dpi) - gp).norm(), 1e-10 * (1.0 + g.norm())) << "sample " << k;
    gravityOfParamsAfterCrba(m, d, dpi, dg);
    EXPECT_LT((dg - (gp - g)).norm(), 1e-10 * (1.0 + g.norm())) << "sample " << k;
    EXPECT_GT((gp - g).norm(), 0.5);  // the perturbation is not nothing [Nm]
    coriolisTimesAfterCrba(m, d, qd, b, cb2);
    EXPECT_EQ(cb2, cb);
  }
}

TEST(Dynamics, MdotEqualsCPlusCTransposed) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(4);
  const double h = 1e-6;
  for (int k = 0; k < 10; ++k) {
    const VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 2.0);
    const MatrixX Mp = crba(m, d, q + h * qd);
    const MatrixX Mm = crba(m, d, q - h * qd);
    const MatrixX Mdot = (Mp - Mm) / (2 * h);
    MatrixX C;
    coriolisMatrix(m, d, q, qd, C);
    const MatrixX err = Mdot - (C + C.transpose());
    EXPECT_LT(err.norm(), 1e-6 * (1.0 + Mdot.norm())) << "sample " << k;
    // and N = Mdot - 2C is skew-symmetric
    const MatrixX N = Mdot - 2 * C;
    EXPECT_LT((N + N.transpose()).norm(), 1e-6 * (1.0 + Mdot.norm()));
  }
}

TEST(Dynamics, JacobiansMatchFiniteDifferences) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(5);
  const double h = 1e-7;
  for (const char* fname : {"right_tcp", "left_tcp", "head_link"}) {
    const int f = m.frameId(fname);
    ASSERT_GE(f, 0);
    for (int k = 0; k < 5; ++k) {
      const VectorX q = randomQ(m, rng);
      forwardKinematics(m, d, q);
      MatrixX J(6, m.nq);
      frameJacobian(m, d, f, J);
      Eigen::Matrix3d R0;
      Eigen::Vector3d p0;
      framePose(m, d, f, R0, p0);
      for (int j = 0; j < m.nq; ++j) {
        VectorX qp = q;
        qp[j] += h;
        forwardKinematics(m, d, qp);
        Eigen::Matrix3d R1;
        Eigen::Vector3d p1;
        framePose(m, d, f, R1, p1);
        const Eigen::Vector3d dp = (p1 - p0) / h;
        const Eigen::AngleAxisd aa(R1 * R0.transpose());
        const Eigen::Vector3d dw = aa.axis() * aa.angle() / h;
        EXPECT_LT((dp - J.col(j).head<3>()).norm(), 1e-5) << fname << " col " << j;
        EXPECT_LT((dw - J.col(j).tail<3>()).norm(), 1e-5) << fname << " col " << j;
      }
    }
  }
}

TEST(Dynamics, JdotQdotMatchesFiniteDifferences) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(6);
  const int f = m.frameId("right_tcp");
  const double h = 1e-6;
  for (int k = 0; k < 5; ++k) {
    const VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 1.5);
    const Vector6d jdqd = frameJdotQdot(m, d, f, q, qd);
    MatrixX Jp(6, m.nq), Jm(6, m.nq);
    forwardKinematics(m, d, q + h * qd);
    frameJacobian(m, d, f, Jp);
    forwardKinematics(m, d, q - h * qd);
    frameJacobian(m, d, f, Jm);
    const Vector6d fd = (Jp - Jm) / (2 * h) * qd;
    EXPECT_LT((fd - jdqd).norm(), 1e-5 * (1.0 + fd.norm()));
  }
}

TEST(Dynamics, PointJacobianMatchesFrameJacobian) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(7);
  const int f = m.frameId("right_tcp");
  const VectorX q = randomQ(m, rng);
  forwardKinematics(m, d, q);
  MatrixX J(6, m.nq), Jp(3, m.nq);
  frameJacobian(m, d, f, J);
  pointJacobian(m, d, m.frames[f].body, m.frames[f].placement.r, Jp);
  EXPECT_LT((J.topRows<3>() - Jp).norm(), 1e-12);
}

// The unactuated, undamped robot (all 22 coordinates free, gravity on) conserves energy.
// Integrated with RK4 at 1 kHz for 10 s, the plant integrator.
TEST(Dynamics, EnergyConservationOfUnactuatedPlant) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(8);
  VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 0.5);
  const VectorX tau = VectorX::Zero(m.nq);
  auto energy = [&](const VectorX& x, const VectorX& v) { return kineticEnergy(m, d, x, v) + potentialEnergy(m, d, x); };
  const double E0 = energy(q, qd);
  const double scale = kineticEnergy(m, d, q, qd) + m.totalMass() * 9.81 * 1.0;  // J, a 1 m drop of the robot
  const double dt = 1e-3;
  double max_drift = 0;
  for (int k = 0; k < 10000; ++k) {
    const VectorX k1v = forwardDynamics(m, d, q, qd, tau), k1q = qd;
    const VectorX k2v = forwardDynamics(m, d, q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau), k2q = qd + 0.5 * dt * k1v;
    const VectorX k3v = forwardDynamics(m, d, q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau), k3q = qd + 0.5 * dt * k2v;
    const VectorX k4v = forwardDynamics(m, d, q + dt * k3q, qd + dt * k3v, tau), k4q = qd + dt * k3v;
    q += dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q);
    qd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (k % 100 == 99) max_drift = std::max(max_drift, std::abs(energy(q, qd) - E0) / scale);
  }
  EXPECT_LT(max_drift, 1e-6);
  // and the motion was not trivial
  EXPECT_GT(qd.norm(), 0.1);
}

// Forward dynamics (world-frame passes) inverts the body-frame RNEA.
TEST(Dynamics, ForwardDynamicsInvertsRnea) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(9);
  for (int k = 0; k < 10; ++k) {
    const VectorX q = randomQ(m, rng), qd = randomV(m.nq, rng, 2.0), tau = randomV(m.nq, rng, 50.0);
    const VectorX qdd = forwardDynamics(m, d, q, qd, tau);
    EXPECT_LT((rnea(m, d, q, qd, qdd) - tau).norm(), 1e-8 * (1.0 + tau.norm()));
    // with the base prescribed, the free rows satisfy the equations of motion
    const Eigen::Vector3d ab(0.3, -0.2, 0.5);
    const VectorX qdd2 = forwardDynamicsPrescribed(m, d, q, qd, tau, 3, ab);
    EXPECT_LT((qdd2.head<3>() - ab).norm(), 1e-15);
    const VectorX res = rnea(m, d, q, qd, qdd2) - tau;
    EXPECT_LT(res.tail(m.nq - 3).norm(), 1e-8 * (1.0 + tau.norm()));
  }
}

// M's coordinates form a tree (the base and torso a chain, two arms and the neck branches that
// do not couple), and its L^T D L factorization solves as a dense Cholesky does, on the whole
// matrix and on the block after the base; a matrix that is not positive definite is reported.
TEST(Dynamics, TreeFactorizationSolvesLikeCholesky) {
  const Model& m = robot();
  Data d(m);
  ASSERT_TRUE(d.tree);
  // a right-arm and a left-arm coordinate never couple; an arm's first joint hangs on the torso
  const int ra = m.coordId("right_arm_1"), la = m.coordId("left_arm_1"), t3 = m.coordId("torso_3");
  ASSERT_GE(ra, 0);
  ASSERT_GE(la, 0);
  ASSERT_GE(t3, 0);
  EXPECT_EQ(d.lambda[ra], t3);
  EXPECT_EQ(d.lambda[la], t3);
  std::mt19937 rng(12);
  for (int k = 0; k < 20; ++k) {
    crba(m, d, randomQ(m, rng));
    EXPECT_EQ(d.M(la, ra), 0.0);
    for (int off : {0, 3}) {
      const int n = m.nq - off;
      const MatrixX H = d.M.bottomRightCorner(n, n);
      const VectorX b = randomV(n, rng, 10.0);
      MatrixX A = H;
      VectorX x = b;
      ASSERT_TRUE(treeFactor(d, off, n, A.data(), A.outerStride()));
      treeSolve(d, off, n, A.data(), A.outerStride(), x.data());
      const VectorX x_ref = H.llt().solve(b);
      EXPECT_LT((x - x_ref).norm(), 1e-10 * x_ref.norm());
      EXPECT_LT((H * x - b).norm(), 1e-10 * b.norm());
      // L^T D L = H, L unit lower triangular on the chain entries (L(r, c) where H(c, r) was),
      // 1 / D(r) on the diagonal
      MatrixX L = MatrixX::Identity(n, n);
      VectorX D(n);
      for (int r = 0; r < n; ++r) {
        D[r] = 1.0 / A(r, r);
        for (int c = d.lambda[r + off] - off; c >= 0; c = d.lambda[c + off] - off) L(r, c) = A(c, r);
      }
      EXPECT_LT((L.transpose() * D.asDiagonal() * L - H).norm(), 1e-12 * H.norm());
    }
  }
  MatrixX A = d.M;
  A(ra, ra) = -1.0;
  EXPECT_FALSE(treeFactor(d, 0, m.nq, A.data(), A.outerStride()));
}

namespace {
// The plant itself (not a hand-written integrator) on the unactuated, undamped robot (base free,
// no end stops, no contacts, gravity on) from a random state: the largest energy error over
// [0, 1 s] and over [T - 1 s, T], relative to the scale of a 1 m drop of the robot.
struct EnergyError {
  double first = 0, last = 0, moved = 0;
};
EnergyError plantEnergyError(PlantParams::Integrator integrator, double dt, double T) {
  const Model& m = robot();
  Data d(m);
  std::mt19937 rng(8);
  const VectorX q0 = randomQ(m, rng), v0 = randomV(m.nq, rng, 0.5);
  PlantParams pp;
  pp.base_free = true;
  pp.end_stops = false;
  pp.torque_limits = false;
  pp.integrator = integrator;
  pp.dt = dt;
  Plant plant(m, pp);
  plant.setState(q0, v0);
  plant.setCommand(VectorX::Zero(m.nq), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  auto energy = [&] { return kineticEnergy(m, d, plant.q(), plant.qd()) + potentialEnergy(m, d, plant.q()); };
  const double E0 = energy(), scale = kineticEnergy(m, d, q0, v0) + m.totalMass() * 9.81 * 1.0;
  EnergyError out;
  const long n = std::lround(T / dt), n1 = std::lround(1.0 / dt);
  for (long k = 0; k < n; ++k) {
    plant.step();
    const double e = std::abs(energy() - E0) / scale;
    if (k < n1) out.first = std::max(out.first, e);
    if (k >= n - n1) out.last = std::max(out.last, e);
  }
  out.moved = plant.qd().norm();
  return out;
}
}  // namespace

// RK4, the plant's default, 10 s at 1 kHz: the energy is conserved to 1e-6 of the scale, and the
// error does not grow. (A semi-implicit Euler, tried for speed, drifts from 2e-3 in the first
// second to 5e-2 in the last.)
TEST(Dynamics, PlantConservesTheEnergyOfTheUnactuatedRobot) {
  const EnergyError e = plantEnergyError(PlantParams::Integrator::RK4, 1e-3, 10.0);
  EXPECT_LT(std::max(e.first, e.last), 1e-6);
  EXPECT_GT(e.moved, 0.1);  // it moved
  std::printf("plant RK4: energy error %.2e in the first second, %.2e in the last\n", e.first, e.last);
}

// Heun's method, the missions' plant: second order, so its energy error over the same 10 s is
// larger than RK4's but small (below 1e-4 of the scale), and it falls with the step between h^2
// (the error that oscillates) and h^3 (the drift: on an oscillation of frequency w a step scales
// the amplitude by 1 + (w h)^4 / 8, the rate is w^4 h^3 / 8): to between an eighth and a quarter
// at half the step. RK4 falls faster (h^4 to h^5). The order is read off the first second: the
// free robot is chaotic, so over 10 s the two steps' trajectories part, and the last second's
// errors belong to different motions (a block solver tried for M, rounding differently, moved the
// ratio of the largest errors over 10 s from 6.6 to 2.2; the first second's stayed at 4.0).
TEST(Dynamics, HeunPlantIsSecondOrderInTheEnergyError) {
  const EnergyError h1 = plantEnergyError(PlantParams::Integrator::Heun, 1e-3, 10.0);
  const EnergyError h2 = plantEnergyError(PlantParams::Integrator::Heun, 5e-4, 10.0);
  EXPECT_LT(std::max(h1.first, h1.last), 1e-4);
  EXPECT_GT(h1.moved, 0.1);
  const double ratio = h1.first / h2.first;
  EXPECT_GT(ratio, 3.5);
  EXPECT_LT(ratio, 8.5);
  const EnergyError r1 = plantEnergyError(PlantParams::Integrator::RK4, 2e-3, 4.0);
  const EnergyError r2 = plantEnergyError(PlantParams::Integrator::RK4, 1e-3, 4.0);
  const double ratio4 = std::max(r1.first, r1.last) / std::max(r2.first, r2.last);
  EXPECT_GT(ratio4, 10.0);
  std::printf("plant Heun: energy error %.2e at 1 ms, %.2e at 0.5 ms over 10 s; in the first second %.2e and %.2e "
              "(ratio %.2f; RK4 at 2 ms / 1 ms: %.1f)\n",
              std::max(h1.first, h1.last), std::max(h2.first, h2.last), h1.first, h2.first, ratio, ratio4);
}
