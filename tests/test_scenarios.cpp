// The thesis scenarios of `chore sim` and the Done-when criteria of the hierarchy issue, read
// from each scenario's --json summary.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "test_util.hpp"

using nlohmann::json;

namespace {

json sim(const std::string& args) {
  const CmdResult r = sh(std::string(CHORE_BIN) + " sim " + args + " --json -");
  EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
  return r.code == 0 ? json::parse(r.out) : json::object();
}

}  // namespace

TEST(Scenarios, Planar4Projectors) {
  const json s = sim("planar4-projectors")["summary"];
  for (const char* v : {"augmented-dynamic", "augmented-general", "augmented-acceleration"})
    for (int l = 0; l < 3; ++l) EXPECT_LT(s["variants"][v]["steady_state_error"][l].get<double>(), 1e-3) << v << l;
  EXPECT_TRUE(s["none_worst_on_level_1"].get<bool>());
  EXPECT_TRUE(s["successive_level_3_not_kept"].get<bool>());
  EXPECT_TRUE(s["variants"]["none"]["settling_time_s"].is_number());
}

TEST(Scenarios, Planar4Stability) {
  const json r = sim("planar4-stability --set sim=2");
  const json& s = r["summary"];
  EXPECT_TRUE(r["series"].contains("S.3") && r["series"].contains("Sdot.1") && r["series"].contains("level_err.2"));
  const double S0 = s["S_start"][0].get<double>();
  // S_1 non-increasing after the step (to 1e-8 of its start per step: round-off and the finite
  // difference of Jbar-dot)
  EXPECT_LT(s["S1_max_increase"].get<double>(), 1e-8 * S0);
  // S_2 and S_3 settle in turn (Fig. 5.18). Measured: monotone once the level above is below
  // 1e-5 of its start; at the 1 % gate S_2 still rises from level 1's residual motion, as (5.67)
  // holds within A_{i-1} only.
  EXPECT_LT(s["S2_max_increase_after_S1_below_1e-5"].get<double>(), 1e-6 * s["S_start"][1].get<double>());
  EXPECT_LT(s["S3_max_increase_after_S2_below_1e-5"].get<double>(), 1e-6);
  for (int l = 0; l < 3; ++l) EXPECT_LT(s["final_level_err"][l].get<double>(), 1e-3);
  // on Fig. 5.18's scale S_2 and S_3 fall from the 1 % gates on: their rises after it add up to
  // under 1 % of the level's start; each rise is the coupling term of (5.65)
  EXPECT_LT(s["S2_total_rise_after_S1_below_1pct_fraction"].get<double>(), 0.01);
  EXPECT_LT(s["S3_total_rise_after_S2_below_1pct_fraction"].get<double>(), 0.01);
  for (int l = 0; l < 3; ++l) EXPECT_LT(s["rise_beyond_coupling_fraction"][l].get<double>(), 1e-4) << l;
  const json s3 = sim("planar4-stability --set sim=3")["summary"];
  EXPECT_TRUE(s3["converged"].get<bool>());
  const json nomu = sim("planar4-stability --set sim=2 --set tau_mu=false")["summary"];
  EXPECT_GT(nomu["S1_max_increase"].get<double>(), 100 * s["S1_max_increase"].get<double>());
}

TEST(Scenarios, UnilateralContinuousVsDiscontinuous) {
  for (const char* sc : {"planar3-unilateral", "table-unilateral"}) {
    const json c = sim(std::string(sc) + " --set hierarchy.activation=continuous")["summary"];
    const json d = sim(std::string(sc) + " --set hierarchy.activation=discontinuous")["summary"];
    std::printf("%s: max |dtau/dt| continuous %.0f (bound %.0f), discontinuous %.0f Nm/s\n", sc,
                c["tau_rate_max"].get<double>(), c["tau_rate_design_bound"].get<double>(), d["tau_rate_max"].get<double>());
    // (the design bound is printed, not asserted: its "rest" term is the run's own rate outside
    // the transitions, so rate <= bound would hold by construction; the slope bound of (4.69)
    // it rests on is tested where it can fail, WbTasks.ActivationIsC1WithTheSlopeBoundOf469 and
    // HierarchyPlanar3.ContinuousActivationBoundsTheTorqueRate)
    EXPECT_LT(5 * c["tau_rate_max"].get<double>(), d["tau_rate_max"].get<double>()) << sc;
    if (std::string(sc) == "table-unilateral") {
      // on the full robot: the continuous activation keeps the torque within the robot's rate
      // limit (libfranka's 1 Nm/ms, the plant's in the missions); switching exceeds it
      EXPECT_LT(c["tau_rate_max"].get<double>(), 1000.0);
      EXPECT_GT(d["tau_rate_max"].get<double>(), 1000.0);
    }
  }
}

TEST(Scenarios, SelfCollisionThrow) {
  double prev = INFINITY;
  for (const char* xi : {"0", "0.7", "1.0", "1.3"}) {
    const json s = sim(std::string("sca-throw --set sca.damping_ratio=") + xi)["summary"];
    const double pen = s["penetration_into_field"].get<double>();
    std::printf("xi %s: d_min %.4f m\n", xi, s["d_min"].get<double>());
    EXPECT_GT(s["d_min"].get<double>(), 0.0) << xi;
    EXPECT_LT(pen, prev) << xi;
    prev = pen;
  }
  // without the avoidance the hands collide: the scenario does test something
  EXPECT_LE(sim("sca-throw --set sca.enabled=false")["summary"]["d_min"].get<double>(), 0.0);
}

TEST(Scenarios, PlatformSingularityAvoidance) {
  const json on = sim("icr --set sap.enabled=true")["summary"], off = sim("icr --set sap.enabled=false")["summary"];
  std::printf("steering rate peak %.1f rad/s with, %.1f without; errors %.3f m %.1f deg\n", on["steer_rate_peak"].get<double>(),
              off["steer_rate_peak"].get<double>(), on["base_pos_err_max"].get<double>(), on["base_ang_err_max_deg"].get<double>());
  EXPECT_LE(on["steer_rate_peak"].get<double>(), 0.5 * off["steer_rate_peak"].get<double>());
  EXPECT_TRUE(on["within_7cm_15deg"].get<bool>());
  EXPECT_LT(off["d_icr_min"].get<double>(), on["d_icr_min"].get<double>());
  // through the whole-body controller (the platform_singularity task in the admittance): the
  // ICR keeps off the wheel and the steering slows down, with the kinematic loop's parameters
  const json con = sim("icr --set loop=controller")["summary"], coff = sim("icr --set loop=controller --set sap.enabled=false")["summary"];
  std::printf("through the controller: ICR to the wheel %.3f m with, %.3f m without; steering peak %.1f / %.1f rad/s\n",
              con["d_icr_min"].get<double>(), coff["d_icr_min"].get<double>(), con["steer_rate_peak"].get<double>(),
              coff["steer_rate_peak"].get<double>());
  EXPECT_GT(con["d_icr_min"].get<double>(), 3 * coff["d_icr_min"].get<double>());
  EXPECT_LT(con["steer_rate_peak"].get<double>(), coff["steer_rate_peak"].get<double>());
  EXPECT_EQ(con["health"].get<std::string>(), "");
}

TEST(Scenarios, TorsoWorkspaceAndWholeBodyTrajectory) {
  const json on = sim("torso-workspace")["summary"], off = sim("torso-workspace --set torso_workspace.enabled=false")["summary"];
  EXPECT_FALSE(on["torso_2_torque_saturated"].get<bool>());
  EXPECT_TRUE(off["torso_2_torque_saturated"].get<bool>());
  EXPECT_LT(on["torso_2_max_rad"].get<double>(), off["torso_2_max_rad"].get<double>());
  const json w = sim("wholebody-trajectory");
  EXPECT_GE(w["summary"]["levels"].get<int>(), 6);
  EXPECT_LT(w["summary"]["tcp_error_final"].get<double>(), 0.01);
  EXPECT_GT(w["summary"]["d_min_self"].get<double>(), 0.0);
  EXPECT_TRUE(w["series"].contains("task_tau.cartesian_right") && w["series"].contains("task_tau.joint_damping"));
}

// Fig. 5.21-5.23 on the full robot: a step of the right TCP with the default hierarchy, tau_mu
// (5.60) on and off. As on Justin, tau_mu is small against the level-1 torque (1.8 against
// 28.4 Nm there) and the storage functions are nearly the same both ways (Fig. 5.23; here within
// 0.04 % of the step's energy, the lowest levels differing most); S_1 does not rise
// after the step (Sdot_1 <= 0, (5.67)) but by the simulation's round-off and the plant's base lag
// (6e-9 J of 2.5 J, 5e-9 J without tau_mu); tau_mu feeds no power in.
TEST(Scenarios, TauMuSmallAgainstTheLevelTorqueAndTheStorageFunctionsAlike) {
  const json s = sim("tau-mu")["summary"];
  const json &on = s["tau_mu_on"], &off = s["tau_mu_off"];
  std::printf("|tau_mu| %.3f Nm against the level-1 torque %.1f Nm; S_1 rises %.2e J at most (%.2e J without)\n",
              on["tau_mu_max_Nm"].get<double>(), on["level1_torque_max_Nm"].get<double>(), on["S1_max_rise_J"].get<double>(),
              off["S1_max_rise_J"].get<double>());
  EXPECT_GT(on["tau_mu_max_Nm"].get<double>(), 0.01);  // it is on
  EXPECT_EQ(off["tau_mu_max_Nm"].get<double>(), 0.0);
  EXPECT_LT(on["tau_mu_max_Nm"].get<double>(), 0.1 * on["level1_torque_max_Nm"].get<double>());
  EXPECT_LT(on["P_mu_max_abs_W"].get<double>(), 1e-9);
  // every level's S_i within 1 % of the step's energy (level 1's peak) of its run without tau_mu
  const double E = s["S_difference_per_level"][0]["peak_J"].get<double>();
  EXPECT_GT(E, 1.0);  // the step loads level 1
  for (const auto& l : s["S_difference_per_level"]) EXPECT_LE(l["max_abs_diff_J"].get<double>(), 0.01 * E) << l.dump();
  EXPECT_LT(on["S1_max_rise_J"].get<double>(), 1e-6);
  for (const auto& v : s["S_min_per_level"]) EXPECT_GE(v.get<double>(), 0.0);
  // the throw with tau_mu: the avoidance still keeps the hands apart
  EXPECT_GT(sim("sca-throw --set tau_mu=true")["summary"]["d_min"].get<double>(), 0.0);
}

TEST(Scenarios, UnknownSetKeyIsAUsageError) {
  const CmdResult r = sh(std::string(CHORE_BIN) + " sim icr --set sap.enabld=true");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown key 'sap.enabld'"), std::string::npos) << r.err;
}
