// Controller behaviour that does not need a full simulation: validation, the torque as the
// gradient of the storage function, real-time discipline, malformed LCM input.
#include <gtest/gtest.h>

#include <climits>
#include <cstring>

#include <lcm/lcm-cpp.hpp>
#include <random>

#include "alloc_counter.hpp"
#include "chore/controller.hpp"
#include "chore/config_msg.hpp"
#include "chore/nodes.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore/plant.hpp"
#include "chore/self_collision.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/robot_state_t.hpp"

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
  for (int i = 0; i < 7; ++i) q[m.coordId("right_arm_" + std::to_string(i + 1))] = arm[i];
  return q;
}

ControllerConfig holdConfig(const Model& m, const VectorX& q) {
  Data d(m);
  forwardKinematics(m, d, q);
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  framePose(m, d, m.frameId("right_tcp"), R, p);
  ControllerConfig c;
  CartesianTaskConfig t;
  t.ref_pos = p + Eigen::Vector3d(0.05, -0.02, 0.03);
  t.ref_quat = Eigen::Quaterniond(R) * Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()));
  c.cartesian.push_back(t);
  return c;
}

}  // namespace

TEST(Controller, RejectsInvalidConfigurationsWithReasons) {
  const Model& m = robot();
  const VectorX q = home(m);
  const ControllerConfig good = holdConfig(m, q);
  EXPECT_EQ(validateConfig(good, m), "");
  struct Case {
    std::function<void(ControllerConfig&)> edit;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {[](ControllerConfig& c) { c.cartesian[0].k_tra.x() = -1; }, "k_tra"},
      {[](ControllerConfig& c) { c.cartesian[0].k_rot.y() = NAN; }, "k_rot"},
      {[](ControllerConfig& c) { c.cartesian[0].damping_ratio = 3; }, "damping_ratio"},
      {[](ControllerConfig& c) { c.cartesian[0].wrench_lower[0] = 5; }, "lower <= 0 <= upper"},
      {[](ControllerConfig& c) { c.cartesian[0].wrench_upper[2] = NAN; }, "NaN"},
      {[](ControllerConfig& c) { c.cartesian[0].ref_quat.coeffs() << 0, 0, 0, 2; }, "unit quaternion"},
      {[](ControllerConfig& c) { c.cartesian.push_back(c.cartesian[0]); }, "duplicate"},
      {[](ControllerConfig& c) { c.cartesian[0].level = 2; }, "level"},
      {[](ControllerConfig& c) { c.adm_mass.z() = 0; }, "adm_mass"},
      {[](ControllerConfig& c) { c.joint_damping = -1; }, "joint_damping"},
      {[](ControllerConfig& c) { c.status_rate_hz = 5000; }, "status_rate"},
      {[](ControllerConfig& c) { c.tool_mass[0] = -0.1; }, "tool_mass"},
  };
  for (const auto& cs : cases) {
    ControllerConfig c = good;
    cs.edit(c);
    const std::string why = validateConfig(c, m);
    EXPECT_NE(why.find(cs.expect), std::string::npos) << "got '" << why << "' expected to mention " << cs.expect;
  }
  // a rejected configuration leaves the previous one running
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(good, 0, q, &why)) << why;
  ControllerConfig bad = good;
  bad.config_id = 7;
  bad.cartesian[0].k_tra.x() = -5;
  EXPECT_FALSE(ctrl.configure(bad, 0, q, &why));
  EXPECT_EQ(ctrl.config().config_id, good.config_id);
}

// At rest, tau (minus gravity) is -dV_imp/dq: finite differences of the storage function.
TEST(Controller, TorqueIsNegativeGradientOfStorageAtRest) {
  const Model& m = robot();
  const VectorX q = home(m);
  ControllerConfig cfg = holdConfig(m, q);
  cfg.base_active = false;
  cfg.gravity_compensation = false;
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(cfg, 0, q, &why)) << why;
  const VectorX zero = VectorX::Zero(m.nq);
  const VectorX tau = ctrl.update(0, q, zero).tau;
  const double h = 1e-6;
  for (int j = m.n_base; j < m.nq; ++j) {
    VectorX qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    WholeBodyController c1(m), c2(m);
    c1.configure(cfg, 0, q, &why);
    c2.configure(cfg, 0, q, &why);
    const double dV = (c1.update(0, qp, zero).V_imp - c2.update(0, qm, zero).V_imp) / (2 * h);
    EXPECT_NEAR(tau[j], -dV, 1e-4 * (1 + std::abs(dV))) << m.coord_name[j];
  }
}

TEST(Controller, NoHeapAllocationInTheCycle) {
  const Model& m = robot();
  VectorX q = home(m);
  const ControllerConfig cfg = holdConfig(m, q);
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(cfg, 0, q, &why));
  Plant plant(m, PlantParams{});
  Tool tool;
  tool.tip = Eigen::Vector3d(0.12, 0, 0);
  tool.tip_radius = 0.03;
  plant.attachTool(kRight, tool);
  Surface floor;
  plant.addSurface(floor);
  plant.setState(q, VectorX::Zero(m.nq));
  for (int k = 0; k < 10; ++k) {
    const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
  if (!heapCounting()) GTEST_SKIP() << "AddressSanitizer owns malloc: no allocation counts";
  // the counter counts: an Eigen vector and a std::vector allocate
  const uint64_t a0 = heapAllocations();
  { VectorX v(1000); v.setZero(); std::vector<int> w(10); EXPECT_EQ(w.size(), 10u); }
  EXPECT_GE(heapAllocations() - a0, 2u);
  const uint64_t a1 = heapAllocations();
  for (int k = 0; k < 500; ++k) {
    const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
  EXPECT_EQ(heapAllocations() - a1, 0u);
}

// A malformed or truncated message is counted and dropped; the controller keeps running.
TEST(ControllerNode, DropsMalformedMessagesAndKeepsRunning) {
  const Model& m = robot();
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  ControllerNode node(lcm, m);
  chore_msgs::robot_state_t s{};
  s.version = chore_msgs::robot_state_t::VERSION;
  s.n = m.nq;
  const VectorX q = home(m);
  s.q.assign(q.data(), q.data() + m.nq);
  s.qd.assign(m.nq, 0.0);
  s.tau_measured.assign(m.nq, 0.0);
  auto drain = [&] {
    while (lcm.handleTimeout(0) > 0) {
    }
  };
  s.utime = 1000;
  lcm.publish(channels::kState, &s);
  drain();
  EXPECT_EQ(node.cycles(), 1);
  // garbage, a truncated copy of a valid message, a wrong dimension, NaN
  const uint8_t garbage[7] = {1, 2, 3, 4, 5, 6, 7};
  lcm.publish(channels::kState, garbage, sizeof garbage);
  std::vector<uint8_t> buf(s.getEncodedSize());
  s.encode(buf.data(), 0, buf.size());
  lcm.publish(channels::kState, buf.data(), buf.size() / 2);
  chore_msgs::robot_state_t wrong = s;
  wrong.n = 5;
  wrong.q.resize(5);
  wrong.qd.resize(5);
  wrong.tau_measured.resize(5);
  lcm.publish(channels::kState, &wrong);
  chore_msgs::robot_state_t nan = s;
  nan.q[4] = NAN;
  lcm.publish(channels::kState, &nan);
  lcm.publish(channels::kConfig, garbage, sizeof garbage);
  // lengths that crashed LCM 1.3's generated decoders: n = 2^28 (2 GiB allocated, then a heap
  // overflow), n = -1 (std::length_error out of the handler), a string length of INT_MIN
  auto putInt32 = [](std::vector<uint8_t>& b, size_t at, int32_t v) {
    for (int k = 0; k < 4; ++k) b[at + k] = static_cast<uint8_t>(static_cast<uint32_t>(v) >> (24 - 8 * k));
  };
  for (int32_t bad : {1 << 28, -1}) {
    std::vector<uint8_t> b = buf;
    putInt32(b, 28, bad);  // after the fingerprint, version, utime and seq
    lcm.publish(channels::kState, b.data(), b.size());
  }
  chore_msgs::controller_config_t c{};
  c.version = chore_msgs::controller_config_t::VERSION;
  c.projector = "augmented-dynamic";
  std::vector<uint8_t> cb(c.getEncodedSize());
  c.encode(cb.data(), 0, cb.size());
  for (size_t i = 4; i + 18 <= cb.size(); ++i)
    if (std::memcmp(cb.data() + i, "augmented-dynamic", 18) == 0) putInt32(cb, i - 4, INT_MIN);
  lcm.publish(channels::kConfig, cb.data(), cb.size());
  drain();
  EXPECT_EQ(node.droppedMessages(), 8);
  EXPECT_EQ(node.cycles(), 1);
  s.utime = 2000;
  lcm.publish(channels::kState, &s);
  drain();
  EXPECT_EQ(node.cycles(), 2);  // still running
}

// The output limiter (libfranka's limitRate): a configured controller whose state jumps asks for
// a torque step far beyond 1 Nm/ms; each command it sends differs from the one before by at most
// rate * period, also after states it never saw (a lost state must not let the next command
// change twice as much: the plant that held the last command would see 2 Nm in 1 ms).
TEST(ControllerNode, LimitsEachCommandsTorqueChange) {
  const Model& m = robot();
  for (const bool limit : {false, true}) {
    lcm::LCM lcm("memq://");
    ASSERT_TRUE(lcm.good());
    ControllerNode node(lcm, m);
    if (limit) node.setTorqueRateLimit(1000, 0.001);
    std::vector<std::vector<double>> taus;
    struct Sink {
      std::vector<std::vector<double>>* taus;
      void on(const lcm::ReceiveBuffer*, const std::string&, const chore_msgs::joint_command_t* c) { taus->push_back(c->tau); }
    } sink{&taus};
    lcm.subscribe(channels::kCommand, &Sink::on, &sink);
    auto drain = [&] {
      while (lcm.handleTimeout(0) > 0) {
      }
    };
    const chore_msgs::controller_config_t cm = configToMsg(defaultHierarchy(m, {}));
    lcm.publish(channels::kConfig, &cm);
    chore_msgs::robot_state_t s{};
    s.version = chore_msgs::robot_state_t::VERSION;
    s.n = m.nq;
    VectorX q = home(m);
    s.qd.assign(m.nq, 0.0);
    s.tau_measured.assign(m.nq, 0.0);
    const int j = m.coordId("right_arm_2");
    for (int k = 0; k < 60; ++k) {
      if (k == 10) q[j] += 1.5;  // the posture jumps: the joint task pulls back with stiffness * 1.5 rad
      s.q.assign(q.data(), q.data() + m.nq);
      s.utime = 1000 * (k + 1 + (k >= 20 ? 5 : 0));  // five states lost after the 20th
      s.seq = k;
      lcm.publish(channels::kState, &s);
      drain();
    }
    ASSERT_EQ(taus.size(), 60u);
    double worst = 0;
    for (size_t k = 1; k < taus.size(); ++k)
      for (int i = m.n_base; i < m.nq; ++i) worst = std::max(worst, std::abs(taus[k][i] - taus[k - 1][i]));
    if (!limit) {
      EXPECT_GT(worst, 10.0) << "the jump must ask for a step, or the check below proves nothing";
      EXPECT_EQ(node.rateLimited(), 0);
    } else {
      EXPECT_LE(worst, 1.0 + 1e-9);
      EXPECT_GT(node.rateLimited(), 10);
    }
  }
}

// Both TCPs under Cartesian impedance at once, closed loop with the plant (no LCM).
TEST(Controller, BothHandsConvergeToTheirReferences) {
  const Model& m = robot();
  VectorX q = home(m);
  const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
  const double mirror[7] = {-1, 1, -1, 1, -1, 1, -1};
  for (int i = 0; i < 7; ++i) q[m.coordId("left_arm_" + std::to_string(i + 1))] = arm[i] * mirror[i];
  Data d(m);
  forwardKinematics(m, d, q);
  ControllerConfig cfg;
  Eigen::Vector3d target[2];
  for (int s = 0; s < 2; ++s) {
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, m.frameId(s ? "left_tcp" : "right_tcp"), R, p);
    CartesianTaskConfig t;
    t.name = s ? "cartesian_left" : "cartesian_right";
    t.side = s;
    target[s] = p + Eigen::Vector3d(0.05, s ? 0.03 : -0.03, 0.04);
    t.ref_pos = target[s];
    t.ref_quat = Eigen::Quaterniond(R);
    t.traj_duration = 0.5;  // quintic
    cfg.cartesian.push_back(t);
  }
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(cfg, 0, q, &why)) << why;
  Plant plant(m, PlantParams{});
  plant.setState(q, VectorX::Zero(m.nq));
  for (int k = 0; k < 3000; ++k) {
    const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
  const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
  for (int s = 0; s < 2; ++s) {
    EXPECT_LT(o.pos_err[s], 2e-3) << s;
    EXPECT_LT((o.tcp_pose[s].head<3>() - target[s]).norm(), 2e-3) << s;
  }
  EXPECT_LT(o.E_kin, 1e-3);
}

// Contact with a box: a sphere pressed 1 mm into its top feels k * depth upwards, and the
// wrist sensor sees it.
// The robot at home with a 2 cm tool tip sphere 10 cm ahead of the right TCP.
struct TipAtHome {
  const Model& m = robot();
  VectorX q = home(m);
  Data d{m};
  Eigen::Matrix3d R;
  Eigen::Vector3d p, tip;
  Tool tool;
  TipAtHome() {
    forwardKinematics(m, d, q);
    framePose(m, d, m.frameId("right_tcp"), R, p);
    tool.tip = Eigen::Vector3d(0.1, 0, 0);
    tool.tip_radius = 0.02;
    tip = p + R * tool.tip;
  }
};

TEST(Plant, SphereOnBoxTopGivesSpringForce) {
  TipAtHome h;
  const Model& m = h.m;
  const VectorX& q = h.q;
  Data& d = h.d;
  const Eigen::Matrix3d& R = h.R;
  const Tool& tool = h.tool;
  const Eigen::Vector3d tip = h.tip;
  PlantParams pp;
  Plant plant(m, pp);
  plant.attachTool(kRight, tool);
  Surface box;
  box.type = Surface::Box;
  box.name = "table";
  box.half = Eigen::Vector3d(0.03, 0.03, 0.05);  // small: only the tool tip reaches it
  box.point = tip - Eigen::Vector3d(0, 0, tool.tip_radius - 0.001 + box.half.z());
  plant.addSurface(box);
  plant.setState(q, VectorX::Zero(m.nq));
  VectorX g = computeGravity(m, d, q);
  plant.setCommand(g, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  plant.step();
  ASSERT_EQ(plant.contacts().size(), 1u);
  const ContactInfo& c = plant.contacts().front();
  EXPECT_EQ(c.surface, "table");
  EXPECT_NEAR(c.force_w.z(), pp.contact_stiffness * 0.001, 0.3 * pp.contact_stiffness * 0.001);
  EXPECT_LE(c.force_w.head<2>().norm(), pp.friction * c.force_w.z() + 1e-9);  // inside the friction cone
  // the sensor reports the same force in the TCP frame
  const Vector6d w = plant.tcpWrench(kRight);
  EXPECT_NEAR((R * w.head<3>() - c.force_w).norm(), 0.0, 0.05 * c.force_w.norm() + 1e-9);
}

// A cup (a mug, 5 mm wall and bottom): the tool tip 1 mm into its inner wall is pushed toward
// the axis, 1 mm into its bottom upward, 1 mm into its rim upward, 1 mm into its outer wall
// outward; 2 cm beside it nothing touches.
TEST(Plant, CupPushesFromEachOfItsFaces) {
  TipAtHome h;
  const Eigen::Vector3d tip = h.tip;
  PlantParams pp;
  auto contactWith = [&](const Eigen::Vector3d& cup_centre) {
    Plant plant(h.m, pp);
    plant.attachTool(kRight, h.tool);
    Surface cup;
    cup.type = Surface::Cup;
    cup.name = "mug";
    cup.half = Eigen::Vector3d(0.04, 0.04, 0.05);
    cup.wall = 0.005;
    cup.point = cup_centre;
    plant.addSurface(cup);
    plant.setState(h.q, VectorX::Zero(h.m.nq));
    plant.setCommand(computeGravity(h.m, h.d, h.q), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    plant.step();
    // the tip's contacts, on its sphere (the test's short tool takes the hand into the cup too)
    std::vector<ContactInfo> tipc;
    for (const auto& x : plant.contacts())
      if ((x.point_w - tip).norm() < h.tool.tip_radius + 1e-3) tipc.push_back(x);
    return tipc;
  };
  const double k1mm = 0.5 * pp.contact_stiffness * 0.001;
  // inner wall: the tip 1 mm into it on the cup's -y side, halfway up
  auto c = contactWith(tip + Eigen::Vector3d(0, 0.035 - 0.02 + 0.001, 0));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.front().surface, "mug");
  EXPECT_GT(c.front().force_w.y(), k1mm);  // toward the axis (+y)
  EXPECT_LT(std::abs(c.front().force_w.z()), 0.5 * c.front().force_w.y());
  // bottom: the tip on the axis, 1 mm into it
  c = contactWith(tip + Eigen::Vector3d(0, 0, 0.045 - 0.02 + 0.001));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_GT(c.front().force_w.z(), k1mm);
  EXPECT_LT(c.front().force_w.head<2>().norm(), 0.5 * c.front().force_w.z());
  // rim: the tip over the middle of the wall, 1 mm into its top
  c = contactWith(tip + Eigen::Vector3d(0, 0.0375, -(0.05 + 0.02 - 0.001)));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_GT(c.front().force_w.z(), k1mm);
  EXPECT_LT(c.front().force_w.head<2>().norm(), 0.5 * c.front().force_w.z());
  // outer wall: the tip beside the cup (-y), 1 mm into it, pushed away (-y)
  c = contactWith(tip + Eigen::Vector3d(0, 0.04 + 0.02 - 0.001, 0));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_LT(c.front().force_w.y(), -k1mm);
  EXPECT_LT(std::abs(c.front().force_w.z()), 0.5 * std::abs(c.front().force_w.y()));
  // 2 cm beside its outer wall: no contact
  EXPECT_TRUE(contactWith(tip + Eigen::Vector3d(0, 0.08, 0)).empty());
}

// A perturbed plant (the controller's model is off by +-10 % masses, 5 cm centres of mass)
// keeps the hand near its reference under the impedance: the gravity mismatch leaves an error
// of a few centimetres at 500 N/m, and the task-free null space sags slowly.
TEST(Plant, PerturbedModelDiffersAndStaysControllable) {
  const Model& m = robot();
  Model pm = m;
  perturbModel(pm, 42, 0.1, 0.05);
  double dm = 0;
  for (int i = 0; i < m.nu; ++i) dm = std::max(dm, std::abs(pm.inertia[i].m - m.inertia[i].m) / std::max(1e-9, m.inertia[i].m));
  EXPECT_GT(dm, 0.01);
  EXPECT_LE(dm, 0.1 + 1e-12);
  const VectorX q = home(m);
  ControllerConfig cfg = holdConfig(m, q);
  WholeBodyController ctrl(m);
  std::string why;
  ASSERT_TRUE(ctrl.configure(cfg, 0, q, &why));
  Plant plant(pm, PlantParams{});
  plant.setState(q, VectorX::Zero(m.nq));
  for (int k = 0; k < 4000; ++k) {
    const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
  const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
  EXPECT_TRUE(o.finite);
  EXPECT_LT(o.pos_err[0], 0.05);
}

// The gravity identification: a plant whose link masses are 10 % off the controller's model rests
// at three postures (the torso bent, an arm raised or out) under a soft posture spring; the fit of
// the torques that held it predicts the model's gravity error at a fourth posture it never
// visited (most of it), and where it rests its posture sags less than without (the same run).
// The cycles, the samples and fits among them, allocate nothing.
TEST(Controller, GravityIdentifiedAtRestPredictsTheModelsErrorElsewhere) {
  const Model& m = robot();
  Model pm = m;
  perturbModel(pm, 2, 0.1, 0.0);  // the masses of mass10's seed 2
  auto posture = [&](double t2, double t3, double r2, double l2, double l4) {
    VectorX q = home(m);
    q[m.coordId("torso_2")] = t2, q[m.coordId("torso_3")] = t3;
    q[m.coordId("right_arm_2")] += r2, q[m.coordId("left_arm_2")] = l2, q[m.coordId("left_arm_4")] = l4;
    return q;
  };
  const std::vector<VectorX> visit = {posture(0.3, 0.5, 0.0, 0.3, 0.8), posture(0.6, 0.2, -0.5, -0.4, 1.2), posture(0.1, 0.9, 0.3, 0.8, 0.4)};
  const VectorX unseen = posture(0.5, 0.6, -0.2, 0.0, 1.5);
  auto config = [&](const VectorX& q, bool identify) {
    ControllerConfig c;
    c.base_active = false;
    c.gravity_identification = identify;
    TaskSpec post;
    post.name = "posture", post.type = "joint_impedance", post.level = 1, post.group = "upper";
    post.params = {{"stiffness", 30}, {"damping_ratio", 0.7}, {"traj_duration", 1.0}};
    post.target.assign(q.data() + 3, q.data() + m.nq);
    c.tasks = {post};
    return c;
  };
  uint64_t allocations = 0;
  auto run = [&](bool identify, VectorX* fit, int* samples) {
    Plant plant(pm, PlantParams{});
    plant.setState(visit[0], VectorX::Zero(m.nq));
    WholeBodyController ctrl(m);
    std::string why;
    for (const VectorX& q : visit) {
      EXPECT_TRUE(ctrl.configure(config(q, identify), plant.time(), plant.q(), &why)) << why;
      for (int k = 0; k < 7000; ++k) {  // 1 s to get there, 6 s to settle and rest
        const uint64_t a = heapCounting() ? heapAllocations() : 0;
        const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
        if (heapCounting()) allocations += heapAllocations() - a;
        *samples = o.gravity_id_samples;
        plant.setCommand(o.tau, o.base_vel, o.base_acc);
        plant.step();
      }
    }
    *fit = ctrl.gravityEstimate();
    return (plant.q() - visit.back()).tail(m.nq - 3).cwiseAbs().maxCoeff();
  };
  VectorX fit, none;
  int samples = 0, samples_off = 0;
  const double sag_on = run(true, &fit, &samples), sag_off = run(false, &none, &samples_off);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(samples_off, 0);
  EXPECT_EQ(none.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GE(samples, 3);
  // the fit's correction at the unseen posture against the model's error there
  Data d(m), dp(pm);
  const VectorX g_true = computeGravity(pm, dp, unseen);
  crba(m, d, unseen);
  const VectorX g_nom = computeGravityAfterCrba(m, d);
  VectorX corr(m.nq);
  gravityOfParamsAfterCrba(m, d, fit, corr);
  const double before = (g_true - g_nom).tail(m.nq - 3).cwiseAbs().maxCoeff(), after = (g_true - g_nom - corr).tail(m.nq - 3).cwiseAbs().maxCoeff();
  EXPECT_GT(before, 2.0) << "the perturbed masses change the gravity [Nm]";

  EXPECT_LT(after, 0.35 * before) << "the model's error " << before << " Nm, with the fit " << after << " Nm";
  EXPECT_GT(sag_off, 0.02) << "the soft posture sags [rad] (seed 2: the torso falls forward to its end stop, 1.48 rad)";
  EXPECT_LT(sag_on, 0.3 * sag_off) << "identified, it sags " << sag_on << " rad (" << sag_off << " without)";
}

// lcm_coretypes.h decodes doubles through int64_t pointers; built with strict aliasing, GCC 12
// -O2 returned the zeros of a value-initialized message (the project builds with
// -fno-strict-aliasing)
TEST(Messages, DoublesSurviveAnEncodeDecodeRoundTrip) {
  chore_msgs::plant_tool_t t{};
  t.side = 0;
  t.attach = 1;
  t.mass = 0.4;
  t.tip[0] = 0.2;
  t.tip_radius = 0.02;
  std::vector<uint8_t> buf(t.getEncodedSize());
  ASSERT_EQ(t.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  chore_msgs::plant_tool_t m{};
  ASSERT_EQ(m.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  EXPECT_EQ(m.mass, 0.4);
  EXPECT_EQ(m.tip[0], 0.2);
  EXPECT_EQ(m.tip_radius, 0.02);
}

// The status names the closest self-collision pair: at random postures, the controller's
// self_pair is the pair SelfCollision::distances finds closest (the reference computed apart),
// wherever that distance lies within the field's reach (exact there, a bound beyond).
TEST(Controller, ReportsTheClosestSelfCollisionPair) {
  const Model& m = robot();
  std::mt19937 rng(7);
  int checked = 0;
  for (int trial = 0; trial < 200 && checked < 20; ++trial) {
    VectorX q = home(m);
    for (int j = m.n_base; j < m.nq; ++j) {
      std::uniform_real_distribution<double> u(m.lower[j], m.upper[j]);
      q[j] = u(rng);
    }
    ControllerConfig cfg = defaultHierarchy(m, {});
    WholeBodyController ctrl(m);
    std::string why;
    if (!ctrl.configure(cfg, 0, q, &why)) continue;
    const auto& o = ctrl.update(0, q, VectorX::Zero(m.nq));
    Data d(m);
    forwardKinematics(m, d, q);
    SelfCollision sca(m);
    const auto& all = sca.distances(d);
    const PairDistance* best = nullptr;
    for (const auto& pd : all)
      if (!best || pd.d < best->d) best = &pd;
    ASSERT_NE(best, nullptr);
    if (best->d > 0.3) continue;  // beyond the fields' reach the status gives a bound, no pair
    ++checked;
    EXPECT_NEAR(o.d_min_self, best->d, 1e-9) << trial;
    EXPECT_EQ(o.self_pair[0], best->a) << trial;
    EXPECT_EQ(o.self_pair[1], best->b) << trial;
  }
  EXPECT_GE(checked, 10);
}

// A base path streamed as the executive streams it (a segment of 0.1 s a configuration, the
// path's velocity at each waypoint as the end velocity) drives the torques smoothly: no joint's
// commanded torque changes faster than libfranka's 1 Nm/ms across the switches (segments at
// constant velocity, or started from the reference of the cycle before, stepped the torso by 88
// and 8.6 Nm in a cycle).
TEST(Controller, StreamedBasePathKeepsTorqueRatesBelowTheLimit) {
  const Model& m = robot();
  const VectorX q0 = home(m);
  PlantParams pp;  // no rate limit: what the controller commands
  Plant plant(m, pp);
  plant.setState(q0, VectorX::Zero(m.nq));
  WholeBodyController ctrl(m);
  auto config = [&](const Eigen::Vector3d& target, const Eigen::Vector3d& v_end, double T) {
    ControllerConfig c;
    c.base_active = true;
    c.transition_time = 0.5;
    TaskSpec b;
    b.name = "base", b.type = "joint_impedance", b.level = 1, b.group = "base";
    b.params = {{"stiffness", 1500}, {"damping_ratio", 1.0}, {"traj_duration", T}};
    b.target = {target.x(), target.y(), target.z(), v_end.x(), v_end.y(), v_end.z()};
    TaskSpec post;
    post.name = "posture", post.type = "joint_impedance", post.level = 2, post.group = "upper";
    post.params = {{"stiffness", 150}, {"damping_ratio", 0.7}};
    post.target.assign(q0.data() + 3, q0.data() + m.nq);
    c.tasks = {b, post};
    return c;
  };
  // a path from rest: 1 s at 0.3 m/s^2 and 1 rad/s^2, 1 s at constant velocity, 1 s braking
  auto pose = [](double t) {
    auto s = [](double t) { return t < 1 ? 0.5 * t * t : t < 2 ? 0.5 + (t - 1) : t < 3 ? 1.5 + (t - 2) - 0.5 * (t - 2) * (t - 2) : 2.0; };
    return Eigen::Vector3d(0.3 * s(t), 0.0, 1.0 * s(t));
  };
  std::string why;
  ASSERT_TRUE(ctrl.configure(config(pose(0), Eigen::Vector3d::Zero(), 0), 0, plant.q(), &why)) << why;
  VectorX tau_prev;
  double worst = 0;
  const double dt_seg = 0.1;
  for (int k = 0; k <= 32; ++k) {
    if (k > 0) {
      const double tk = k * dt_seg;
      const Eigen::Vector3d v = k < 30 ? Eigen::Vector3d((pose(tk + dt_seg) - pose(tk - dt_seg)) / (2 * dt_seg)) : Eigen::Vector3d::Zero();
      ASSERT_TRUE(ctrl.configure(config(pose(tk), v, dt_seg), plant.time() - plant.params().dt, plant.q(), &why)) << why;
    }
    for (int i = 0; i < 100; ++i) {
      const auto& o = ctrl.update(plant.time(), plant.q(), plant.qd());
      if (tau_prev.size()) worst = std::max(worst, (o.tau - tau_prev).tail(m.nq - 3).cwiseAbs().maxCoeff() / pp.dt);
      tau_prev = o.tau;
      plant.setCommand(o.tau, o.base_vel, o.base_acc);
      plant.step();
    }
  }
  EXPECT_LT(worst, 1000.0) << "fastest commanded torque change [Nm/s]";
  EXPECT_NEAR(plant.q()[0], 0.6, 0.05);  // and it drove the path
  EXPECT_NEAR(plant.q()[2], 2.0, 0.1);
}

// The plant clips a commanded torque change to its rate limit and counts it; without commands
// for its timeout the base stops.
TEST(Plant, ClipsTorqueRatesAndStopsTheBaseWithoutCommands) {
  const Model& m = robot();
  PlantParams pp;
  pp.torque_rate_limit = 1000, pp.command_timeout = 0.05;
  Plant plant(m, pp);
  plant.setState(home(m), VectorX::Zero(m.nq));
  const int j = m.coordId("right_arm_4");
  VectorX tau = VectorX::Zero(m.nq);
  plant.setCommand(tau, Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d::Zero());
  plant.step();
  tau[j] = 20;  // a 20 Nm step
  for (int k = 0; k < 5; ++k) {
    plant.setCommand(tau, Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d::Zero());
    EXPECT_NEAR(plant.tauApplied()[j], 1.0 * (k + 1), 1e-9) << k;
    plant.step();
  }
  EXPECT_EQ(plant.safety().tau_rate_count, 5);
  EXPECT_NEAR(plant.safety().tau_rate_max, 20000.0, 1e-6);  // the first step: 20 Nm in 1 ms
  EXPECT_EQ(plant.safety().command_timeouts, 0);
  for (int k = 0; k < 300; ++k) plant.step();
  EXPECT_EQ(plant.safety().command_timeouts, 1);
  EXPECT_LT(std::abs(plant.qd()[0]), 0.01) << "the base drove on without commands";
}
