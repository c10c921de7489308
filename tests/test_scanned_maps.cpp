// Maps as a scanner makes them: a floor and a ceiling, a map in its own frame, unknown space,
// speckles; and the simulated depth scan (chore scene scan) that makes such maps of any home.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <fstream>
#include <string>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <octomap/OcTree.h>

#include "chore/planner.hpp"
#include "chore/scan.hpp"

using namespace chore::planner;
using Eigen::Vector3d;

namespace {

std::string tmp(const std::string& name) { return std::string(CHORE_TEST_TMP) + "/" + name; }

// A corridor as a scan records it, in the scanner's frame: the floor at -0.3 m (its returns
// spread by 1 cm of noise over two voxel layers), a ceiling 2.6 m above the floor, walls 1.8 m
// apart along x from 0 to 8 m (the robot is 1.42 m wide with its arms in the carrying posture),
// and what a case adds (tops across it, speckles).
struct Corridor {
  double floor = -0.3, width = 1.8, length = 8.0;
  std::vector<SceneBox> across;  // boxes (in the frame above the floor: z from the floor)
  std::vector<Vector3d> speckles;  // single voxels (z from the floor)
  std::string write(const std::string& name) const {
    octomap::OcTree t(0.05);
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 0.01);
    for (double x = -0.5; x < length + 0.5; x += 0.025)
      for (double y = -width / 2 - 0.3; y < width / 2 + 0.3; y += 0.025) {
        t.updateNode(octomap::point3d(x, y, floor + n(rng)), true);        // the floor
        t.updateNode(octomap::point3d(x, y, floor + 2.6 + n(rng)), true);  // the ceiling
      }
    for (double x = -0.5; x < length + 0.5; x += 0.025)
      for (double z = floor; z < floor + 2.6; z += 0.025)
        for (double s : {-1.0, 1.0}) t.updateNode(octomap::point3d(x, s * (width / 2 + 0.05), z), true);
    for (const auto& b : across)
      for (double x = b.center.x() - b.size.x() / 2; x < b.center.x() + b.size.x() / 2; x += 0.025)
        for (double y = b.center.y() - b.size.y() / 2; y < b.center.y() + b.size.y() / 2; y += 0.025)
          for (double z = b.center.z() - b.size.z() / 2; z < b.center.z() + b.size.z() / 2; z += 0.025)
            t.updateNode(octomap::point3d(x, y, floor + z), true);
    // the corridor's inside seen free, as rays through it record it (a speckle is a return in
    // space seen free)
    for (double x = -0.475; x < length + 0.5; x += 0.05)  // voxel centres
      for (double y = -width / 2 + 0.025; y < width / 2; y += 0.05)
        for (double z = floor + 0.075; z < floor + 2.55; z += 0.05)
          if (!t.search(x, y, z)) t.updateNode(octomap::point3d(x, y, z), false);
    for (const auto& p : speckles) t.updateNode(octomap::point3d(p.x(), p.y(), floor + p.z()), true);
    t.updateInnerOccupancy();
    const std::string path = tmp(name);
    std::ofstream f(path, std::ios::binary);
    t.writeBinary(f);
    return path;
  }
};

BasePlan planAlong(const Map& m, unsigned seed = 1) {
  const CollisionChecker c(m, Footprint::justinDriving(0.03));
  BasePlanRequest req;
  req.start = {1.0, 0.0, 0.0};
  req.goal = {7.0, 0.0, 0.0};
  req.time_limit = 1.0;
  return planBase(c, req, seed);
}

}  // namespace

// The floor is found (-0.3 m, 1 cm noise over two layers) and moved to the robot's z = 0, its
// voxels cleared; the ceiling and a shelf at 2.1 m are above the robot; a lone voxel at torso
// height is noise. The robot passes. With a table top at 0.75 m across the corridor it does not
// (the base would fit under it, the torso does not), nor with the speckle kept.
TEST(ScannedMaps, FloorCeilingOverhangsAndSpeckles) {
  Corridor open;
  open.across.push_back({"shelf", Vector3d(4.0, 0.0, 2.125), Vector3d(0.6, 1.8, 0.05)});
  // two returns in mid-air, and one beyond the wall, in unknown space: a surface seen sparsely
  open.speckles = {Vector3d(3.0, 0.0, 1.2), Vector3d(5.0, 0.2, 0.5), Vector3d(3.0, 1.125, 1.2)};
  const std::string open_path = open.write("corridor_open.bt");
  const Map m = Map::load(open_path, MapOptions{});
  const MapReport& r = m.report();
  EXPECT_TRUE(r.file);
  EXPECT_EQ(r.floor, "estimated");
  EXPECT_NEAR(r.floor_z, -0.3, 0.025);
  EXPECT_NEAR(r.z, 0.3, 1e-9) << "moved by whole voxels to the robot's z = 0";
  EXPECT_GT(r.floor_share, 0.9);
  EXPECT_GT(r.floor_voxels, 5000u);
  EXPECT_EQ(r.speckle_clusters, 2u);
  EXPECT_TRUE(m.columnOccupied(3.0, 1.125, 1.1, 1.3)) << "a lone voxel next to unknown space is kept";
  EXPECT_FALSE(m.columnOccupied(4.0, 0.0, 0.0, 2.0)) << "floor cleared, the shelf above the robot's 1.9 m";
  EXPECT_TRUE(m.columnOccupied(4.0, 0.0, 2.05, 2.2)) << "the shelf";
  EXPECT_TRUE(m.columnOccupied(4.0, 0.0, 2.55, 2.65)) << "the ceiling";
  EXPECT_TRUE(m.floorKnown(4.0, 0.0));
  const BasePlan pass = planAlong(m);
  EXPECT_TRUE(pass.success) << pass.reason;

  Corridor table = open;
  table.across.push_back({"table_top", Vector3d(4.0, 0.0, 0.725), Vector3d(0.8, 1.8, 0.05)});
  const Map mt = Map::load(table.write("corridor_table.bt"), MapOptions{});
  EXPECT_FALSE(mt.columnOccupied(4.0, 0.0, 0.0, 0.65)) << "the base's band under the top is free";
  const CollisionChecker base_only(mt, [] {
    Footprint f;
    f.boxes.push_back(Footprint::justinDriving(0.03).boxes.front());
    return f;
  }());
  EXPECT_TRUE(base_only.free({4.0, 0.0, 0.0})) << "the platform alone fits under the top";
  const BasePlan refused = planAlong(mt);
  EXPECT_FALSE(refused.success) << "the torso does not pass under a 0.75 m top";

  MapOptions keep;
  keep.speckle_voxels = 0;
  const Map ms = Map::load(open_path, keep);
  EXPECT_EQ(ms.report().speckle_clusters, 0u);
  EXPECT_FALSE(planAlong(ms).success) << "the speckle at 1.2 m in the middle blocks the torso when kept";

  // the floor where the scanner put it, given: the same map
  MapOptions given;
  given.floor_z = -0.3;
  const Map mg = Map::load(open_path, given);
  EXPECT_EQ(mg.report().floor, "given");
  EXPECT_TRUE(planAlong(mg).success);
  // without moving the floor to 0 (z given as 0), the robot stands 0.3 m below it: in the floor
  MapOptions unmoved;
  unmoved.z = 0;
  unmoved.floor_z = 0.0;
  const Map mu = Map::load(open_path, unmoved);
  EXPECT_FALSE(planAlong(mu).success);
}

// A map in its own frame: the built-in home drawn a quarter turn and 2 m away from where it
// lies, read back with that frame, answers as the home does at every pose.
TEST(ScannedMaps, MapOriginPlacesTheMapInTheHome) {
  const SceneDescription home = loadSceneDescription(defaultScenePath());
  // map frame -> home: p_home = R(yaw) p_map + t, so the map holds R^T (p_home - t)
  const double yaw = M_PI / 2;
  const Vector3d t(2.0, -1.0, 0.0);
  SceneDescription moved = home;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix();
  for (auto& b : moved.boxes) {
    b.center = R.transpose() * (b.center - t);
    b.yaw -= yaw;
  }
  const Vector3d c0 = R.transpose() * (home.min - t), c1 = R.transpose() * (home.max - t);
  moved.min = c0.cwiseMin(c1), moved.max = c0.cwiseMax(c1);
  moved.min.z() = home.min.z(), moved.max.z() = home.max.z();
  const std::string path = tmp("home_moved.bt");
  Map::fromScene(moved).save(path);
  MapOptions o;
  o.x = t.x(), o.y = t.y(), o.yaw = yaw;
  const Map placed = Map::load(path, o), as_is = Map::load(path, MapOptions{}), truth = Map::fromScene(home);
  EXPECT_EQ(placed.report().floor, "none") << "a drawn map has no floor";
  const CollisionChecker cp(placed, Footprint::justinDriving(0.03)), ca(as_is, Footprint::justinDriving(0.03)),
      ct(truth, Footprint::justinDriving(0.03));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(home.min.x(), home.max.x()), uy(home.min.y(), home.max.y()), ut(-M_PI, M_PI);
  int same = 0, same_unplaced = 0, n = 400;
  for (int k = 0; k < n; ++k) {
    const Vector3d p(ux(rng), uy(rng), ut(rng));
    same += cp.free(p) == ct.free(p);
    same_unplaced += ca.free(p) == ct.free(p);
  }
  EXPECT_EQ(same, n);
  EXPECT_LT(same_unplaced, 0.9 * n) << "the frame matters (else this test shows nothing)";
}

// The simulated scan of the built-in home: a floor and a ceiling, walls where the home has them,
// the floor inside solid furniture unknown; base paths as in the drawn map; unknown space
// counted occupied fills the furniture's insides; and it is deterministic.
TEST(ScannedMaps, ScanOfTheHome) {
  SceneDescription home = loadSceneDescription(defaultScenePath());
  ScanOptions so;
  so.poses = scanPoses(home);
  ASSERT_GE(so.poses.size(), 6u);
  so.step = 0.02;  // coarser than the default, for the test's time
  const std::string path = tmp("home_scan.bt"), again = tmp("home_scan2.bt");
  ScanReport rep;
  scanScene(home, so, path, &rep);
  EXPECT_GT(rep.returns, rep.rays * 9 / 10) << "a closed home returns nearly every ray";
  const Map m = Map::load(path, MapOptions{});
  EXPECT_EQ(m.report().floor, "estimated");
  EXPECT_NEAR(m.report().floor_z, 0.0, 0.025);
  EXPECT_FALSE(m.columnOccupied(3.5, 3.0, 0.0, 2.0)) << "the living room's middle";
  EXPECT_TRUE(m.columnOccupied(3.5, 3.0, 2.3, 2.7)) << "the ceiling above it";
  EXPECT_TRUE(m.floorKnown(3.5, 3.0));
  EXPECT_TRUE(m.columnsOccupied(0.05, 3.9, 0.15, 4.1, 0.5, 1.5)) << "the west wall's face (x = 0.1 m; its inside unseen)";
  // walls where they are: a point 10 cm off a wall's face is free at every height the robot has
  EXPECT_FALSE(m.columnOccupied(0.25, 4.0, 0.1, 1.9));
  // every pose the drawn map finds free with 10 cm to spare the scan finds free
  const Map drawn = Map::fromScene(home);
  const CollisionChecker cs(m, Footprint::justinDriving(0.03)), cd(drawn, Footprint::justinDriving(0.13));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(home.min.x(), home.max.x()), uy(home.min.y(), home.max.y()), ut(-M_PI, M_PI);
  int roomy = 0, agree = 0;
  for (int k = 0; k < 300; ++k) {
    const Vector3d p(ux(rng), uy(rng), ut(rng));
    if (!cd.free(p)) continue;
    ++roomy;
    agree += cs.free(p);
  }
  EXPECT_GT(roomy, 30);
  EXPECT_EQ(agree, roomy);
  BasePlanRequest req;
  req.start = {3.5, 3.0, 0.0};
  req.goal = {2.0, 6.8, M_PI / 2};  // into the kitchen
  const BasePlan p = planBase(cs, req, 1);
  EXPECT_TRUE(p.success) << p.reason;
  // unknown space: inside the sofa (a solid box, 0 to 0.8 m) nothing was seen
  const SceneBox* sofa = nullptr;
  for (const auto& b : home.boxes)
    if (b.name == "sofa") sofa = &b;
  ASSERT_NE(sofa, nullptr);
  const Vector3d in = sofa->center;
  EXPECT_FALSE(m.floorKnown(in.x(), in.y()));
  EXPECT_FALSE(m.columnOccupied(in.x(), in.y(), 0.1, 0.2)) << "unknown is free by default";
  MapOptions occ;
  occ.unknown_occupied = true;
  const Map mo = Map::load(path, occ);
  EXPECT_EQ(mo.report().unknown, "occupied");
  EXPECT_GT(mo.report().unknown_voxels, 1000u);
  EXPECT_TRUE(mo.columnOccupied(in.x(), in.y(), 0.1, 0.2));
  EXPECT_FALSE(mo.columnOccupied(3.5, 3.0, 0.2, 1.9)) << "what the scan saw free stays free";
  EXPECT_TRUE(CollisionChecker(mo, Footprint::justinDriving(0.03)).free({3.5, 3.0, 0.0}));
  // a map drawn from boxes records no free space: all of it unknown, all of it solid
  const std::string drawn_path = tmp("home_drawn.bt");
  drawn.save(drawn_path);
  EXPECT_THROW(Map::load(drawn_path, occ), PlannerError);
  // the same scan again: the same file
  scanScene(home, so, again, nullptr);
  std::FILE* a = std::fopen(path.c_str(), "rb");
  std::FILE* b = std::fopen(again.c_str(), "rb");
  ASSERT_TRUE(a && b);
  int ca = 0, cb = 0;
  bool same = true;
  while (ca != EOF) {
    ca = std::fgetc(a), cb = std::fgetc(b);
    if (ca != cb) same = false;
  }
  std::fclose(a), std::fclose(b);
  EXPECT_TRUE(same);
}

TEST(ScannedMaps, BadOptionsAreInputErrors) {
  SceneDescription home = loadSceneDescription(defaultScenePath());
  const std::string path = tmp("home_drawn_opts.bt");
  Map::fromScene(home).save(path);
  auto loads = [&](auto set) {
    MapOptions o;
    set(o);
    try {
      Map::load(path, o);
      return std::string();
    } catch (const PlannerError& e) {
      EXPECT_EQ(e.kind, PlannerError::Input);
      return std::string(e.what());
    }
  };
  EXPECT_NE(loads([](MapOptions& o) { o.x = NAN; }), "");
  EXPECT_NE(loads([](MapOptions& o) { o.floor_clearance = -0.1; }), "");
  EXPECT_NE(loads([](MapOptions& o) { o.speckle_voxels = -1; }), "");
  EXPECT_NE(loads([](MapOptions& o) { o.floor_z = INFINITY; }), "");
  EXPECT_EQ(loads([](MapOptions& o) { o.yaw = 0.3; }), "");
  ScanOptions so;
  EXPECT_THROW(scanScene(home, so, tmp("none.bt")), PlannerError) << "no poses";
  so.poses = {Vector3d(100, 100, 0)};
  EXPECT_THROW(scanScene(home, so, tmp("none.bt")), PlannerError) << "outside the bounds";
  so.poses = {Vector3d(3.5, 3.0, 0)};
  so.height = 5.0;
  EXPECT_THROW(scanScene(home, so, tmp("none.bt")), PlannerError) << "above the ceiling";
  so.height = 1.5;
  so.step = 0.001;
  so.poses.assign(20, Vector3d(3.5, 3.0, 0));
  EXPECT_THROW(scanScene(home, so, tmp("none.bt")), PlannerError) << "more than 50 million rays";
  // a map two voxels 1.5 km apart: a column grid of 900 million cells is refused, not allocated
  {
    octomap::OcTree t(0.05);
    t.updateNode(octomap::point3d(0, 0, 0.5), true);
    t.updateNode(octomap::point3d(1500, 1500, 0.5), true);
    std::ofstream f(tmp("far.bt"), std::ios::binary);
    t.writeBinary(f);
  }
  try {
    Map::load(tmp("far.bt"), MapOptions{});
    ADD_FAILURE() << "a 1.5 km map loaded";
  } catch (const PlannerError& e) {
    EXPECT_NE(std::string(e.what()).find("at most 10 million"), std::string::npos) << e.what();
  }
  MapOptions occ;
  occ.unknown_occupied = true;
  EXPECT_THROW(Map::load(tmp("far.bt"), occ), PlannerError);
}

// Unknown space as occupied in a small file that spans a large box (20 x 20 x 8 m at 5 cm: 25.6
// million voxels, all but 122 unknown) is filled as whole cubes: loaded in a child process
// limited to 512 MB of address space, it fills every voxel of the box and keeps what was seen.
// (Filled a voxel at a time, a 5 KB file of the fuzzer's took 1.4 GB.)
TEST(ScannedMaps, UnknownSpaceOfALargeBoxFillsInBoundedMemory) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "an address-space limit and ASan's shadow memory do not mix";
#endif
  octomap::OcTree t(0.05);
  t.updateNode(octomap::point3d(0.025f, 0.025f, 0.025f), false);
  t.updateNode(octomap::point3d(19.975f, 19.975f, 7.975f), false);
  for (int k = 20; k < 140; ++k) t.updateNode(octomap::point3d(10.025f, 10.025f, 0.025f + 0.05f * k), true);  // a pole: no floor
  {
    std::ofstream f(tmp("large_box.bt"), std::ios::binary);
    ASSERT_TRUE(t.writeBinary(f));
  }
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    rlimit lim{512u << 20, 512u << 20};
    setrlimit(RLIMIT_AS, &lim);
    try {
      MapOptions occ;
      occ.unknown_occupied = true;
      const Map m = Map::load(tmp("large_box.bt"), occ);
      const bool all = m.report().unknown_voxels == 400u * 400 * 160 - 2 - 120 && m.report().floor == "none";
      const bool seen = !m.columnOccupied(0.025, 0.025, 0.0, 0.05) && m.columnOccupied(10.025, 10.025, 4.0, 4.05);
      const bool filled = m.columnOccupied(5.0, 15.0, 2.0, 2.05) && m.columnOccupied(19.975, 0.025, 7.95, 8.0);
      _exit(all && seen && filled ? 0 : 3);
    } catch (const std::bad_alloc&) {
      _exit(4);
    } catch (...) {
      _exit(5);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0) << "3: wrong fill, 4: out of memory, 5: another error";
}

// The fuzzer's 4.8 KB .bt (tests/maps/fuzz_huge_leaf.bt): its floor estimated off z = 0, the map
// moves into the home's frame, which re-inserts every occupied voxel, and a pruned leaf of it
// holds billions (the release build ran for minutes). Refused, an input error, before the move.
TEST(ScannedMaps, AMoveOfBillionsOfVoxelsIsRefused) {
  const std::string path = std::string(CHORE_SOURCE_DIR) + "/tests/maps/fuzz_huge_leaf.bt";
  try {
    Map::load(path, MapOptions{});
    ADD_FAILURE() << "loaded";
  } catch (const PlannerError& e) {
    EXPECT_EQ(e.kind, PlannerError::Input);
    EXPECT_NE(std::string(e.what()).find("sets more than 10000000 voxels"), std::string::npos) << e.what();
  }
}

// The fuzzer's 151-byte .bt (tests/maps/fuzz_bbx_edge.bt) with the floor given: its leaves reach
// the edge of OctoMap's key range, so the floor band's box, bounded by the map's metric maximum,
// ends outside it, where OctoMap's metric-box iterator dereferences a null tree (SIGSEGV in the
// release build); and past that, a leaf of it reaching down to the floor band held more voxels
// than the band may clear (the loop over its whole cube ran for minutes). An input error now, at
// once.
TEST(ScannedMaps, ABoxToTheKeyRangesEdgeIsIteratedSafely) {
  const std::string path = std::string(CHORE_SOURCE_DIR) + "/tests/maps/fuzz_bbx_edge.bt";
  MapOptions o;
  o.floor_z = 0.0;
  try {
    Map::load(path, o);
    ADD_FAILURE() << "loaded";
  } catch (const PlannerError& e) {
    EXPECT_EQ(e.kind, PlannerError::Input);
    EXPECT_NE(std::string(e.what()).find("clearing its floor band (up to z = 0.09 m) sets more than 10000000 voxels"), std::string::npos)
        << e.what();
  }
}

// A quarter turn and a move by whole voxels take a leaf to a box of voxels, set as the nodes it
// holds whole: one occupied leaf of 12.8 m (16.8 million voxels at 5 cm, more than a move may
// re-insert one at a time) moved by (0.35, -0.1, 0.05) m and turned 90 degrees lands where it
// should, face by face, and loads. (The stream written by hand: root child 7, then child 0 down to
// the leaf at depth 8, the cube [0, 12.8) m on each axis.)
TEST(ScannedMaps, AQuarterTurnMovesALargeLeafWhole) {
  std::string stream;
  for (int d = 0; d < 8; ++d) {
    const unsigned char bits = d < 7 ? 3 : 2;  // the first child: an inner node, at depth 7 an occupied leaf
    const unsigned char b[2] = {d == 0 ? static_cast<unsigned char>(0) : bits, d == 0 ? static_cast<unsigned char>(3u << 6) : static_cast<unsigned char>(0)};
    stream.append(reinterpret_cast<const char*>(b), 2);
  }
  {
    std::ofstream f(tmp("leaf.bt"), std::ios::binary);
    f << "# Octomap OcTree binary file\nid OcTree\nsize 9\nres 0.05\ndata\n" << stream;
  }
  MapOptions o;
  o.floor_z = 0.0, o.x = 0.35, o.y = -0.1, o.z = 0.05, o.yaw = M_PI / 2;
  const Map m = Map::load(tmp("leaf.bt"), o);
  // (x, y, z) -> (-y, x, z) + the move: x in [-12.45, 0.35), y in [-0.1, 12.7), z in [0.05, 12.85)
  const double in = 0.025;
  EXPECT_TRUE(m.columnOccupied(0.35 - in, 5.0, 1.0, 1.1));
  EXPECT_FALSE(m.columnOccupied(0.35 + in, 5.0, 1.0, 1.1));
  EXPECT_TRUE(m.columnOccupied(-12.45 + in, 5.0, 1.0, 1.1));
  EXPECT_FALSE(m.columnOccupied(-12.45 - in, 5.0, 1.0, 1.1));
  EXPECT_TRUE(m.columnOccupied(-5.0, -0.1 + in, 1.0, 1.1));
  EXPECT_FALSE(m.columnOccupied(-5.0, -0.1 - in, 1.0, 1.1));
  EXPECT_TRUE(m.columnOccupied(-5.0, 12.7 - in, 1.0, 1.1));
  EXPECT_FALSE(m.columnOccupied(-5.0, 12.7 + in, 1.0, 1.1));
  // (the bottom lies in the band above the floor at z = 0.05 that is cleared)
  EXPECT_TRUE(m.columnOccupied(-5.0, 5.0, 12.84, 12.849));
  EXPECT_FALSE(m.columnOccupied(-5.0, 5.0, 12.86, 13.0));
}

// A few hundred bytes of large occupied leaves stacked high: 1024 leaves of 12.8 m at 5 cm, a
// 102.4 x 102.4 x 204.8 m block, cover 16 leaves in each of its 4.2 million columns (67 million
// column pieces, 0.8 GB as the column summary first held them). Refused, an input error, before
// anything is allocated for them. The tree is written as OctoMap's binary stream by hand (two bits
// per child, bit 2i+1 alone an occupied leaf, both an inner node; depth first).
TEST(ScannedMaps, LargeLeavesStackedHighAreRefused) {
  std::string stream;
  size_t nodes = 0;
  auto node = [&](auto&& self, int depth, const std::vector<int>& inner, bool full) -> void {
    ++nodes;
    unsigned char b[2] = {0, 0};
    auto set = [&](int i, int bits) { b[i / 4] |= static_cast<unsigned char>(bits << (2 * (i % 4))); };
    std::vector<int> down;
    if (full) {
      for (int i = 0; i < 8; ++i) set(i, depth == 7 ? 2 : 3);
      if (depth < 7) down = {0, 1, 2, 3, 4, 5, 6, 7};
    } else {
      for (int i : inner) set(i, 3);
      down = inner;
    }
    stream.append(reinterpret_cast<char*>(b), 2);
    for (int i : down) {
      if (depth == 7) break;
      if (!full && depth == 4) self(self, depth + 1, {}, true);                   // the two 102.4 m cubes, full
      else if (!full) self(self, depth + 1, depth == 3 ? std::vector<int>{0, 4} : std::vector<int>{depth == 0 ? 7 : 0}, false);
      else self(self, depth + 1, {}, true);
      (void)i;
    }
    if (full && depth == 7) nodes += 8;  // the leaves
  };
  node(node, 0, {7}, false);
  ASSERT_EQ(nodes, 5u + 2 + 16 + 128 + 1024);
  {
    std::ofstream f(tmp("stacked.bt"), std::ios::binary);
    f << "# Octomap OcTree binary file\nid OcTree\nsize " << nodes << "\nres 0.05\ndata\n" << stream;
  }
  MapOptions o;
  o.floor_z = 0.0;
  try {
    Map::load(tmp("stacked.bt"), o);
    ADD_FAILURE() << "loaded";
  } catch (const PlannerError& e) {
    EXPECT_EQ(e.kind, PlannerError::Input);
    EXPECT_NE(std::string(e.what()).find("1024 occupied leaves cover more than 40000000 column pieces"), std::string::npos) << e.what();
  }
}

// A map file is checked before OctoMap reads it (OctoMap 1.9 trusts its stream): a tree cut
// short, one deeper than 16 levels, a header size that disagrees, another tree type are input
// errors in bounded time and memory; the same tree as .bt and as .ot reads the same.
TEST(ScannedMaps, CorruptMapFilesAreRefusedBeforeOctomapReadsThem) {
  octomap::OcTree t(0.05);
  for (double x = 0; x < 2; x += 0.05) t.updateNode(octomap::point3d(x, 0.3, 0.5), true);
  t.updateNode(octomap::point3d(1.0, 1.0, 1.0), false);
  {
    std::ofstream f(tmp("good.bt"), std::ios::binary);
    ASSERT_TRUE(t.writeBinary(f));
  }
  ASSERT_TRUE(t.write(tmp("good.ot")));
  const Map bt = Map::load(tmp("good.bt"), MapOptions{}), ot = Map::load(tmp("good.ot"), MapOptions{});
  EXPECT_GT(bt.occupiedLeaves(), 20u);
  EXPECT_EQ(bt.occupiedLeaves(), ot.occupiedLeaves());
  EXPECT_TRUE(bt.columnOccupied(1.0, 0.3, 0.4, 0.6));
  auto bytes = [](const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  const std::string b = bytes(tmp("good.bt")), o = bytes(tmp("good.ot"));
  const size_t data = b.find("data\n") + 5, odata = o.find("data\n") + 5;
  auto withSize = [](std::string t, const std::string& n) {
    const size_t a = t.find("size ");
    return t.replace(a, t.find('\n', a) - a, "size " + n);
  };
  auto refused = [&](const std::string& name, const std::string& content, const char* says) {
    std::ofstream(tmp(name), std::ios::binary) << content;
    try {
      Map::load(tmp(name), MapOptions{});
      ADD_FAILURE() << name << " loaded";
    } catch (const PlannerError& e) {
      EXPECT_EQ(e.kind, PlannerError::Input);
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << name << ": " << e.what();
    }
  };
  refused("cut.bt", b.substr(0, b.size() - 3), "ends inside its tree");
  refused("cut.ot", o.substr(0, o.size() - 3), "ends inside its tree");
  // every child an inner node, all the way down: past 16 levels (the fuzzer's: OctoMap read
  // uninitialized bytes past the end and grew 1.3 GB of nodes)
  refused("deep.bt", withSize(b.substr(0, data), "100000000") + std::string(64, '\xff'), "deeper than OctoMap's 16 levels");
  std::string chain;
  for (int k = 0; k < 40; ++k) chain += std::string("\0\0\0\0\x01", 5);
  refused("deep.ot", withSize(o.substr(0, odata), "100000000") + chain, "deeper than OctoMap's 16 levels");
  refused("size.bt", withSize(b, "1"), "more nodes than its header's size");
  refused("size2.bt", withSize(b, "100000"), "its header says 100000");
  std::string other = o;
  other.replace(other.find("id OcTree"), 9, "id ColorOcTree");
  refused("color.ot", other, "type 'ColorOcTree'");
  refused("nodata.bt", "# Octomap OcTree binary file\nid OcTree\nsize 1\nres 0.05\n", "no 'data' line");
  std::string res = b;
  res.replace(res.find("res "), 4, "res -");
  refused("res.bt", res, "resolution");
}
