// The whole-body hierarchy on the full robot: the default hierarchy of Fig. 6.3 in closed loop,
// strictness of the runtime projectors against the reference implementation, per-level storage
// functions (5.64) against the reference, never negative and adding up to V, P_diss, online (de)activation without torque steps, rejection of
// bad configurations as a whole, and no heap allocation in the cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "chore/controller.hpp"
#include "chore/multilevel.hpp"
#include "chore/plant.hpp"
#include "chore/projectors.hpp"
#include "chore/tasks.hpp"

using namespace chore;

namespace {

const Model& robot() {
  static Model m = loadUrdf(defaultUrdfPath());
  return m;
}

VectorX home(const Model& m) {
  VectorX q = VectorX::Zero(m.nq);
  q[m.coordId("torso_2")] = 0.15;
  q[m.coordId("torso_3")] = 0.3;
  const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
  for (int i = 0; i < 7; ++i) {
    q[m.coordId("right_arm_" + std::to_string(i + 1))] = arm[i];
    q[m.coordId("left_arm_" + std::to_string(i + 1))] = (i % 2 ? 1 : -1) * arm[i];
  }
  return q;
}

// a frame's world pose at q
void poseAt(const Model& m, const VectorX& q, const char* frame, Eigen::Matrix3d& R, Eigen::Vector3d& p) {
  Data d(m);
  forwardKinematics(m, d, q);
  framePose(m, d, m.frameId(frame), R, p);
}

CartesianTaskConfig reach(const Model& m, const VectorX& q, const Eigen::Vector3d& dp, double T = 0.0) {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  poseAt(m, q, "right_tcp", R, p);
  CartesianTaskConfig t;
  t.ref_pos = p + dp;
  t.ref_quat = Eigen::Quaterniond(R);
  t.traj_duration = T;
  return t;
}

// Four bilateral levels: the right TCP a little off, the left TCP a little off, the torso,
// every upper-body joint (the last level takes the remaining null space)
ControllerConfig fourLevels(const Model& m, const VectorX& q) {
  ControllerConfig c;
  CartesianTaskConfig r = reach(m, q, {0.05, 0.02, -0.03});
  CartesianTaskConfig l = r;
  Eigen::Matrix3d Rl;
  Eigen::Vector3d pl;
  poseAt(m, q, "left_tcp", Rl, pl);
  l.ref_pos = pl + Eigen::Vector3d(0.03, 0, 0.02), l.ref_quat = Eigen::Quaterniond(Rl);
  l.name = "cartesian_left", l.side = kLeft, l.level = 2;
  c.cartesian = {r, l};
  TaskSpec torso, posture;
  torso.name = "torso", torso.type = "torso_impedance", torso.level = 3;
  posture.name = "posture", posture.type = "joint_impedance", posture.level = 4, posture.group = "upper";
  c.tasks = {torso, posture};
  return c;
}

struct Loop {
  const Model& m;
  WholeBodyController ctrl;
  Plant plant;
  explicit Loop(const Model& model, PlantParams pp = {}) : m(model), ctrl(model), plant(model, pp) {}
  void step() {
    const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
};

// The same cycles on a hierarchy of `levels` levels (a) and on it without its lowest level (b):
// 20 states near q0 (joint offsets up to spread, velocities up to 0.5), one cycle apart; the
// torque must be the same to the bit, then f(k, t, q, qd, out_a, out_b) checks the rest.
template <class F>
void againstItWithoutTheLowestLevel(WholeBodyController& a, WholeBodyController& b, int levels, const Model& m,
                                    const VectorX& q0, unsigned seed, double spread, F f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 20; ++k) {
    VectorX q = q0, qd(m.nq);
    for (int i = 0; i < m.nq; ++i) q[i] += spread * u(rng), qd[i] = 0.5 * u(rng);
    const double t = 1e-3 * (k + 1);
    const ControllerOutput& oa = a.update(t, q, qd);
    const ControllerOutput& ob = b.update(t, q, qd);
    ASSERT_EQ(oa.n_levels, levels);
    ASSERT_EQ(ob.n_levels, levels - 1);
    EXPECT_EQ((oa.tau - ob.tau).cwiseAbs().maxCoeff(), 0.0) << "cycle " << k;
    f(k, t, q, qd, oa, ob);
  }
}

}  // namespace

TEST(WholeBody, DefaultHierarchyConvergesAndLevelStorageAddsUpToV) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  Loop L(m);
  L.plant.setState(q0, VectorX::Zero(m.nq));
  ControllerConfig c = defaultHierarchy(m, {reach(m, q0, {0.15, -0.05, 0.1}, 1.0)});
  std::string why;
  ASSERT_TRUE(L.ctrl.configure(c, 0, q0, &why)) << why;
  EXPECT_GE(L.ctrl.output().n_levels, 6);
  double max_sum_err = 0, s_min = INFINITY;
  for (int k = 0; k < 4000; ++k) {
    L.step();
    const auto& o = L.ctrl.output();
    ASSERT_TRUE(o.finite) << "cycle " << k;
    double sum = 0;
    for (int l = 0; l < o.n_levels; ++l) {
      sum += o.levels[l].S;
      s_min = std::min(s_min, o.levels[l].S);
    }
    max_sum_err = std::max(max_sum_err, std::abs(sum - o.V));
  }
  const auto& o = L.ctrl.output();
  std::printf("pos err %.4f m, levels %d, d_min_self %.3f, V %.4f\n", o.pos_err[0], o.n_levels, o.d_min_self, o.V);
  for (int l = 0; l < o.n_levels; ++l)
    std::printf("  level %d: S %.5f T %.5f V %.5f r %.3f err %.4f act %.2f\n", l + 1, o.levels[l].S, o.levels[l].T,
                o.levels[l].V, o.levels[l].r, o.levels[l].err, o.levels[l].activation);
  EXPECT_LT(o.pos_err[0], 0.01);
  // the levels' kinetic parts partition E_kin (the last one's is computed, not the remainder)
  EXPECT_LT(max_sum_err, 1e-9);
  EXPECT_GE(s_min, 0.0);
  EXPECT_GT(o.d_min_self, 0.0);
}

// The runtime projectors (Gram-Schmidt rows in the Mbar^-1 or identity metric) against the
// reference implementation of Ch. 4 on the full robot: three levels, the torque of level 3
// through N_3 of every variant, and strictness J_i Mbar^-1 N_3 tau = 0 where claimed.
TEST(WholeBody, RuntimeProjectorsMatchTheReference) {
  const Model& m = robot();
  VectorX q = home(m);
  q[m.coordId("left_arm_2")] += 0.3;
  const std::vector<std::string> kinds = {"none", "successive-static", "successive-dynamic", "augmented-static",
                                          "augmented-dynamic"};
  for (const auto& kind : kinds) {
    ControllerConfig c;
    c.base_active = false;
    c.gravity_compensation = false;
    c.joint_damping = 0;
    c.projector = kind;
    CartesianTaskConfig r = reach(m, q, {0, 0, 0});
    r.k_tra.setZero(), r.k_rot.setZero(), r.damping_ratio = 0;
    CartesianTaskConfig l = r;
    l.name = "cartesian_left", l.side = kLeft, l.level = 2;
    c.cartesian = {r, l};
    TaskSpec ji;
    ji.name = "posture", ji.type = "joint_impedance", ji.level = 3, ji.group = "upper";
    ji.params = {{"stiffness", 30}, {"damping_ratio", 0}};
    for (int k = m.n_base; k < m.nq; ++k) ji.target.push_back(q[k] + 0.1 * std::sin(k));
    c.tasks = {ji};
    WholeBodyController ctrl(m);
    std::string why;
    ASSERT_TRUE(ctrl.configure(c, 0, q, &why)) << why;
    const VectorX tau = ctrl.update(0, q, VectorX::Zero(m.nq)).tau;
    // reference
    Data d(m);
    const MatrixX M = crba(m, d, q);
    MatrixX Mbar = MatrixX::Zero(m.nq, m.nq);
    Mbar.diagonal().head(3) = c.adm_mass;
    Mbar.bottomRightCorner(m.nq - 3, m.nq - 3) = M.bottomRightCorner(m.nq - 3, m.nq - 3);
    MatrixX J1(6, m.nq), J2(6, m.nq);
    frameJacobian(m, d, m.frameId("right_tcp"), J1);
    frameJacobian(m, d, m.frameId("left_tcp"), J2);
    J1.leftCols(3).setZero(), J2.leftCols(3).setZero();
    VectorX tau3 = VectorX::Zero(m.nq);
    for (int k = m.n_base; k < m.nq; ++k) tau3[k] = -30 * (q[k] - ji.target[k - m.n_base]);
    ProjectorKind pk;
    ASSERT_TRUE(projectorFromName(kind, &pk));
    const auto N = nullSpaceProjectors(pk, {J1, J2, MatrixX::Identity(m.nq, m.nq)}, Mbar);
    VectorX expect = N[2] * tau3;
    expect.head(3).setZero();  // the base rows carry no torque (the base is held)
    const double rel = (tau - expect).norm() / expect.norm();
    std::printf("%-20s |tau| %.3f  rel. difference to the reference %.2e  |J1 Mbar^-1 tau| %.2e\n", kind.c_str(),
                tau.norm(), rel, (J1 * Mbar.ldlt().solve(tau)).norm());
    EXPECT_LT(rel, 1e-9) << kind;
    if (kind == "augmented-dynamic") {
      EXPECT_LT((J1 * Mbar.ldlt().solve(tau)).norm(), 1e-9 * tau.norm());
      EXPECT_LT((J2 * Mbar.ldlt().solve(tau)).norm(), 1e-9 * tau.norm());
    }
    if (kind == "none") {
      EXPECT_GT((J1 * Mbar.ldlt().solve(tau)).norm(), 1e-3 * tau.norm());
    }
  }
}

// The levels' storage functions (5.64) against the reference implementation of Sec. 5.2
// (multilevel.cpp: Z_i (5.51), Jbar_i (5.44), Lambda_i (5.56), dense, from the model's frame
// Jacobians) on the full robot with its base: at random states, every level's kinetic part
// T_i = S_i - V_i is 1/2 v_i^T Lambda_i v_i with v_i = Jbar_i ydot, ydot = [admittance
// velocity; joint velocities] and the metric Mbar = blkdiag(M_adm, M_qq) (5.17). Then, while a
// task fades out (its rows partially active, the rows below no longer orthonormal), every T_i
// stays >= 0 and they add up to E_kin: the last level's share is not a remainder but the
// kinetic energy of what the rows above leave, so the sum is a check. Seen to fail: with
// 1/2 a v^2 a row instead of 1/2 a (2 - a) v^2 (the sum), and with the remainder E_kin - sum
// the last level took before (S_i down to -0.24 J here).
TEST(WholeBody, LevelStorageIsTheReferenceKineticEnergyAndNeverNegative) {
  const Model& m = robot();
  const int nu = m.nq - 3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const std::string kind : {"augmented-dynamic", "successive-static"}) {
    double worst = 0, worst_sum = 0, t_min = INFINITY;
    int partial = 0;
    for (int trial = 0; trial < 8; ++trial) {
      VectorX q = home(m), qd(m.nq);
      for (int i = 3; i < m.nq; ++i) q[i] += 0.2 * u(rng);
      for (int i = 0; i < m.nq; ++i) qd[i] = 0.6 * u(rng);
      ControllerConfig c = fourLevels(m, q);
      c.projector = kind;
      WholeBodyController ctrl(m);
      std::string why;
      ASSERT_TRUE(ctrl.configure(c, 0, q, &why)) << why;
      // three cycles at the state: the springs give the admittance a velocity
      for (int k = 0; k < 3; ++k) ctrl.update(1e-3 * k, q, qd);
      const ControllerOutput& o = ctrl.output();
      ASSERT_EQ(o.n_levels, 4);
      ASSERT_GT(o.base_vel.norm(), 1e-6);
      // the reference
      Data d(m);
      const MatrixX M = crba(m, d, q);
      MatrixX Mbar = MatrixX::Zero(m.nq, m.nq);
      Mbar.diagonal().head(3) = c.adm_mass;
      Mbar.bottomRightCorner(nu, nu) = M.bottomRightCorner(nu, nu);
      VectorX yd(m.nq);
      yd << o.base_vel, qd.tail(nu);
      std::vector<Level> lv(4);
      lv[0].J.resize(6, m.nq), lv[1].J.resize(6, m.nq);
      frameJacobian(m, d, m.frameId("right_tcp"), lv[0].J);
      frameJacobian(m, d, m.frameId("left_tcp"), lv[1].J);
      const std::vector<int> tc = groupCoords(m, "torso"), uc = groupCoords(m, "upper");
      lv[2].J = MatrixX::Zero(tc.size(), m.nq);
      for (size_t k = 0; k < tc.size(); ++k) lv[2].J(k, tc[k]) = 1;
      lv[3].J = MatrixX::Zero(uc.size(), m.nq);
      for (size_t k = 0; k < uc.size(); ++k) lv[3].J(k, uc[k]) = 1;
      for (auto& x : lv) x.grad = VectorX::Zero(x.J.rows()), x.D = MatrixX::Zero(x.J.rows(), x.J.rows());
      const MultiLevelOutput ref =
          multiLevelCompliance(lv, Mbar, MatrixX::Zero(m.nq, m.nq), q, yd, [](const VectorX&, std::vector<MatrixX>&, MatrixX&) {}, false);
      double e_kin = 0.5 * yd.dot(Mbar * yd);
      EXPECT_NEAR(o.E_kin, e_kin, 1e-10 * e_kin);
      for (int i = 0; i < 4; ++i) {
        const double T_ref = 0.5 * ref.v[i].dot(ref.Lambda[i] * ref.v[i]);
        EXPECT_NEAR(o.levels[i].T, T_ref, 1e-9 * e_kin) << kind << " trial " << trial << " level " << i + 1;
        EXPECT_NEAR(o.levels[i].S - o.levels[i].V, o.levels[i].T, 1e-12 * (1 + o.levels[i].S));
        worst = std::max(worst, std::abs(o.levels[i].T - T_ref) / e_kin);
      }
      // the left task leaves: it fades out over the transition time
      ControllerConfig c2 = c;
      c2.cartesian.pop_back();
      c2.tasks[0].level = 2, c2.tasks[1].level = 3;  // the tasks below move up: they fade over too
      c2.transition_time = 0.5;
      ASSERT_TRUE(ctrl.configure(c2, 3e-3, q, &why)) << why;
      for (int k = 0; k < 12; ++k) {
        VectorX qk = q, qdk = qd;
        for (int i = 3; i < m.nq; ++i) qk[i] += 0.05 * u(rng);
        for (int i = 0; i < m.nq; ++i) qdk[i] += 0.3 * u(rng);
        const ControllerOutput& ok = ctrl.update(3e-3 + 0.04 * (k + 1), qk, qdk);
        double sum = 0;
        for (int i = 0; i < ok.n_levels; ++i) {
          sum += ok.levels[i].T;
          t_min = std::min(t_min, ok.levels[i].T);
          EXPECT_GE(ok.levels[i].T, 0.0) << kind << " level " << i + 1 << " cycle " << k;
          EXPECT_GE(ok.levels[i].S, 0.0) << kind << " level " << i + 1 << " cycle " << k;
        }
        for (const auto& ts : ok.tasks)
          if (*ts.name == "cartesian_left" && ts.activation > 0.05 && ts.activation < 0.95) ++partial;
        EXPECT_NEAR(sum, ok.E_kin, 1e-10 * ok.E_kin) << kind << " cycle " << k;
        worst_sum = std::max(worst_sum, std::abs(sum - ok.E_kin) / ok.E_kin);
      }
    }
    std::printf("%-18s T_i against the reference: %.1e of E_kin at most; while a task fades (%d partial cycles): "
                "sum of T_i off E_kin by %.1e, smallest T_i %.2e J\n",
                kind.c_str(), worst, partial, worst_sum, t_min);
    EXPECT_GT(partial, 40);
  }
}

// P_diss counts every damping term: without projections (projector none), the base held and
// no velocity-dependent compensation, the damping torques are what the torque changes by when
// the velocities do (every damping is linear in them), so -qd^T (tau(q, qd) - tau(q, 0)) is the
// power they take out. The default hierarchy with an end stop, a torso-workspace bound and an
// obstacle at the hand in range. Seen to fail with the joint tasks' or the end stops' share
// left out.
TEST(WholeBody, DissipatedPowerCountsEveryDampingTerm) {
  const Model& m = robot();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  VectorX q0 = home(m);
  const int e = m.coordId("right_arm_4");
  q0[e] = m.upper[e] - 0.06;  // inside the end stop's margin
  ControllerConfig c = defaultHierarchy(m, {reach(m, q0, {0.02, 0.01, 0.0})});
  c.projector = "none";
  c.base_active = false;
  c.coupling_compensation = false;
  {
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    poseAt(m, q0, "right_tcp", R, p);
    BoxObstacle b;
    b.name = "shelf", b.center = p + Eigen::Vector3d(0, 0, -0.2), b.half = {0.2, 0.2, 0.05};
    c.obstacles = {b};
  }
  double worst = 0, p_min = INFINITY;
  int damped_tasks_min = 1000;
  for (int trial = 0; trial < 6; ++trial) {
    VectorX q = q0, qd(m.nq);
    for (int i = 3; i < m.nq; ++i) q[i] += 0.01 * u(rng);
    for (int i = 0; i < m.nq; ++i) qd[i] = 0.5 * u(rng);
    qd.head(3).setZero();
    WholeBodyController a(m), b(m);
    std::string why;
    ASSERT_TRUE(a.configure(c, 0, q, &why)) << why;
    ASSERT_TRUE(b.configure(c, 0, q, &why)) << why;
    const ControllerOutput& oa = a.update(0, q, qd);
    const ControllerOutput& ob = b.update(0, q, VectorX::Zero(m.nq));
    const double P = -qd.dot(oa.tau - ob.tau);
    EXPECT_NEAR(oa.P_diss, P, 1e-9 * P) << "trial " << trial;
    worst = std::max(worst, std::abs(oa.P_diss - P) / P);
    p_min = std::min(p_min, P);
    int damped = 0;
    for (const auto& ts : oa.tasks)
      if (ts.activation > 0 && ts.tau_norm > 0 && *ts.name != "torso_impedance") ++damped;
    damped_tasks_min = std::min(damped_tasks_min, damped);
  }
  std::printf("P_diss against -qd^T (tau(qd) - tau(0)): %.1e relative at most (P %.2f W at least, %d tasks with a "
              "torque at least)\n",
              worst, p_min, damped_tasks_min);
  EXPECT_GE(damped_tasks_min, 4);
}

// tau_mu (5.60) in the 1 kHz hierarchy against the dense reference (multilevel.cpp: mu (5.57)
// from Jbar-dot by central differences along ydot, Z_i (5.51), Jbar_i (5.44)) on the full robot:
// four levels (the right TCP, the left TCP, the torso, every upper-body joint), random states, the
// runtime's row rates from a cycle 1 us before at q - 1e-6 ydot. The reference's tau_mu is
// power-conserving by itself (tau_mu^T ydot = 0: mu is skew); the runtime removes what power
// its tau_mu has (partly active rows, the rates' discretization), so its match with the
// reference shows that there was none to remove. Off (ControllerConfig::tau_mu = false) it is
// zero and the torque differs by exactly it; tau_mu_max scales it, its direction kept. Seen to
// fail with the complement level's (Mbar - sum U^T U) w term left out (21 % off the reference).
// The reference's last-level basis had to be made smooth in q for this (a kernel from a
// decomposition at q +- h turned within the null space: 42 % off, its own power not conserved).
TEST(WholeBody, TauMuMatchesTheReferenceAndConservesPower) {
  const Model& m = robot();
  const int nu = m.nq - 3;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst = 0, worst_p = 0, mu_min = INFINITY;
  for (int trial = 0; trial < 6; ++trial) {
    VectorX q = home(m), qd = VectorX::Zero(m.nq);
    for (int i = 3; i < m.nq; ++i) q[i] += 0.2 * u(rng), qd[i] = 1.0 * u(rng);
    ControllerConfig c = fourLevels(m, q);
    c.base_active = false;
    c.tau_mu = true;
    c.tau_mu_max = 1e6;  // unbounded here; the bound below
    const double h = 1e-6;
    WholeBodyController on(m), off(m), bounded(m);
    std::string why;
    ASSERT_TRUE(on.configure(c, 0, q, &why)) << why;
    ControllerConfig c_off = c, c_b = c;
    c_off.tau_mu = false;
    c_b.tau_mu_max = 1.0;
    ASSERT_TRUE(off.configure(c_off, 0, q, &why)) << why;
    ASSERT_TRUE(bounded.configure(c_b, 0, q, &why)) << why;
    on.update(0, q - h * qd, qd);
    off.update(0, q - h * qd, qd);
    bounded.update(0, q - h * qd, qd);
    const ControllerOutput& o = on.update(h, q, qd);
    const ControllerOutput& of = off.update(h, q, qd);
    const ControllerOutput& ob = bounded.update(h, q, qd);
    // the bound scales tau_mu down to tau_mu_max, its direction kept
    const VectorX mu_b = ob.tau - of.tau;
    EXPECT_NEAR(mu_b.norm(), std::min(1.0, o.tau_mu_norm), 1e-9);
    EXPECT_NEAR(mu_b.dot(o.tau - of.tau), mu_b.norm() * o.tau_mu_norm, 1e-9 * o.tau_mu_norm);
    ASSERT_EQ(o.n_levels, 4);
    EXPECT_EQ(of.tau_mu_norm, 0.0);
    // the reference
    auto jacobians = [&](const VectorX& x, std::vector<MatrixX>& J, MatrixX& Mb) {
      Data d(m);
      const MatrixX M = crba(m, d, x);
      Mb = MatrixX::Zero(m.nq, m.nq);
      Mb.diagonal().head(3) = c.adm_mass;
      Mb.bottomRightCorner(nu, nu) = M.bottomRightCorner(nu, nu);
      J.assign(4, MatrixX());
      J[0].resize(6, m.nq), J[1].resize(6, m.nq);
      frameJacobian(m, d, m.frameId("right_tcp"), J[0]);
      frameJacobian(m, d, m.frameId("left_tcp"), J[1]);
      J[0].leftCols(3).setZero(), J[1].leftCols(3).setZero();  // the base is held
      const std::vector<int> tc = groupCoords(m, "torso"), uc = groupCoords(m, "upper");
      J[2] = MatrixX::Zero(tc.size(), m.nq);
      for (size_t k = 0; k < tc.size(); ++k) J[2](k, tc[k]) = 1;
      J[3] = MatrixX::Zero(uc.size(), m.nq);
      for (size_t k = 0; k < uc.size(); ++k) J[3](k, uc[k]) = 1;
    };
    std::vector<MatrixX> J;
    MatrixX Mbar;
    jacobians(q, J, Mbar);
    Data d(m);
    MatrixX C;
    coriolisMatrix(m, d, q, qd, C);
    MatrixX Cbar = MatrixX::Zero(m.nq, m.nq);
    Cbar.bottomRightCorner(nu, nu) = C.bottomRightCorner(nu, nu);
    std::vector<Level> lv(4);
    for (int i = 0; i < 4; ++i)
      lv[i].J = J[i], lv[i].grad = VectorX::Zero(J[i].rows()), lv[i].D = MatrixX::Zero(J[i].rows(), J[i].rows());
    const MultiLevelOutput ref = multiLevelCompliance(
        lv, Mbar, Cbar, q, qd, [&](const VectorX& x, std::vector<MatrixX>& Jx, MatrixX& Mx) { jacobians(x, Jx, Mx); }, true);
    const VectorX mu_ref = ref.tau_mu.tail(nu);
    const VectorX mu = o.tau - of.tau;  // what tau_mu adds to the torque
    const double rel = (mu.tail(nu) - mu_ref).norm() / mu_ref.norm();
    EXPECT_LT(rel, 1e-4) << "trial " << trial;
    EXPECT_NEAR(o.tau_mu_norm, mu.tail(nu).norm(), 1e-9 * o.tau_mu_norm);
    const double p_rel = std::abs(ref.tau_mu.dot(qd)) / (ref.tau_mu.norm() * qd.norm());
    EXPECT_LT(p_rel, 1e-4) << "trial " << trial;
    worst = std::max(worst, rel), worst_p = std::max(worst_p, p_rel), mu_min = std::min(mu_min, mu_ref.norm());
  }
  std::printf("tau_mu against the reference: %.1e relative at most (|tau_mu| %.2f Nm at least); "
              "the reference's |tau_mu^T ydot| / (|tau_mu| |ydot|) %.1e at most\n",
              worst, mu_min, worst_p);
  EXPECT_GT(mu_min, 0.05);
}

TEST(WholeBody, BadConfigurationsAreRejectedWholeAndTheLastGoodOneKeepsRunning) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  const ControllerConfig good = defaultHierarchy(m, {reach(m, q0, {0.1, 0, 0})});
  ASSERT_EQ(validateConfig(good, m), "");
  struct Case {
    std::function<void(ControllerConfig&)> edit;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {[](ControllerConfig& c) { c.tasks[0].type = "levitation"; }, "unknown task type"},
      {[](ControllerConfig& c) { c.tasks[1].name = c.tasks[0].name; }, "duplicate"},
      {[](ControllerConfig& c) { c.tasks[1].name = "cartesian_right"; }, "duplicate"},
      {[](ControllerConfig& c) {
         for (auto& t : c.tasks)
           if (t.level == 3) t.level = 2;
       },
       "level 3 is empty"},
      {[](ControllerConfig& c) { c.tasks[8].target = {0.1, 0.2}; }, "target has 2 values"},
      {[](ControllerConfig& c) { c.tasks[0].params["f_max"] = NAN; }, "f_max must be finite"},
      {[](ControllerConfig& c) { c.tasks[8].params["stiffness"] = -5; }, "stiffness must be >= 0"},
      {[](ControllerConfig& c) { c.tasks[2].params["gain"] = 1; }, "unknown parameter 'gain'"},
      {[](ControllerConfig& c) { c.tasks[2].params["d1"] = 0.5; }, "d1 must be < d0"},
      {[](ControllerConfig& c) { c.tasks[7].group = "tail"; }, "unknown or empty joint group"},
      {[](ControllerConfig& c) { c.projector = "magic"; }, "unknown projector"},
      {[](ControllerConfig& c) { c.projector = "augmented-acceleration"; }, "planar scenarios only"},
      {[](ControllerConfig& c) { c.tasks[0].level = 0; }, "level must be in"},
      {[](ControllerConfig& c) { c.transition_time = -1; }, "transition_time"},
      {[](ControllerConfig& c) { c.obstacles.push_back({"box", {1, 0, 0}, {0, 1, 1}, 0}); }, "half extents"},
  };
  Loop L(m);
  L.plant.setState(q0, VectorX::Zero(m.nq));
  std::string why;
  ControllerConfig first = good;
  first.config_id = 7;
  ASSERT_TRUE(L.ctrl.configure(first, 0, q0, &why)) << why;
  for (int k = 0; k < 50; ++k) L.step();
  for (const auto& cs : cases) {
    ControllerConfig c = good;
    c.config_id = 8;
    cs.edit(c);
    EXPECT_FALSE(L.ctrl.configure(c, L.plant.time(), L.plant.q(), &why));
    EXPECT_NE(why.find(cs.expect), std::string::npos) << "got '" << why << "' expected to mention " << cs.expect;
    EXPECT_EQ(L.ctrl.config().config_id, 7);
    L.step();
    EXPECT_TRUE(L.ctrl.output().finite);
  }
  EXPECT_EQ(L.ctrl.output().n_levels, 7);
}

// Deactivating a task, or moving it to another level, fades it over transition_time: the
// largest one-cycle torque change stays far below the step that an instant switch makes.
TEST(WholeBody, OnlineActivationAndLevelMovesWithoutTorqueSteps) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  auto run = [&](double transition, bool move) {
    Loop L(m);
    VectorX q = q0;
    q[m.coordId("torso_2")] += 0.1;  // the torso impedance pulls back: its torque is large
    L.plant.setState(q, VectorX::Zero(m.nq));
    ControllerConfig c = defaultHierarchy(m, {reach(m, q, {0.0, 0, 0})});
    for (auto& t : c.tasks)
      if (t.type == "torso_impedance") t.target = {q0[m.coordId("torso_1")], q0[m.coordId("torso_2")], q0[m.coordId("torso_3")]};
    c.transition_time = transition;
    std::string why;
    EXPECT_TRUE(L.ctrl.configure(c, 0, q, &why)) << why;
    for (int k = 0; k < 300; ++k) L.step();
    ControllerConfig c2 = c;
    for (auto& t : c2.tasks)
      if (t.type == "torso_impedance") {
        if (move) t.level = 3;
        else t.active = false;
      } else if (move && t.type == "joint_damping") {
        t.level = 6;
      }
    VectorX prev = L.ctrl.output().tau;
    double max_step = 0;
    EXPECT_TRUE(L.ctrl.configure(c2, L.plant.time(), L.plant.q(), &why)) << why;
    for (int k = 0; k < 1000; ++k) {
      L.step();
      const double st = (L.ctrl.output().tau - prev).cwiseAbs().maxCoeff();
      max_step = std::max(max_step, st);
      prev = L.ctrl.output().tau;
    }
    return max_step;
  };
  for (bool move : {false, true}) {
    const double smooth = run(0.5, move), instant = run(0.0, move);
    std::printf("%s: largest one-cycle torque change %.3f Nm with a 0.5 s transition, %.3f Nm instantly\n",
                move ? "move torso impedance to level 3" : "deactivate torso impedance", smooth, instant);
    EXPECT_LT(smooth * 5, instant);
  }
}

TEST(WholeBody, NoHeapAllocationInTheFullCycle) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  Loop L(m);
  L.plant.setState(q0, VectorX::Zero(m.nq));
  // with a streamed reference and the force-limit feedback on a wrist wrench above the limit
  CartesianTaskConfig t = reach(m, q0, {0.2, -0.1, 0.1}, 5.0);
  t.traj_linear = true;
  t.wrench_upper[0] = 10;
  t.force_feedback = 2;
  t.force_feedback_i = 60;
  ControllerConfig c = defaultHierarchy(m, {t});
  c.obstacles.push_back({"table", {0.9, -0.3, 0.4}, {0.3, 0.4, 0.02}, 0.2});
  c.tau_mu = true;  // its cycles too
  std::string why;
  ASSERT_TRUE(L.ctrl.configure(c, 0, q0, &why)) << why;
  for (int k = 0; k < 100; ++k) L.step();
  const VectorX q = L.plant.q(), qd = L.plant.qd();
  Vector6d w = Vector6d::Zero();
  w[0] = -14;  // 4 N over the limit
  if (!heapCounting()) GTEST_SKIP() << "AddressSanitizer owns malloc: no allocation counts";
  const auto a0 = heapAllocations();
  for (int k = 0; k < 1000; ++k) {
    L.ctrl.setMeasuredWrench(kRight, w);
    L.ctrl.update(L.plant.time() + 1e-3 * k, q, qd);
  }
  EXPECT_EQ(heapAllocations() - a0, 0u);
}

// The force-limit feedback: with the wrist sensor reading more than the limit along the
// limited axis, the spring force drops by gain * excess (plus the integral, which winds down
// again below the limit); without it, or below the limit, the saturated spring alone.
TEST(WholeBody, ForceLimitFeedbackHoldsTheMeasuredForceAtTheLimit) {
  const Model& m = robot();
  const VectorX q = home(m), qd = VectorX::Zero(m.nq);
  const Eigen::Matrix3d R = reach(m, q, Eigen::Vector3d::Zero()).ref_quat.toRotationMatrix();  // the TCP's
  ControllerConfig c;
  c.base_active = false;
  CartesianTaskConfig t = reach(m, q, 0.1 * R.col(0));  // 10 cm behind a surface along tool x
  t.name = "press";
  t.k_tra = Eigen::Vector3d(500, 500, 500);
  t.wrench_upper[0] = 10.0;
  t.force_feedback = 2.0;
  t.force_feedback_i = 60.0;
  c.cartesian = {t};
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(c, 0.0, q, &why)) << why;
  double tt = 0;
  auto fx = [&](double measured) {  // the tool applies `measured` N along tool x
    Vector6d w = Vector6d::Zero();
    w[0] = -measured;  // the contact force on the robot, TCP frame
    ctrl.setMeasuredWrench(kRight, w);
    tt += 1e-3;
    return ctrl.update(tt, q, qd).wrench_spring[kRight][0];
  };
  EXPECT_NEAR(ctrl.update(tt, q, qd).wrench_spring[kRight][0], 10.0, 1e-9);  // no sensor yet
  EXPECT_NEAR(fx(8.0), 10.0, 1e-9);                                         // below the limit
  const double f1 = fx(14.0);                                               // 4 N over it
  EXPECT_NEAR(f1, 10.0 - 2.0 * 4.0 - 60.0 * 4.0 * 1e-3, 1e-9);
  for (int k = 0; k < 19; ++k) fx(14.0);
  const double f21 = fx(14.0);  // the integral keeps pulling it down
  EXPECT_NEAR(f21, 10.0 - 8.0 - 60.0 * 4.0 * 0.021, 1e-6);
  for (int k = 0; k < 100; ++k) fx(14.0);
  EXPECT_NEAR(fx(14.0), 10.0 - 8.0 - 10.0, 1e-9);  // the integral at most cancels the limit
  double f = 0;
  for (int k = 0; k < 2000; ++k) f = fx(8.0);  // below again: winds down to the spring alone
  EXPECT_NEAR(f, 10.0, 1e-9);
  // off (the thesis's saturated spring alone): the sensor changes nothing
  c.cartesian[0].force_feedback = c.cartesian[0].force_feedback_i = 0;
  c.config_id = 2;
  ASSERT_TRUE(ctrl.configure(c, tt, q, &why)) << why;
  EXPECT_NEAR(fx(14.0), 10.0, 1e-9);
  // bad gains are rejected
  c.cartesian[0].force_feedback = -1;
  EXPECT_FALSE(ctrl.configure(c, tt, q, &why));
  EXPECT_NE(why.find("force_feedback"), std::string::npos) << why;
}

// A level of unit rows that completes the span of the rows above (the drive: the base's joint
// impedance on level 1, a posture on every upper-body coordinate on level 2, joint damping on
// level 3) takes the shortcut: no basis for its rows, nothing for the levels below, its kinetic
// energy the rest. The torque and the level storage must be those of the same hierarchy without
// the starved bottom level (computed the general way: there level 2 is the last), to the bit;
// and a posture that leaves coordinates free must leave the bottom level its torque.
TEST(WholeBody, CompletingUnitRowLevelStarvesTheLevelsBelowExactly) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  auto config = [&](bool damping, const std::string& posture_group) {
    ControllerConfig c;
    c.base_active = true;
    c.transition_time = 0.0;
    TaskSpec b;
    b.name = "base", b.type = "joint_impedance", b.level = 1, b.group = "base";
    b.params = {{"stiffness", 1500}, {"damping_ratio", 1.0}, {"traj_duration", 0.0}};
    b.target = {0.1, -0.05, 0.2};
    TaskSpec p;
    p.name = "posture", p.type = "joint_impedance", p.level = 2, p.group = posture_group;
    p.params = {{"stiffness", 150}, {"damping_ratio", 0.7}};
    for (int k : groupCoords(m, posture_group)) p.target.push_back(q0[k] + 0.05);
    TaskSpec d;
    d.name = "joint_damping", d.type = "joint_damping", d.level = 3, d.group = "upper";
    c.tasks = {b, p};
    if (damping) c.tasks.push_back(d);
    return c;
  };
  WholeBodyController a(m), b(m), free_coords(m);
  std::string why;
  ASSERT_TRUE(a.configure(config(true, "upper"), 0, q0, &why)) << why;
  ASSERT_TRUE(b.configure(config(false, "upper"), 0, q0, &why)) << why;
  ASSERT_TRUE(free_coords.configure(config(true, "arms"), 0, q0, &why)) << why;
  againstItWithoutTheLowestLevel(a, b, 3, m, q0, 5, 0.1, [&](int, double t, const VectorX& q, const VectorX& qd,
                                                           const ControllerOutput& oa, const ControllerOutput& ob) {
    EXPECT_EQ(oa.levels[0].T, ob.levels[0].T);
    EXPECT_EQ(oa.levels[1].T, ob.levels[1].T);
    EXPECT_EQ(oa.levels[2].tau_norm, 0.0);
    EXPECT_EQ(oa.levels[2].T, 0.0);
    EXPECT_GT(oa.levels[1].T, 0.0);
    EXPECT_NEAR(oa.levels[0].T + oa.levels[1].T, oa.E_kin, 1e-12 * (1 + oa.E_kin));
    const ControllerOutput& of = free_coords.update(t, q, qd);
    EXPECT_GT(of.levels[2].tau_norm, 1e-3) << "the torso and the neck are free: joint damping acts there";
    EXPECT_GT(of.levels[2].T, 0.0);
  });
}

// The missions' plant integrator (Heun's method) against the reference (RK4) in the mission's
// kind of motion: the default hierarchy with the platform admittance on drives the tip of a
// wiper-like tool (the mission's compliant lip, 3 kN/m) 5 cm into a pane along tool x within 1 s
// and presses it there with the window's gains (a 10 N force limit, the force feedback), 3 s.

// Levels below the lowest one with an active task (the sweep's end stops and singularity
// avoidance under its joint impedance, while no joint is near a limit): they add no torque, so
// the cycle builds no projector rows for the lowest active level, which takes the kinetic energy
// the levels above leave, as the last level does. The torque is the bitwise same as without the
// inactive level, the inactive level reports no torque and no energy, and the levels' T add up
// to E_kin. With a joint inside its end stop's margin the level below is active and gets torque
// through the projector of the levels above.
TEST(WholeBody, LevelsBelowTheLowestActiveOneAddNothingAndItTakesTheRest) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  auto config = [&](bool end_stops) {
    ControllerConfig c = defaultHierarchy(m, {reach(m, q0, {0.1, 0.05, 0.05}, 0.0)});
    c.tasks.clear();
    TaskSpec sc;
    sc.name = "self_collision", sc.type = "self_collision", sc.level = 2;
    TaskSpec ji;
    ji.name = "joint_impedance", ji.type = "joint_impedance", ji.level = 3, ji.group = "upper";
    ji.params = {{"stiffness", 50}, {"damping_ratio", 0.7}};
    for (int k : groupCoords(m, "upper")) ji.target.push_back(q0[k]);
    TaskSpec es;
    es.name = "end_stops", es.type = "end_stops", es.level = 4, es.group = "upper";
    c.tasks = {sc, ji};
    if (end_stops) c.tasks.push_back(es);
    c.transition_time = 0.0;
    return c;
  };
  WholeBodyController a(m), b(m);
  std::string why;
  ASSERT_TRUE(a.configure(config(true), 0, q0, &why)) << why;
  ASSERT_TRUE(b.configure(config(false), 0, q0, &why)) << why;
  againstItWithoutTheLowestLevel(a, b, 4, m, q0, 11, 0.05, [&](int k, double, const VectorX&, const VectorX&,
                                                            const ControllerOutput& oa, const ControllerOutput& ob) {
    for (int l = 0; l < 3; ++l) EXPECT_EQ(oa.levels[l].T, ob.levels[l].T) << "level " << l + 1 << ", cycle " << k;
    EXPECT_EQ(oa.levels[3].tau_norm, 0.0);
    EXPECT_EQ(oa.levels[3].T, 0.0);
    EXPECT_EQ(oa.levels[3].S, 0.0);
    EXPECT_GT(oa.levels[2].T, 0.0);
    EXPECT_NEAR(oa.levels[0].T + oa.levels[1].T + oa.levels[2].T, oa.E_kin, 1e-12 * (1 + oa.E_kin));
  });
  // the joint impedance on the arms only, a neck joint inside its end stop's margin: the end stops
  // are active and act through the hierarchy (on the upper body above, they would be starved)
  WholeBodyController c(m), d(m);
  ControllerConfig ca = config(true), cb = config(false);
  for (ControllerConfig* cc : {&ca, &cb}) {
    cc->tasks[1].group = "arms";
    cc->tasks[1].target.clear();
    for (int k : groupCoords(m, "arms")) cc->tasks[1].target.push_back(q0[k]);
  }
  ASSERT_TRUE(c.configure(ca, 0, q0, &why)) << why;
  ASSERT_TRUE(d.configure(cb, 0, q0, &why)) << why;
  VectorX q = q0, qd = VectorX::Zero(m.nq);
  const int e = m.coordId("neck_pan");
  q[e] = m.upper[e] - 0.02;
  qd[m.coordId("right_arm_2")] = 0.3, qd[e] = 0.2;
  const ControllerOutput& oc = c.update(1.0, q, qd);
  EXPECT_GT(oc.levels[3].tau_norm, 1e-3);
  EXPECT_NEAR(oc.levels[0].T + oc.levels[1].T + oc.levels[2].T + oc.levels[3].T, oc.E_kin, 1e-12 * (1 + oc.E_kin));
  const ControllerOutput& od = d.update(1.0, q, qd);
  EXPECT_GT((oc.tau - od.tau).cwiseAbs().maxCoeff(), 1e-3);
}
// Both runs must agree on the TCP path and the base path to 0.1 mm and on the force to 1 %.
TEST(WholeBody, HeunPlantTracksTheRk4PlantInContact) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  const CartesianTaskConfig tcp = reach(m, q0, Eigen::Vector3d::Zero());  // the TCP's pose now
  const Eigen::Matrix3d R = tcp.ref_quat.toRotationMatrix();
  const Eigen::Vector3d pt = tcp.ref_pos;
  Tool tool;
  tool.mass = 0.3;
  tool.com = Eigen::Vector3d(0.06, 0, 0);
  tool.tip = Eigen::Vector3d(0.12, 0, 0);
  tool.tip_radius = 0.02;
  // a pane 20 x 20 cm, 1 cm thick, 2 cm ahead of the tip (a finite box: no other volume meets it)
  Surface wall;
  wall.name = "wall";
  wall.type = Surface::Box;
  wall.R = R;
  wall.half = Eigen::Vector3d(0.005, 0.1, 0.1);
  wall.point = pt + R * tool.tip + (tool.tip_radius + 0.02 + 0.005) * R.col(0);
  const Eigen::Vector3d normal = -R.col(0);
  struct Run {
    std::vector<Eigen::Vector3d> tcp, base;
    double f_max = 0, f_end = 0;
  };
  auto run = [&](PlantParams::Integrator integrator) {
    PlantParams pp;
    pp.tool_contact_stiffness = 3000;
    pp.tool_contact_damping = 60;
    pp.integrator = integrator;
    Loop L(m, pp);
    L.plant.attachTool(kRight, tool);
    L.plant.addSurface(wall);
    L.plant.setState(q0, VectorX::Zero(m.nq));
    CartesianTaskConfig t = reach(m, q0, R * tool.tip + 0.05 * R.col(0), 1.0);
    t.wrench_upper[0] = 10.0;  // the window's gains (knowledge base): stiffness, force feedback
    t.k_tra = Eigen::Vector3d(100, 500, 1000);
    t.force_feedback = 2.0;
    t.force_feedback_i = 60.0;
    ControllerConfig c = defaultHierarchy(m, {t});
    c.tool_mass[kRight] = tool.mass;
    c.tool_com[kRight] = tool.com;
    c.tool_tip[kRight] = tool.tip;
    std::string why;
    EXPECT_TRUE(L.ctrl.configure(c, 0, q0, &why)) << why;
    Run r;
    for (int k = 0; k < 3000; ++k) {
      L.ctrl.setMeasuredWrench(kRight, L.plant.tcpWrench(kRight));
      L.step();
      double f = 0;
      for (const auto& ct : L.plant.contacts())
        if (ct.surface == "wall") f += ct.force_w.dot(normal);
      r.f_max = std::max(r.f_max, f);
      r.f_end = f;
      const auto& o = L.ctrl.output();
      EXPECT_TRUE(o.finite);
      r.tcp.push_back(o.tcp_pose[kRight].head<3>());
      r.base.push_back(L.plant.q().head<3>());
    }
    return r;
  };
  const Run a = run(PlantParams::Integrator::RK4), b = run(PlantParams::Integrator::Heun);
  double dtcp = 0, dbase = 0;
  for (size_t k = 0; k < a.tcp.size(); ++k) {
    dtcp = std::max(dtcp, (a.tcp[k] - b.tcp[k]).norm());
    dbase = std::max(dbase, (a.base[k] - b.base[k]).norm());
  }
  std::printf("RK4 vs Heun: TCP %.2e m, base %.2e, wall force peak %.3f / %.3f N, at the end %.3f / %.3f N\n", dtcp, dbase,
              a.f_max, b.f_max, a.f_end, b.f_end);
  EXPECT_GT(a.f_max, 8.0);  // it pressed the pane
  EXPECT_LT(dtcp, 1e-4);
  EXPECT_LT(dbase, 1e-4);
  EXPECT_NEAR(b.f_max, a.f_max, 0.01 * a.f_max);
  EXPECT_NEAR(b.f_end, a.f_end, 0.01 * a.f_end);
}

// A streamed (linear) segment whose successor comes a few cycles late (delayed, lost or bunched
// states step the executive's clock) runs on at its velocity for those cycles instead of
// stopping: the tool is not braked by the damping and restarted, so the torque has no kink
// at the late change. (Stopped, the window's force swung by 4 N at every segment change under
// 2-5 ms delays.) After the grace the reference rests where it ran to.
TEST(WholeBody, StreamedSegmentRunsOnWhenTheNextComesLate) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  auto run = [&](int late_cycles, double* ref_moved_late, double* largest_change) {
    Loop L(m);
    L.plant.setState(q0, VectorX::Zero(m.nq));
    ControllerConfig c;
    c.base_active = false;
    c.transition_time = 0;
    CartesianTaskConfig t = reach(m, q0, {0, 0, 0});
    c.cartesian = {t};
    std::string why;
    EXPECT_TRUE(L.ctrl.configure(c, 0.0, q0, &why)) << why;
    for (int k = 0; k < 200; ++k) L.step();
    // ten streamed segments of 50 ms, 5 mm each along y, each late_cycles late
    Eigen::Vector3d ref = t.ref_pos;
    double worst = 0;
    for (int s = 0; s < 10; ++s) {
      ref += Eigen::Vector3d(0, 0.005, 0);
      CartesianTaskConfig seg = t;
      seg.ref_pos = ref;
      seg.traj_duration = 0.05;
      seg.traj_linear = s > 0;  // the first from rest
      c.cartesian = {seg};
      c.config_id = 2 + s;
      EXPECT_TRUE(L.ctrl.configure(c, L.plant.time(), L.plant.q(), &why)) << why;
      const int cycles = 50 + (s > 0 && s < 9 ? late_cycles : 0);
      VectorX prev = L.ctrl.output().tau;
      Eigen::Vector3d at_end = Eigen::Vector3d::Zero();
      for (int k = 0; k < cycles; ++k) {
        L.step();
        const auto& o = L.ctrl.output();
        if (k == 49) at_end = Eigen::Vector3d(o.tcp_ref[kRight][0], o.tcp_ref[kRight][1], o.tcp_ref[kRight][2]);
        if (k == cycles - 1 && s == 5)
          *ref_moved_late = (Eigen::Vector3d(o.tcp_ref[kRight][0], o.tcp_ref[kRight][1], o.tcp_ref[kRight][2]) - at_end).y();
        // the torque's change from one cycle to the next: a step (the tool braked by the damping,
        // then pushed on) stands out of a smooth streamed motion
        if (s >= 2 && k >= 1) worst = std::max(worst, (o.tau - prev).cwiseAbs().maxCoeff());
        prev = o.tau;
      }
    }
    *largest_change = worst;
  };
  double moved_on = 0, kink_on_time = 0, moved_late = 0, kink_late = 0;
  run(0, &moved_on, &kink_on_time);
  run(4, &moved_late, &kink_late);
  std::printf("largest one-cycle torque change: %.3f Nm on time, %.3f Nm with each segment 4 cycles late; the reference ran on %.2f mm\n",
              kink_on_time, kink_late, 1e3 * moved_late);
  // 5 mm in 50 ms is 0.1 m/s: 4 late cycles at it are at most 0.4 mm
  EXPECT_GT(moved_late, 0.0003);  // (less: each segment starts where the last ran on to)
  EXPECT_LT(moved_late, 0.0004 + 1e-9);
  EXPECT_LT(kink_late, 1.5 * kink_on_time + 0.05);
}

// The platform singularity avoidance as the cycle runs it (the admittance shaped by
// platformSingularityAvoidance, controller.cpp): a base impedance toward a pose 0.6 rad turned
// about a wheel (the straight path in x, y, theta keeps the ICR within 0.1 m of that wheel),
// once with and once without a platform_singularity task. Without, the ICR comes within a few
// mm of the wheel, where the wheel's steering axis is singular; with, the repulsion keeps it
// beyond a quarter of the field's reach d0, and the status reports the ICR's distance.
TEST(WholeBody, PlatformSingularityAvoidanceInTheCycleKeepsTheIcrOffTheWheels) {
  const Model& m = robot();
  const std::vector<Eigen::Vector2d> wheels = wheelPositions(m);
  ASSERT_FALSE(wheels.empty());
  const VectorX q0 = home(m);
  const Eigen::Vector2d w = wheels[0];
  const double dth = 0.6;
  // the base after turning by dth about the wheel (base frame = world frame at q0: theta 0)
  const Eigen::Vector2d p1 = w - Eigen::Rotation2Dd(dth) * w;
  const double d0 = taskParamDefaults("platform_singularity").at("d0");
  double dmin[2];
  for (const bool sap : {false, true}) {
    Loop L(m);
    L.plant.setState(q0, VectorX::Zero(m.nq));
    ControllerConfig c = defaultHierarchy(m, {});
    c.adm_mass = Eigen::Vector3d(7.5, 7.5, 7.5);  // the same response on every axis: a straight path
    c.adm_damping = Eigen::Vector3d(24, 24, 24);
    TaskSpec b;
    b.name = "base", b.type = "joint_impedance", b.group = "base", b.level = 6;
    b.params = {{"stiffness", 40}, {"damping_ratio", 1.0}};
    b.target = {p1.x(), p1.y(), dth};
    c.tasks.push_back(b);
    if (sap) {
      TaskSpec s;
      s.name = "sap", s.type = "platform_singularity", s.level = 6;
      c.tasks.push_back(s);
    }
    std::string why;
    ASSERT_TRUE(L.ctrl.configure(c, 0, q0, &why)) << why;
    dmin[sap] = INFINITY;
    int reported = 0;
    for (int k = 0; k < 4000; ++k) {
      const double th = L.plant.q()[2];  // the heading the cycle sees
      L.step();
      const ControllerOutput& o = L.ctrl.output();
      // the ICR of the commanded base velocity, as the avoidance computes it
      const SapResult r = platformSingularityAvoidance(o.base_vel, th, wheels, 0, d0, 0);
      if (std::abs(o.base_vel.z()) > 0.2 && std::hypot(o.base_vel.x(), o.base_vel.y()) > 0.05) {
        dmin[sap] = std::min(dmin[sap], r.d);
        if (sap && std::isfinite(o.d_icr)) {
          ++reported;
          EXPECT_NEAR(o.d_icr, r.d, 1e-9);
        }
      }
    }
    if (sap) {
      EXPECT_GT(reported, 100);
    }
    EXPECT_NEAR(L.plant.q()[2], dth, 0.05) << (sap ? "with" : "without") << " the avoidance";
  }
  std::printf("ICR to the wheel, closest: %.4f m without the avoidance, %.4f m with (d0 %.2f m)\n", dmin[0], dmin[1], d0);
  EXPECT_LT(dmin[0], 0.01);
  EXPECT_GT(dmin[1], 0.25 * d0);
}
