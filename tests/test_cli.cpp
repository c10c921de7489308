// The `chore` command end to end: scenarios meet the figures, bad input exits 2 with a
// one-line reason, runs are deterministic, logs are LCM logs.
#include <gtest/gtest.h>

#include "test_util.hpp"

#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>

using nlohmann::json;

namespace {

std::string tmpPath(const std::string& name) { return std::string(CHORE_TEST_TMP) + "/" + name; }

CmdResult run(const std::string& args) { return sh(std::string(CHORE_BIN) + " " + args); }

json sim(const std::string& args) {
  const std::string f = tmpPath("sim.json");
  const CmdResult r = run("sim " + args + " --quiet --json " + f);
  EXPECT_EQ(r.code, 0) << r.err;
  std::ifstream in(f);
  return json::parse(in);
}

double num(const json& j, const char* k) {
  EXPECT_TRUE(j.contains(k) && j[k].is_number()) << k << " missing or null in " << j.dump();
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : NAN;
}

}  // namespace

TEST(Cli, StepSettlesWithinHalfASecondAndIsPassiveWithIdealBase) {
  const json r = sim("step --set plant.base_lag=0");
  const json& s = r["summary"];
  EXPECT_LT(num(s, "settle_time_1cm"), 0.5);
  EXPECT_LT(num(s, "V_increase_max_per_step"), 1e-6);
  EXPECT_EQ(num(s, "torque_saturated_cycles"), 0);
#if !defined(__SANITIZE_ADDRESS__)  // (ASan's shadow memory and quarantine: 175 MB)
  EXPECT_LT(num(s, "peak_rss_mb"), 100);
#endif
  // the series the issue names, at >= 100 Hz
  const json& se = r["series"];
  for (const char* k : {"t", "tcp_pos_err.right", "tcp_rot_err.right", "F_contact.right", "V", "Vdot", "E_kin",
                        "base_pose", "base_vel", "tau", "tau_rate_max", "S.1", "Sdot.1"})
    EXPECT_TRUE(se.contains(k)) << k;
  const auto& t = se["t"];
  ASSERT_GT(t.size(), 100u);
  EXPECT_LE(t[1].get<double>() - t[0].get<double>(), 0.01 + 1e-9);
  EXPECT_EQ(se["F_contact.right"][0].size(), 3u);
  EXPECT_EQ(se["base_pose"][0].size(), 3u);
}

TEST(Cli, StepWithBaseLagStillSettles) {
  const json r = sim("step");
  EXPECT_LT(num(r["summary"], "settle_time_1cm"), 0.5);
  EXPECT_TRUE(r["summary"].contains("overshoot_pct"));
}

// The thesis's central stability result (Fig. 5.9 vs 5.10).
TEST(Cli, CriticalAdmittanceNeedsCouplingCompensation) {
  const json with = sim("admittance-critical");
  EXPECT_LT(num(with["summary"], "V_ratio_5s"), 0.01);
  EXPECT_LT(num(with["summary"], "V_max_after_5s_ratio"), 0.01);
  // without it the run diverges: exit 1 with the reason, the JSON written all the same
  const std::string f = tmpPath("sim_unstable.json");
  const CmdResult r = run("sim admittance-critical --set controller.coupling_compensation=false --quiet --json " + f);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("chore sim: the "), std::string::npos) << r.err;
  std::ifstream in(f);
  const json without = json::parse(in);
  EXPECT_FALSE(without["success"].get<bool>());
  EXPECT_GT(num(without["summary"], "V_max_after_5s_ratio"), 0.01);
  EXPECT_FALSE(without["summary"]["converged"].get<bool>());
  EXPECT_TRUE(with["success"].get<bool>());
}

// A run that diverged to non-finite output, or whose controller never ran (its states dropped),
// has failed: exit 1 with the reason (both exited 0 and looked like results).
TEST(Cli, RunsThatDivergeOrNeverRunExitOne) {
  for (const auto& [args, expect] : std::vector<std::pair<std::string, std::string>>{
           {"sim step --set controller.k_rot=1e-12,1e100,1e6", "diverged: non-finite"},
           {"sim step --set plant.base_lag=5e-324", "the controller ran 1 of 4001 cycles"}}) {
    const CmdResult r = run(args + " --quiet");
    EXPECT_EQ(r.code, 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << args << " said: " << r.err;
  }
}

// Table 5.2 without coupling compensation, on the default plant: the robot oscillates visibly
// and the oscillation decays, as on Rollin' Justin (Sec. 5.1.4, Fig. 5.5-5.8); with it, no
// oscillation. The plant's base loop decides it: with a 30 ms lag the same run grows, exit 1
// (that was the default, and the scenarios contradicted the thesis).
TEST(Cli, TableTwoWithoutCompensationOscillatesAndDecays) {
  const json without = sim("phri --set controller.coupling_compensation=false")["summary"];
  EXPECT_GE(num(without, "oscillation_half_cycles"), 6);
  EXPECT_GT(num(without, "oscillation_hz"), 1.0);
  EXPECT_LT(num(without, "oscillation_hz"), 4.0);
  EXPECT_LT(num(without, "oscillation_decay_per_period"), 0.95);
  EXPECT_LT(num(without, "V_ratio_5s"), 0.1);
  EXPECT_LT(num(without, "final_pos_err"), 0.005);
  const json with = sim("phri")["summary"];
  EXPECT_LE(num(with, "oscillation_half_cycles"), 2);
  EXPECT_TRUE(with["converged"].get<bool>());
  const CmdResult slow = run("sim phri --set controller.coupling_compensation=false --set plant.base_lag=0.03 --quiet --json -");
  EXPECT_EQ(slow.code, 1) << slow.err;
  EXPECT_NE(slow.err.find("the oscillation after the push grows"), std::string::npos) << slow.err;
  EXPECT_GT(num(json::parse(slow.out)["summary"], "oscillation_decay_per_period"), 1.0);
}

// chore sim takes chore run's fault settings: a tenth of the states and statuses lost, the push
// still absorbed, the loss recorded; messages corrupted wholesale stop the controller (exit 1);
// a world offset has no home to act on (exit 2).
TEST(Cli, SimulationsTakeFaultSettings) {
  const json r = sim("phri --faults loss10");
  EXPECT_TRUE(r["success"].get<bool>());
  EXPECT_EQ(r["faults"]["name"], "loss10");
  const json& st = r["transport"]["CHORE_ROBOT_STATE"];
  EXPECT_NEAR(st["dropped"].get<double>() / st["sent"].get<double>(), 0.1, 0.02) << st.dump();
  EXPECT_NEAR(r["summary"]["controller_cycles"].get<double>(), st["delivered"].get<double>(), 1.0);
  EXPECT_TRUE(r["summary"]["converged"].get<bool>());
  EXPECT_LT(num(r["summary"], "final_pos_err"), 0.005);
  const CmdResult bad = run("sim phri --quiet --faults '{\"transport\":[{\"channel\":\"*\",\"corrupt\":0.5}]}'");
  EXPECT_EQ(bad.code, 1) << bad.err;
  EXPECT_NE(bad.err.find("the controller ran"), std::string::npos) << bad.err;
  const CmdResult world = run("sim phri --quiet --faults offset3cm");
  EXPECT_EQ(world.code, 2);
  EXPECT_NE(world.err.find("world offsets need a home"), std::string::npos) << world.err;
}

TEST(Cli, PhysicalInteractionPushIsAbsorbedAndReleased) {
  const json r = sim("phri");
  EXPECT_TRUE(r["summary"]["converged"].get<bool>());
  EXPECT_GT(num(r["summary"], "max_deviation_m"), 0.005);  // the push did move the hand
  EXPECT_LT(num(r["summary"], "final_pos_err"), 0.005);
}

TEST(Cli, WallContactForceIsBoundedByTheLimit) {
  const json r = sim("wall-contact");
  const json& s = r["summary"];
  EXPECT_GE(num(s, "normal_force_steady_min"), 9.0);
  EXPECT_LE(num(s, "normal_force_steady_max"), 10.5);
  EXPECT_LT(num(s, "tangential_force_steady_max"), 0.5);
}

TEST(Cli, SameCommandSameLogBytes) {
  const std::string a = tmpPath("a.lcmlog"), b = tmpPath("b.lcmlog");
  ASSERT_EQ(run("sim step --duration 1.5 --quiet --log " + a).code, 0);
  ASSERT_EQ(run("sim step --duration 1.5 --quiet --log " + b).code, 0);
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  const std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_GT(sa.size(), 10000u);
  EXPECT_TRUE(sa == sb);
  // and it is an LCM log with every channel, stamped with simulation time
  lcm::LogFile log(a, "r");
  ASSERT_TRUE(log.good());
  std::map<std::string, int> count;
  int64_t last = -1;
  bool monotonic = true;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    ++count[e->channel];
    monotonic &= e->timestamp >= last;
    last = e->timestamp;
  }
  EXPECT_TRUE(monotonic);
  EXPECT_EQ(count["CHORE_ROBOT_STATE"], 1501);
  EXPECT_EQ(count["CHORE_JOINT_COMMAND"], 1501);
  EXPECT_GE(count["CHORE_CONTROLLER_CONFIG"], 2);
  EXPECT_GT(count["CHORE_CONTROLLER_STATUS"], 100);
  EXPECT_LE(last, 1500000);
}

TEST(Cli, BadInputExitsTwoWithOneLineReason) {
  const std::string bad_urdf = tmpPath("bad.urdf");
  {
    std::ofstream f(bad_urdf);
    f << "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>";
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"sim nosuch", "unknown scenario"},
      {"sim step --set controller.nosuch=1", "unknown key"},
      {"sim step --set controller.k_tra=nan", "NaN"},
      {"sim step --set controller.k_tra=-100", ">= 0"},
      {"sim step --set controller.k_tra=1,2", "1 or 3"},
      {"sim step --set controller.damping_ratio=3", "damping_ratio"},
      {"sim step --set controller.force_lower=5", "lower <= 0 <= upper"},
      {"sim step --set plant.base_lag=abc", "not a number"},
      {"sim step --duration -1", "duration"},
      {"sim step --urdf /nonexistent.urdf", "cannot read URDF"},
      {"sim step --urdf " + bad_urdf, "invalid URDF"},
      {"sim step --bogus", "unknown option"},
      {"frobnicate", "unknown command"},
      {"model dump --q 1,2,3", "expects 22 values"},
      {"bench nosuch", "unknown benchmark"},
      {"run \"wipe the window\" --integrator euler", "known: heun, rk4"},
      {"run \"wipe the window\" --cpu 4000", "is not one this process may use"},
      {"run \"wipe the window\" --cpu first", "expects a CPU number"},
      {"bench controller --cpu any", "--cpu is for chore bench mission"},
      {"node plant --integrator rk5", "known: heun, rk4"},
      {"sim step --set plant.perturb_seed=0.5", "whole number"},
      {"sim step --set plant.perturb_seed=1e300", "<= 4294967295"},
      {"sim step --set plant.perturb_seed=4294967299", "<= 4294967295"},
      {"sim step --set plant.mass_error=2", "<= 0.9"},
      {"run \"wipe the window\" --kill-controller-at 1e308", "(0, 1000000]"},
      {"run \"wipe the window\" --pull-tool-at -3", "(0, 1000000]"},
      {"plan base --goal 2,6.8,90", "for degrees write 90deg"},
      {"plan base --goal 2,6.8,400deg", "beyond 360deg"},
      {"plan base --goal 2,6.8,north", "is not an angle"},
      {"plan base --goal 2,6.8", "expects x,y,theta"},
      {"plan base --goal 2,6.8,1.57 --time-limit 20min", "[0.001, 600] s"},
      {"plan base --goal 2,6.8,1.57 --time-limit soon", "with a unit: 500ms"},
      {"node plant --step-timeout 2h", "[0.001, 60] s"},
      {"plan base --goal 2,6.8,1.57 --map-origin 0,0,90", "for degrees write 90deg"},
  };
  for (const auto& [args, expect] : cases) {
    const CmdResult r = run(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << args << " said: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << " said: " << r.err;
  }
}

// chore kb set takes KEY VALUE pairs and KEY=VALUE alike, in one transaction.
TEST(Cli, KbSetTakesPairsAndKeyEqualsValue) {
  const std::string kb = tmpPath("kv.sqlite");
  std::remove(kb.c_str());
  ASSERT_EQ(run("kb --kb " + kb + " set wipe_window.path.speed=18cm/s wipe_window.reference_offset 0.01").code, 0);
  EXPECT_NE(run("kb --kb " + kb + " get wipe_window.path.speed").out.find("0.18 m/s"), std::string::npos);
  EXPECT_NE(run("kb --kb " + kb + " get wipe_window.reference_offset").out.find("0.01 m"), std::string::npos);
  const CmdResult bad = run("kb --kb " + kb + " set wipe_window.path.speed=0.1 wipe_window.reference_offset");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("has no value"), std::string::npos) << bad.err;
  EXPECT_NE(run("kb --kb " + kb + " get wipe_window.path.speed").out.find("0.18 m/s"), std::string::npos) << "nothing half-written";
}

// Angles are radians, or degrees with deg: the same goal either way.
TEST(Cli, GoalHeadingInRadiansOrDegrees) {
  const CmdResult rad = run("plan base --goal 2,6.8,1.5707963267948966 --json -"), deg = run("plan base --goal 2,6.8,90deg --json -");
  ASSERT_EQ(rad.code, 0) << rad.err;
  ASSERT_EQ(deg.code, 0) << deg.err;
  const auto g = nlohmann::json::parse(deg.out)["goal"];
  EXPECT_NEAR(g[2].get<double>(), M_PI / 2, 1e-12);
  EXPECT_EQ(nlohmann::json::parse(rad.out)["path"], nlohmann::json::parse(deg.out)["path"]);
}

// --json - leaves stdout to the JSON alone: the benchmark's and the lists' text go to stderr,
// and an error is a JSON object there too (with the exit code), its one line on stderr as well.
TEST(Cli, JsonOnStdoutIsJsonAlone) {
  for (const char* args : {"bench controller-core --cycles 200 --json -", "sim --list --json -", "sim --list-params --json -"}) {
    const CmdResult r = run(args);
    ASSERT_EQ(r.code, 0) << args << ": " << r.err;
    EXPECT_NO_THROW(json::parse(r.out)) << args << " wrote: " << r.out.substr(0, 200);
    EXPECT_FALSE(r.err.empty()) << args << ": its text belongs on stderr";
  }
  const CmdResult r = run("sim step --set controller.k_tra=nan --json -");
  EXPECT_EQ(r.code, 2);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["success"], false);
  EXPECT_EQ(j["exit_code"], 2);
  EXPECT_NE(j["error"].get<std::string>().find("NaN"), std::string::npos) << j.dump();
  EXPECT_NE(r.err.find("NaN"), std::string::npos) << r.err;
}

TEST(Cli, ModelDumpIsConsistent) {
  const CmdResult r = run("model dump --random 3 --json -");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  const int n = j["dofs"].size();
  EXPECT_EQ(n, 22);
  EXPECT_EQ(j["M"].size(), static_cast<size_t>(n));
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) EXPECT_NEAR(j["M"][a][b].get<double>(), j["M"][b][a].get<double>(), 1e-12);
  EXPECT_EQ(j["J.right"].size(), 6u);
  EXPECT_EQ(j["J.right"][0].size(), static_cast<size_t>(n));
  EXPECT_EQ(j["coupling"].size(), j["urdf_joints"].size());
  EXPECT_EQ(j["c"].size(), static_cast<size_t>(n));
  EXPECT_EQ(j["g"].size(), static_cast<size_t>(n));
  EXPECT_TRUE(j["urdf"].get<std::string>().find("justin.urdf") != std::string::npos);
  // the coupling row of torso_4 is -(torso_2 + torso_3)
  int row = -1;
  for (size_t i = 0; i < j["urdf_joints"].size(); ++i)
    if (j["urdf_joints"][i] == "torso_4") row = i;
  ASSERT_GE(row, 0);
  double sum = 0;
  for (const auto& x : j["coupling"][row]) sum += x.get<double>();
  EXPECT_DOUBLE_EQ(sum, -2.0);
}

TEST(Cli, HelpEverywhere) {
  for (const char* c : {"--help", "sim --help", "model --help", "bench --help"}) {
    const CmdResult r = run(c);
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.out.find("usage"), std::string::npos) << c;
  }
  const CmdResult lp = run("sim --list-params");
  EXPECT_NE(lp.out.find("controller.coupling_compensation"), std::string::npos);
  EXPECT_NE(lp.out.find("plant.base_lag"), std::string::npos);
}
