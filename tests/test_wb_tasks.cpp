// The unilateral tasks as the controller runs them (controller/src/wb_tasks.cpp, through
// makeTask): each task's generalized force at rest is the negative gradient of the potential it
// reports, by central finite differences over every coordinate (base included) at random
// postures where the task is active, and its damping only takes energy out.
#include <gtest/gtest.h>

#include <random>

#include "chore/controller.hpp"
#include "chore/self_collision.hpp"
#include "wb_tasks.hpp"

using namespace chore;

namespace {

const Model& robot() {
  static Model m = loadUrdf(defaultUrdfPath());
  return m;
}

// One cycle's context at q, as WholeBodyController::Impl::ctx builds it (the base active).
struct Rig {
  const Model& m;
  Data d;
  Eigen::LLT<MatrixX> llt;
  MatrixX minv;
  VectorX q, yd;
  std::vector<BoxObstacle> obstacles;
  explicit Rig(const Model& model) : m(model), d(model), q(VectorX::Zero(model.nq)), yd(VectorX::Zero(model.nq)) {}
  wb::Ctx at(const VectorX& qq) {
    q = qq;
    crba(m, d, q);  // also forward kinematics
    const int nb = m.n_base, nu = m.nq - nb;
    llt.compute(d.M.bottomRightCorner(nu, nu));
    minv = llt.solve(MatrixX::Identity(nu, nu));
    wb::Ctx c;
    c.m = &m, c.d = &d, c.t = 0, c.q = &q, c.yd = &yd, c.nb = nb, c.nu = nu, c.base = nb == 3;
    c.llt_qq = &llt, c.minv_qq = &minv, c.adm_mass = Eigen::Vector3d(60, 60, 20);
    c.obstacles = &obstacles;
    return c;
  }
};

TaskSpec spec(const std::string& type) {
  TaskSpec s;
  s.name = type, s.type = type, s.level = 1;
  s.params = taskParamDefaults(type);
  return s;
}

VectorX randomPosture(const Model& m, std::mt19937& rng) {
  VectorX q(m.nq);
  for (int i = 0; i < m.nq; ++i) {
    const double lo = std::isfinite(m.lower[i]) ? m.lower[i] : -2.0, hi = std::isfinite(m.upper[i]) ? m.upper[i] : 2.0;
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

struct Check {
  int active = 0;      // postures where the task had a potential
  double worst = 0;    // max |tau + dV/dq| / (1 + |tau|_inf)
  double worst_power = -INFINITY;  // max of the damping's power tau_d . yd
};

// At q (yd = 0): tau = -dV/dq by central differences, then the damping's power at a random yd.
void checkAt(Rig& r, wb::Task& task, const VectorX& q, std::mt19937& rng, Check& out) {
  r.yd.setZero();
  task.update(r.at(q));
  if (!(task.V > 1e-9)) return;
  ++out.active;
  const VectorX tau = task.tau;
  const double V0 = task.V;
  VectorX grad(q.size());
  const double h = 1e-6;
  for (int k = 0; k < q.size(); ++k) {
    VectorX qp = q, qm = q;
    qp[k] += h, qm[k] -= h;
    task.update(r.at(qp));
    const double Vp = task.V;
    task.update(r.at(qm));
    grad[k] = (Vp - task.V) / (2 * h);
  }
  const double e = (tau + grad).cwiseAbs().maxCoeff() / (1 + tau.cwiseAbs().maxCoeff());
  if (e > out.worst) out.worst = e;
  EXPECT_LT(e, 1e-4) << task.type << ": V = " << V0 << ", tau = " << tau.transpose() << "\n-dV/dq = " << (-grad).transpose();
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < r.yd.size(); ++i) r.yd[i] = u(rng);
  task.update(r.at(q));
  const double power = (task.tau - tau).dot(r.yd);
  out.worst_power = std::max(out.worst_power, power);
  EXPECT_LE(power, 1e-9 * (1 + tau.norm())) << task.type << ": the damping put energy in";
}

// checkAt at random postures (seeded) until `want` had the task active, at most `tries`
Check atRandomPostures(const std::string& type, unsigned seed, int want, int tries, SelfCollision* sca = nullptr) {
  const Model& m = robot();
  Rig r(m);
  auto task = wb::makeTask(spec(type), m, VectorX::Zero(m.nq), sca);
  Check c;
  if (!task) return ADD_FAILURE() << "no task of type " << type, c;
  std::mt19937 rng(seed);
  for (int n = 0; n < tries && c.active < want; ++n) checkAt(r, *task, randomPosture(m, rng), rng, c);
  EXPECT_GE(c.active, want) << type;
  std::printf("%s: %d active postures, worst relative gradient error %.2e\n", type.c_str(), c.active, c.worst);
  return c;
}

}  // namespace

TEST(WbTasks, EndStopForceIsMinusTheGradientOfItsPotential) {
  atRandomPostures("end_stops", 1, 30, 40);  // 0.15 rad margins on 19 joints: nearly every posture
}

// (3.58): zero with every joint inside its limits by more than the margin; past the margin,
// V = k e^2 of each joint's excursion e beyond it and a row for that joint only.
TEST(WbTasks, EndStopPotentialIsZeroInsideTheMarginsAndQuadraticBeyond) {
  const Model& m = robot();
  Rig r(m);
  const TaskSpec s = spec("end_stops");
  const double k = s.params.at("stiffness"), margin = s.params.at("margin");
  auto task = wb::makeTask(s, m, VectorX::Zero(m.nq), nullptr);
  ASSERT_TRUE(task);
  VectorX q = VectorX::Zero(m.nq);  // inside: every limited joint at its range's middle
  for (int i = 3; i < m.nq; ++i)
    if (std::isfinite(m.lower[i]) && std::isfinite(m.upper[i])) q[i] = 0.5 * (m.lower[i] + m.upper[i]);
  task->update(r.at(q));
  EXPECT_EQ(task->V, 0.0);
  EXPECT_EQ(task->tau.norm(), 0.0);
  EXPECT_EQ(task->rows, 0);
  const int j = m.coordId("right_arm_4");
  const double e = 0.04;
  q[j] = m.upper[j] - margin + e;  // 0.04 rad past the upper margin
  task->update(r.at(q));
  EXPECT_NEAR(task->V, k * e * e, 1e-12);
  EXPECT_NEAR(task->tau[j], -2 * k * e, 1e-9);
  ASSERT_EQ(task->rows, 1);
  EXPECT_EQ(task->J(0, j), 1.0);
}

// (3.56): nothing acts while the manipulability is above m0; below it the force raises it.
TEST(WbTasks, SingularityTaskActsOnlyBelowM0AndRaisesTheManipulability) {
  const Model& m = robot();
  Rig r(m);
  VectorX q = VectorX::Zero(m.nq);
  const double home[7] = {-0.5203, 1.4253, -0.8111, 0.15, -0.2249, -1.5844, -0.2236};  // the elbow almost straight
  for (int i = 0; i < 7; ++i) q[m.coordId("right_arm_" + std::to_string(i + 1))] = home[i];
  TaskSpec s = spec("singularity");
  s.side = kRight;
  auto probe = wb::makeTask(s, m, q, nullptr);
  probe->update(r.at(q));
  const double m_here = wb::taskManipulability(*probe);
  ASSERT_GT(m_here, 0.0);
  s.params["m0"] = 0.5 * m_here;
  auto above = wb::makeTask(s, m, q, nullptr);
  above->update(r.at(q));
  EXPECT_EQ(above->V, 0.0);
  EXPECT_EQ(above->tau.norm(), 0.0);
  s.params["m0"] = m_here + 0.01;
  auto below = wb::makeTask(s, m, q, nullptr);
  below->update(r.at(q));
  EXPECT_GT(below->V, 0.0);
  const VectorX f = below->tau;  // at rest: the spring's force alone
  ASSERT_GT(f.norm(), 0.0);
  EXPECT_GT(std::abs(f[m.coordId("right_arm_4")]), 0.0);  // it bends the elbow
  probe->update(r.at(q + 1e-3 * f / f.norm()));
  EXPECT_GT(wb::taskManipulability(*probe), m_here);
}

TEST(WbTasks, SingularityForceIsMinusTheGradientOfItsPotential) {
  const Model& m = robot();
  Rig r(m);
  for (int side : {kRight, kLeft}) {
    TaskSpec s = spec("singularity");
    s.side = side;
    auto task = wb::makeTask(s, m, VectorX::Zero(m.nq), nullptr);
    ASSERT_TRUE(task);
    std::mt19937 rng(2 + side);
    Check c;
    const std::string arm = side == kRight ? "right_arm_" : "left_arm_";
    for (int n = 0; n < 200 && c.active < 20; ++n) {
      VectorX q = randomPosture(m, rng);
      // near the stretched elbow and an aligned wrist, where the manipulability is small
      q[m.coordId(arm + "4")] = std::uniform_real_distribution<double>(-0.15, 0.15)(rng);
      q[m.coordId(arm + "6")] = std::uniform_real_distribution<double>(-0.15, 0.15)(rng);
      checkAt(r, *task, q, rng, c);
    }
    EXPECT_GE(c.active, 20) << "side " << side;
    std::printf("singularity side %d: %d active postures, worst relative gradient error %.2e\n", side, c.active, c.worst);
  }
}

TEST(WbTasks, SelfCollisionForceIsMinusTheGradientOfItsPotential) {
  ASSERT_FALSE(robot().volumes.empty());
  SelfCollision sca(robot());
  atRandomPostures("self_collision", 4, 30, 200, &sca);
}

TEST(WbTasks, EnvironmentCollisionForceIsMinusTheGradientOfItsPotential) {
  const Model& m = robot();
  Rig r(m);
  auto task = wb::makeTask(spec("env_collision"), m, VectorX::Zero(m.nq), nullptr);
  ASSERT_TRUE(task);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  Check c;
  const int tcp = m.frameId("right_tcp");
  for (int n = 0; n < 200 && c.active < 30; ++n) {
    const VectorX q = randomPosture(m, rng);
    Data d(m);
    forwardKinematics(m, d, q);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, tcp, R, p);
    // a turned box by the hand: its centre 5-25 cm farther from the hand than its smallest half
    // extent, so the hand is near it, touching it or inside it (as deep as 24 cm)
    BoxObstacle b;
    b.half = Eigen::Vector3d(0.2 + 0.1 * u(rng), 0.3 + 0.1 * u(rng), 0.25 + 0.1 * u(rng));
    b.yaw = u(rng);
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    b.center = p + dir * (b.half.minCoeff() + 0.15 + 0.1 * u(rng));
    r.obstacles = {b};
    checkAt(r, *task, q, rng, c);
  }
  EXPECT_GE(c.active, 30);
  std::printf("env_collision: %d active postures, worst relative gradient error %.2e\n", c.active, c.worst);
}

TEST(WbTasks, TorsoWorkspaceForceIsMinusTheGradientOfItsPotential) { atRandomPostures("torso_workspace", 6, 30, 200); }

// F_load 0 (the default) is the weight joint 3 carries in the controller's model: 39.5 kg in
// justin.urdf (torso_3_link and everything beyond it, summed from the file), 387.5 N, and a
// tool's payload adds its weight. The task with the default matches the one given that weight,
// and differs from the thesis's specified 470 N where a torque line is near. Seen to fail with
// the weight scaled by 0.924 (torso_4's subtree, 358 N).
TEST(WbTasks, TorsoWorkspaceLoadIsTheWeightTheModelsTorsoCarries) {
  Model tooled = robot();
  attachPayload(tooled, tooled.frameId("right_tcp"), 1.0, Eigen::Vector3d::Zero());
  const double g = robot().gravity.norm();
  for (const auto& [model, kg] : {std::pair<const Model*, double>{&robot(), 39.5}, {&tooled, 40.5}}) {
    Rig r(*model);
    std::mt19937 rng(5);
    TaskSpec def = spec("torso_workspace"), given = def, thesis = def;
    given.params["f_load"] = kg * g;
    thesis.params["f_load"] = 470;
    const VectorX q0 = VectorX::Zero(model->nq);
    auto a = wb::makeTask(def, *model, q0, nullptr), b = wb::makeTask(given, *model, q0, nullptr),
         c = wb::makeTask(thesis, *model, q0, nullptr);
    int active = 0, differ = 0;
    for (int k = 0; k < 400; ++k) {
      const VectorX q = randomPosture(*model, rng);
      a->update(r.at(q)), b->update(r.at(q)), c->update(r.at(q));
      if (!(a->V > 1e-9)) continue;
      ++active;
      EXPECT_NEAR(a->V, b->V, 1e-9 * (1 + b->V));
      EXPECT_LT((a->tau - b->tau).norm(), 1e-9 * (1 + b->tau.norm()));
      if ((a->tau - c->tau).norm() > 1e-3 * (1 + c->tau.norm())) ++differ;
    }
    EXPECT_GE(active, 30);
    EXPECT_GE(differ, 5);
  }
}

// The activation of the unilateral rows (4.68) as the cycle computes it: 1 below theta1, 0 above
// theta2, C1 (zero slope at both ends), and with the singularity task's interval
// theta2 - theta1 = 1.5 / N'_max its slope is at most N'_max (4.69), reached in the middle.
TEST(WbTasks, ActivationIsC1WithTheSlopeBoundOf469) {
  const double np = taskParamDefaults("singularity").at("n_prime_max"), m0 = taskParamDefaults("singularity").at("m0");
  const double t1 = m0 - 1.5 / np, t2 = m0, w = t2 - t1;
  EXPECT_EQ(wb::unilateralActivation(t1 - 1e-3, t1, t2, false), 1.0);
  EXPECT_EQ(wb::unilateralActivation(t1, t1, t2, false), 1.0);
  EXPECT_EQ(wb::unilateralActivation(t2, t1, t2, false), 0.0);
  EXPECT_EQ(wb::unilateralActivation(t2 + 1e-3, t1, t2, false), 0.0);
  double slope_max = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double a = t1 + w * k / n, b = t1 + w * (k + 1) / n;
    const double s = std::abs(wb::unilateralActivation(b, t1, t2, false) - wb::unilateralActivation(a, t1, t2, false)) / (b - a);
    slope_max = std::max(slope_max, s);
  }
  EXPECT_LE(slope_max, np * (1 + 1e-6));
  EXPECT_GT(slope_max, np * (1 - 1e-6));
  // C1: the one-sided slopes at both ends vanish (1e-6 of the interval in: below 1e-5 N'_max)
  const double h = 1e-6 * w;
  EXPECT_LT(std::abs(wb::unilateralActivation(t1 + h, t1, t2, false) - 1.0) / h, 1e-5 * np);
  EXPECT_LT(std::abs(wb::unilateralActivation(t2 - h, t1, t2, false)) / h, 1e-5 * np);
  // the discontinuous variant (4.62) switches at theta2
  EXPECT_EQ(wb::unilateralActivation(t2 - h, t1, t2, true), 1.0);
  EXPECT_EQ(wb::unilateralActivation(t2 + h, t1, t2, true), 0.0);
}

// The force feedback's energy tank (CartesianTaskConfig::force_feedback_tank): the wrist
// sensor reads 20 N against a 5 N limit along the reference's x while the TCP moves away along
// -x at 5 cm/s, so the feedback (gain 2, integral 60 /s) keeps lowering the spring's force in
// the direction of the motion: energy the spring's V does not account for. Over 2 s the energy
// it puts in, the sum of -(Rd f_fb) . v dt, stays within the tank's start plus what the task's
// damping took out; with a tank that never empties the same motion puts in several times more,
// so the bound is the tank's doing. Seen to fail with the tank's scaling left out.
TEST(CartesianForceFeedback, EnergyItPutsInIsBoundedByTheTank) {
  const Model& m = robot();
  auto run = [&](double tank0, double& put_in, double& damped, bool& limited, double& tank_min) {
    Rig r(m);
    VectorX q = VectorX::Zero(m.nq);
    q[m.coordId("torso_2")] = 0.15, q[m.coordId("torso_3")] = 0.3;
    const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
    for (int i = 0; i < 7; ++i) q[m.coordId("right_arm_" + std::to_string(i + 1))] = arm[i];
    const int frame = m.frameId("right_tcp");
    wb::Ctx c = r.at(q);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, r.d, frame, R, p);
    CartesianTaskConfig cfg;
    cfg.ref_pos = p, cfg.ref_quat = Eigen::Quaterniond(R);
    cfg.wrench_upper[0] = 5.0;
    cfg.force_feedback = 2.0, cfg.force_feedback_i = 60.0;
    cfg.force_feedback_tank = tank0;
    wb::CartesianTask ct(cfg, frame, m.nq);
    ct.start(0, p, Eigen::Quaterniond(R));
    std::array<Vector6d, 2> wrench = {Vector6d::Zero(), Vector6d::Zero()};
    std::vector<int> arm_c;
    for (int i = 0; i < 7; ++i) arm_c.push_back(m.coordId("right_arm_" + std::to_string(i + 1)));
    put_in = damped = 0, limited = false, tank_min = INFINITY;
    const double dt = 1e-3;
    for (int k = 0; k < 2000; ++k) {
      c = r.at(q);
      c.t = k * dt, c.dt = dt;
      framePose(m, r.d, frame, R, p);
      const Eigen::Matrix3d Rd = ct.qdes.toRotationMatrix();
      // the contact wrench on the robot in the TCP frame: the tool pushes with 20 N along Rd x
      wrench[kRight].head<3>() = R.transpose() * (-20.0 * Rd.col(0));
      c.wrench = &wrench;
      // the arm's joint velocities that move the TCP along -Rd x at 5 cm/s
      MatrixX J(6, m.nq);
      frameJacobian(m, r.d, frame, J);
      MatrixX Ja(3, 7);
      for (int i = 0; i < 7; ++i) Ja.col(i) = J.block<3, 1>(0, arm_c[i]);
      const Eigen::VectorXd qa = Ja.completeOrthogonalDecomposition().solve(Eigen::Vector3d(-0.05 * Rd.col(0)));
      r.yd.setZero();
      for (int i = 0; i < 7; ++i) r.yd[arm_c[i]] = qa[i];
      ct.update(c);
      const Eigen::Vector3d v = J.topRows<3>() * r.yd;
      put_in += -(Rd * ct.f_fb).dot(v) * dt;
      damped += ct.P_diss * dt;
      limited = limited || ct.tank_limited;
      tank_min = std::min(tank_min, ct.tank);
      q += dt * r.yd;
    }
  };
  double in_t, damped_t, tank_min_t, in_u, damped_u, tank_min_u;
  bool lim_t, lim_u;
  run(0.2, in_t, damped_t, lim_t, tank_min_t);
  run(1e6, in_u, damped_u, lim_u, tank_min_u);
  std::printf("energy the feedback put in over 2 s: %.3f J with a 0.2 J tank (its damping took out %.3f J, the tank "
              "at least %.2e J), %.3f J with an endless one\n",
              in_t, damped_t, tank_min_t, in_u);
  EXPECT_LE(in_t, 0.2 + damped_t + 1e-9);
  EXPECT_GE(tank_min_t, -1e-12);
  EXPECT_TRUE(lim_t);
  EXPECT_FALSE(lim_u);
  EXPECT_GT(in_u, 3 * (0.2 + damped_t));
}
