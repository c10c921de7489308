// Home descriptions: the loader refuses bad files with a short reason, the generator is
// deterministic and makes homes that load and hold what the chores need, the top view is
// labelled, and a mission runs in a home other than the built-in one.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include <Eigen/Core>

#include "chore/home.hpp"
#include "test_util.hpp"

using nlohmann::json;

namespace {

const std::string kBin = CHORE_BIN;
const std::string kTmp = CHORE_TEST_TMP;
const std::string kSrc = CHORE_SOURCE_DIR;

CmdResult run(const std::string& args) { return sh("CHORE_HOME=" + kTmp + "/homes_home " + kBin + " " + args); }

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

json builtIn() { return json::parse(slurp(kSrc + "/data/homes/home.json")); }

}  // namespace

// Every kind of bad file: exit 2, one line naming what is wrong, never the file echoed.
TEST(Homes, BadFilesExitTwoWithAShortReason) {
  auto write = [](const std::string& name, const std::string& text) {
    const std::string p = kTmp + "/home_bad_" + name + ".json";
    std::ofstream(p) << text;
    return p;
  };
  std::string deep;
  for (int i = 0; i < 100000; ++i) deep += "[";
  json dup = builtIn();
  dup["boxes"].push_back(dup["boxes"][0]);
  json outside = builtIn();
  outside["objects"][0]["position"] = {30, 2, 1};
  json normal = builtIn();
  normal["objects"][0]["normal"] = {0.5, 0, 0};
  json unknown = builtIn();
  unknown["furniture"] = json::array();
  json version = builtIn();
  version["version"] = 2;
  json nosolid = builtIn();
  nosolid["objects"][4]["solid"] = "no_such_box";
  json floor = builtIn();
  floor["bounds"]["min"] = {0, 0, -0.3};
  json variant = builtIn();
  variant["variants"].push_back(variant["variants"][0]);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {kTmp + "/no_such_home.json", "does not exist"},
      {write("json", "{\"format\": \"chore-home\", "), "not valid JSON"},
      {write("deep", deep), "nested deeper than 32"},
      {write("type", "[1, 2, 3]"), "must be an object"},
      {write("format", "{\"version\": 1}"), "not a chore home file"},
      {write("version", version.dump()), "format version 2 is not supported"},
      {write("dup", dup.dump()), "used twice"},
      {write("outside", outside.dump()), "outside the bounds"},
      {write("normal", normal.dump()), "unit vector"},
      {write("unknown", unknown.dump()), "unknown field 'furniture'"},
      {write("nosolid", nosolid.dump()), "names no box"},
      {write("floor", floor.dump()), "must be 0"},
      {write("variant", variant.dump()), "used twice"},
  };
  for (const auto& [file, expect] : cases) {
    const CmdResult r = run("home check " + file);
    EXPECT_EQ(r.code, 2) << file << ": " << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << file << " said: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_LT(r.err.size(), 400u) << r.err;
  }
  // the same refusals where a mission would start, before the robot moves
  const CmdResult mission = run("run \"wipe the window\" --quiet --home " + kTmp + "/home_bad_dup.json");
  EXPECT_EQ(mission.code, 2);
  EXPECT_NE(mission.err.find("used twice"), std::string::npos) << mission.err;
  const CmdResult var = run("run \"wipe the window\" --quiet --variant nosuch");
  EXPECT_EQ(var.code, 2);
  EXPECT_NE(var.err.find("known: blocked"), std::string::npos) << var.err;
}

// The built-in home reads back as it was written: canonical form and digest are stable.
TEST(Homes, CanonicalFormRoundTrips) {
  const chore::home::Home h = chore::home::loadHome(kSrc + "/data/homes/home.json");
  const std::string copy = kTmp + "/home_roundtrip.json";
  chore::home::saveHome(h, copy);
  const chore::home::Home back = chore::home::loadHome(copy);
  EXPECT_EQ(chore::home::toJson(back), chore::home::toJson(h));
  EXPECT_EQ(back.digest, h.digest);
  EXPECT_EQ(h.digest.size(), 16u);
  ASSERT_NE(h.variant("blocked"), nullptr);
  EXPECT_EQ(h.worldSolids("blocked").size(), h.solids.size() + 1);
  EXPECT_TRUE(chore::home::geometryProblems(h).empty()) << chore::home::geometryProblems(h).front();
  for (const auto* s : h.ofClass("storage"))
    for (const char* tool : {"window_wiper", "broom", "mug_brush"}) EXPECT_EQ(s->tools.count(tool), 1u) << tool;
}

// Generated homes: the same seed gives the same file, and seeds 1-30 give homes that load with
// no overlapping boxes, a window, a floor, a mug on a table, a storage with the three tools, and
// doorways the robot passes in its carrying posture (1.42 m).
TEST(Homes, GeneratedHomesAreDeterministicAndHoldWhatTheChoresNeed) {
  ASSERT_EQ(run("home generate --seed 4 --out " + kTmp + "/gen4a.json").code, 0);
  ASSERT_EQ(run("home generate --seed 4 --out " + kTmp + "/gen4b.json").code, 0);
  ASSERT_EQ(run("home generate --seed 5 --out " + kTmp + "/gen5.json").code, 0);
  EXPECT_EQ(slurp(kTmp + "/gen4a.json"), slurp(kTmp + "/gen4b.json"));
  EXPECT_NE(slurp(kTmp + "/gen4a.json"), slurp(kTmp + "/gen5.json"));
  std::set<int> room_counts;
  for (unsigned long long seed = 1; seed <= 30; ++seed) {
    chore::home::GenerateOptions o;
    o.seed = seed;
    const chore::home::Home h = chore::home::generate(o);
    const auto problems = chore::home::geometryProblems(h);
    EXPECT_TRUE(problems.empty()) << "seed " << seed << ": " << problems.front();
    EXPECT_GE(h.ofClass("window").size(), 1u) << seed;
    EXPECT_EQ(h.ofClass("floor").size(), 1u) << seed;
    EXPECT_EQ(h.ofClass("mug").size(), 1u) << seed;
    EXPECT_EQ(h.ofClass("table").size(), 1u) << seed;
    ASSERT_EQ(h.ofClass("storage").size(), 1u) << seed;
    for (const char* tool : {"window_wiper", "broom", "mug_brush"}) EXPECT_NE(h.storageOf(tool), nullptr) << seed << " " << tool;
    for (const auto& d : h.doorways) EXPECT_GE(d.width, 1.6) << seed << " " << d.name;
    room_counts.insert(static_cast<int>(h.doorways.size()) + 1);
  }
  EXPECT_GE(room_counts.size(), 3u);  // several shapes, not one
  // bad options: exit 2
  EXPECT_EQ(run("home generate --seed 1 --rooms 9 --out " + kTmp + "/x.json").code, 2);
  EXPECT_EQ(run("home generate --seed -1 --out " + kTmp + "/x.json").code, 2);
  EXPECT_EQ(run("home generate --seed 1 --size 3x3 --out " + kTmp + "/x.json").code, 2);
  EXPECT_EQ(run("home generate --out " + kTmp + "/x.json").code, 2);
}

// The floor strokes in homes nobody tuned for.
// - Seed 14's floor begins beside the end of an inner wall: with only the arm checked, the first
//   lanes put the base in the next room and the broom's shaft through the wall (the wrist met it
//   with 700 N). No base pose of the plan may see its head across a wall.
// - No stroke is shorter than three poses on the floor.
// - Seed 13's first stroke ends beside the tool storage, where the head cannot be lifted and
//   moved on; while every later move started from there the plan covered 4 % of the floor.
// - The plan does not depend on what OMPL planned before it in the same process: a mission (which
//   plans its fetch drive first) plans what `chore plan tool` plans with the same seed (seed 3's
//   home: 69 % in the mission against 92 % from the command line before).
TEST(Homes, SweepPlansInGeneratedHomes) {
  auto crosses = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const json& box) {
    const Eigen::Vector2d c(box["center"][0].get<double>(), box["center"][1].get<double>());
    const Eigen::Vector2d h(0.5 * box["size"][0].get<double>(), 0.5 * box["size"][1].get<double>());
    for (int i = 0; i <= 100; ++i) {
      const Eigen::Vector2d p = a + (b - a) * (i / 100.0);
      if (((p - c).cwiseAbs() - h).maxCoeff() < 0) return true;
    }
    return false;
  };
  for (int seed : {13, 14}) {
    const std::string f = kTmp + "/sweep_gen" + std::to_string(seed) + ".json";
    ASSERT_EQ(run("home generate --seed " + std::to_string(seed) + " --out " + f).code, 0);
    const CmdResult r = run("plan tool --chore sweep_floor --home " + f + " --json -");
    ASSERT_EQ(r.code, 0) << r.err;
    const json j = json::parse(r.out);
    EXPECT_GE(j["coverage"].get<double>(), 0.9) << "seed " << seed;
    const json h = json::parse(slurp(f));
    int across = 0;
    for (const auto& pz : j["path"]) {
      const Eigen::Vector2d base(pz["base"][0].get<double>(), pz["base"][1].get<double>());
      const Eigen::Vector2d head(pz["contact"][0].get<double>(), pz["contact"][1].get<double>());
      for (const auto& b : h["boxes"])
        if (b["kind"] == "wall" && crosses(base, head, b)) ++across;
    }
    EXPECT_EQ(across, 0) << "seed " << seed << ": poses with the head across a wall from the base";
    // no stroke of fewer than three poses on the floor (seed 13 had 10 of one pose; lifting
    // straight after such a touch-down held the head back and the wrist went to the floor)
    int short_strokes = 0, run = 0;
    for (const auto& pz : j["path"]) {
      if (pz["in_contact"].get<bool>()) {
        ++run;
        continue;
      }
      short_strokes += run > 0 && run < 3;
      run = 0;
    }
    EXPECT_EQ(short_strokes, 0) << "seed " << seed;
  }
  const std::string f3 = kTmp + "/sweep_gen3.json";
  ASSERT_EQ(run("home generate --seed 3 --out " + f3).code, 0);
  const CmdResult p = run("plan tool --chore sweep_floor --home " + f3 + " --seed 1 --json -");
  ASSERT_EQ(p.code, 0) << p.err;
  const CmdResult m = run("run sweep_floor --home " + f3 + " --seed 1 --quiet --kill-controller-at 25 --json -");
  ASSERT_FALSE(m.out.empty()) << m.err;
  double planned = -1;
  const json mj = json::parse(m.out);
  for (const auto& ph : mj["phases"])
    if (ph["name"] == "plan") planned = ph.value("planned_coverage", -1.0);
  EXPECT_DOUBLE_EQ(planned, json::parse(p.out)["coverage"].get<double>());
}

// The broom in the L-shaped flat: its stand sits in a 1.3 m pocket between a shelf and the east
// wall, the robot's elbows 5 cm from the shelf at the pickup pose. Turning the hand to hold the
// broom head down moves the right arm alone (planner::carryPosture, the posture the carrying
// footprint holds): the left elbow stays where the footprint has it. With the torso free to
// twist (the IK's rest only, or the hierarchy's Cartesian target) the left elbow met the shelf,
// 38-71 N, and again as the first drive set off.
TEST(Homes, BroomPickupInTheLShapedFlatTouchesNothing) {
  const CmdResult m = run("run sweep_floor --home " + kSrc + "/tests/homes/l_shaped.json --seed 1 --quiet --kill-controller-at 32 --json -");
  ASSERT_FALSE(m.out.empty()) << m.err;
  const json j = json::parse(m.out);
  double grasp = -1;
  for (const auto& d : j["decisions"])
    if (d["detail"].value("action", "") == "grasped the tool") grasp = d["detail"]["hand_from_hang_point_m"].get<double>();
  EXPECT_GE(grasp, 0.0);
  EXPECT_LE(grasp, 0.3);
  int fetches = 0;
  for (const auto& p : j["phases"]) {
    if (p["name"] != "fetch_tool") continue;
    ++fetches;
    const json peaks = p.value("contact_peaks_N", json::object());
    for (auto it = peaks.begin(); it != peaks.end(); ++it)
      ADD_FAILURE() << p["name"] << ": " << it.key() << " pressed " << it.value() << " N";
  }
  EXPECT_EQ(fetches, 1);
  // nor on the first 4.6 s of the drive toward the first stroke, until the kill
  for (const auto& d : j["detections"]) EXPECT_NE(d["type"], "drive_contact") << d.dump();
}

// The top view names every object as text a printout keeps, and has a scale bar.
TEST(Homes, TopViewIsLabelled) {
  const std::string svg = kTmp + "/home_view.svg";
  ASSERT_EQ(run("home show " + kSrc + "/tests/homes/corridor.json --svg " + svg).code, 0);
  const std::string s = slurp(svg);
  const json h = json::parse(slurp(kSrc + "/tests/homes/corridor.json"));
  for (const auto& o : h["objects"]) EXPECT_NE(s.find(">" + o["name"].get<std::string>() + "</text>"), std::string::npos) << o["name"];
  EXPECT_NE(s.find("class=\"scalebar\""), std::string::npos);
  EXPECT_NE(s.find(">1 m</text>"), std::string::npos);
  EXPECT_NE(s.find("(east)"), std::string::npos);
  EXPECT_EQ(run("home show " + kSrc + "/tests/homes/corridor.json").code, 2);  // nothing to write
}

// A home nobody tuned for: the studio with its window in the west wall. "wipe the window"
// there fetches the wiper from its stand (the hand within the grasp tolerance of its hang
// point), wipes the west window and stows the tool; the log's summary names the home.
TEST(Homes, WindowMissionInTheStudio) {
  const CmdResult r = run("run \"wipe the window\" --quiet --json - --home " + kSrc + "/tests/homes/west_window.json");
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>()) << j["reason"];
  EXPECT_EQ(j["target"], "window");
  EXPECT_GE(j["coverage"].get<double>(), 0.95);
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  EXPECT_EQ(j["home"]["name"], "west_window");
  double grasp = -1;
  for (const auto& d : j["decisions"])
    if (d["detail"].value("action", "") == "grasped the tool") grasp = d["detail"]["hand_from_hang_point_m"].get<double>();
  EXPECT_GE(grasp, 0.0);
  EXPECT_LE(grasp, 0.3);
  for (const auto& p : j["phases"]) EXPECT_EQ(p["status"], "done") << p.dump();
}

// chore bench homes over one generated home and one chore: the table's contract fields, and a
// second run over the same --out reuses the results instead of running them again.
TEST(Homes, BenchHomesReportsSuccessPerChoreAndResumes) {
  const std::string out = kTmp + "/bench_homes_out";
  sh("rm -rf " + out);
  const CmdResult r = run("bench homes --seeds 2-2 --chores wipe_window --jobs 1 --out " + out + " --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["benchmark"], "homes");
  EXPECT_EQ(j["generated"], 1);
  ASSERT_TRUE(j["table"].contains("wipe_window"));
  for (const char* f : {"applicable", "feasible", "succeeded", "success_rate"}) EXPECT_TRUE(j["table"]["wipe_window"].contains(f)) << f;
  ASSERT_EQ(j["rows"].size(), 1u);
  const json& row = j["rows"][0];
  EXPECT_EQ(row["chore"], "wipe_window");
  if (row["feasible"].get<bool>()) {
    EXPECT_TRUE(row.contains("success"));
    EXPECT_EQ(row["success"].get<bool>(), row["cause"].get<std::string>().empty()) << row.dump();
  } else {
    EXPECT_FALSE(row["reason"].get<std::string>().empty());
  }
  EXPECT_NE(r.err.find("success (of feasible)"), std::string::npos) << r.err;
  // resumed: the same figures, nothing run again
  const CmdResult again = run("bench homes --seeds 2-2 --chores wipe_window --jobs 1 --out " + out + " --json -");
  ASSERT_EQ(again.code, 0) << again.err;
  const json j2 = json::parse(again.out);
  EXPECT_EQ(j2["table"], j["table"]);
  EXPECT_EQ(again.err.find("missions 1/1"), std::string::npos) << again.err;
  EXPECT_EQ(run("bench homes --seeds 3-1").code, 2);
  const CmdResult bad = run("bench homes --no-generated --chores nosuch");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("unknown chore"), std::string::npos) << bad.err;
}

// A scanned map as a home's belief: chore scene scan makes it, the home file names it, and the
// planner and a mission work in it (the floor found, the ceiling above the robot); a frame that
// puts the dock in a wall, bad options and bad scan options are input errors before the robot
// moves.
TEST(Homes, ScannedBeliefAndMapFrames) {
  const std::string scan = kTmp + "/homes_scan.bt", home = kTmp + "/homes_scanned.json";
  const CmdResult s = run("scene scan --out " + scan + " --step 0.02 --json -");
  ASSERT_EQ(s.code, 0) << s.err;
  const json sj = json::parse(s.out);
  EXPECT_GT(sj["rays"].get<long>(), 10000);
  EXPECT_GE(sj["poses"].size(), 6u);
  json h = builtIn();
  h["belief"] = {{"map", scan}};
  std::ofstream(home) << h.dump(2);
  const CmdResult p = run("plan base --home " + home + " --goal 2,6.8,1.57 --json -");
  ASSERT_EQ(p.code, 0) << p.err << p.out;
  const json pj = json::parse(p.out);
  EXPECT_EQ(pj["map_read"]["floor"], "estimated");
  EXPECT_NEAR(pj["map_read"]["floor_z"].get<double>(), 0.0, 0.025);
  EXPECT_GT(pj["map_read"]["floor_voxels_cleared"].get<long>(), 1000);
  // base paths in the scan, re-checked against the home's solids: none collides
  const CmdResult b = run("bench planner --map " + scan + " --home " + kSrc + "/data/homes/home.json --pairs 10 --log " + kTmp +
                          "/homes_ompl.log --json -");
  ASSERT_EQ(b.code, 0) << b.err;
  const json bj = json::parse(b.out);
  EXPECT_EQ(bj["success_rate"].get<double>(), 1.0);
  EXPECT_EQ(bj["truth"]["paths_colliding"].get<long>(), 0);
  EXPECT_GT(bj["truth"]["samples"].get<long>(), 1000);
  EXPECT_EQ(bj["map_read"]["floor"], "estimated");
  // ... and the check sees a collision where there is one: a map without the coffee table,
  // in the middle of the living room, plans through it
  json nt = builtIn();
  json kept = json::array();
  for (const auto& x : nt["boxes"])
    if (x["name"] != "coffee_table") kept.push_back(x);
  nt["boxes"] = kept;
  std::ofstream(kTmp + "/homes_no_table.json") << nt.dump(2);
  ASSERT_EQ(run("scene build --home " + kTmp + "/homes_no_table.json --out " + kTmp + "/homes_no_table.bt").code, 0);
  const CmdResult bt = run("bench planner --map " + kTmp + "/homes_no_table.bt --home " + kSrc + "/data/homes/home.json --pairs 30 --log " +
                           kTmp + "/homes_ompl.log --json -");
  EXPECT_EQ(bt.code, 1) << bt.err;
  EXPECT_GE(json::parse(bt.out)["truth"]["paths_colliding"].get<long>(), 1);
  const std::string log = kTmp + "/homes_scanned.lcm";
  const CmdResult m = run("run \"clean the mug\" --quiet --json - --home " + home + " --log " + log);
  ASSERT_EQ(m.code, 0) << m.err << m.out;
  // the same command, home and seed give the same log (the map's read times stay out of it)
  ASSERT_EQ(sh("mv " + log + " " + log + ".1").code, 0);
  ASSERT_EQ(run("run \"clean the mug\" --quiet --home " + home + " --log " + log).code, 0);
  EXPECT_EQ(sh("cmp -s " + log + " " + log + ".1").code, 0) << "two runs with the scanned belief logged different bytes";
  sh("rm -f " + log + " " + log + ".1");
  const json mj = json::parse(m.out);
  EXPECT_TRUE(mj["success"].get<bool>()) << mj["reason"];
  EXPECT_GE(mj["coverage"].get<double>(), 0.9);
  // (the drawn home's mission peaks at 14.6 N, the brush on the cup's inner wall; the scanned
  // belief may not press harder than that by more than 10 %)
  EXPECT_LE(mj["max_contact_force"].get<double>(), 16.0);
  // the map 3 m east of where it belongs: the dock lies in its west wall
  const CmdResult off = run("run \"clean the mug\" --quiet --map " + scan + " --map-origin 3,0,0");
  EXPECT_EQ(off.code, 2);
  EXPECT_NE(off.err.find("dock"), std::string::npos) << off.err;
  EXPECT_NE(off.err.find("map-origin"), std::string::npos) << off.err;
  // the same in the home file's belief
  h["belief"] = {{"map", scan}, {"origin", {3, 0, 0}}};
  std::ofstream(kTmp + "/homes_scanned_off.json") << h.dump(2);
  EXPECT_EQ(run("run \"clean the mug\" --quiet --home " + kTmp + "/homes_scanned_off.json").code, 2);
  for (const char* bad : {"--map-origin 1,2", "--map-origin 0,0,7", "--unknown maybe", "--floor-clearance 2", "--speckle -1", "--floor-z x"})
    EXPECT_EQ(run(std::string("plan base --goal 2,6.8,1.57 --map ") + scan + " " + bad).code, 2) << bad;
  h["belief"] = {{"map", scan}, {"unknown", "sometimes"}};
  std::ofstream(kTmp + "/homes_scanned_bad.json") << h.dump(2);
  const CmdResult hb = run("home check " + kTmp + "/homes_scanned_bad.json");
  EXPECT_EQ(hb.code, 2);
  EXPECT_NE(hb.err.find("belief.unknown"), std::string::npos) << hb.err;
  for (const char* bad : {"--fov 400,10", "--step 0", "--height 3", "--poses 50,50", "--noise -1"})
    EXPECT_EQ(run(std::string("scene scan --out ") + kTmp + "/homes_x.bt " + bad).code, 2) << bad;
  EXPECT_EQ(run("scene scan --out " + kTmp + "/homes_x.txt").code, 2);
}
