// The executive's monitor and reaction policy without a simulation: generated status, contact
// and state streams in, typed detections out; situations in, reactions out. The test links the
// executive's units alone (no LCM, plant, controller or planner).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <set>

#include "chore/monitor.hpp"
#include "chore/policy.hpp"
#include "chore/coverage.hpp"
#include "chore/learned_world.hpp"
#include "chore/mission_plan.hpp"
#include "chore/error.hpp"

using namespace chore::exec;
using Eigen::Vector3d;

namespace {

constexpr double kDt = 0.01;  // the status's 100 Hz

MonitorParams params() {
  MonitorParams p;
  p.position_tolerance = 0.02;
  p.stall_time = 1.0;
  p.conflict_ratio = 0.1;
  p.force_saturation_time = 0.5;
  p.contact_loss_time = 0.5;
  p.contact_force_min = 2.0;
  p.force_limit = 10.0;
  p.self_collision_min = 0.005;
  p.watchdog = 0.1;
  p.drive_force_max = 30.0;
  p.drive_posture_stop = 0.5;
  return p;
}

// three base coordinates and two upper-body joints (torso_2 in [-1, 1.57], elbow in [-2, 2])
RobotInfo robot() {
  RobotInfo r;
  r.volumes = {"base", "torso", "right_forearm"};
  r.coords = {"x", "y", "theta", "torso_2", "right_elbow"};
  r.lower = {-1e9, -1e9, -1e9, -1.0, -2.0};
  r.upper = {1e9, 1e9, 1e9, 1.57, 2.0};
  r.first_joint = 3;
  return r;
}
const std::vector<double> kFree = {0, 0, 0, 0.2, 0.3};
const std::vector<double> kAtStop = {0, 0, 0, 1.565, 0.3};

// A status at time t: the tool at tcp with its reference at ref, the wrist sensor measuring
// force (tool frame = world: identity orientation) f, the task "wipe_window_right" on level 2
struct Status {
  double t = 0;
  Vector3d tcp = Vector3d::Zero(), ref = Vector3d::Zero(), f = Vector3d::Zero();
  double E_kin = 0.0, S2 = 1.0, r2 = 1.0, d_min_self = INFINITY;
  chore_msgs::controller_status_t msg() const {
    chore_msgs::controller_status_t s{};
    s.utime = static_cast<int64_t>(std::llround(t * 1e6));
    for (int i = 0; i < 3; ++i) s.tcp_pose[0][i] = tcp[i], s.tcp_ref[0][i] = ref[i], s.wrench_estimate[0][i] = f[i];
    s.tcp_pose[0][3] = 1;  // w
    s.tcp_ref[0][3] = 1;
    s.n_levels = 2;
    s.S = {0.5, S2};
    s.Sdot = {0, 0};
    s.level_V = {0, 0};
    s.level_err = {0, 0};
    s.activation = {1, 1};
    s.level_r = {1.0, r2};
    s.level_tau = {0, 0};
    s.n_tasks = 1;
    s.task_name = {"wipe_window_right"};
    s.task_level = {2};
    s.task_activation = {1};
    s.task_err = {0};
    s.task_tau = {3.0};
    s.task_rows = {6};
    s.d_min_self = d_min_self;
    s.self_pair[0] = 1, s.self_pair[1] = 2;
    s.d_min_env = INFINITY;
    s.E_kin = E_kin;
    s.V = 1.0;
    return s;
  }
};

Expectation working(bool in_contact = true, bool stroke = true) {
  Expectation e;
  e.phase = "execute";
  e.cartesian = true;
  e.in_contact = in_contact;
  e.stroke = stroke;
  e.task = "wipe_window";
  e.normal = Vector3d(-1, 0, 0);  // the window faces -x: the pane pushes the tool along -x
  return e;
}
Expectation driving(double t0 = 0) {
  Expectation e;
  e.phase = "drive";
  e.phase_t0 = t0;
  e.driving = true;
  e.drive_stop_armed = true;
  return e;
}

// a status stream from t0 to t1 (inclusive, 100 Hz); the findings with the time of the first
struct Stream {
  std::vector<Finding> all;
  double first_t = NAN;
  int count(Detection d) const {
    int n = 0;
    for (const auto& f : all) n += f.type == d;
    return n;
  }
  const Finding* find(Detection d) const {
    for (const auto& f : all)
      if (f.type == d) return &f;
    return nullptr;
  }
};
Stream stream(Monitor& m, Status s, double t0, double t1, const Expectation& e, const std::vector<double>& q = kFree) {
  Stream r;
  for (int k = 0; t0 + k * kDt <= t1 + 1e-9; ++k) {
    s.t = t0 + k * kDt;
    const size_t before = r.all.size();
    m.status(s.msg(), q, s.t, e, r.all);
    if (r.all.size() > before && std::isnan(r.first_t)) r.first_t = s.t;
  }
  return r;
}

chore_msgs::contact_sensor_t contacts(double t, const std::vector<std::pair<std::string, std::pair<Vector3d, Vector3d>>>& c) {
  chore_msgs::contact_sensor_t m{};
  m.utime = static_cast<int64_t>(std::llround(t * 1e6));
  m.n = static_cast<int32_t>(c.size());
  for (const auto& [v, pf] : c) {
    m.volume.push_back(v);
    m.point.push_back({pf.first.x(), pf.first.y(), pf.first.z()});
    m.force.push_back({pf.second.x(), pf.second.y(), pf.second.z()});
  }
  return m;
}
const Occupied kNothing = [](const Vector3d&) { return false; };
const Occupied kWallAtX2 = [](const Vector3d& p) { return p.x() >= 2.0; };  // a wall beyond x = 2 m

}  // namespace

// ---- the monitor, one case per detection

TEST(Monitor, LocalMinimumAfterTheStallTimeWithStorageNotFalling) {
  Monitor m(params(), robot());
  Status s;
  s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.0, 0.05, 1.0);  // 5 cm tangential error, at rest
  const Stream r = stream(m, s, 0.0, 1.5, working(false, false));
  ASSERT_EQ(r.count(Detection::LocalMinimum), 1);
  EXPECT_NEAR(r.first_t, 1.0, 1e-6);  // monitor.stall_time after the error came
  const Finding& f = *r.find(Detection::LocalMinimum);
  EXPECT_EQ(f.detail["level"], 2);
  EXPECT_NEAR(f.detail["error_m"].get<double>(), 0.05, 1e-12);
  EXPECT_TRUE(m.stalled());
  EXPECT_EQ(m.stallCause(), "local_minimum");
  EXPECT_EQ(std::string(name(Detection::LocalMinimum)), "local_minimum");
}

TEST(Monitor, NoLocalMinimumWhileTheStorageFallsOrTheRobotMoves) {
  {  // S of the level falls 5 % over the stall time: the task still converges
    Monitor m(params(), robot());
    std::vector<Finding> out;
    Status s;
    s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.0, 0.05, 1.0);
    for (int k = 0; k <= 150; ++k) {
      s.t = k * kDt, s.S2 = 1.0 - 0.05 * s.t;
      m.status(s.msg(), kFree, s.t, working(false, false), out);
    }
    EXPECT_TRUE(out.empty());
  }
  {  // moving (E_kin 0.1 J)
    Monitor m(params(), robot());
    Status s;
    s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.0, 0.05, 1.0), s.E_kin = 0.1;
    EXPECT_TRUE(stream(m, s, 0.0, 2.0, working(false, false)).all.empty());
  }
  {  // the error along the normal is the press, not a stall (in contact)
    Monitor m(params(), robot());
    Status s;
    s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.05, 0, 1.0), s.f = Vector3d(-5, 0, 0);
    EXPECT_EQ(stream(m, s, 0.0, 2.0, working(true, true)).count(Detection::LocalMinimum), 0);
  }
  {  // just under the stall time
    Monitor m(params(), robot());
    Status s;
    s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.0, 0.05, 1.0);
    EXPECT_TRUE(stream(m, s, 0.0, 0.99, working(false, false)).all.empty());
  }
}

TEST(Monitor, ConflictWhenTheLevelAboveStarvesTheTask) {
  Monitor m(params(), robot());
  Status s;
  s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.0, 0.05, 1.0), s.E_kin = 0.2, s.r2 = 0.02;
  const Stream r = stream(m, s, 0.0, 1.5, working(false, false));
  ASSERT_EQ(r.count(Detection::Conflict), 1);
  EXPECT_NEAR(r.first_t, 1.0, 1e-6);
  EXPECT_NEAR(r.find(Detection::Conflict)->detail["r"].get<double>(), 0.02, 1e-12);
  EXPECT_EQ(m.stallCause(), "conflict");
  // r above the ratio: none
  Monitor m2(params(), robot());
  s.r2 = 0.5;
  EXPECT_EQ(stream(m2, s, 0.0, 1.5, working(false, false)).count(Detection::Conflict), 0);
}

TEST(Monitor, ContactLostOnAStrokeAndReArmedByTheReaction) {
  Monitor m(params(), robot());
  Status s;
  s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.01, 0, 1.0), s.E_kin = 0.1;
  s.f = Vector3d(-5, 0, 0);  // 5 N against the normal (-x): pressing
  EXPECT_TRUE(stream(m, s, 0.0, 1.0, working()).all.empty());
  EXPECT_NEAR(m.lastForce(), 5.0, 1e-12);
  s.f = Vector3d(-0.5, 0, 0);  // below monitor.contact_force_min
  Stream r = stream(m, s, 1.01, 2.0, working());
  ASSERT_EQ(r.count(Detection::ContactLost), 1);
  EXPECT_NEAR(r.first_t, 1.51, 1e-6);
  EXPECT_TRUE(m.contactLost());
  // off a stroke (a descent, lifted) it is not watched
  Monitor off(params(), robot());
  EXPECT_TRUE(stream(off, s, 0.0, 2.0, working(true, false)).all.empty());
  // re-armed (the stiffness raised): lost again after another contact_loss_time
  m.rearmContactLoss();
  r = stream(m, s, 2.01, 3.0, working());
  ASSERT_EQ(r.count(Detection::ContactLost), 1);
  EXPECT_NEAR(r.first_t, 2.51, 1e-6);
}

TEST(Monitor, ForceBeyondTheLimitForItsTime) {
  Monitor m(params(), robot());
  Status s;
  s.tcp = Vector3d(1.0, 0, 1.0), s.ref = Vector3d(1.01, 0, 1.0), s.E_kin = 0.1;
  s.f = Vector3d(-10.4, 0, 0);  // within the limit + 5 %
  EXPECT_TRUE(stream(m, s, 0.0, 1.0, working()).all.empty());
  s.f = Vector3d(-12, 0, 0);
  const Stream r = stream(m, s, 1.01, 2.2, working());
  EXPECT_EQ(r.count(Detection::ForceLimitExceeded), 2);  // at 1.51 s and 2.01 s: once per saturation time
  EXPECT_NEAR(r.first_t, 1.51, 1e-6);
  EXPECT_NEAR(m.maxForce(), 12.0, 1e-12);
  EXPECT_NEAR(m.maxForceTime(), 1.01, 1e-9);
  EXPECT_EQ(m.maxForcePhase(), "execute");
}

TEST(Monitor, ACupsWallPushesTowardItsAxis) {
  Monitor m(params(), robot());
  Expectation e = working();
  e.toward_axis = true, e.axis_point = Vector3d(2.0, 0, 0.8);
  Status s;
  s.tcp = Vector3d(2.03, 0, 0.85), s.ref = s.tcp, s.E_kin = 0.1;
  s.f = Vector3d(-4, 0, 0);  // the wall at +x of the axis pushes the brush toward it
  stream(m, s, 0.0, 0.1, e);
  EXPECT_NEAR(m.lastForce(), 4.0, 1e-12);
  s.tcp = Vector3d(1.97, 0, 0.85), s.ref = s.tcp;  // on the other side the same force pulls away
  stream(m, s, 0.11, 0.2, e);
  EXPECT_NEAR(m.lastForce(), -4.0, 1e-12);
}

TEST(Monitor, SelfCollisionOnceWithTheVolumesNames) {
  Monitor m(params(), robot());
  Status s;
  s.d_min_self = 0.02;
  EXPECT_TRUE(stream(m, s, 0.0, 0.5, driving()).all.empty());
  s.d_min_self = 0.001;
  const Stream r = stream(m, s, 0.51, 1.0, driving());
  ASSERT_EQ(r.count(Detection::SelfCollision), 1);
  EXPECT_EQ(r.find(Detection::SelfCollision)->detail["volumes"], nlohmann::json({"torso", "right_forearm"}));
  EXPECT_TRUE(m.selfCollided());
  EXPECT_NEAR(m.minSelfDistance(), 0.001, 1e-15);
}

TEST(Monitor, ControllerSilentAfterTheWatchdog) {
  Monitor m(params(), robot());
  std::vector<Finding> out;
  m.clock(5.0, 0, out);  // nothing heard yet: the watchdog waits for the first status
  EXPECT_TRUE(out.empty());
  Status s;
  s.t = 1.0;
  m.status(s.msg(), kFree, 1.0, driving(), out);
  m.heard(1.05);  // a joint command
  m.clock(1.14, 0, out);
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(m.silent());
  m.clock(1.15, 0, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::ControllerSilent);
  EXPECT_NEAR(out[0].detail["since_s"].get<double>(), 1.05, 1e-12);
  EXPECT_TRUE(m.silent());
  m.clock(2.0, 0, out);
  EXPECT_EQ(out.size(), 1u);  // once
}

TEST(Monitor, PlantAndPlannerSilent) {
  Monitor m(params(), robot());
  std::vector<Finding> out;
  m.noState(3.0, 5, out);
  m.noState(4.0, 5, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::PlantSilent);
  EXPECT_TRUE(m.plantSilent());
  out.clear();
  EXPECT_TRUE(Monitor::planned("base", "", out));
  EXPECT_FALSE(Monitor::planned("base", "no answer from the planner", out));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::PlannerFailed);
  EXPECT_EQ(out[0].detail["reason"], "no answer from the planner");
}

TEST(Monitor, BodyContactsOncePerVolumeAndPhaseTheFloorNot) {
  Monitor m(params(), robot());
  std::vector<Finding> out;
  // 20 N on the torso at a mapped wall (x = 2 m), 5 N on the forearm, the wheels on the floor
  const auto c = contacts(1.0, {{"torso", {Vector3d(1.95, 0, 1.0), Vector3d(-20, 0, 0)}},
                                {"right_forearm", {Vector3d(1.0, 0.5, 1.0), Vector3d(0, -5, 0)}},
                                {"base", {Vector3d(0, 0, 0.0), Vector3d(0, 0, 400)}}});
  m.contacts(c, driving(), kWallAtX2, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::DriveContact);
  EXPECT_EQ(out[0].detail["volume"], "torso");
  EXPECT_EQ(out[0].detail["mapped"], true);
  m.contacts(c, driving(), kWallAtX2, out);
  EXPECT_EQ(out.size(), 1u);  // once a phase
  EXPECT_NEAR(m.peaks().at("torso"), 20.0, 1e-12);
  EXPECT_EQ(m.peaks().count("right_forearm"), 0u);  // below 10 N
  // a new phase, working: a work contact, and (unmapped) a candidate obstacle
  m.phaseBegin();
  Expectation w = working();
  w.phase_t0 = 5.0;
  m.contacts(contacts(5.5, {{"right_forearm", {Vector3d(1.0, 0.5, 1.0), Vector3d(0, -15, 0)}}}), w, kWallAtX2, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].type, Detection::WorkContact);
  EXPECT_EQ(out[1].detail["mapped"], false);
  EXPECT_EQ(out[2].type, Detection::ObstacleSensed);
  EXPECT_NEAR((out[2].at - Vector3d(1.0, 0.6, 1.0)).norm(), 0, 1e-12);  // 10 cm behind the point
  EXPECT_EQ(m.peaks().count("torso"), 0u);
  // the tool touching its surface while working is no contact
  m.contacts(contacts(5.6, {{"tool_right", {Vector3d(1.0, 0, 1.0), Vector3d(-15, 0, 0)}}}), w, kNothing, out);
  EXPECT_EQ(out.size(), 3u);
}

TEST(Monitor, DriveForceLimitOnUnknownObjectsOnly) {
  Monitor m(params(), robot());
  std::vector<Finding> out;
  // mapped (the wall): the footprint's fault, reported, no stop
  m.contacts(contacts(1.0, {{"torso", {Vector3d(1.95, 0, 1.0), Vector3d(-50, 0, 0)}}}), driving(), kWallAtX2, out);
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::DriveContact);
  // two unknown objects beyond the limit in one message: one stop
  out.clear();
  m.contacts(contacts(1.1, {{"right_forearm", {Vector3d(1.0, 0.5, 1.0), Vector3d(0, -40, 0)}},
                            {"base", {Vector3d(0.4, 0, 0.3), Vector3d(-45, 0, 0)}}}),
             driving(), kNothing, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].type, Detection::DriveForceLimit);
  EXPECT_EQ(out[0].detail["volume"], "right_forearm");
  EXPECT_EQ(out[0].detail["limit_N"], 30.0);
  EXPECT_EQ(out[1].type, Detection::DriveContact);
  EXPECT_EQ(out[2].type, Detection::DriveContact);
  EXPECT_EQ(m.takeDriveUnmapped().size(), 2u);  // for the base planner's map
  EXPECT_TRUE(m.takeDriveUnmapped().empty());
  // a stop already under way: none
  out.clear();
  Expectation e = driving();
  e.drive_stop_armed = false;
  m.contacts(contacts(1.2, {{"right_forearm", {Vector3d(1.0, 0.5, 1.0), Vector3d(0, -40, 0)}}}), e, kNothing, out);
  EXPECT_EQ(out.size(), 0u);  // (the forearm was reported in this phase already)
}

TEST(Monitor, PostureForcedByAnUnknownObjectAndPostureLost) {
  Monitor m(params(), robot());
  std::vector<Finding> out;
  const Expectation e = driving(0.0);
  // an unknown object presses the forearm at 1.0 s; torso_2 at its end stop from 1.0 s
  m.contacts(contacts(1.0, {{"right_forearm", {Vector3d(1.0, 0.5, 1.0), Vector3d(0, -20, 0)}}}), e, kNothing, out);
  out.clear();
  Status s;
  Stream r;
  Expectation armed = e;
  for (int k = 0; k <= 120; ++k) {  // 1.0 .. 2.2 s; the executive disarms the stop on the finding
    s.t = 1.0 + k * kDt;
    const size_t before = r.all.size();
    m.status(s.msg(), kAtStop, s.t, armed, r.all);
    if (r.all.size() > before && std::isnan(r.first_t)) r.first_t = s.t;
    armed.drive_stop_armed = r.count(Detection::DrivePostureForced) == 0;
  }
  ASSERT_EQ(r.count(Detection::DrivePostureForced), 1);
  EXPECT_EQ(r.find(Detection::DrivePostureForced)->detail["joint"], "torso_2");
  EXPECT_NEAR(r.first_t, 1.5, 1e-6);  // monitor.drive_posture_stop
  ASSERT_EQ(r.count(Detection::PostureLost), 1);
  EXPECT_NEAR(r.find(Detection::PostureLost)->detail["limit_rad"].get<double>(), 1.57, 1e-12);
  // without an unknown object pressing: the posture is lost, the drive not stopped
  Monitor m2(params(), robot());
  r = stream(m2, s, 1.0, 2.2, e, kAtStop);
  EXPECT_EQ(r.count(Detection::DrivePostureForced), 0);
  EXPECT_EQ(r.count(Detection::PostureLost), 1);
  // not driving: neither
  Monitor m3(params(), robot());
  EXPECT_TRUE(stream(m3, s, 1.0, 2.2, working(false, false), kAtStop).all.empty());
  EXPECT_EQ(jointAtStop(robot(), kAtStop), 3);
  EXPECT_EQ(jointAtStop(robot(), kFree), -1);
  EXPECT_EQ(jointAtStop(robot(), {0, 0}), -1);  // a state of the wrong size
}

TEST(Monitor, CoverageGap) {
  std::vector<Finding> out;
  EXPECT_TRUE(Monitor::coverage(0.96, 0.95, out));
  EXPECT_FALSE(Monitor::coverage(0.90, 0.95, out));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].type, Detection::CoverageGap);
}

// ---- the reaction policy, one case per reaction

TEST(Policy, EachReaction) {
  auto r = [](Detection d, Step s, Path p = Path::Running, bool floor = false, int attempts = 0, int max = 3, bool at_bound = false,
              bool off = false) {
    Situation x{d, s, p, floor, attempts, max, at_bound, off};
    return react(x);
  };
  using D = Detection;
  // safety: hold and stop in any step
  for (Step s : {Step::Drive, Step::Execute, Step::Approach})
    for (D d : {D::SelfCollision, D::ControllerSilent, D::PlantSilent}) EXPECT_EQ(r(d, s), Reaction::HoldAndStop);
  // drives: a protective stop while retries are left
  EXPECT_EQ(r(D::DriveForceLimit, Step::Drive, Path::Either, false, 0), Reaction::ProtectiveStop);
  EXPECT_EQ(r(D::DrivePostureForced, Step::Stow, Path::Either, false, 2), Reaction::ProtectiveStop);
  EXPECT_EQ(r(D::DriveForceLimit, Step::Fetch, Path::Either, false, 3), Reaction::HoldAndStop);
  // the tool stuck: the path stops; then the base is re-placed, or the floor's stroke skipped
  EXPECT_EQ(r(D::LocalMinimum, Step::Execute), Reaction::StopPath);
  EXPECT_EQ(r(D::Conflict, Step::Approach), Reaction::StopPath);
  EXPECT_EQ(r(D::LocalMinimum, Step::Execute, Path::Stopped, false, 0), Reaction::ReplaceBase);
  EXPECT_EQ(r(D::Conflict, Step::Execute, Path::Stopped, false, 3), Reaction::HoldAndStop);
  EXPECT_EQ(r(D::LocalMinimum, Step::Execute, Path::Stopped, true, 0), Reaction::SkipStroke);
  EXPECT_EQ(r(D::LocalMinimum, Step::Execute, Path::Stopped, true, 7), Reaction::SkipStroke);  // not counted
  EXPECT_EQ(r(D::ContactLost, Step::Rewipe, Path::Stopped, true, 0), Reaction::SkipStroke);
  EXPECT_EQ(r(D::LocalMinimum, Step::Approach, Path::Stopped), Reaction::ReplaceBase);
  EXPECT_EQ(r(D::LocalMinimum, Step::Retreat, Path::Stopped), Reaction::LeaveUnfinished);
  // contact lost: press harder up to the bound; at the bound stop (held off) or keep (at the surface)
  EXPECT_EQ(r(D::ContactLost, Step::Execute), Reaction::RaiseStiffness);
  EXPECT_EQ(r(D::ContactLost, Step::Rewipe, Path::Running, false, 0, 3, true, true), Reaction::StopPath);
  EXPECT_EQ(r(D::ContactLost, Step::Execute, Path::Running, false, 0, 3, true, false), Reaction::KeepStiffness);
  EXPECT_EQ(r(D::ContactLost, Step::Execute, Path::Stopped), Reaction::ReplaceBase);
  // the planner: retry a drive's plan, the next placement for a re-placement, else stop
  EXPECT_EQ(r(D::PlannerFailed, Step::Drive, Path::Either, false, 1), Reaction::RetryPlan);
  EXPECT_EQ(r(D::PlannerFailed, Step::Drive, Path::Either, false, 3), Reaction::HoldAndStop);
  EXPECT_EQ(r(D::PlannerFailed, Step::Replace, Path::Either, false, 0), Reaction::NextPlacement);
  EXPECT_EQ(r(D::PlannerFailed, Step::Execute, Path::Either), Reaction::HoldAndStop);
  // coverage: wipe again while passes are left
  EXPECT_EQ(r(D::CoverageGap, Step::Rewipe, Path::Either, false, 2), Reaction::WipeAgain);
  EXPECT_EQ(r(D::CoverageGap, Step::Rewipe, Path::Either, false, 3), Reaction::HoldAndStop);
  // learned, reported
  EXPECT_EQ(r(D::ObstacleSensed, Step::Execute), Reaction::LearnObstacle);
  for (D d : {D::DriveContact, D::WorkContact, D::ForceLimitExceeded, D::PostureLost}) EXPECT_EQ(r(d, Step::Execute), Reaction::Report);
}

TEST(Policy, EveryDetectionHasARuleAndEveryRuleIsReachable) {
  std::set<int> covered;
  for (const Rule& rule : rules()) covered.insert(static_cast<int>(rule.detection));
  for (int d = static_cast<int>(Detection::LocalMinimum); d <= static_cast<int>(Detection::PlannerFailed); ++d)
    EXPECT_TRUE(covered.count(d)) << name(static_cast<Detection>(d)) << " has no rule";
  // a rule shadowed by an earlier one (same detection, steps, condition, path) would never match
  const auto& t = rules();
  for (size_t i = 0; i < t.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      EXPECT_FALSE(t[j].detection == t[i].detection && t[j].condition == t[i].condition && t[j].path == t[i].path && t[j].steps == t[i].steps)
          << "rule " << i << " (" << name(t[i].detection) << ") is shadowed by rule " << j;
}

// ---- coverage and the learned world

TEST(Coverage, APlannedStrokeWipedHalfIsHalfCovered) {
  Coverage c;
  c.c = Vector3d(0, 0, 1), c.u = Vector3d::UnitY(), c.v = Vector3d::UnitZ(), c.n = Vector3d(-1, 0, 0);
  c.radius = 0.05;
  c.plannedSegment(Vector3d(0, 0, 1), Vector3d(0, 1.0, 1));  // a 1 m stroke, 10 cm footprint
  EXPECT_EQ(c.fraction(), 0.0);
  for (int k = 0; k <= 250; ++k) c.stamp(c.done, Vector3d(0, 0.002 * k, 1));  // wiped along its first half
  EXPECT_NEAR(c.fraction(), 0.5, 0.06);
  for (int k = 250; k <= 500; ++k) c.stamp(c.done, Vector3d(0, 0.002 * k, 1));
  EXPECT_NEAR(c.fraction(), 1.0, 1e-12);
  // wiping next to the path adds nothing
  Coverage off = c;
  off.done.clear(), off.hit = 0, off.counted_planned = 0, off.last_done = std::numeric_limits<long>::min();
  for (int k = 0; k <= 500; ++k) off.stamp(off.done, Vector3d(0, 0.002 * k, 1.5));
  EXPECT_EQ(off.fraction(), 0.0);
}

TEST(Coverage, ACupsWallUnrolled) {
  Coverage c;
  c.c = Vector3d(2, 0, 0.8), c.n = Vector3d::UnitZ(), c.u = Vector3d::UnitX(), c.v = Vector3d::UnitY();
  c.radius = 0.01, c.cyl_radius = 0.04;
  // a ring round the inner wall at one height, planned; wiped over half the turn
  const int n = 200;
  for (int k = 0; k < n; ++k) {
    const double a0 = -M_PI + 2 * M_PI * k / n, a1 = -M_PI + 2 * M_PI * (k + 1) / n;
    c.plannedSegment(c.c + Vector3d(0.04 * std::cos(a0), 0.04 * std::sin(a0), 0.02), c.c + Vector3d(0.04 * std::cos(a1), 0.04 * std::sin(a1), 0.02));
  }
  for (int k = 0; k <= n / 2; ++k) {
    const double a = 2 * M_PI * k / n * 0.5 * 2 - M_PI;  // -pi .. 0
    c.stamp(c.done, c.c + Vector3d(0.04 * std::cos(a), 0.04 * std::sin(a), 0.02));
  }
  EXPECT_NEAR(c.fraction(), 0.5, 0.08);
}

TEST(LearnedWorld, SensedBoxesOncePerPatchLearnedAtAStallMetOnDrives) {
  LearnedWorld w;
  EXPECT_TRUE(w.sense(Vector3d(1, 1, 1)));
  EXPECT_FALSE(w.sense(Vector3d(1.05, 1, 1)));  // the same patch
  EXPECT_TRUE(w.sense(Vector3d(1.3, 1, 1)));
  ASSERT_EQ(w.sensed().size(), 2u);
  EXPECT_EQ(w.sensed()[0].size, Vector3d::Constant(0.2));
  // the stall: the sensed boxes and the recent contacts off the map join the learned ones
  std::deque<std::pair<double, Vector3d>> recent = {{0.0, Vector3d(1.0, 1.02, 1)}, {0.0, Vector3d(3, 0, 1)}, {0.0, Vector3d(5, 0, 1)}};
  const auto mapped = [](const Vector3d& p) { return p.x() > 4; };  // the wall at x > 4 is on the map
  EXPECT_EQ(w.learn(recent, mapped), 3);  // two sensed, (3, 0, 1); (1, 1.02) is a sensed patch, (5, 0) mapped
  EXPECT_TRUE(w.sensed().empty());
  EXPECT_EQ(w.learned().size(), 3u);
  EXPECT_EQ(w.learned()[2].name, "learned_2");
  EXPECT_EQ(w.learn(recent, mapped), 0);  // nothing new
  // a drive met two objects, one of them learned already
  EXPECT_EQ(w.rememberDrive({Vector3d(3.05, 0, 1), Vector3d(7, 7, 0.5)}), 1);
  EXPECT_EQ(w.met().size(), 1u);
  // at most 30 sensed
  LearnedWorld many;
  int kept = 0;
  for (int k = 0; k < 40; ++k) kept += many.sense(Vector3d(k * 0.5, 0, 1));
  EXPECT_EQ(kept, 30);
}

// ---- the mission plan

TEST(MissionPlan, TheTemplateAsCheckedSteps) {
  const MissionPlan p = planMission({"fetch_tool", "drive", "place_base", "approach", "execute", "retreat", "stow_tool"}, "wipe_window");
  ASSERT_EQ(p.steps.size(), 7u);
  EXPECT_EQ(p.steps.front(), StepKind::FetchTool);
  EXPECT_EQ(std::string(name(p.steps[4])), "execute");
  EXPECT_TRUE(p.uses_tool);
  // a chore without a tool of its own
  EXPECT_FALSE(planMission({"drive", "approach", "execute"}, "x").uses_tool);
  auto refused = [](const std::vector<std::string>& steps) {
    try {
      planMission(steps, "wipe_window");
    } catch (const chore::UsageError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused({"drive", "execute"}).find("execute before approach"), std::string::npos) << refused({"drive", "execute"});
  EXPECT_NE(refused({"approach", "drive"}).find("approach before drive"), std::string::npos);
  EXPECT_NE(refused({"drive", "stow_tool"}).find("stow_tool before fetch_tool"), std::string::npos);
  EXPECT_NE(refused({"drive", "fetch_tool"}).find("fetch_tool after drive"), std::string::npos);
  EXPECT_NE(refused({"drive", "drive"}).find("drive twice"), std::string::npos);
  EXPECT_NE(refused({"drive", "dirve"}).find("unknown step 'dirve'"), std::string::npos);
  EXPECT_NE(refused({}).find("empty"), std::string::npos);
}
