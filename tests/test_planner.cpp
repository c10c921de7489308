// Base planning in the built-in home: paths between seeded random free poses succeed and are
// collision-free when re-checked at 1 cm with the robot's physical footprint.
#include <gtest/gtest.h>

#include "test_util.hpp"
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include <Eigen/Geometry>
#include <octomap/OcTree.h>

#include "chore/planner.hpp"
#include "chore/tool_paths.hpp"

using namespace chore::planner;
using nlohmann::json;

namespace {

const Map& home() {
  static Map m = Map::fromScene(loadSceneDescription(defaultScenePath()));
  return m;
}

// n seeded random poses of the built-in home that are free for the checker
std::vector<Eigen::Vector3d> freePoses(const CollisionChecker& c, size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.2, 7.8), ut(-M_PI, M_PI);
  std::vector<Eigen::Vector3d> poses;
  while (poses.size() < n) {
    const Eigen::Vector3d p(ux(rng), ux(rng), ut(rng));
    if (c.free(p)) poses.push_back(p);
  }
  return poses;
}

}  // namespace

TEST(Planner, MapOfTheHome) {
  const Map& m = home();
  EXPECT_DOUBLE_EQ(m.resolution(), 0.05);
  EXPECT_GT(m.occupiedLeaves(), 1000u);
  // walls are there, the middle of the living room is free
  EXPECT_TRUE(m.columnOccupied(0.05, 4.0, 0.0, 2.0));
  EXPECT_FALSE(m.columnOccupied(4.0, 3.0, 0.0, 2.5));
  const CollisionChecker c(m, Footprint::justinDriving(0.03));
  EXPECT_TRUE(c.free({3.5, 3.0, 0.0}));
  EXPECT_FALSE(c.free({0.2, 4.0, 0.0}));   // in the west wall
  EXPECT_FALSE(c.free({2.0, 6.0, 0.0}));   // on the kitchen table
  EXPECT_FALSE(c.free({9.0, 3.0, 0.0}));   // outside
  EXPECT_TRUE(c.free({2.65, 4.5, M_PI / 2}));   // through the doorway, aligned
  EXPECT_FALSE(c.free({2.65, 4.5, M_PI / 4}));  // diagonal: the arms do not fit the 1.8 m door
}

// The driving footprint holds the arms in the carrying posture (the doorway fits them only
// aligned) and, with a chore named, its tool as carried: the broom stands head down 0.22 m
// ahead of the platform, low enough to pass under the arms' boxes.
TEST(Planner, DrivingFootprintHoldsTheArmsAndTheCarriedTool) {
  const Map& m = home();
  const CollisionChecker bare(m, Footprint::justinDriving(0.03));
  Footprint with_broom = Footprint::justinDriving(0.03);
  with_broom.carrying({0, 0, -1}, 1.1, 0.4, 0.03);
  EXPECT_EQ(with_broom.boxes.size(), bare.footprint().boxes.size() + 2);
  const CollisionChecker broom(m, with_broom);
  // facing south 5 cm before the armchair's north face (y = 1.4, 0.8 m high): the platform and
  // the arms are clear, the broom's head at (2.3, 1.23, 0.15) is inside the armchair
  const Eigen::Vector3d before_armchair(2.65, 1.88, -M_PI / 2);
  EXPECT_TRUE(bare.free(before_armchair));
  EXPECT_FALSE(broom.free(before_armchair));
  EXPECT_TRUE(broom.free({2.65, 2.3, -M_PI / 2}));  // 0.4 m further back
  // the hands and 0.2 m of tool reach 0.9 m ahead: 0.85 m before the kitchen window's wall
  // they are in it, 1.05 m before it not
  EXPECT_FALSE(bare.free({2.0, 7.05, M_PI / 2}));
  EXPECT_TRUE(bare.free({2.0, 6.85, M_PI / 2}));
  // a broom held forward (its direction is the tool's, in the base frame) reaches 1.1 m further
  Footprint forward = Footprint::justinDriving(0.03);
  forward.carrying({1, 0, 0}, 1.1, 0.4, 0.03);
  EXPECT_FALSE(CollisionChecker(m, forward).free({2.0, 6.85, M_PI / 2}));
}

// A broom is carried head down: the hand turns where the home posture holds it, by the right arm
// alone (carryPosture: torso, left arm and neck stay at home; an IK free to move the torso
// twisted it 0.15 rad and took the left elbow 10 cm out, into a shelf beside a tool stand), and
// that swings the right elbow ahead and out beyond the footprint's arm boxes. The turned arm's
// volumes join the carrying footprint (chore plan base --carrying).
TEST(Planner, CarryingFootprintHoldsTheTurnedArm) {
  const chore::Model model = chore::loadUrdf(chore::defaultUrdfPath());
  ArmIk ik(model, Eigen::Vector3d::Zero());
  ik.setLeftArmHome(true);
  const chore::VectorX q0 = ik.home();
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  chore::VectorX q;
  EXPECT_FALSE(carryHandPose(model, q0, {0.2, 0, 0}, {1, 0, 0}, &R, &p));  // the wiper: held as at home
  EXPECT_FALSE(carryPosture(model, q0, {0.2, 0, 0}, {1, 0, 0}, &q));
  EXPECT_EQ(q, q0);
  ASSERT_TRUE(carryHandPose(model, q0, {1.1, 0, 0}, {0, 0, -1}, &R, &p));   // the broom, head down
  EXPECT_NEAR((R * Eigen::Vector3d::UnitX()).z(), -1.0, 1e-9);             // the handle points down
  ASSERT_TRUE(carryPosture(model, q0, {1.1, 0, 0}, {0, 0, -1}, &q));
  int moved = 0;
  for (int k = 0; k < model.nq; ++k) {
    const bool right_arm = model.coord_name[k].rfind("right_arm_", 0) == 0;
    if (!right_arm) {
      EXPECT_EQ(q[k], q0[k]) << model.coord_name[k];
    }
    moved += right_arm && std::abs(q[k] - q0[k]) > 0.05;
  }
  EXPECT_GE(moved, 2);
  chore::Data d(model);
  chore::forwardKinematics(model, d, q);
  Eigen::Matrix3d Rq;
  Eigen::Vector3d pq;
  chore::framePose(model, d, model.frameId("right_tcp"), Rq, pq);
  EXPECT_LT((pq - p).norm(), 2e-3);                          // the hand where it was
  EXPECT_LT((Rq * Eigen::Vector3d::UnitX()).z(), -0.99);     // the handle down
  Footprint held = Footprint::justinDriving(0.03);
  held.carrying({0, 0, -1}, 1.1, 0.4, 0.03);
  Footprint turned = held;
  addVolumeBoxes(turned, model, q, "right", 0.03);
  ASSERT_GT(turned.boxes.size(), held.boxes.size());
  double ahead = 0;
  for (size_t k = held.boxes.size(); k < turned.boxes.size(); ++k) ahead = std::max(ahead, turned.boxes[k].center.x() + 0.5 * turned.boxes[k].size.x());
  EXPECT_GT(ahead, 0.7) << ahead;  // the turned elbow's box: 0.74 m ahead of the base
}

// The placement's static feasibility: the home posture's gravity torques are well within the
// joints' limits; the torso bent forward (torso_2 at 1.2 rad, torso_3 at 0) with the arms
// out puts more on torso_2 than its 230 Nm allow.
TEST(Planner, GravityShareOfAPosture) {
  const chore::Model model = chore::loadUrdf(chore::defaultUrdfPath());
  chore::Data d(model);
  ArmIk ik(model, Eigen::Vector3d::Zero());
  ik.setLeftArmHome(true);
  chore::VectorX q = ik.home();
  const double home_share = gravityShare(model, d, q);
  EXPECT_GT(home_share, 0.05);
  EXPECT_LT(home_share, 0.5);
  q[model.coordId("torso_2")] = 1.2;
  q[model.coordId("torso_3")] = 0.0;
  for (const char* j : {"right_arm_2", "left_arm_2"}) q[model.coordId(j)] = 0.0;  // the arms straight
  const double bent = gravityShare(model, d, q);
  EXPECT_GT(bent, kMaxGravityShare);
  const chore::VectorX& g = chore::computeGravity(model, d, q);
  EXPECT_NEAR(bent, std::abs(g[model.coordId("torso_2")]) / model.effort[model.coordId("torso_2")], 1e-12);
  std::printf("gravity share: home %.2f, bent forward %.2f (torso_2 %.0f Nm of %.0f)\n", home_share, bent,
              g[model.coordId("torso_2")], model.effort[model.coordId("torso_2")]);
}

// FCL agrees with a brute-force voxel test on the boxes it is asked about.
TEST(Planner, CheckerAgreesWithVoxelBruteForce) {
  const Map& m = home();
  const Footprint fp = Footprint::justinDriving(0.0);
  const CollisionChecker c(m, fp);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(0.3, 7.7), ut(-M_PI, M_PI);
  int disagree = 0, n = 0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d pose(ux(rng), ux(rng), ut(rng));
    // brute force: any occupied voxel centre strictly inside a footprint box (shrunk by half a
    // voxel, so boundary voxels do not count) means collision; any voxel touching a grown box
    // is needed for "free" to be wrong
    auto hits = [&](double grow) {
      const double r = m.resolution();
      for (const auto& b : fp.boxes) {
        const double cs = std::cos(pose.z()), sn = std::sin(pose.z());
        const Eigen::Vector2d cw(pose.x() + cs * b.center.x() - sn * b.center.y(), pose.y() + sn * b.center.x() + cs * b.center.y());
        const double R = 0.5 * b.size.head<2>().norm() + r;
        for (double x = cw.x() - R; x <= cw.x() + R; x += r / 2)
          for (double y = cw.y() - R; y <= cw.y() + R; y += r / 2) {
            const double lx = cs * (x - cw.x()) + sn * (y - cw.y()), ly = -sn * (x - cw.x()) + cs * (y - cw.y());
            if (std::abs(lx) > b.size.x() / 2 + grow || std::abs(ly) > b.size.y() / 2 + grow) continue;
            for (double z = b.center.z() - b.size.z() / 2 - grow; z <= b.center.z() + b.size.z() / 2 + grow; z += r / 2) {
              const auto* node = m.octree().search(x, y, z);
              if (node && m.octree().isNodeOccupied(node)) return true;
            }
          }
      }
      return false;
    };
    const bool fcl_free = c.free(pose);
    const bool surely_hit = hits(-m.resolution()), maybe_hit = hits(m.resolution());
    ++n;
    if (fcl_free && surely_hit) ++disagree;
    if (!fcl_free && !maybe_hit) ++disagree;
  }
  EXPECT_EQ(disagree, 0) << "of " << n;
}

TEST(Planner, BasePathsBetweenRandomFreePosesAreCollisionFree) {
  const Map& m = home();
  const CollisionChecker planning(m, Footprint::justinDriving(0.03));
  const Footprint physical = Footprint::justinDriving(0.0);
  const CollisionChecker recheck(m, physical);
  const std::vector<Eigen::Vector3d> poses = freePoses(planning, 20, 2026);
  int ok = 0, total = 0, collisions = 0;
  for (size_t i = 0; i < poses.size(); ++i)
    for (size_t j = i + 1; j < poses.size(); j += 3) {
      BasePlanRequest req;
      req.start = poses[i];
      req.goal = poses[j];
      const BasePlan plan = planBase(planning, req, 7);
      ++total;
      if (!plan.success) continue;
      ++ok;
      EXPECT_LT((plan.path.front() - poses[i]).norm(), 1e-9);
      EXPECT_LT((plan.path.back() - poses[j]).norm(), 1e-6);
      for (const auto& q : densify(plan.path, 0.01, footprintRadius(physical)))
        if (!recheck.free(q)) ++collisions;
      // the trajectory stays within the base limits and ends at the goal at rest
      ASSERT_FALSE(plan.trajectory.empty());
      for (const auto& tp : plan.trajectory) {
        EXPECT_LE(tp.vel.head<2>().norm(), req.v_max * 1.0001 + 1e-9);
        EXPECT_LE(std::abs(tp.vel.z()), req.w_max * 1.0001 + 1e-9);
      }
      EXPECT_LT((plan.trajectory.back().pose.head<2>() - poses[j].head<2>()).norm(), 1e-6);
      EXPECT_LT(plan.trajectory.back().vel.norm(), 1e-9);
    }
  EXPECT_GE(ok, 0.99 * total) << ok << " of " << total;
  EXPECT_EQ(collisions, 0);
}

// With the short-way search (short_way_iterations > 0) a base path turns the short way: its net
// turn from the start's heading to the goal's is the one of at most pi. In SE(2) alone a path
// turns whichever way its samples led (from the living room into the kitchen, 90 deg from
// heading 0, it turned 270 deg clockwise).
namespace {
double netTurn(const BasePlan& p) {
  double net = 0;
  for (size_t k = 1; k < p.path.size(); ++k) net += std::remainder(p.path[k].z() - p.path[k - 1].z(), 2 * M_PI);
  return net;
}
}  // namespace

TEST(Planner, BasePathsTurnTheShortWay) {
  const Map& m = home();
  const CollisionChecker c(m, Footprint::justinDriving(0.03));
  for (unsigned seed : {1u, 2u, 3u}) {
    restartRandomSequence(seed);
    BasePlanRequest req;
    req.start = {3.5, 3.0, 0.0};
    req.goal = {2.0, 6.8, M_PI / 2};
    req.short_way_iterations = 20000;
    const BasePlan p = planBase(c, req, seed);
    ASSERT_TRUE(p.success) << p.reason;
    EXPECT_NEAR(netTurn(p), M_PI / 2, 1e-6) << "seed " << seed << ", " << p.rotation << " rad turned";
    for (const auto& q : p.path) EXPECT_TRUE(q.z() >= -M_PI && q.z() < M_PI) << q.z();  // as SE(2)'s
  }
  // between random free poses: none turns the long way; in SE(2) alone some do (the check can fail)
  const std::vector<Eigen::Vector3d> poses = freePoses(c, 21, 11);
  int long_way = 0, long_way_se2 = 0, ok = 0;
  for (long budget : {20000L, 0L}) {
    restartRandomSequence(5);
    for (size_t i = 0; i + 1 < poses.size(); ++i) {
      BasePlanRequest req;
      req.start = poses[i];
      req.goal = poses[i + 1];
      req.short_way_iterations = budget;
      const BasePlan p = planBase(c, req, 5);
      if (!p.success) continue;
      const double turn = std::remainder(req.goal.z() - req.start.z(), 2 * M_PI);
      const bool lw = std::abs(netTurn(p) - turn) > M_PI;
      (budget > 0 ? long_way : long_way_se2) += lw;
      ok += budget > 0;
      EXPECT_FALSE(budget > 0 && lw) << "from " << req.start.transpose() << " to " << req.goal.transpose() << ": " << netTurn(p) << " rad";
    }
  }
  EXPECT_GE(ok, 19);
  EXPECT_EQ(long_way, 0);
  EXPECT_GT(long_way_se2, 0);
}

TEST(Planner, CliIsDeterministicAndRejectsBadInput) {
  const std::string dir = CHORE_TEST_TMP;
  const std::string bin = CHORE_BIN;
  const CmdResult a = sh(bin + " plan base --goal 2.0,6.85,1.57 --seed 11 --json -");
  const CmdResult b = sh(bin + " plan base --goal 2.0,6.85,1.57 --seed 11 --json -");
  ASSERT_EQ(a.code, 0) << a.err;
  json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_TRUE(ja["success"].get<bool>());
  EXPECT_GT(ja["path"].size(), 1u);
  for (const char* k : {"success", "path", "length", "time_ms", "trajectory"}) EXPECT_TRUE(ja.contains(k)) << k;
  ja.erase("time_ms");  // wall clock: the only field that may differ
  jb.erase("time_ms");
  EXPECT_EQ(ja.dump(), jb.dump());
  // maps: build, show, reload
  ASSERT_EQ(sh(bin + " scene build --out " + dir + "/home.bt").code, 0);
  ASSERT_EQ(sh(bin + " scene show --map " + dir + "/home.bt --png " + dir + "/home.png --svg " + dir + "/home.svg").code, 0);
  std::ifstream png(dir + "/home.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  // the drawings: a scale bar, the axes in metres, the objects labelled; a base path with its
  // start and goal marked and headings as arrows
  auto slurp = [](const std::string& f) {
    std::ifstream in(f);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string shown = slurp(dir + "/home.svg");
  EXPECT_NE(shown.find("class=\"scalebar\""), std::string::npos);
  EXPECT_NE(shown.find("m (east)"), std::string::npos);
  EXPECT_NE(shown.find(">kitchen_window</text>"), std::string::npos);
  ASSERT_EQ(sh(bin + " plan base --to kitchen_window --svg " + dir + "/path.svg --png " + dir + "/path.png").code, 0);
  const std::string drawn = slurp(dir + "/path.svg");
  for (const char* mark : {"class=\"start\"", "class=\"goal\"", "class=\"path\"", "class=\"scalebar\"", ">start</text>", ">goal</text>"})
    EXPECT_NE(drawn.find(mark), std::string::npos) << mark;
  size_t arrows = 0;
  for (size_t at = drawn.find("class=\"heading\""); at != std::string::npos; at = drawn.find("class=\"heading\"", at + 1)) ++arrows;
  EXPECT_GE(arrows, 2u) << "a heading at the start and at the goal";
  EXPECT_EQ(sh("test -s " + dir + "/path.png").code, 0);
  EXPECT_EQ(sh(bin + " plan base --goal 6.5,6.5,0 --map " + dir + "/home.bt").code, 0);
  std::ofstream(dir + "/empty.bt").close();
  std::ofstream(dir + "/corrupt.bt") << "# Octomap OcTree binary file\nid OcTree\nsize 99\nres 0.05\ndata\ngarbage";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"plan base --goal 6.5,6.5,0 --map " + dir + "/missing.bt", "does not exist"},
      {"plan base --goal 6.5,6.5,0 --map " + dir + "/empty.bt", "empty"},
      {"plan base --goal 6.5,6.5,0 --map " + dir + "/corrupt.bt", "not a readable OctoMap"},
      {"plan base --goal 0.05,4.0,0", "goal is in collision"},
      {"plan base --from 2.0,6.0,0 --goal 6.5,6.5,0", "start is in collision"},
      {"plan base --goal 12,3,0", "outside the map"},
      {"plan base --goal 1,2", "expects x,y,theta"},
      {"plan base --goal 6.5,6.5,0 --planner astar", "unknown planner"},
      {"plan base --to nosuch_window --kb " + dir + "/planner_bad_kb.sqlite", "has no object 'nosuch_window'"},
      {"plan base --goal 3.5,3.0,0.1 --carrying nosuch --kb " + dir + "/planner_bad_kb.sqlite", "unknown chore"},
      {"scene build --home " + dir + "/missing.json", "does not exist"},
  };
  for (const auto& [args, expect] : bad) {
    const CmdResult r = sh(bin + " " + args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << args << " said: " << r.err;
  }
  // no path within the time limit: exit 1 with the reason, never a hang
  const CmdResult slow = sh(bin + " plan base --goal 2.0,6.85,1.57 --time-limit 0.001");
  EXPECT_EQ(slow.code, 1);
  EXPECT_NE(slow.out.find("time limit"), std::string::npos) << slow.out << slow.err;
  // a goal or start heading of exactly +pi (a base facing west) plans like -pi (OMPL's SO(2) is
  // [-pi, pi): such a goal was never met, "no path within the time limit")
  for (const char* args : {"--goal 6.5,6.5,3.141592653589793", "--from 6.5,6.5,3.141592653589793 --goal 3.5,3.0,0"}) {
    const CmdResult west = sh(bin + " plan base " + args + " --json -");
    EXPECT_EQ(west.code, 0) << args << ": " << west.err;
  }
}

// `plan base --to TARGET` finds a stand-off pose the driving footprint (arms and tool included)
// fits for every target of the home: 0.9 m before the first two left the hands in the wall, the
// horizontal ones were approached from +x into the table and the tool corner's wall.
TEST(Planner, EveryTargetOfTheHomeCanBeDrivenTo) {
  const std::string bin = CHORE_BIN, kb = std::string(CHORE_TEST_TMP) + "/planner_to_kb.sqlite";
  std::remove(kb.c_str());
  for (const char* t : {"kitchen_window", "living_window", "kitchen_table", "mug", "tool_corner", "living_floor"}) {
    const CmdResult r = sh(bin + " plan base --to " + t + " --kb " + kb + " --json -");
    ASSERT_EQ(r.code, 0) << t << ": " << r.err;
    const json j = json::parse(r.out);
    EXPECT_TRUE(j["success"].get<bool>()) << t;
    ASSERT_FALSE(j["path"].empty()) << t;
    const json& goal = j["path"].back();
    const CollisionChecker c(home(), Footprint::justinDriving(0.03));
    EXPECT_TRUE(c.free({goal[0].get<double>(), goal[1].get<double>(), goal[2].get<double>()})) << t;
  }
}

TEST(Planner, ToolPathsCoverTheirSurfacesAndAreReachable) {
  const std::string bin = CHORE_BIN, kb = std::string(CHORE_TEST_TMP) + "/planner_kb.sqlite";
  std::remove(kb.c_str());
  struct Case {
    std::string chore, target;
    double min_coverage;
  };
  // the sweep: 93.3 % with the second round of passes (lanes shifted by a quarter and three
  // quarters of the spacing) and the head's ends checked on every lifted move (94.3 % with the
  // first round's moves checking the centre only below 30 cm where nothing else was free)
  for (const Case& c : std::vector<Case>{{"wipe_window", "living_window", 0.95}, {"wipe_window", "kitchen_window", 0.95},
                                          {"sweep_floor", "living_floor", 0.92}, {"clean_mug", "mug", 0.90}}) {
    const CmdResult r = sh(bin + " plan tool --kb " + kb + " --chore " + c.chore + " --target " + c.target + " --json -");
    ASSERT_EQ(r.code, 0) << c.chore << ": " << r.err;
    json j = json::parse(r.out);
    EXPECT_TRUE(j["success"].get<bool>()) << c.chore;
    EXPECT_GE(j["coverage"].get<double>(), c.min_coverage) << c.chore << " on " << c.target;
    EXPECT_DOUBLE_EQ(j["reachable_fraction"].get<double>(), 1.0) << c.chore;
    EXPECT_GT(j["length"].get<double>(), 0.1);
    EXPECT_TRUE(j.contains("overlap"));
    // the reference lies behind the surface by the knowledge base's offset
    const auto& p0 = j["path"][1];
    const double off = (Eigen::Vector3d(p0["reference"][0], p0["reference"][1], p0["reference"][2]) -
                        Eigen::Vector3d(p0["contact"][0], p0["contact"][1], p0["contact"][2])).norm();
    EXPECT_GT(off, 0.0);
    // the left arm is checked at home, where the executive holds it: both windows' placements
    // have it clear (the living window's is the 7th candidate by reach, turned 0.4 rad; while
    // the placement verified the best 5 only, it had none, and the mission's left elbow met the
    // east wall with 86 N)
    if (c.chore == "wipe_window") {
      ASSERT_TRUE(j["placement"].contains("left_arm_clear")) << c.target;
      EXPECT_TRUE(j["placement"]["left_arm_clear"].get<bool>()) << c.target << ": " << j["placement"].dump();
      EXPECT_EQ(j["placement"]["reason"].get<std::string>().find("the left arm not clear"), std::string::npos);
    }
    // a fixed base placement is one the base can drive to (the base planner's driving footprint)
    if (j["placement"].contains("base")) {
      const auto& b = j["placement"]["base"];
      const std::string goal = std::to_string(b[0].get<double>()) + "," + std::to_string(b[1].get<double>()) + "," +
                               std::to_string(b[2].get<double>());
      const CmdResult drive = sh(bin + " plan base --kb " + kb + " --goal " + goal + " --json -");
      EXPECT_EQ(drive.code, 0) << c.chore << " on " << c.target << ": placement " << goal << ": " << drive.out << drive.err;
    }
    // a lifted move between strokes, followed straight from pose to pose as the controller does,
    // keeps the head clear of walls and furniture (checked every 1 cm: the samples of a move
    // can lie 25 cm apart where the base turns, and one such move went through a 10 cm wall);
    // above 30 cm (over and beside the furniture's tops) both ends of the 40 cm head as well:
    // one came down from 55 cm with its end on the coffee table's edge
    if (c.chore == "sweep_floor") {
      const auto& path = j["path"];
      int lifted_moves = 0, high_points = 0, low_points = 0, low_ends_in = 0;
      auto free = [](const Eigen::Vector3d& x) {
        return !home().columnOccupied(x.x(), x.y(), std::max(0.0, x.z() - 0.05), x.z() + 0.05);
      };
      for (size_t k = 1; k < path.size(); ++k) {
        if (path[k]["in_contact"].get<bool>() && path[k - 1]["in_contact"].get<bool>()) continue;
        ++lifted_moves;
        const Eigen::Vector3d a(path[k - 1]["contact"][0], path[k - 1]["contact"][1], path[k - 1]["contact"][2]);
        const Eigen::Vector3d b(path[k]["contact"][0], path[k]["contact"][1], path[k]["contact"][2]);
        const auto& qj = path[k]["quat"];
        const Eigen::Quaterniond q(qj[0].get<double>(), qj[1].get<double>(), qj[2].get<double>(), qj[3].get<double>());
        const Eigen::Vector3d half = 0.2 * (q * Eigen::Vector3d::UnitY());  // the head's half width (knowledge base: 0.40 m)
        const int n = static_cast<int>(std::ceil((b - a).norm() / 0.01));
        for (int i = 1; i < n; ++i) {
          const Eigen::Vector3d x = a + (b - a) * (double(i) / n);
          ASSERT_TRUE(free(x)) << "lifted move " << k - 1 << " -> " << k << " passes through the map at " << x.transpose();
          if (x.z() <= 0.3) {
            ++low_points;
            low_ends_in += !free(x + half) + !free(x - half);
            continue;
          }
          ++high_points;
          ASSERT_TRUE(free(x + half) && free(x - half))
              << "lifted move " << k - 1 << " -> " << k << ": an end of the head meets the map at " << x.transpose();
        }
      }
      EXPECT_GT(lifted_moves, 100);
      EXPECT_GT(high_points, 100);  // it went over the furniture
      // below 30 cm too: where a lane is cut by furniture the move between its runs took the
      // head's end along it (the coffee table's side: 12.65 N at its corner); the 1 cm points
      // with an end in the map were 3.2 % of the low ones (263 of 8238), then 0.9 % (77 of 8657)
      // while the first round's moves fell back to the centre alone, now none (of 9385)
      ASSERT_GT(low_points, 1000);
      EXPECT_EQ(low_ends_in, 0) << low_ends_in << " of " << low_points;
      std::printf("sweep plan: %d of %d low lifted points (1 cm) with an end of the head in the map\n", low_ends_in, low_points);
      // the timing: a stroke's start lowers the reference through the floor at most 0.075 m/s,
      // and the base's velocity from segment to segment (the controller follows each at
      // constant velocity) changes by at most 0.3 m/s on the floor (the base's sideways steps
      // at full speed changed it by 0.6 m/s: 11.3-11.5 N against the 10 N limit)
      auto vec = [](const json& v) { return Eigen::Vector3d(v[0], v[1], v[2]); };
      double touch_max = 0, dv_max = 0;
      Eigen::Vector2d v_prev = Eigen::Vector2d::Zero();
      int touch_downs = 0;
      for (size_t k = 1; k < path.size(); ++k) {
        const double dt = path[k]["t"].get<double>() - path[k - 1]["t"].get<double>();
        ASSERT_GT(dt, 0.0) << "pose " << k;
        const Eigen::Vector2d v = (vec(path[k]["base"]) - vec(path[k - 1]["base"])).head<2>() / dt;
        if (k > 1 && path[k - 1]["in_contact"].get<bool>()) dv_max = std::max(dv_max, (v - v_prev).norm());
        v_prev = v;
        if (!path[k - 1]["in_contact"].get<bool>() && path[k]["in_contact"].get<bool>()) {
          ++touch_downs;
          touch_max = std::max(touch_max, (vec(path[k]["reference"]) - vec(path[k - 1]["reference"])).norm() / dt);
        }
      }
      EXPECT_GT(touch_downs, 20);
      EXPECT_LE(touch_max, 0.075 + 1e-9);
      EXPECT_LE(dv_max, 0.3);
      std::printf("sweep plan: %d touch-downs at most %.3f m/s, base velocity steps on the floor at most %.3f m/s\n",
                  touch_downs, touch_max, dv_max);
    }
    // the same command gives the same plan
    const CmdResult r2 = sh(bin + " plan tool --kb " + kb + " --chore " + c.chore + " --target " + c.target + " --json -");
    json j2 = json::parse(r2.out);
    j.erase("time_ms");
    j2.erase("time_ms");
    EXPECT_EQ(j.dump(), j2.dump()) << c.chore;
  }
  // the window placement says why
  const CmdResult pl = sh(bin + " plan place --kb " + kb + " --chore wipe_window --json -");
  ASSERT_EQ(pl.code, 0) << pl.err;
  const json jp = json::parse(pl.out);
  EXPECT_NE(jp["placement"]["reason"].get<std::string>().find("reaches all"), std::string::npos);
  EXPECT_FALSE(jp.contains("path"));
  // bad input
  EXPECT_EQ(sh(bin + " plan tool --kb " + kb + " --chore nosuch").code, 2);
  EXPECT_EQ(sh(bin + " plan tool --kb " + kb + " --chore wipe_window --target mug").code, 2);
}

// FCL's box-vs-octree distance is used for clearance: check it against the voxels themselves
// (FCL 0.7 has known errors there, so this is what we rely on, tested).
TEST(Planner, ClearanceAgreesWithVoxelDistances) {
  const Map& m = home();
  Footprint fp;
  fp.boxes.push_back({Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(0.8, 0.8, 0.6)});
  const CollisionChecker c(m, fp);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> ux(0.6, 7.4), ut(-M_PI, M_PI);
  const double r = m.resolution();
  int checked = 0, bad = 0, near = 0;
  for (int k = 0; k < 400 && checked < 80; ++k) {
    const Eigen::Vector3d pose(ux(rng), ux(rng), ut(rng));
    if (!c.free(pose)) continue;
    const double d = c.clearance(pose, 1.0);
    // exact distance from the box to each occupied voxel cube, by sampling the cube's surface
    // finely enough (1 cm) for a 1.5 cm tolerance
    double best = 1.0;
    const Eigen::Matrix2d Rt = Eigen::Rotation2Dd(-pose.z()).toRotationMatrix();
    for (auto it = m.octree().begin_leafs(); it != m.octree().end_leafs(); ++it) {
      if (!m.octree().isNodeOccupied(*it)) continue;
      const double h = it.getSize() / 2;
      const Eigen::Vector3d cen(it.getX(), it.getY(), it.getZ());
      if ((cen.head<2>() - pose.head<2>()).norm() > 0.6 + 1.0 + h * 1.5) continue;
      for (double ax = -h; ax <= h + 1e-9; ax += std::min(h, 0.01))
        for (double ay = -h; ay <= h + 1e-9; ay += std::min(h, 0.01))
          for (double az : {-h, h, 0.0}) {
            const Eigen::Vector3d pnt = cen + Eigen::Vector3d(ax, ay, az);
            const Eigen::Vector2d l = Rt * (pnt.head<2>() - pose.head<2>());
            const double dx = std::max(0.0, std::abs(l.x()) - 0.4), dy = std::max(0.0, std::abs(l.y()) - 0.4);
            const double dz = std::max(0.0, std::max(0.0 - pnt.z(), pnt.z() - 0.6));
            best = std::min(best, std::sqrt(dx * dx + dy * dy + dz * dz));
          }
    }
    ++checked;
    near += best < 0.5;
    if (std::abs(d - best) > 0.015 + r * 0.1) {
      ++bad;
      ADD_FAILURE() << "pose " << pose.transpose() << ": FCL " << d << " voxels " << best;
    }
  }
  EXPECT_GT(checked, 30);
  EXPECT_GT(near, 10);  // the test is about poses near obstacles, not the cap
  EXPECT_EQ(bad, 0);
}

// The octree near the robot as boxes for the controller's environment-collision task: exactly
// the occupied voxels (every one covered, no free space included), far fewer boxes than voxels.
TEST(Map, ObstacleBoxesAreExactlyTheOccupiedVoxels) {
  using namespace chore::planner;
  const Map map = Map::fromScene(loadSceneDescription(defaultScenePath()));
  const Eigen::Vector2d c(1.6, 6.85);
  const double radius = 1.5;
  const auto boxes = map.obstacleBoxes(c, radius);
  const double r = map.resolution();
  double box_volume = 0;
  for (const auto& b : boxes) box_volume += b.size.prod();
  // the occupied voxels whose centres lie in the region, counted at the map's resolution
  size_t voxels = 0, covered = 0;
  const auto& tree = map.octree();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const int n = static_cast<int>(std::lround(it.getSize() / r));
    for (int a = 0; a < n; ++a)
      for (int b2 = 0; b2 < n; ++b2)
        for (int d = 0; d < n; ++d) {
          const Eigen::Vector3d p(it.getX() - it.getSize() / 2 + (a + 0.5) * r, it.getY() - it.getSize() / 2 + (b2 + 0.5) * r,
                                  it.getZ() - it.getSize() / 2 + (d + 0.5) * r);
          if (std::abs(p.x() - c.x()) > radius - r || std::abs(p.y() - c.y()) > radius - r) continue;
          ++voxels;
          for (const auto& bx : boxes)
            if (((p - bx.center).cwiseAbs() - 0.5 * bx.size).maxCoeff() < 0) {
              ++covered;
              break;
            }
        }
  }
  std::printf("%zu occupied voxels near the window placement -> %zu boxes\n", voxels, boxes.size());
  ASSERT_GT(voxels, 1000u);
  EXPECT_EQ(covered, voxels);
  EXPECT_LT(boxes.size() * 20, voxels);
  // no free space inside the boxes: their volume is the voxels' (the region's edge cells aside)
  EXPECT_LE(box_volume, 1.25 * voxels * r * r * r);
}

// What a client learned, added to a map: the same octree as a scene that had the box from the
// start (so a planner told of it plans as on a map file holding it), a saved and reloaded map
// takes it too, and a box that is not one is refused.
TEST(Map, LearnedBoxesAreOccupiedAsIfMapped) {
  SceneDescription scene = loadSceneDescription(defaultScenePath());
  SceneBox chair;
  chair.name = "learned_0";
  chair.center = Eigen::Vector3d(4.0, 3.0, 0.5);
  chair.size = Eigen::Vector3d(0.2, 0.2, 0.2);
  Map added = Map::fromScene(scene);
  EXPECT_FALSE(added.columnOccupied(4.0, 3.0, 0.3, 0.7));
  const size_t before = added.occupiedLeaves();
  added.addBoxes({chair});
  EXPECT_TRUE(added.columnOccupied(4.0, 3.0, 0.3, 0.7));
  EXPECT_FALSE(added.columnOccupied(4.0, 3.0, 0.7, 2.0));  // only where the box is
  EXPECT_GT(added.occupiedLeaves(), before);
  scene.boxes.push_back(chair);
  const Map mapped = Map::fromScene(scene);
  std::ostringstream a, b;
  added.octree().writeBinaryConst(a);
  mapped.octree().writeBinaryConst(b);
  EXPECT_TRUE(a.str() == b.str()) << "the octrees differ";
  const std::string file = std::string(CHORE_TEST_TMP) + "/learned_map.bt";
  Map::fromScene(loadSceneDescription(defaultScenePath())).save(file);
  Map loaded = Map::load(file);
  loaded.addBoxes({chair});
  EXPECT_TRUE(loaded.columnOccupied(4.0, 3.0, 0.3, 0.7));
  for (const Eigen::Vector3d& size : {Eigen::Vector3d(0, 0.2, 0.2), Eigen::Vector3d(-1, 1, 1), Eigen::Vector3d(NAN, 1, 1)}) {
    SceneBox bad = chair;
    bad.size = size;
    EXPECT_THROW(loaded.addBoxes({bad}), PlannerError);
  }
}

// Tool paths are timed at the pattern speed with the acceleration limit: at rest in the
// meander's 90-degree corners, nowhere faster than the speed, no speed change steeper than
// the limit between poses.
TEST(ToolPaths, MeanderSlowsIntoItsCornersWithinTheAccelerationLimit) {
  Surface win;
  win.center = Eigen::Vector3d(1.5, 8.0, 1.5);
  win.normal = Eigen::Vector3d(0, -1, 0);
  win.size = Eigen::Vector3d(0.8, 0.6, 0.01);
  PatternParams p;
  p.speed = 0.15;
  p.acceleration = 0.15;
  p.lane_spacing = 0.2;
  p.footprint = Eigen::Vector2d(0.3, 0.02);
  const ToolPath tp = windowMeander(win, p);
  ASSERT_GT(tp.poses.size(), 20u);
  // speed of each piece, and the corners (direction change above 45 degrees)
  const size_t n = tp.poses.size();
  std::vector<double> v(n, 0.0);
  double vmax = 0, dv_max = 0;
  int corners = 0;
  for (size_t i = 1; i < n; ++i) {
    const double d = (tp.poses[i].contact - tp.poses[i - 1].contact).norm(), dt = tp.poses[i].t - tp.poses[i - 1].t;
    ASSERT_GT(dt, 0.0) << i;
    v[i] = d / dt;
    vmax = std::max(vmax, v[i]);
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector3d a = tp.poses[i].contact - tp.poses[i - 1].contact, b = tp.poses[i + 1].contact - tp.poses[i].contact;
    if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
    if (a.normalized().dot(b.normalized()) < std::cos(M_PI / 4)) {
      ++corners;
      // the pieces on both sides of a sharp corner are slow: the speed ramps from 0 over them
      const double lim = std::sqrt(2 * p.acceleration * std::max(a.norm(), b.norm())) + 1e-9;
      EXPECT_LE(v[i], lim) << "into the corner at pose " << i;
      EXPECT_LE(v[i + 1], lim) << "out of the corner at pose " << i;
    }
    const double dt = 0.5 * (tp.poses[i + 1].t - tp.poses[i - 1].t);
    dv_max = std::max(dv_max, std::abs(v[i + 1] - v[i]) / dt);
  }
  EXPECT_GE(corners, 2);
  EXPECT_LE(vmax, p.speed + 1e-9);
  EXPECT_GT(vmax, 0.9 * p.speed);  // and it does reach the speed on the lanes
  EXPECT_LE(dv_max, 2.0 * p.acceleration);  // piecewise-constant speeds: within a factor of 2
  // a high limit: the same path at the speed nearly everywhere, so shorter
  PatternParams fast = p;
  fast.acceleration = 10;
  EXPECT_LT(windowMeander(win, fast).duration, tp.duration);
}

// The plan's volume check sees a capsule whose side reaches into an obstacle: a thin post 5 mm
// inside the side of the arm's longest horizontal capsule, away from the columns at its ends and
// centre (the broadphase that looked at those three columns alone passed it, and the sweep's left
// arm pressed into the wall's end), and the tool hand's extra clearance rejects a post just off
// the hand's surface that the plain check passes.
TEST(ToolPaths, VolumeCheckSeesACapsuleSideAndTheHandsClearance) {
  using chore::Data;
  using chore::Model;
  using chore::VectorX;
  const Model model = chore::loadUrdf(chore::defaultUrdfPath());
  ArmIk ik(model, Eigen::Vector3d(0.2, 0, 0));
  ik.setLeftArmHome(true);
  const VectorX q = ik.home();
  Data d(model);
  chore::forwardKinematics(model, d, q);
  auto ends = [&](const chore::Volume& v, Eigen::Vector3d& a, Eigen::Vector3d& b) {
    a = d.op[v.body] + d.oR[v.body] * v.a;
    b = d.op[v.body] + d.oR[v.body] * v.b;
  };
  // the capsule with the longest horizontal extent, off the base
  const chore::Volume* cap = nullptr;
  double best = 0;
  for (const auto& v : model.volumes) {
    if (v.body < 0 || model.body_name[v.body] == "base_link" || v.type == chore::VolumeType::Sphere) continue;
    Eigen::Vector3d a, b;
    ends(v, a, b);
    if ((b - a).head<2>().norm() > best) best = (b - a).head<2>().norm(), cap = &v;
  }
  ASSERT_NE(cap, nullptr);
  ASSERT_GT(best, 0.12) << cap->name;
  ASSERT_GT(cap->radius, 0.04) << cap->name;
  Eigen::Vector3d a, b;
  ends(*cap, a, b);
  SceneDescription empty;
  empty.name = "empty";
  empty.min = Eigen::Vector3d(-2, -2, 0);
  empty.max = Eigen::Vector3d(2, 2, 2.5);
  empty.resolution = 0.01;
  ASSERT_TRUE(VolumeChecker(model, Map::fromScene(empty)).free(q)) << "the home posture in an empty room";
  // a 1 cm post, vertical, its centre 5 mm inside the capsule's side at a quarter of its length
  const Eigen::Vector3d at = a + 0.25 * (b - a);
  const Eigen::Vector2d axis = (b - a).head<2>().normalized(), side(-axis.y(), axis.x());
  SceneDescription post = empty;
  SceneBox p;
  p.name = "post";
  p.center = Eigen::Vector3d(at.x(), at.y(), at.z()) + Eigen::Vector3d(side.x(), side.y(), 0) * (cap->radius - 0.005);
  p.size = Eigen::Vector3d(0.01, 0.01, 0.04);
  post.boxes.push_back(p);
  const Map post_map = Map::fromScene(post);
  const double z0 = p.center.z() - 0.02, z1 = p.center.z() + 0.02;
  for (const Eigen::Vector3d& c : {a, b, Eigen::Vector3d(0.5 * (a + b))})
    ASSERT_FALSE(post_map.columnOccupied(c.x(), c.y(), z0, z1)) << "the post stands in the column of an end or the centre";
  const VolumeChecker check(model, post_map);
  EXPECT_FALSE(check.free(q)) << "a post 5 mm inside " << cap->name << "'s side passed";
  EXPECT_EQ(check.lastHit(), cap->name);
  // the hand: a post 1.5 cm off its surface, straight out along x or y, passes without the extra
  // clearance and fails with 3 cm of it
  const chore::Volume* hand = nullptr;
  for (const auto& v : model.volumes)
    if (v.name == "right_hand") hand = &v;
  ASSERT_NE(hand, nullptr);
  Eigen::Vector3d ha, hb;
  ends(*hand, ha, hb);
  const Eigen::Vector3d hc = 0.5 * (ha + hb);
  const double reach = hand->radius + 0.5 * (hb - ha).norm();
  int tried = 0;
  const std::vector<Eigen::Vector3d> dirs = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1, 0)};
  for (const Eigen::Vector3d& dir : dirs) {
    SceneDescription near = empty;
    SceneBox h;
    h.name = "near_hand";
    h.center = hc + dir * (reach + 0.015 + 0.005);
    h.size = Eigen::Vector3d(0.01, 0.01, 0.01);
    near.boxes.push_back(h);
    const Map near_map = Map::fromScene(near);
    if (!VolumeChecker(model, near_map).free(q)) continue;  // another volume of the arm is there
    ++tried;
    VolumeChecker::Options o;
    o.hand_pad = 0.03;
    EXPECT_FALSE(VolumeChecker(model, near_map, o).free(q)) << "3 cm of clearance around the hand";
    o.hand_pad = 0.005;
    EXPECT_TRUE(VolumeChecker(model, near_map, o).free(q)) << "5 mm of clearance around the hand";
  }
  EXPECT_GT(tried, 0);
  // the body without the tool arm (the floor plan's checks of the torso where the controller
  // holds it): a post in the right hand fails the full check, passes without the right arm
  {
    SceneDescription in_hand = empty;
    SceneBox h;
    h.name = "in_hand";
    h.center = hc;
    h.size = Eigen::Vector3d(0.02, 0.02, 0.02);
    in_hand.boxes.push_back(h);
    const Map in_map = Map::fromScene(in_hand);
    const VolumeChecker full(model, in_map);
    EXPECT_FALSE(full.free(q));
    EXPECT_EQ(full.lastHit(), "right_hand");
    VolumeChecker::Options o;
    o.left_arm = false;
    EXPECT_FALSE(VolumeChecker(model, in_map, o).free(q));
    o.left_arm = true;
    o.right_arm = false;
    EXPECT_TRUE(VolumeChecker(model, in_map, o).free(q));
  }
}

// A tool's shaft against the map: a 10 cm wall between the hand and the head blocks it, the
// same segment beside the wall (farther than its radius) or ending in the wall within end_free
// does not, and the radius counts (a shaft passing 1.5 cm from the wall's face with 2 cm of it).
TEST(ToolPaths, ShaftCheckSeesAWallBetweenHandAndHead) {
  SceneDescription s;
  s.name = "wall";
  s.min = Eigen::Vector3d(0, 0, 0);
  s.max = Eigen::Vector3d(4, 4, 2.5);
  s.resolution = 0.01;
  SceneBox w;
  w.name = "wall";
  w.center = Eigen::Vector3d(2.0, 1.0, 1.25);  // x 1.95-2.05, y 0-2
  w.size = Eigen::Vector3d(0.1, 2.0, 2.5);
  s.boxes.push_back(w);
  const Map m = Map::fromScene(s);
  // hand at x 1.6, head at x 2.4 on the floor: through the wall
  EXPECT_FALSE(shaftFree(m, Eigen::Vector3d(1.6, 1.0, 0.9), Eigen::Vector3d(2.4, 1.0, 0.0), 0.02, 0.06));
  // the same beside the wall's end (y 2.1: 10 cm past it)
  EXPECT_TRUE(shaftFree(m, Eigen::Vector3d(1.6, 2.1, 0.9), Eigen::Vector3d(2.4, 2.1, 0.0), 0.02, 0.06));
  // 1.5 cm past the wall's end: free as a line, blocked with a 2 cm radius
  EXPECT_TRUE(shaftFree(m, Eigen::Vector3d(1.6, 2.015, 0.9), Eigen::Vector3d(2.4, 2.015, 0.0), 0.0, 0.06));
  EXPECT_FALSE(shaftFree(m, Eigen::Vector3d(1.6, 2.015, 0.9), Eigen::Vector3d(2.4, 2.015, 0.0), 0.02, 0.06));
  // ending in the wall: blocked, unless the part in it is the head's (end_free)
  EXPECT_FALSE(shaftFree(m, Eigen::Vector3d(1.5, 1.0, 0.5), Eigen::Vector3d(2.0, 1.0, 0.5), 0.0, 0.02));
  EXPECT_TRUE(shaftFree(m, Eigen::Vector3d(1.5, 1.0, 0.5), Eigen::Vector3d(2.0, 1.0, 0.5), 0.0, 0.06));
}

// A column keeps its occupied intervals, not the hull from its lowest to its highest voxel: the
// built-in home as a scan sees it, with a floor (a 10 cm slab whose top lies 5 cm below the
// robot's z = 0) and a ceiling (a 20 cm slab at 2.4 m), and with a table top standing on
// nothing (a 5 cm slab at 0.70 m, as a scan of a table whose legs it missed), plans as the
// built-in home does, and the space under the top is free. With one hull per column, floor and
// ceiling made every column solid: no pose was free ("start is in collision").
TEST(Planner, CeilingsAndOverhangsLeaveTheSpaceBelowThemFree) {
  SceneDescription scene = loadSceneDescription(defaultScenePath());
  const Eigen::Vector3d mid = 0.5 * (scene.min + scene.max), ext = scene.max - scene.min;
  scene.max.z() = std::max(scene.max.z(), 2.6);
  scene.boxes.push_back({"ceiling", Eigen::Vector3d(mid.x(), mid.y(), 2.5), Eigen::Vector3d(ext.x(), ext.y(), 0.2)});
  scene.boxes.push_back({"floor", Eigen::Vector3d(mid.x(), mid.y(), -0.1), Eigen::Vector3d(ext.x(), ext.y(), 0.1)});
  scene.min.z() = std::min(scene.min.z(), -0.15);
  scene.boxes.push_back({"table_top", Eigen::Vector3d(5.5, 3.0, 0.725), Eigen::Vector3d(0.8, 0.6, 0.05)});
  const Map m = Map::fromScene(scene);
  // (a box's lower face at 2.4 m rounds to the voxel below it: the queries keep a voxel off)
  EXPECT_FALSE(m.columnOccupied(4.0, 3.0, 0.0, 2.3));  // the living room, below the ceiling
  EXPECT_TRUE(m.columnOccupied(4.0, 3.0, 2.45, 2.55));  // the ceiling
  EXPECT_TRUE(m.columnOccupied(4.0, 3.0, -0.12, -0.08));  // the floor
  EXPECT_FALSE(m.columnOccupied(5.5, 3.0, 0.0, 0.6));  // under the table top
  EXPECT_TRUE(m.columnOccupied(5.5, 3.0, 0.6, 0.8));    // the top
  EXPECT_TRUE(m.columnsOccupied(5.2, 2.8, 5.8, 3.2, 0.7, 0.75));
  EXPECT_FALSE(m.columnTable(0.0, 0.6).any(5.2, 2.8, 5.8, 3.2));
  EXPECT_TRUE(m.columnTable(0.0, 2.45).any(5.2, 2.8, 5.8, 3.2));
  const CollisionChecker c(m, Footprint::justinDriving(0.03)), plain(home(), Footprint::justinDriving(0.03));
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(3.5, 3.0, 0.0), Eigen::Vector3d(2.65, 4.5, M_PI / 2), Eigen::Vector3d(1.5, 6.8, 0.3)})
    EXPECT_EQ(c.free(x), plain.free(x)) << x.transpose();
  EXPECT_TRUE(c.free({3.5, 3.0, 0.0}));
  EXPECT_FALSE(c.free({5.5, 3.0, 0.0}));  // the torso meets the top
  BasePlanRequest req;
  req.start = {3.5, 3.0, 0.0};
  req.goal = {2.0, 6.8, M_PI / 2};  // into the kitchen
  const BasePlan p = planBase(c, req, 1);
  EXPECT_TRUE(p.success) << p.reason;
}
