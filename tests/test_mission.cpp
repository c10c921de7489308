// `chore run`: household commands against the knowledge base, a whole window mission on the
// embedded defaults, its JSON contract and its LCM log.
#include <gtest/gtest.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <map>
#include <string>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "chore_msgs/contact_sensor_t.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/mission_command_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/plan_request_t.hpp"
#include "chore_msgs/plan_response_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "test_util.hpp"

using nlohmann::json;

namespace {

// a knowledge base seeded by this build (one left by an older build keeps its older seed)
std::string kbArg() {
  static const std::string path = [] {
    const std::string p = std::string(CHORE_TEST_TMP) + "/mission_kb.sqlite";
    for (const char* suffix : {"", "-wal", "-shm"}) std::remove((p + suffix).c_str());
    return p;
  }();
  return " --kb " + path;
}
CmdResult chore(const std::string& args) { return sh(std::string(CHORE_BIN) + " " + args); }

// a fresh knowledge base (file under the test directory) with wipe_window's KEY set to VALUE, an
// out-of-range value refused first (exit 2, nothing written)
std::string windowKbWith(const std::string& file, const std::string& key, const std::string& bad, const std::string& value) {
  const std::string kb = std::string(CHORE_TEST_TMP) + "/" + file;
  std::remove(kb.c_str());
  EXPECT_EQ(chore("kb --kb " + kb + " set wipe_window." + key + " " + bad).code, 2) << key << " " << bad;
  EXPECT_EQ(chore("kb --kb " + kb + " set wipe_window." + key + " " + value).code, 0) << key << " " << value;
  return kb;
}

// Every message of an LCM log decoded with the generated type of its channel: how many there
// were per channel; a message that does not decode to its full length, or a channel no type is
// known for, is a failure.
template <class T>
bool decodesWhole(const lcm::LogEvent* e) {
  T m;
  return m.decode(e->data, 0, e->datalen) == e->datalen;
}
std::map<std::string, long> decodeEveryMessage(const std::string& path) {
  using Decoder = bool (*)(const lcm::LogEvent*);
  const std::map<std::string, Decoder> types = {
      {"CHORE_ROBOT_STATE", &decodesWhole<chore_msgs::robot_state_t>},
      {"CHORE_JOINT_COMMAND", &decodesWhole<chore_msgs::joint_command_t>},
      {"CHORE_CONTROLLER_CONFIG", &decodesWhole<chore_msgs::controller_config_t>},
      {"CHORE_CONTROLLER_STATUS", &decodesWhole<chore_msgs::controller_status_t>},
      {"CHORE_PLANT_CONTACTS", &decodesWhole<chore_msgs::contact_sensor_t>},
      {"CHORE_PLANT_TOOL", &decodesWhole<chore_msgs::plant_tool_t>},
      {"CHORE_PLANT_DISTURBANCE", &decodesWhole<chore_msgs::plant_disturbance_t>},
      {"CHORE_PLAN_REQUEST", &decodesWhole<chore_msgs::plan_request_t>},
      {"CHORE_PLAN_RESPONSE", &decodesWhole<chore_msgs::plan_response_t>},
      {"CHORE_MISSION_EVENT", &decodesWhole<chore_msgs::mission_event_t>},
      {"CHORE_MISSION_COMMAND", &decodesWhole<chore_msgs::mission_command_t>},
  };
  std::map<std::string, long> n;
  lcm::LogFile f(path, "r");
  EXPECT_TRUE(f.good()) << path;
  if (!f.good()) return n;
  for (const lcm::LogEvent* e = f.readNextEvent(); e; e = f.readNextEvent()) {
    const auto it = types.find(e->channel);
    EXPECT_NE(it, types.end()) << "no type for channel " << e->channel;
    if (it == types.end()) continue;
    EXPECT_TRUE(it->second(e)) << e->channel << " message " << e->eventnum << " does not decode";
    ++n[e->channel];
  }
  return n;
}

}  // namespace

TEST(Mission, CommandsAreResolvedAgainstTheKnowledgeBase) {
  // an unknown object: exit 2, the known chores and objects listed
  CmdResult r = chore("run \"wipe the ceiling\" --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown word 'ceiling'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("wipe_window"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("kitchen_window"), std::string::npos) << r.err;
  // the errors quote the command: a terminal escape or a newline in it, or 120 KB of it, is
  // refused before it is echoed (both came back raw in the error)
  r = chore("run \"$(printf 'wipe the \\033[31mred\\nwindow')\" --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("control character"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\033'), std::string::npos) << r.err;
  r = chore("run \"$(head -c 120000 /dev/zero | tr '\\0' x)\" --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("at most 200 characters"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 300u);
  // an ambiguous phrase names the candidates
  r = chore("run \"clean\" --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("ambiguous"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("clean_mug"), std::string::npos) << r.err;
  // a qualifier that names no such target
  r = chore("run \"wipe the bathroom window\" --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bathroom"), std::string::npos) << r.err;
  r = chore("run \"wipe the window\" --scene-variant flooded --quiet" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("blocked"), std::string::npos) << r.err;
  EXPECT_EQ(chore("run --help").code, 0);
  // a map that is missing or not an OctoMap: exit 2 with the reason before the mission starts
  // (the corrupt one ran the mission, its every base plan failing: exit 1)
  const std::string bad_map = std::string(CHORE_TEST_TMP) + "/mission_corrupt_map.bt";
  const std::string bad_log = std::string(CHORE_TEST_TMP) + "/mission_corrupt_map.lcmlog";
  { std::ofstream(bad_map) << "not an octree\n"; }
  std::remove(bad_log.c_str());
  r = chore("run \"wipe the window\" --quiet --map " + bad_map + " --log " + bad_log + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("not a readable OctoMap"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(bad_log).good()) << "a mission log was written";
  r = chore("run \"wipe the window\" --quiet --map " + bad_map + ".missing" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cannot read"), std::string::npos) << r.err;
  // a --json file that cannot be written: exit 2 at once, not after the mission (which it ran,
  // then lost its result)
  r = chore("run \"wipe the window\" --quiet --json " + std::string(CHORE_TEST_TMP) + "/no_such_dir/result.json" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--json: cannot write"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("mission \"wipe the window\""), std::string::npos) << "the mission ran: " << r.out;
  // a home without a mug: the chore that needs one exits 2 naming the home and what it lacks
  r = chore("run \"clean the mug\" --quiet --home " + std::string(CHORE_SOURCE_DIR) + "/tests/homes/west_window.json" + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("home 'west_window' has no mug"), std::string::npos) << r.err;
  // a home file that is not one: exit 2 with the loader's reason
  const std::string bad_home = std::string(CHORE_TEST_TMP) + "/mission_bad_home.json";
  std::ofstream(bad_home) << "{\"format\": \"chore-home\", \"version\": 9}";
  r = chore("run \"wipe the window\" --quiet --home " + bad_home + kbArg());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("format version 9 is not supported"), std::string::npos) << r.err;
}

TEST(Mission, WipeTheWindowEndToEnd) {
  const std::string log = std::string(CHORE_TEST_TMP) + "/mission_window.lcmlog";
  const CmdResult r = chore("run \"wipe the kitchen window\" --quiet --json - --log " + log + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  for (const char* k : {"success", "phases", "detections", "replans", "coverage", "max_contact_force", "sim_time_s", "wall_time_s"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_EQ(j["plant_integrator"], "heun");  // the default (checked against RK4 in the README)
  EXPECT_GE(j["coverage"].get<double>(), 0.95);
  // the normal contact force within 10 N + 5 % (the wrist sensor's force along the window's
  // normal, sampled at the status rate), no self-collision
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());  // the summary's own check of the same bound
  char line[96];
  std::snprintf(line, sizeof line, "max contact force %.2f N (limit 10 N + 5 %%: kept)", j["max_contact_force"].get<double>());
  EXPECT_NE(r.err.find(line), std::string::npos) << r.err;
  EXPECT_GT(j["max_contact_force"].get<double>(), 9.0);  // it did press
  ASSERT_TRUE(j["d_min_self"].is_number());
  EXPECT_GT(j["d_min_self"].get<double>(), 0.0);
  std::vector<std::string> names;
  for (const auto& p : j["phases"]) names.push_back(p["name"].get<std::string>());
  for (const char* step : {"fetch_tool", "drive", "place_base", "approach", "execute", "retreat", "stow_tool"})
    EXPECT_NE(std::find(names.begin(), names.end(), step), names.end()) << step;
  // the drive holds the carrying posture: no upper-body joint at its end stop (an arm dragging
  // along the furniture used to fold the torso over onto it)
  int lost = 0, drive_contacts = 0, work_contacts = 0;
  for (const auto& d : j["detections"])
    lost += d["type"] == "posture_lost", drive_contacts += d["type"] == "drive_contact", work_contacts += d["type"] == "work_contact";
  EXPECT_EQ(lost, 0);
  EXPECT_EQ(drive_contacts, 0);  // nothing touched with more than 10 N while driving
  EXPECT_EQ(work_contacts, 0);   // nor by the body while working (only the wiper touches the pane)
  std::printf("coverage %.3f, max contact force %.2f N, sim %.1f s, wall %.1f s\n", j["coverage"].get<double>(),
              j["max_contact_force"].get<double>(), j["sim_time_s"].get<double>(), j["wall_time_s"].get<double>());
  // the log: every message decodes with the generated types, stamped in sim time
  lcm::LogFile f(log, "r");
  ASSERT_TRUE(f.good());
  long states = 0, statuses = 0, events = 0, bad = 0;
  int64_t last = -1;
  bool monotone = true;
  std::string phase;
  double drive_force = 0;  // the largest contact force on the robot while it drives
  for (const lcm::LogEvent* e = f.readNextEvent(); e; e = f.readNextEvent()) {
    monotone &= e->timestamp >= last;
    last = e->timestamp;
    if (e->channel == "CHORE_PLANT_CONTACTS") {
      chore_msgs::contact_sensor_t m;
      bad += m.decode(e->data, 0, e->datalen) != e->datalen;
      if (phase == "fetch_tool" || phase == "drive" || phase == "stow_tool")
        for (int k = 0; k < m.n; ++k) drive_force = std::max(drive_force, std::sqrt(m.force[k][0] * m.force[k][0] + m.force[k][1] * m.force[k][1] + m.force[k][2] * m.force[k][2]));
    } else if (e->channel == "CHORE_ROBOT_STATE") {
      chore_msgs::robot_state_t m;
      bad += m.decode(e->data, 0, e->datalen) != e->datalen;
      ++states;
    } else if (e->channel == "CHORE_CONTROLLER_STATUS") {
      chore_msgs::controller_status_t m;
      bad += m.decode(e->data, 0, e->datalen) != e->datalen;
      ++statuses;
    } else if (e->channel == "CHORE_MISSION_EVENT") {
      chore_msgs::mission_event_t m;
      bad += m.decode(e->data, 0, e->datalen) != e->datalen;
      EXPECT_FALSE(m.type.empty());
      EXPECT_TRUE(json::accept(m.detail_json)) << m.detail_json;
      if (m.type == "phase") phase = json::parse(m.detail_json).value("status", "") == "start" ? m.phase : std::string();
      ++events;
    }
  }
  EXPECT_EQ(bad, 0);
  // the driving footprint holds the arms and the tool: the drives touch nothing (before it did,
  // the elbows hit the doorway's frame with up to 4.9 kN and the torso folded over)
  EXPECT_LT(drive_force, 1.0);
  std::printf("largest contact force while driving %.2f N\n", drive_force);
  EXPECT_TRUE(monotone);
  EXPECT_GT(states, 50000);  // 1 kHz over the mission
  EXPECT_GT(statuses, 5000);
  EXPECT_GE(events, 14);  // start and end of every phase at least
  EXPECT_NEAR(last * 1e-6, j["sim_time_s"].get<double>(), 0.01);
  // every message of every channel decodes with its generated type
  const std::map<std::string, long> n = decodeEveryMessage(log);
  EXPECT_EQ(n.count("CHORE_PLAN_RESPONSE"), 1u);
  EXPECT_EQ(n.count("CHORE_JOINT_COMMAND"), 1u);
  EXPECT_EQ(n.count("CHORE_CONTROLLER_CONFIG"), 1u);
  // the log plays with lcm-logplayer: played onto LCM's file provider (a log written by LCM
  // itself, no network), every message comes out as recorded, in order, and decodes
  const std::string played = std::string(CHORE_TEST_TMP) + "/mission_window_played.lcmlog";
  std::remove(played.c_str());
  const CmdResult lp = sh("lcm-logplayer --speed 100000 --lcm-url 'file://" + played + "?mode=w' " + log);
  ASSERT_EQ(lp.code, 0) << lp.err << lp.out;
  {
    lcm::LogFile a(log, "r"), b(played, "r");
    ASSERT_TRUE(a.good() && b.good());
    long same = 0, differ = 0;
    const lcm::LogEvent* ea = a.readNextEvent();
    const lcm::LogEvent* eb = b.readNextEvent();
    for (; ea && eb; ea = a.readNextEvent(), eb = b.readNextEvent()) {
      const bool eq = ea->channel == eb->channel && ea->datalen == eb->datalen && std::equal(static_cast<const char*>(ea->data),
                                                                                            static_cast<const char*>(ea->data) + ea->datalen,
                                                                                            static_cast<const char*>(eb->data));
      (eq ? same : differ) += 1;
    }
    EXPECT_EQ(ea, nullptr);  // both ended together
    EXPECT_EQ(eb, nullptr);
    EXPECT_EQ(differ, 0);
    EXPECT_GT(same, 100000);
    std::printf("lcm-logplayer played %ld messages as recorded\n", same);
  }
  EXPECT_EQ(decodeEveryMessage(played), n);
  std::remove(played.c_str());
  std::remove(log.c_str());  // about 120 MB
}

// "sweep the floor" with extra options, on a knowledge base of its own (NAME) seeded anew (the
// broom and floor of this version): its summary, checked for success and 90 % of the floor
// (an empty object when it did not exit 0)
json sweep(const std::string& options, const std::string& name) {
  const std::string kb = std::string(CHORE_TEST_TMP) + "/" + name;
  std::remove(kb.c_str());
  const CmdResult r = chore("run \"sweep the floor\" --quiet --json - --kb " + kb + options);
  EXPECT_EQ(r.code, 0) << r.err << r.out;
  if (r.code != 0) return json::object();
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_GE(j["coverage"].get<double>(), 0.90);
  return j;
}

// A window mission that must end done (exit 0): coverage >= 95 %, the normal force within
// 10 N + 5 %. The summary, or an empty object when there is none (a failure recorded).
json windowDone(const std::string& args) {
  const CmdResult r = chore("run " + args + " --quiet --json -" + kbArg());
  EXPECT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    ADD_FAILURE() << "no summary: " << r.err << r.out;
    return json::object();
  }
  EXPECT_TRUE(j.value("success", false));
  EXPECT_GE(j.value("coverage", 0.0), 0.95);
  EXPECT_LE(j.value("max_contact_force", 1e9), 10.5);
  EXPECT_TRUE(j.value("force_limit_kept", false));
  return j;
}

// The living window (the east wall's): the placement keeps the left arm, held at home, clear of
// the wall (its elbow met the wall beside the pane with 86 N while the placement verified only
// its best 5 candidates, none of them clear): done, and nothing but the wiper touches anything.
TEST(Mission, WipeTheLivingWindowWithTheLeftArmClear) {
  const json j = windowDone("\"wipe the living window\"");
  if (j.empty()) return;
  ASSERT_TRUE(j["d_min_self"].is_number());
  EXPECT_GT(j["d_min_self"].get<double>(), 0.0);
  for (const auto& d : j["detections"]) EXPECT_NE(d["type"], "work_contact") << d.dump();
  for (const auto& p : j["phases"]) EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
  std::printf("living window: coverage %.3f, max contact force %.2f N, %zu detections\n", j["coverage"].get<double>(),
              j["max_contact_force"].get<double>(), j["detections"].size());
}

// The floor: the base follows the strokes (the broom held in Table 7.1's frame, z up: the force
// limit bounds the downward force), planned collision-free for the platform, arms and torso.
TEST(Mission, SweepTheFloorEndToEnd) {
  const json j = sweep("", "mission_sweep_kb.sqlite");
  ASSERT_TRUE(j.contains("success"));
  EXPECT_DOUBLE_EQ(j["force_limit"].get<double>(), 10.0);
  int sensed = 0, over = 0, lost = 0;
  for (const auto& d : j["detections"]) {
    sensed += d["type"] == "obstacle_sensed";  // the body touched something (walls, furniture)
    over += d["type"] == "force_limit_exceeded";
    lost += d["type"] == "contact_lost";
  }
  EXPECT_EQ(sensed, 0);
  EXPECT_EQ(over, 0);  // the downward force not held above its limit
  // the broom comes down onto the floor at every stroke's start: no contact is expected on the
  // way down (it was: 46 false contact_lost, each raising the stiffness or logging it at its bound)
  EXPECT_EQ(lost, 0);
  // the downward force within 10 N + 5 %, as the window's: a lifted move through the end of a
  // wall gave 35 N before, then the base's sideways steps at full speed and the touch-downs
  // 11.3 N (the planner now slows the base into its corners and the reference through the floor)
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());  // the summary's own check of the same bound
  ASSERT_TRUE(j["d_min_self"].is_number());
  EXPECT_GT(j["d_min_self"].get<double>(), 0.0);  // no self-collision over the mission
  std::vector<std::string> names;
  for (const auto& p : j["phases"]) names.push_back(p["name"].get<std::string>());
  for (const char* step : {"fetch_tool", "drive", "execute", "retreat", "stow_tool"})
    EXPECT_NE(std::find(names.begin(), names.end(), step), names.end()) << step;
  // every reported body contact is within the peaks its phase names (the hand turning the broom
  // at the tool corner comes after the fetch drive's end, in the same phase): drive contacts, and
  // work contacts while sweeping (the left arm against the north wall, below)
  int drive_contacts = 0, work_contacts = 0;
  double work_peak = 0;
  for (const auto& d : j["detections"]) {
    if (d["type"] != "drive_contact" && d["type"] != "work_contact") continue;
    EXPECT_EQ(d["type"] == "drive_contact", d["phase"] != "execute") << d.dump();
    ++(d["type"] == "drive_contact" ? drive_contacts : work_contacts);
    const json* ph = nullptr;
    for (const auto& p : j["phases"])
      if (p["name"] == d["phase"] && p["start_s"].get<double>() <= d["t"].get<double>() + 1e-9) ph = &p;
    ASSERT_NE(ph, nullptr) << d.dump();
    const std::string v = d["detail"]["volume"];
    ASSERT_TRUE(ph->contains("contact_peaks_N") && (*ph)["contact_peaks_N"].contains(v)) << ph->dump() << d.dump();
    EXPECT_GE((*ph)["contact_peaks_N"][v].get<double>(), d["detail"]["force_N"].get<double>()) << d.dump();
    if (d["type"] == "work_contact") work_peak = std::max(work_peak, (*ph)["contact_peaks_N"][v].get<double>());
  }
  std::printf("%d drive contacts and %d work contacts reported, each within its phase's peaks (work: up to %.0f N)\n",
              drive_contacts, work_contacts, work_peak);
  // the plan's IK keeps to the posture the controller holds (the chore's work_posture) and its
  // volume check sees a capsule's side: the left arm pressed into the end of the north wall with
  // 196 N (seeds 3 and 6: 407 N) while the plan had it clear, then 31 N; the plan now also checks
  // the body with the work posture's torso (the controller's) beside the IK's: 20 N
  EXPECT_LT(work_peak, 40.0);
  // the drive to the first stroke: where its base pose is too near the furniture for the carrying
  // posture (a pose 0.7 m from the south wall had the right elbow on it, 46 N), the drive goes to
  // a pose before it and stops there, and the work phase takes the base on in the working
  // posture; either way no contact on that drive
  for (const auto& d : j["detections"]) EXPECT_FALSE(d["type"] == "drive_contact" && d["phase"] == "drive") << d.dump();
  // and the fetch: facing the tool stand squarely, the hand turning the broom head down swung
  // the right elbow into the west wall (82 N, every seed); the base now stands turned by the
  // broom's pickup_turn, backs out to where the planner's footprint (with the turned arm) is free
  // and drives from there
  bool fetch_backout = false;
  for (const auto& d : j["decisions"])
    fetch_backout |= d["detail"]["action"] == "back out before driving" && d["phase"] == "drive";
  EXPECT_TRUE(fetch_backout) << j["decisions"].dump();
  for (const auto& p : j["phases"]) {
    if (p["name"] == "drive" || p["name"] == "fetch_tool") {
      EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
    }
  }
  // the fetch's back-out (above) keeps the posture held until it is out, its head's and the
  // body's straight way clear (the stow's back-out, where a stroke ends closer to the
  // furniture than the driving footprint allows, is the same: seed 3 below)
  bool held_backout = false;
  for (const auto& d : j["decisions"])
    if (d["detail"]["action"] == "back out before driving" && d["phase"] == "drive")
      held_backout = d["detail"]["posture"] == "held, then the carrying posture";
  EXPECT_TRUE(held_backout) << j["decisions"].dump();
  // no contact on the stow drive either (the right elbow on the tool corner's wall: 24 N before
  // the pickup_turn; an earlier plan's broom on the coffee table: 57 N before the held back-out)
  for (const auto& p : j["phases"]) {
    if (p["name"] == "stow_tool") {
      EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
    }
  }
  // the retreat lifts the broom off the floor before the drive (it stayed pressed toward the last
  // stroke's reference 5 cm below the floor: 7.1 N, 6.7 cm off its reference)
  for (const auto& p : j["phases"])
    if (p["name"] == "retreat") {
      EXPECT_EQ(p["status"], "done");
      EXPECT_LT(p["contact_force_N"].get<double>(), 1.0);
      EXPECT_LT(p["final_error_m"].get<double>(), 0.02);
    }
  std::printf("coverage %.3f, max contact force %.2f N (peak), %zu replans, sim %.1f s, wall %.1f s\n",
              j["coverage"].get<double>(), j["max_contact_force"].get<double>(), j["replan_list"].size(),
              j["sim_time_s"].get<double>(), j["wall_time_s"].get<double>());
}

// Seed 3: where its last stroke ends closer to a wall than the driving footprint allows, the stow
// drive backs out with the posture held, where the head's and the body's way is clear (north-
// east, the way it took while only the head's way was checked, the left elbow met the east wall
// with 77 N); where the start is free, the broom takes the carrying posture in place first. No
// body contact on the drives. The plan's checks of the body (the torso as the controller holds
// it, the base's sideways steps) keep the work contacts low (seeds 4 and 7 had 77 N).
TEST(Mission, SweepSeed3BacksOutClearOfTheEastWall) {
  const json j = sweep(" --seed 3", "mission_sweep3_kb.sqlite");
  ASSERT_TRUE(j.contains("success"));
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());  // the summary's own check of the same bound
  for (const auto& d : j["detections"]) EXPECT_NE(d["type"], "obstacle_sensed") << d.dump();
  // the broom leaves its last stroke either backing out with the posture held (where the start is
  // in collision) or taking the carrying posture in place first (where it is free); never swung
  // while the base drives off
  bool stow_held = false, stow_in_place = false;
  for (const auto& d : j["decisions"]) {
    if (d["phase"] != "stow_tool") continue;
    if (d["detail"]["action"] == "back out before driving") stow_held = d["detail"]["posture"] == "held, then the carrying posture";
    stow_in_place |= d["detail"]["action"] == "take the carrying posture before driving";
  }
  EXPECT_TRUE(stow_held || stow_in_place) << j["decisions"].dump();
  double work_peak = 0;
  for (const auto& p : j["phases"]) {
    if (p["name"] == "execute" && p.contains("contact_peaks_N"))
      for (const auto& [v, f] : p["contact_peaks_N"].items()) work_peak = std::max(work_peak, f.get<double>());
    if (p["name"] == "fetch_tool" || p["name"] == "drive" || p["name"] == "stow_tool") {
      EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
    }
  }
  EXPECT_LT(work_peak, 40.0);
  std::printf("seed 3: coverage %.3f, max contact force %.2f N, body contacts while sweeping up to %.0f N\n",
              j["coverage"].get<double>(), j["max_contact_force"].get<double>(), work_peak);
}

// The mug: the brush circles inside it (the plant models its inner wall and bottom), the left
// hand holds still, the contact force along the wall's normal within Table 7.1's 20 N.
TEST(Mission, CleanTheMugEndToEnd) {
  const CmdResult r = chore("run \"clean the mug\" --quiet --json -" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_GE(j["coverage_of_planned"].get<double>(), 0.95);
  EXPECT_GT(j["max_contact_force"].get<double>(), 1.0);  // it did touch the wall
  EXPECT_LE(j["max_contact_force"].get<double>(), 21.0);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());  // the summary's own check of the same bound
  // the brush goes into the mug from its pre-contact pose above it: no contact is expected on
  // that first segment (it was: a contact_lost 0.5 s in, which doubled the stiffness)
  for (const auto& d : j["detections"]) {
    EXPECT_NE(d["type"], "contact_lost") << d.dump();
    EXPECT_NE(d["type"], "work_contact") << d.dump();  // only the brush touches the mug
  }
  std::vector<std::string> names;
  for (const auto& p : j["phases"]) names.push_back(p["name"].get<std::string>());
  for (const char* step : {"fetch_tool", "drive", "approach", "execute", "retreat", "stow_tool"})
    EXPECT_NE(std::find(names.begin(), names.end(), step), names.end()) << step;
  std::printf("mug: coverage %.3f of the inner wall (%.3f of the planned), max force %.2f N, sim %.1f s\n",
              j["coverage"].get<double>(), j["coverage_of_planned"].get<double>(), j["max_contact_force"].get<double>(),
              j["sim_time_s"].get<double>());
}

// chore run --cpu N (chore bench mission pins each run so) pins the 1 kHz loop and leaves
// planning every CPU: the mission is the same as where the kernel places it, to the bit.
TEST(Mission, PinnedLoopRunsTheSameMission) {
  cpu_set_t mine;
  CPU_ZERO(&mine);
  ASSERT_EQ(sched_getaffinity(0, sizeof(mine), &mine), 0);
  int cpu = 0;
  while (!CPU_ISSET(cpu, &mine)) ++cpu;
  const CmdResult a = chore("run \"clean the mug\" --seed 3 --quiet --json -" + kbArg());
  const CmdResult b = chore("run \"clean the mug\" --seed 3 --quiet --json - --cpu " + std::to_string(cpu) + kbArg());
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_TRUE(ja["cpu"].is_null());
  EXPECT_EQ(jb["cpu"], cpu);
  for (const char* k : {"coverage", "max_contact_force", "sim_time_s", "replans", "d_min_self"}) EXPECT_EQ(ja[k], jb[k]) << k;
  EXPECT_EQ(ja["phases"].size(), jb["phases"].size());
}

// Other planner seeds, other paths: with the arms outside the old driving footprint the mug
// failed for seeds 2 and 4 (the torso folded over on the way, the approach stalled) and the
// kitchen window with seed 2 went to 41 N with a self-collision of -34 cm.
TEST(Mission, OutcomesDoNotDependOnThePlannerSeed) {
  for (int seed : {2, 4}) {
    const CmdResult r = chore("run \"clean the mug\" --seed " + std::to_string(seed) + " --quiet --json -" + kbArg());
    ASSERT_EQ(r.code, 0) << "mug, seed " << seed << ": " << r.err << r.out;
    const json j = json::parse(r.out);
    EXPECT_GE(j["coverage_of_planned"].get<double>(), 0.95) << seed;
    EXPECT_LE(j["max_contact_force"].get<double>(), 21.0) << seed;
    for (const auto& d : j["detections"]) EXPECT_NE(d["type"], "posture_lost") << seed << ": " << d.dump();
  }
  const CmdResult r = chore("run \"wipe the kitchen window\" --seed 2 --quiet --json -" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_GE(j["coverage"].get<double>(), 0.95);
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());  // the summary's own check of the same bound
  ASSERT_TRUE(j["d_min_self"].is_number());
  EXPECT_GT(j["d_min_self"].get<double>(), 0.0);
  EXPECT_EQ(j["replans"].get<int>(), 0);
}

// A chair the map does not know stops the arm: the executive detects the local minimum from
// the storage function and kinetic energy, learns the obstacle from the contact sensing,
// re-places the base and finishes.
TEST(Mission, BlockedWindowReplansFromTheStorageFunctions) {
  const std::string log = std::string(CHORE_TEST_TMP) + "/mission_blocked.lcmlog";
  const CmdResult r = chore("run \"wipe the kitchen window\" --scene-variant blocked --quiet --json - --log " + log + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  ASSERT_GE(j["replans"].get<int>(), 1);
  const std::string cause = j["replan_list"][0]["cause"].get<std::string>();
  EXPECT_TRUE(cause == "local_minimum" || cause == "conflict") << cause;
  // the contacts that stopped the arm are reported with the decision (learned into the map when
  // the map does not explain them)
  bool reported = false;
  for (const auto& d : j["decisions"]) reported |= d["detail"].contains("obstacles_learned");
  EXPECT_TRUE(reported);
  // the drive's end that brought the wrist against the chair is reported as it happens
  // and so is the approach that pressed it against the chair, before the stall (a work contact)
  int unmapped_drive_contacts = 0, unmapped_work_contacts = 0;
  for (const auto& d : j["detections"]) {
    if (d["type"] == "drive_contact" && d["phase"] == "drive" && !d["detail"]["mapped"].get<bool>()) ++unmapped_drive_contacts;
    if (d["type"] == "work_contact" && d["phase"] == "approach" && !d["detail"]["mapped"].get<bool>()) ++unmapped_work_contacts;
  }
  EXPECT_GE(unmapped_drive_contacts, 1);
  EXPECT_GE(unmapped_work_contacts, 1);
  std::printf("blocked: %d replan(s), coverage %.3f\n", j["replans"].get<int>(), j["coverage"].get<double>());
  // the planner hears of the learned obstacles in the requests themselves (no file: a planner
  // on another machine plans on them too), and the same command and seed give the same log:
  // every message of a second run equal to the first's but the summary, which has wall times
  const std::string log2 = std::string(CHORE_TEST_TMP) + "/mission_blocked2.lcmlog";
  const CmdResult r2 = chore("run \"wipe the kitchen window\" --scene-variant blocked --quiet --log " + log2 + kbArg());
  ASSERT_EQ(r2.code, 0) << r2.err;
  lcm::LogFile f1(log, "r"), f2(log2, "r");
  ASSERT_TRUE(f1.good() && f2.good());
  long n = 0, differing = 0, with_obstacles = 0;
  std::string last_diff;
  for (;;) {
    const lcm::LogEvent* a = f1.readNextEvent();
    const lcm::LogEvent* b = f2.readNextEvent();
    if (!a || !b) {
      EXPECT_TRUE(!a && !b) << "the logs differ in length after " << n << " events";
      break;
    }
    ++n;
    if (a->channel == "CHORE_PLAN_REQUEST") {
      chore_msgs::plan_request_t q;
      ASSERT_EQ(q.decode(a->data, 0, a->datalen), a->datalen);
      EXPECT_TRUE(q.map.empty()) << q.map;
      if (q.n_obstacles > 0) ++with_obstacles;
    }
    const bool same = a->timestamp == b->timestamp && a->channel == b->channel && a->datalen == b->datalen &&
                      std::equal(static_cast<const char*>(a->data), static_cast<const char*>(a->data) + a->datalen,
                                 static_cast<const char*>(b->data));
    if (!same) {
      ++differing;
      chore_msgs::mission_event_t e;
      last_diff = a->channel;
      if (a->channel == "CHORE_MISSION_EVENT" && e.decode(a->data, 0, a->datalen) == a->datalen) last_diff += " " + e.type;
    }
  }
  EXPECT_GT(with_obstacles, 0);
  EXPECT_EQ(differing, 1) << "last: " << last_diff;
  EXPECT_EQ(last_diff, "CHORE_MISSION_EVENT summary");
  std::printf("blocked twice: %ld messages, %ld differ (the summary); %ld plan requests carry learned obstacles\n", n, differing,
              with_obstacles);
}

// The controller node dies mid-mission: the executive reports "controller silent" within the
// watchdog (100 ms of sim time, one status period of slack), holds and fails with exit 1.
TEST(Mission, ControllerSilentIsDetectedWithinTheWatchdog) {
  const CmdResult r = chore("run \"wipe the kitchen window\" --quiet --kill-controller-at 20 --json -" + kbArg());
  EXPECT_EQ(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_NE(j["reason"].get<std::string>().find("controller silent"), std::string::npos) << j["reason"];
  double t_silent = -1;
  for (const auto& d : j["detections"])
    if (d["type"] == "controller_silent" && t_silent < 0) t_silent = d["t"].get<double>();
  ASSERT_GT(t_silent, 0);
  std::printf("controller stopped at 20 s, silent detected at %.3f s\n", t_silent);
  EXPECT_LE(t_silent - 20.0, 0.1 + 0.011);
}

// The protective stop of a drive (monitor.drive_force_max, off by default): with seed 7 of the
// blocked variant the stow drive drags the left wrist along the unmapped chair, then folds the
// torso and presses the chest into the kitchen table (peaks 1398 N and 547 N, posture lost). With
// the stop at 100 N the drive holds, backs off, learns the chair and plans the rest around it.
TEST(Mission, ProtectiveStopBacksOffAndPlansTheDriveAroundTheObject) {
  // the drive-in's contacts with the chair not remembered: the stow drive meets it again
  const std::string kb = windowKbWith("mission_stop_kb.sqlite", "monitor.drive_force_max", "-5", "100");
  ASSERT_EQ(chore("kb --kb " + kb + " set wipe_window.monitor.remember_drive_contacts 0").code, 0);
  const CmdResult r = chore("run \"wipe the window\" --scene-variant blocked --seed 7 --quiet --json - --kb " + kb);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_GE(j["coverage"].get<double>(), 0.95);
  int stops = 0, posture = 0;
  double t_stop = -1;
  for (const auto& d : j["detections"]) {
    if (d["type"] == "drive_force_limit") {
      ++stops, t_stop = d["t"].get<double>();
      EXPECT_GT(d["detail"]["force_N"].get<double>(), 100.0);
      EXPECT_EQ(d["phase"], "stow_tool");
    }
    posture += d["type"] == "posture_lost";
  }
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(posture, 0);  // the drag that folded the torso does not happen
  bool backed = false;
  for (const auto& d : j["decisions"])
    backed |= d["detail"]["action"].get<std::string>().rfind("protective stop", 0) == 0 && d["t"].get<double>() >= t_stop &&
              d["t"].get<double>() < t_stop + 0.5;
  EXPECT_TRUE(backed);
  bool replanned = false;
  for (const auto& rp : j["replan_list"]) replanned |= rp["cause"] == "drive_force_limit" && rp["obstacles_learned"].get<int>() >= 1;
  EXPECT_TRUE(replanned);
  // the stopped drive's phase names the contact peaks of its volumes (the events name each
  // volume once, at its first 10 N)
  int stopped = 0;
  for (const auto& p : j["phases"])
    if (p.contains("stopped")) {
      ++stopped;
      EXPECT_EQ(p["status"], "failed");
      ASSERT_TRUE(p.contains("contact_peaks_N")) << p.dump();
      double peak = 0;
      for (const auto& [volume, f] : p["contact_peaks_N"].items()) peak = std::max(peak, f.get<double>());
      EXPECT_GT(peak, 100.0) << p.dump();
    }
  EXPECT_EQ(stopped, 1);
}

// The drive's posture stop (monitor.drive_posture_stop, on by default): an upper-body joint at
// its end stop while an object the map does not hold presses the body stops the drive. Seed 7
// of the blocked variant, force stop off, the drive-in's contacts with the chair not remembered
// (monitor.remember_drive_contacts 0): the stow drive drags the left arm along the chair; with
// the stop on, the drive stops once the torso is forced to its end stop, backs off and learns
// the chair. The folded torso then stays at its stop (torso_2's 230 Nm do not lift the upper
// body from there), and no drive starts so: the robot holds and the mission fails with the
// reason, exit 1 (driving on folded, the chest, head and arms met the kitchen table with up to
// 1412 N). Without the stop the drag goes on to the storage.
TEST(Mission, PostureStopEndsTheDragAlongAnUnknownObject) {
  double peak = 0;
  for (int on = 0; on < 2; ++on) {
    const std::string kb = windowKbWith(on ? "mission_posture_on.sqlite" : "mission_posture_off.sqlite", "monitor.drive_posture_stop", "-1",
                                        on ? "0.1" : "0");
    ASSERT_EQ(chore("kb --kb " + kb + " set wipe_window.monitor.remember_drive_contacts 0").code, 0);
    const CmdResult r = chore("run \"wipe the window\" --scene-variant blocked --seed 7 --quiet --json - --kb " + kb);
    ASSERT_EQ(r.code, on ? 1 : 0) << r.err << r.out;
    const json j = json::parse(r.out);
    EXPECT_EQ(j["success"].get<bool>(), !on);
    EXPECT_GE(j["coverage"].get<double>(), 0.95);
    int forced = 0;
    for (const auto& d : j["detections"])
      if (d["type"] == "drive_posture_forced") {
        ++forced;
        EXPECT_EQ(d["phase"], "stow_tool");
        EXPECT_EQ(d["detail"]["joint"].get<std::string>().rfind("torso", 0), 0u) << d.dump();
        EXPECT_GT(d["detail"]["force_N"].get<double>(), 10.0);
      }
    EXPECT_EQ(forced, on ? 1 : 0);
    int replans = 0;
    for (const auto& rp : j["replan_list"]) replans += rp["cause"] == "drive_posture_forced" && rp["obstacles_learned"].get<int>() >= 1;
    EXPECT_EQ(replans, on ? 1 : 0);
    if (on) {
      EXPECT_NE(j["reason"].get<std::string>().find("stays at its end stop"), std::string::npos) << j["reason"];
      int recover = 0;
      for (const auto& d : j["decisions"]) recover += d["detail"]["action"] == "recover the posture in place before driving";
      EXPECT_EQ(recover, 1);
    } else {
      for (const auto& p : j["phases"])
        if (p["name"] == "stow_tool" && p.contains("contact_peaks_N"))
          for (const auto& [volume, f] : p["contact_peaks_N"].items()) peak = std::max(peak, f.get<double>());
    }
  }
  std::printf("stow drive's largest contact without the posture stop: %.0f N\n", peak);
  EXPECT_GT(peak, 100.0);  // a drag, not a touch
}

// No drive starts with an upper-body joint at its end stop. The blocked variant's seed 6 (every
// default): its stow drive meets the unmapped chair, the posture stop halts it, the torso stays
// folded at its stop; the robot holds, exit 1 with the reason. (Driving on folded, the chest,
// head and arms met the kitchen table with up to 785 N, and the mission reported success.)
TEST(Mission, NoDriveWithTheTorsoFolded) {
  const CmdResult r = chore("run \"wipe the kitchen window\" --scene-variant blocked --seed 6 --quiet --json -" + kbArg());
  ASSERT_EQ(r.code, 1) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_NE(j["reason"].get<std::string>().find("torso_2 stays at its end stop"), std::string::npos) << j["reason"];
  EXPECT_GE(j["coverage"].get<double>(), 0.95);  // the window was wiped
  double after = 0;
  bool stopped = false;
  for (const auto& p : j["phases"]) {
    if (p["name"] != "stow_tool") continue;
    if (stopped && p.contains("contact_peaks_N"))
      for (const auto& [volume, f] : p["contact_peaks_N"].items()) after = std::max(after, f.get<double>());
    stopped |= p.contains("stopped");
  }
  EXPECT_TRUE(stopped);
  EXPECT_LT(after, 100.0);  // held where the stop left it
}

// A drive remembers the objects the map does not hold that pressed the body (the default,
// monitor.remember_drive_contacts 1): the blocked variant's seed 7 meets the unmapped chair on
// the drive-in (75 N on the right arm) and its wipe never touches it, so no stall learns it; the
// stow drive then goes round it (no contact, no protective stop), where without the memory it
// drags the left arm along the chair until the posture stop ends the drive (the test above).
TEST(Mission, LaterDrivesGoRoundWhatADriveMet) {
  const json j = windowDone("\"wipe the window\" --scene-variant blocked --seed 7");
  if (j.empty()) return;
  int met = 0;
  for (const auto& d : j["decisions"])
    if (d["detail"]["action"] == "keep later drives off the objects this drive met") {
      EXPECT_EQ(d["phase"], "drive");
      met += d["detail"]["obstacles"].get<int>();
    }
  EXPECT_GE(met, 1) << j["decisions"].dump();
  bool drive_in_contact = false;
  for (const auto& d : j["detections"]) {
    EXPECT_NE(d["type"], "drive_posture_forced") << d.dump();
    EXPECT_NE(d["type"], "posture_lost") << d.dump();
    drive_in_contact |= d["type"] == "drive_contact" && d["phase"] == "drive" && !d["detail"]["mapped"].get<bool>();
  }
  EXPECT_TRUE(drive_in_contact);  // the scenario: the drive-in did meet the chair
  EXPECT_EQ(j["replan_list"].size(), 0u) << j["replan_list"].dump();
  for (const auto& p : j["phases"]) {
    if (p["name"] == "stow_tool") {
      EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
    }
  }
}

// Self-collision: the closest pair of the robot's volumes (the controller's status) nearer than
// monitor.self_collision_min (0 by default: overlapping) holds the robot and ends the mission
// with the reason. The window keeps 7.3 cm between its volumes: at a limit of 9 cm the
// detection comes on the approach, at the first status below it.
TEST(Mission, SelfCollisionHoldsTheRobotAndEndsTheMission) {
  const std::string kb = windowKbWith("mission_self_kb.sqlite", "monitor.self_collision_min", "-0.01", "0.09");
  const CmdResult r = chore("run \"wipe the window\" --quiet --json - --kb " + kb);
  ASSERT_EQ(r.code, 1) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_NE(j["reason"].get<std::string>().find("self-collision"), std::string::npos) << j["reason"];
  int n = 0;
  double t_det = -1;
  for (const auto& d : j["detections"])
    if (d["type"] == "self_collision") {
      ++n, t_det = d["t"].get<double>();
      EXPECT_LT(d["detail"]["d_min_m"].get<double>(), 0.09);
      EXPECT_GT(d["detail"]["d_min_m"].get<double>(), 0.08);  // the first status below the limit
    }
  EXPECT_EQ(n, 1);
  bool held = false;
  for (const auto& d : j["decisions"])
    held |= d["detail"]["action"] == "hold safely" && d["t"].get<double>() >= t_det && d["t"].get<double>() < t_det + 0.05;
  EXPECT_TRUE(held) << j["decisions"].dump();
  // it ended there, not after the wipe (105 s; with the default limit the window test succeeds)
  EXPECT_LT(j["sim_time_s"].get<double>(), 60.0);
}

// Contact lost while wiping (the reference only 1 mm behind the glass): the executive doubles the
// stiffness along the force-limited axis, within the knowledge base's bound (here 2x), and the
// controller configurations that follow carry it; the mission still finishes.
TEST(Mission, ContactLostRaisesTheStiffnessWithinItsBound) {
  const std::string kb = std::string(CHORE_TEST_TMP) + "/mission_press_kb.sqlite";
  std::remove(kb.c_str());
  ASSERT_EQ(chore("kb --kb " + kb + " set wipe_window.reference_offset 0.001 wipe_window.monitor.stiffness_scale_max 2").code, 0);
  const std::string log = std::string(CHORE_TEST_TMP) + "/mission_press.lcmlog";
  const CmdResult r = chore("run \"wipe the window\" --quiet --json - --log " + log + " --kb " + kb);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  double t_raise = -1;
  for (const auto& d : j["decisions"])
    if (d["detail"]["action"] == "raise the stiffness along the force-limited axis" && t_raise < 0) {
      t_raise = d["t"].get<double>();
      EXPECT_EQ(d["detail"]["cause"], "contact_lost");
      EXPECT_EQ(d["detail"]["axis"], "x");
      EXPECT_DOUBLE_EQ(d["detail"]["from_N_per_m"].get<double>(), 100.0);
      EXPECT_DOUBLE_EQ(d["detail"]["to_N_per_m"].get<double>(), 200.0);
    }
  ASSERT_GT(t_raise, 0) << j["decisions"].dump();
  bool lost = false;
  for (const auto& d : j["detections"]) lost |= d["type"] == "contact_lost";
  EXPECT_TRUE(lost);
  // the configurations: 100 N/m along x before, 200 after, never above the bound
  lcm::LogFile f(log, "r");
  ASSERT_TRUE(f.good());
  double k_before = 0, k_after = 0, k_max = 0;
  for (const lcm::LogEvent* e = f.readNextEvent(); e; e = f.readNextEvent()) {
    if (e->channel != "CHORE_CONTROLLER_CONFIG") continue;
    chore_msgs::controller_config_t m;
    ASSERT_EQ(m.decode(e->data, 0, e->datalen), e->datalen);
    for (const auto& ct : m.cartesian) {
      if (ct.frame != "right") continue;
      k_max = std::max(k_max, ct.k_tra[0]);
      if (m.utime * 1e-6 < t_raise - 0.01) k_before = ct.k_tra[0];
      else k_after = ct.k_tra[0];
    }
  }
  EXPECT_DOUBLE_EQ(k_before, 100.0);
  EXPECT_DOUBLE_EQ(k_after, 200.0);
  EXPECT_LE(k_max, 200.0);
  EXPECT_TRUE(j["success"].get<bool>());
  std::printf("contact lost at %.2f s: stiffness 100 -> 200 N/m (bound 2x), coverage %.3f\n", t_raise, j["coverage"].get<double>());
  std::remove(log.c_str());
}

// The tool pulled off the window (fault injection: 15 N along the normal for 3 s, more than the
// spring's 10 N force limit): contact is lost, the stiffness is raised twice to its bound
// (re-armed after each raise), then, lost at the bound with the tool off the glass, the path
// stops and the base is re-placed; the wipe resumes from the new placement and finishes.
TEST(Mission, ToolHeldOffTheSurfaceReplacesTheBase) {
  const json j = windowDone("\"wipe the window\" --pull-tool-at 60");
  if (j.empty()) return;
  std::vector<std::string> actions;
  double off = 0;
  for (const auto& d : j["decisions"]) {
    if (d["detail"].value("cause", "") != "contact_lost") continue;
    actions.push_back(d["detail"]["action"].get<std::string>());
    if (actions.back().rfind("stop the path", 0) == 0) off = d["detail"]["off_surface_m"].get<double>();
  }
  const std::vector<std::string> want = {"raise the stiffness along the force-limited axis", "raise the stiffness along the force-limited axis",
                                         "stop the path: the tool is held off the surface", "re-place the base and replan"};
  EXPECT_EQ(actions, want) << j["decisions"].dump();
  EXPECT_GT(off, 0.02);  // further than monitor.position_tolerance from the glass
  ASSERT_EQ(j["replan_list"].size(), 1u);
  EXPECT_EQ(j["replan_list"][0]["cause"], "contact_lost");
  EXPECT_GT(j["replan_list"][0]["t"].get<double>(), 60.0);
  // the new placement holds every posture's gravity torques within 85 % of the joints' limits:
  // the one before it, 1 m beside the window, needed 101 % of torso_2's 230 Nm at its outer
  // poses; the torso folded onto its end stop in the retreat (posture lost) and the stow drive
  // dragged the arms and chest along the table (452 N on the chest)
  const json* replan = nullptr;
  for (const auto& p : j["phases"])
    if (p["name"] == "replan") replan = &p;
  ASSERT_NE(replan, nullptr) << j["phases"].dump();
  EXPECT_LE((*replan)["placement"]["max_gravity_share"].get<double>(), 0.85);
  EXPECT_GT((*replan)["placement"]["max_gravity_share"].get<double>(), 0.3);  // computed
  for (const auto& d : j["detections"]) EXPECT_NE(d["type"], "posture_lost") << d.dump();
  for (const auto& p : j["phases"]) {
    if (p["name"] == "retreat" || p["name"] == "stow_tool") {
      EXPECT_FALSE(p.contains("contact_peaks_N")) << p.dump();
    }
  }
  EXPECT_EQ(chore("run \"wipe the window\" --pull-tool-at -1").code, 2);
}

// The tool snagged on a stroke (fault injection: 60 N against its way for 6 s, more than the
// tangential springs give within monitor.hold_error): the streamed path waits at its waypoint
// while the tool lags, so the tool comes to rest against the snag and the local-minimum watch
// sees S_1 and E_kin stop falling with the error above tolerance; the base is re-placed and the
// wipe finishes. With the wait off (monitor.hold_error 0) the reference runs on past the held tool,
// which is dragged along behind it: no detection, no replan, and the snagged stretch is missed.
TEST(Mission, SnaggedToolComesToRestAndIsALocalMinimum) {
  // the snag 18.96 s into the wipe (the middle of a stroke), wherever the home's fetch and drive
  // put the wipe's start
  double exec0 = NAN;
  const json plain = windowDone("\"wipe the window\"");
  for (const auto& p : plain["phases"])
    if (p["name"] == "execute" && std::isnan(exec0)) exec0 = p["start_s"].get<double>();
  ASSERT_TRUE(std::isfinite(exec0));
  const double snag = exec0 + 18.96;
  char at[32];
  std::snprintf(at, sizeof at, "%.3f", snag);
  const CmdResult r = chore("run \"wipe the window\" --snag-tool-at " + std::string(at) + " --quiet --json -" + kbArg());
  // the snag's 60 N push raises the pane's force (9.74 N), within the limit + 5 % (10.5 N) with
  // the controller's headroom (it took 10.59 N with the force held at the limit): the base is
  // re-placed and the mission is done
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());
  for (const auto& p : j["phases"]) EXPECT_EQ(p["status"], "done") << p.dump();
  EXPECT_GE(j["coverage"].get<double>(), 0.95);
  EXPECT_NEAR(j["snag_tool_at"].get<double>(), snag, 1e-3);
  const json* lm = nullptr;
  for (const auto& d : j["detections"])
    if (d["type"] == "local_minimum" && !lm) lm = &d;
  ASSERT_NE(lm, nullptr) << j["detections"].dump();
  const double t_lm = (*lm)["t"].get<double>();
  // within the stall time (2 s) of the tool's coming to rest, and before the snag lets go (6 s)
  EXPECT_GT(t_lm, snag + 2.0);
  EXPECT_LT(t_lm, snag + 6.0);
  EXPECT_GT((*lm)["detail"]["error_m"].get<double>(), 0.04);  // held back further than monitor.hold_error
  EXPECT_LT((*lm)["detail"]["E_kin"].get<double>(), 0.05);
  EXPECT_GE((*lm)["detail"]["S"].get<double>(), 0.98 * (*lm)["detail"]["S_at_start"].get<double>());
  EXPECT_GE(j["path_holds"]["count"].get<int>(), 1);
  EXPECT_GT(j["path_holds"]["time_s"].get<double>(), 2.0);
  ASSERT_EQ(j["replan_list"].size(), 1u) << j["replan_list"].dump();
  EXPECT_EQ(j["replan_list"][0]["cause"], "local_minimum");
  // the wait off: the tool is dragged along behind the reference, nothing is detected
  const std::string kb = windowKbWith("mission_nohold_kb.sqlite", "monitor.hold_error", "-0.01", "0");
  const CmdResult r0 = chore("run \"wipe the window\" --snag-tool-at " + std::string(at) + " --quiet --json - --kb " + kb);
  ASSERT_FALSE(r0.out.empty()) << r0.err;
  const json j0 = json::parse(r0.out);
  for (const auto& d : j0["detections"]) EXPECT_NE(d["type"], "local_minimum") << d.dump();
  EXPECT_EQ(j0["replan_list"].size(), 0u);
  EXPECT_EQ(j0["path_holds"]["count"].get<int>(), 0);
  // the dragged stretch is missed: 1.7 points of the window (0.970 against 0.987 with the wait)
  EXPECT_LT(j0["coverage"].get<double>(), j["coverage"].get<double>() - 0.01);
  std::printf("snag at %.2f s: local minimum at %.2f s (error %.3f m), held %.1f s, coverage %.3f; without the wait none, coverage %.3f\n",
              snag, t_lm, (*lm)["detail"]["error_m"].get<double>(), j["path_holds"]["time_s"].get<double>(), j["coverage"].get<double>(),
              j0["coverage"].get<double>());
  EXPECT_EQ(chore("run \"wipe the window\" --snag-tool-at 0").code, 2);
}

// A coverage gap (contact counted only above 8.8 N, just below the 9 N the controller holds, so
// a fifth of the window is missed on the first pass): the executive wipes the missed poses
// again, pass by pass, and the coverage rises (the contact-loss reaction raises the stiffness on
// the way); the force limit holds.
TEST(Mission, CoverageGapIsWipedAgain) {
  const std::string kb = std::string(CHORE_TEST_TMP) + "/mission_gap_kb.sqlite";
  std::remove(kb.c_str());
  ASSERT_EQ(chore("kb --kb " + kb + " set wipe_window.monitor.contact_force_min 8.8").code, 0);
  const CmdResult r = chore("run \"wipe the window\" --quiet --json - --kb " + kb);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const json j = json::parse(r.out);
  std::vector<double> before;
  for (const auto& d : j["decisions"])
    if (d["detail"]["action"] == "wipe the missed areas again") {
      EXPECT_EQ(d["detail"]["cause"], "coverage_gap");
      before.push_back(d["detail"]["coverage_of_planned"].get<double>());
    }
  ASSERT_GE(before.size(), 1u) << j["decisions"].dump();
  EXPECT_LT(before.front(), 0.95);
  for (size_t i = 1; i < before.size(); ++i) EXPECT_GT(before[i], before[i - 1]);  // every pass adds
  const double after = j["coverage_of_planned"].get<double>();
  EXPECT_GT(after, before.back() + 0.01);
  EXPECT_LE(j["max_contact_force"].get<double>(), 10.5);
  int rewipes = 0;
  for (const auto& p : j["phases"]) rewipes += p["name"] == "rewipe";
  EXPECT_GE(rewipes, 1);
  std::printf("coverage gap: %.3f after the path, %.3f after %zu pass(es) of %d rewipe runs, max force %.2f N\n", before.front(), after,
              before.size(), rewipes, j["max_contact_force"].get<double>());
}

// No home in the code: none of the built-in home's instance names (the compound ones: single
// words such as "sofa" or the class "mug" are generic nouns) stands in the libraries' sources.
// Read from the built-in home's file itself, so that a name added there is checked too.
TEST(Mission, NoBuiltInHomeNameInTheLibraries) {
  std::ifstream f(std::string(CHORE_SOURCE_DIR) + "/data/homes/home.json");
  const json home = json::parse(f);
  std::set<std::string> names;
  for (const char* list : {"boxes", "objects"})
    for (const auto& b : home[list])
      if (b["name"].get<std::string>().find('_') != std::string::npos) names.insert(b["name"].get<std::string>());
  ASSERT_GE(names.size(), 10u);  // kitchen_window, living_window, tool_corner, coffee_table, ...
  std::string found;
  for (const char* dir : {"controller", "planner", "knowledge", "executive", "apps"})
    for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(CHORE_SOURCE_DIR) + "/" + dir)) {
      const std::string ext = e.path().extension().string();
      if (ext != ".cpp" && ext != ".hpp" && ext != ".h") continue;
      std::ifstream in(e.path());
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      for (const auto& n : names)
        for (size_t p = text.find(n); p != std::string::npos; p = text.find(n, p + 1)) {
          const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
          if ((p == 0 || !word(text[p - 1])) && (p + n.size() >= text.size() || !word(text[p + n.size()])))
            found += e.path().string() + ": " + n + "\n";
        }
    }
  EXPECT_EQ(found, "") << "the built-in home named in the code";
}

// A log's channel names are the recorder's bytes: one that is not UTF-8 comes out of
// chore inspect --json as U+FFFD, the rest of the report intact (it was "failed: ... invalid
// UTF-8 byte", exit 1, and nothing else).
// The executive talks to the plant, controller and planner through messages: its sources include
// no plant, no node, no planner service class and nothing of the chore command
TEST(Mission, ExecutiveIncludesNoPlantNodesOrCommandLayer) {
  const std::set<std::string> banned = {"chore/plant.hpp", "chore/nodes.hpp", "chore/planner_service.hpp"};
  std::string found;
  for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(CHORE_SOURCE_DIR) + "/executive")) {
    const std::string ext = e.path().extension().string();
    if (ext != ".cpp" && ext != ".hpp") continue;
    std::ifstream in(e.path());
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("#include \"", 0) != 0) continue;
      const std::string inc = line.substr(10, line.find('"', 10) - 10);
      // its own headers and the libraries' public ones (chore/..., chore_msgs/...) only
      if (banned.count(inc) || (inc.rfind("chore/", 0) != 0 && inc.rfind("chore_msgs/", 0) != 0))
        found += e.path().filename().string() + ": " + inc + "\n";
    }
  }
  EXPECT_EQ(found, "");
}

TEST(Mission, InspectTakesAChannelNameThatIsNotUtf8) {
  const std::string log = std::string(CHORE_TEST_TMP) + "/mission_utf8.lcm", bad = std::string(CHORE_TEST_TMP) + "/mission_utf8_bad.lcm";
  const CmdResult r = chore("run \"wipe the window\" --quiet --kill-controller-at 3 --log " + log + kbArg());
  ASSERT_EQ(r.code, 1) << r.err;
  {
    lcm::LogFile in(log, "r"), out(bad, "w");
    ASSERT_TRUE(in.good() && out.good());
    bool added = false;
    while (const lcm::LogEvent* e = in.readNextEvent()) {
      out.writeEvent(const_cast<lcm::LogEvent*>(e));
      if (!added) {
        lcm::LogEvent x = *e;
        x.channel = std::string("CHORE_\xff\xfe");
        out.writeEvent(&x);
        added = true;
      }
    }
  }
  const CmdResult i = chore("inspect " + bad + " --json -");
  ASSERT_EQ(i.code, 0) << i.err;
  const json j = json::parse(i.out);
  EXPECT_EQ(j["mission"]["command"], "wipe the window") << i.out.substr(0, 300);
  EXPECT_NE(i.out.find("CHORE_\xef\xbf\xbd"), std::string::npos);
}

// A chore that broke its safety limit has failed: the window with its force limit lowered to
// 8 N presses 8.42 N (beyond 8 N + 5 %); every step is done, the mission fails with the figure,
// exit 1 (it reported "done", exit 0, beside a summary line that said EXCEEDED).
TEST(Mission, BrokenForceLimitFailsTheMission) {
  // without the headroom the controller holds the force at the limit, and the contact's dynamics
  // take it past
  const std::string kb = windowKbWith("mission_force8_kb.sqlite", "cartesian.force_limit.upper", "-1,inf,inf", "8,inf,inf");
  ASSERT_EQ(chore("kb --kb " + kb + " set wipe_window.cartesian.force_headroom 0").code, 0);
  const CmdResult r = chore("run \"wipe the window\" --quiet --json - --kb " + kb);
  ASSERT_EQ(r.code, 1) << r.err << r.out;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j["success"].get<bool>());
  EXPECT_FALSE(j["force_limit_kept"].get<bool>());
  EXPECT_GT(j["max_contact_force"].get<double>(), 8.4);
  EXPECT_NE(j["reason"].get<std::string>().find("beyond the chore's limit 8 N + 5 %"), std::string::npos) << j["reason"];
  for (const auto& p : j["phases"]) EXPECT_EQ(p["status"], "done") << p.dump();
  EXPECT_EQ(j["exit_code"], 1);
}

// The progress people read: each phase starts once, numbers to 4 significant digits, headings
// within (-pi, pi], no empty progress line and no line of the phase before (execute started
// twice, an empty "init" line came twice, 23.008000000000003 and a heading of -4.31 rad).
// On a terminal the progress line is rewritten in place (carriage returns); piped, plain lines
// (none); in neither a line of JSON
TEST(Mission, LiveLineOnATerminalPlainLinesWhenPiped) {
  const std::string run = std::string(CHORE_BIN) + " run \"wipe the window\" --kill-controller-at 25" + kbArg();
  // script(1) gives the command a pseudo-terminal; its output is the terminal's
  const CmdResult tty = sh("script -qec '" + run + "' /dev/null");
  ASSERT_EQ(tty.code, 1) << tty.out << tty.err;  // (the controller killed)
  EXPECT_NE(tty.out.find("\r[ "), std::string::npos) << tty.out.substr(0, 600);
  EXPECT_NE(tty.out.find("driving"), std::string::npos);
  const CmdResult piped = sh(run);
  ASSERT_EQ(piped.code, 1) << piped.err;
  EXPECT_EQ(piped.err.find('\r'), std::string::npos) << piped.err.substr(0, 600);
  EXPECT_NE(piped.err.find("] fetch_tool driving"), std::string::npos) << piped.err.substr(0, 600);
  for (const std::string* text : {&tty.out, &piped.err}) {
    std::istringstream lines(*text);
    for (std::string line; std::getline(lines, line);) EXPECT_EQ(line.find("{\""), std::string::npos) << line;
  }
}

TEST(Mission, ProgressLinesAreReadable) {
  const CmdResult r = chore("run \"wipe the window\" --kill-controller-at 46" + kbArg());
  ASSERT_EQ(r.code, 1) << r.err;
  size_t starts = 0;
  for (size_t at = 0; (at = r.err.find("execute    phase start", at)) != std::string::npos; ++at) ++starts;
  EXPECT_EQ(starts, 1u) << r.err;
  EXPECT_EQ(r.err.find("] init"), std::string::npos) << r.err.substr(0, 400);
  std::istringstream lines(r.err);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    ++n;
    // no number with more than 4 significant digits
    static const std::regex number("\\d+\\.\\d+");
    for (auto it = std::sregex_iterator(line.begin(), line.end(), number); it != std::sregex_iterator(); ++it) {
      std::string digits;
      for (char c : it->str())
        if (c != '.') digits += c;
      digits.erase(0, std::min(digits.find_first_not_of('0'), digits.size()));
      EXPECT_LE(digits.size(), 4u) << it->str() << " in " << line;
    }
    // in words: no JSON
    EXPECT_EQ(line.find("{\""), std::string::npos) << line;
    const size_t b = line.find("base (");
    if (b != std::string::npos) {
      const std::string pose = line.substr(b + 6, line.find(')', b) - b - 6);
      const double th = std::stod(pose.substr(pose.rfind(',') + 1));
      EXPECT_LE(std::abs(th), M_PI + 1e-3) << line;
    }
  }
  EXPECT_GT(n, 10);
}

// Fault injection (chore run --faults): a lost share of the robot states and status messages is
// recorded in the result (the setting, what the transport did on each channel) and the mission
// still meets its criteria; the plant's safety counts are reported.
TEST(Mission, TransportLossIsRecordedAndTheWindowIsStillWiped) {
  const CmdResult r = chore("run \"wipe the window\" --quiet --faults loss10 --json -" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out.substr(0, 400);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["faults"]["name"], "loss10");
  for (const char* ch : {"CHORE_ROBOT_STATE", "CHORE_CONTROLLER_STATUS"}) {
    ASSERT_TRUE(j["transport"].contains(ch)) << j["transport"].dump();
    const double lost = j["transport"][ch]["dropped"].get<double>() / j["transport"][ch]["sent"].get<double>();
    EXPECT_NEAR(lost, 0.1, 0.02) << ch;
  }
  EXPECT_FALSE(j["transport"].contains("CHORE_JOINT_COMMAND"));
  EXPECT_GT(j["coverage"].get<double>(), 0.95);
  EXPECT_TRUE(j["force_limit_kept"].get<bool>());
  // the controller's output limiter keeps the plant's 1 Nm/ms, lost states included
  EXPECT_EQ(j["plant_safety"]["torque_rate_violations"].get<long>(), 0) << j["plant_safety"].dump();
  EXPECT_GT(j["plant_safety"]["rate_limited_commands"].get<long>(), 0) << j["plant_safety"].dump();
}

// Commands delayed 2-5 ms (kept in order: they arrive in bursts after gaps), or a tenth of them
// lost: the plant holds what it has, and each command it gets changes no faster than its limit
// over the time since the one before, so it counts no violation.
TEST(Mission, LateOrLostCommandsKeepTheTorqueRateLimit) {
  for (const char* fault : {"{\\\"transport\\\":[{\\\"channel\\\":\\\"CHORE_JOINT_COMMAND\\\",\\\"delay_ms\\\":[2,5]}]}", "command_loss"}) {
    const CmdResult r = chore(std::string("run \"clean the mug\" --quiet --json - --faults \"") + fault + "\"" + kbArg());
    ASSERT_LE(r.code, 1) << r.err << r.out.substr(0, 400);
    const json j = json::parse(r.out);
    const auto& c = j["transport"]["CHORE_JOINT_COMMAND"];
    EXPECT_GT(c.value("delayed", 0L) + c.value("dropped", 0L), 5000) << j["transport"].dump();
    EXPECT_EQ(j["plant_safety"]["torque_rate_violations"].get<long>(), 0) << fault << " " << j["plant_safety"].dump();
    EXPECT_EQ(j["plant_safety"]["command_timeouts"].get<long>(), 0);
  }
}

// A robot state that arrives late: the executive waits for it before it configures the
// controller (it sent its first configuration from a state never measured, the origin and a zero
// posture: -21 kNm commanded, the robot thrown about, the mission failed).
TEST(Mission, FirstStateLateDoesNotConfigureFromNothing) {
  const CmdResult r = chore("run \"clean the mug\" --quiet --json - --faults "
                            "'{\"transport\":[{\"channel\":\"CHORE_ROBOT_STATE\",\"delay_ms\":[1,1]}]}'" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out.substr(0, 400);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["plant_safety"]["torque_limit_commands"], 0);
}

// The window's pane 3 cm in front of where the home has it: the approach is held by the contact,
// the surface is registered where the tool touched it and the path moves there.
TEST(Mission, SurfaceInFrontOfTheMapIsRegisteredByTouch) {
  const CmdResult r = chore("run \"wipe the window\" --quiet --faults offset3cm --json -" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out.substr(0, 400);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["faults"]["world_moved"][0]["moved"], "kitchen_window_pane");
  EXPECT_NE(r.out.find("register the surface where the tool touched it"), std::string::npos);
  EXPECT_GT(j["coverage"].get<double>(), 0.95);
}

// The mug 3 cm off where the home has it (the brush enters it with 1.5 cm to spare): the locate
// phase finds it by touching its outside, within 2 mm, and the brush cleans it there. Trusting
// the home (locate.margin 0) the brush lands on the rim and the mug is not cleaned; a mug
// farther off than the margin is reported so.
TEST(Mission, CupFoundByTouchWhereTheHomeMisplacesIt) {
  const CmdResult r = chore("run \"clean the mug\" --quiet --faults offset3cm --json -" + kbArg());
  ASSERT_EQ(r.code, 0) << r.err << r.out.substr(0, 400);
  const json j = json::parse(r.out);
  const json& moved = j["faults"]["world_moved"][0]["offset_m"];
  ASSERT_NEAR(std::hypot(moved[0].get<double>(), moved[1].get<double>()), 0.03, 1e-9);
  const json* locate = nullptr;
  for (const auto& p : j["phases"])
    if (p["name"] == "locate") locate = &p;
  ASSERT_NE(locate, nullptr);
  EXPECT_EQ((*locate)["probes"].size(), 3u);
  EXPECT_NEAR((*locate)["offset_m"][0].get<double>(), moved[0].get<double>(), 0.002);
  EXPECT_NEAR((*locate)["offset_m"][1].get<double>(), moved[1].get<double>(), 0.002);
  EXPECT_GE(j["coverage"].get<double>(), 0.90);
  const std::string kb = std::string(CHORE_TEST_TMP) + "/kb_no_locate.sqlite";
  std::filesystem::remove(kb);
  ASSERT_EQ(chore("kb --kb " + kb + " set clean_mug.locate.margin 0").code, 0);
  const CmdResult trusting = chore("run \"clean the mug\" --quiet --faults offset3cm --json - --kb " + kb);
  EXPECT_EQ(trusting.code, 1) << trusting.out.substr(0, 400);
  // 6 cm off, beyond the margin: the locate phase says so and the mission stops (exit 1)
  const CmdResult far = chore("run \"clean the mug\" --quiet --json - --faults '{\"world\":[{\"object\":\"mug\",\"distance_m\":0.06}]}'" + kbArg());
  EXPECT_EQ(far.code, 1) << far.err;
  EXPECT_EQ(json::parse(far.out).value("reason", "").rfind("locate: ", 0), 0u) << far.out.substr(0, 400);
}

// The planner gone after 20 s: the mission stops with the reason, the robot held.
TEST(Mission, PlannerCrashStopsTheMissionWithTheReason) {
  const CmdResult r = chore("run \"wipe the window\" --quiet --faults planner_crash --json -" + kbArg());
  ASSERT_EQ(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_NE(j["reason"].get<std::string>().find("no answer from the planner"), std::string::npos) << j["reason"];
}

// Bad fault settings: exit 2 at once with a short reason that names the key.
TEST(Mission, BadFaultSettingsAreRefused) {
  struct Case {
    std::string arg, says;
  } cases[] = {
      {"'{\"transport\":[{\"channel\":\"CHORE_ROBOT_STATE\",\"drop\":1.5}]}'", "drop: expects a number in [0, 1]"},
      {"'{\"sensors\":{\"ft_noise\":1}}'", "unknown key 'ft_noise'"},
      {"'{\"masses\":{\"error\":-0.1}}'", "masses.error"},
      {"'{\"planner\":{\"crash_at_s\":5,\"no_answer\":0.5}}'", "crash_at_s stands alone"},
      {"'{\"transport\":[{\"channel\":\"A\"},{\"channel\":\"A\"}]}'", "two fault rules for channel 'A'"},
      {"'{\"transport\":[{\"channel\":\"CHORE_PLAN_RESPONSE\"}],\"planner\":{\"no_answer\":1}}'", "two fault rules for channel"},
      {"'{\"transport\":" + std::string(20, '[') + std::string(20, ']') + "}'", "nested deeper"},
      {"no_such_preset", "neither a preset"},
      {"'{\"world\":[{\"object\":\"nowhere\",\"distance_m\":0.03}]}'", "no object 'nowhere'"},
  };
  for (const auto& c : cases) {
    const CmdResult r = chore("run \"wipe the window\" --quiet --faults " + c.arg + kbArg());
    EXPECT_EQ(r.code, 2) << c.arg << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.arg << "\n" << r.err;
    EXPECT_LT(r.err.size(), 400u) << r.err;
  }
}
