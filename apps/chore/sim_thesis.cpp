// The thesis's hierarchy scenarios for `chore sim` (issue: task hierarchy and task library).
// Planar benchmarks run the shared reference simulations; whole-robot scenarios run the
// controller and plant nodes on memq:// like the other scenarios and record the controller's
// status; `icr` drives the platform alone (Sec. 3.2.6 validates the platform kinematics).
#include "chore/wire.hpp"
#include "sim_thesis.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>

#include "chore/controller.hpp"
#include "chore/nodes.hpp"
#include "chore/planar_benchmarks.hpp"
#include "chore/plant.hpp"
#include "chore/self_collision.hpp"
#include "chore/tasks.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "cli_util.hpp"
#include "chore/lcm_log.hpp"
#include "sim.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// --set key=value for these scenarios: each scenario names its keys and defaults
struct Sets {
  std::map<std::string, std::string> v;
  Sets(const std::string& scenario, const std::vector<std::string>& sets, std::map<std::string, std::string> defaults)
      : v(std::move(defaults)) {
    for (const auto& s : sets) {
      const auto eq = s.find('=');
      if (eq == std::string::npos) throw UsageError("--set expects key=value, got '" + s + "'");
      const std::string k = s.substr(0, eq), val = s.substr(eq + 1);
      if (!v.count(k)) {
        std::string known;
        for (const auto& [kk, vv] : v) known += (known.empty() ? "" : ", ") + kk;
        throw UsageError("scenario " + scenario + ": unknown key '" + k + "' (known: " + (known.empty() ? "none" : known) + ")");
      }
      v[k] = val;
    }
  }
  double num(const std::string& k, double lo, double hi) const {
    const std::string& s = v.at(k);
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(x) || x < lo || x > hi)
      throw UsageError(k + ": expects a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + s + "'");
    return x;
  }
  bool flag(const std::string& k) const {
    const std::string& s = v.at(k);
    if (s == "true" || s == "1" || s == "on") return true;
    if (s == "false" || s == "0" || s == "off") return false;
    throw UsageError(k + ": expects true or false, got '" + s + "'");
  }
  std::string choice(const std::string& k, const std::vector<std::string>& options) const {
    const std::string& s = v.at(k);
    for (const auto& o : options)
      if (s == o) return s;
    std::string known;
    for (const auto& o : options) known += (known.empty() ? "" : "|") + o;
    throw UsageError(k + ": expects " + known + ", got '" + s + "'");
  }
  json params() const {
    json p = json::object();
    for (const auto& [k, val] : v) p[k] = val;
    return p;
  }
};

// ---- planar ------------------------------------------------------------------------------
json planar4Projectors(const SimRequest& req) {
  Sets sets("planar4-projectors", req.sets, {});
  json variants = json::object(), series = json::object();
  for (ProjectorKind k : allProjectorKinds()) {
    const ProjectorRun r = runPlanar4Projectors(k, req.duration > 0 ? req.duration : 4.0);
    variants[projectorName(k)] = {{"steady_state_error", {r.err[0], r.err[1], r.err[2]}},
                                  {"joint_impedance_error", r.err[3]},
                                  {"settling_time_s", r.settling_time}};
    json e = json::array();
    for (const auto& x : r.e) e.push_back({x[0], x[1], x[2], x[3]});
    series[std::string("err.") + projectorName(k)] = e;
    if (!series.contains("t")) series["t"] = r.t;
    if (req.progress) std::fprintf(stderr, "[planar4-projectors] %s done\n", projectorName(k));
  }
  json s;
  s["variants"] = variants;
  auto e = [&](const char* n, int l) { return variants[n]["steady_state_error"][l].get<double>(); };
  bool aug_ok = true;
  for (const char* n : {"augmented-dynamic", "augmented-general", "augmented-acceleration"})
    for (int l = 0; l < 3; ++l) aug_ok &= e(n, l) < 1e-3;
  bool none_worst = true;
  for (ProjectorKind k : allProjectorKinds())
    if (k != ProjectorKind::None) none_worst &= e("none", 0) > e(projectorName(k), 0);
  s["augmented_dynamic_levels_1_3_below_1e-3"] = aug_ok;
  s["none_worst_on_level_1"] = none_worst;
  s["successive_level_3_not_kept"] = e("successive-static", 2) > 1e-3 && e("successive-dynamic", 2) > 1e-3;
  return {{"scenario", "planar4-projectors"},
          {"description", "planar 4-DOF (Fig. 4.1), Table 4.1 hierarchy, Table 4.2 gains, every projector"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

json planar4Stability(const SimRequest& req) {
  Sets sets("planar4-stability", req.sets, {{"sim", "2"}, {"tau_mu", "true"}});
  const int sim = static_cast<int>(sets.num("sim", 1, 3));
  const bool mu = sets.flag("tau_mu");
  const double T = req.duration > 0 ? req.duration : 5.0;
  const StabilityRun r = runPlanar4Stability(sim, mu, T);
  json series = json::object();
  std::vector<double> t;
  std::array<std::vector<double>, 3> S, Sd, e;
  for (size_t k = 0; k < r.t.size(); k += 10) {  // every 2 ms
    t.push_back(r.t[k]);
    for (int l = 0; l < 3; ++l) S[l].push_back(r.S[k][l]), Sd[l].push_back(r.Sdot[k][l]), e[l].push_back(r.err[k][l]);
  }
  series["t"] = t;
  for (int l = 0; l < 3; ++l) {
    const std::string n = std::to_string(l + 1);
    series["S." + n] = S[l];
    series["Sdot." + n] = Sd[l];
    series["level_err." + n] = e[l];
  }
  json s;
  s["sim"] = sim;
  s["tau_mu"] = mu;
  s["finite"] = r.finite;
  s["final_level_err"] = {r.final_err[0], r.final_err[1], r.final_err[2]};
  s["S_start"] = {r.S[0][0], r.S[0][1], r.S[0][2]};
  s["S_end"] = {r.S.back()[0], r.S.back()[1], r.S.back()[2]};
  // Fig. 5.18: S_1 non-increasing after the step; S_2 once S_1 is "almost" zero; S_3 after S_2
  s["S1_max_increase"] = maxIncreaseAfter(r, 0, -1);
  s["S2_max_increase_after_S1_below_1pct"] = maxIncreaseAfter(r, 1, 0, 0.01);
  s["S3_max_increase_after_S2_below_1pct"] = maxIncreaseAfter(r, 2, 1, 0.01);
  s["S2_max_increase_after_S1_below_1e-5"] = maxIncreaseAfter(r, 1, 0, 1e-5);
  s["S3_max_increase_after_S2_below_1e-5"] = maxIncreaseAfter(r, 2, 1, 1e-5);
  // the gate from which on S_2 (S_3) no longer rises by more than 1e-6 of its start per step
  auto monotone_gate = [&](int level, int gate) {
    for (double f : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7})
      if (maxIncreaseAfter(r, level, gate, f) <= 1e-6 * std::max(r.S[0][level], 1e-9)) return f;
    return 0.0;
  };
  s["S2_monotone_once_S1_below_fraction"] = monotone_gate(1, 0);
  s["S3_monotone_once_S2_below_fraction"] = monotone_gate(2, 1);
  // the rises after the 1 % gates, summed, as a fraction of the level's start (Fig. 5.18's scale)
  s["S2_total_rise_after_S1_below_1pct_fraction"] = totalIncreaseAfter(r, 1, 0, 0.01) / std::max(r.S[0][1], 1e-300);
  s["S3_total_rise_after_S2_below_1pct_fraction"] = totalIncreaseAfter(r, 2, 1, 0.01) / std::max(r.S[0][2], 1e-300);
  // (5.65)-(5.67): dS_i/dt against the thesis's terms; rises are the coupling through the higher
  // levels' velocities, which vanishes once they stopped
  const StorageTerms st = storageTerms(r);
  s["Sdot_vs_5_65_error_fraction"] = st.fd_error;
  s["rise_beyond_coupling_fraction"] = st.unexplained_rise;
  s["coupling_max_W"] = st.coupling_max;
  s["coupling_max_after_S1_below_1e-5_W"] = st.coupling_max_converged;
  const double s0 = r.S[0][0] + r.S[0][1] + r.S[0][2], s1 = r.S.back()[0] + r.S.back()[1] + r.S.back()[2];
  s["energy_ratio_end"] = s1 / s0;
  s["converged"] = r.finite && s1 < 0.1 * s0;
  return {{"scenario", "planar4-stability"},
          {"description", "multi-level compliance control, Tables 5.4/5.5, simulations #1-#3 (#3: model error)"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

json planar3Unilateral(const SimRequest& req) {
  Sets sets("planar3-unilateral", req.sets, {{"hierarchy.activation", "continuous"}, {"n_prime_max", "30"}, {"m0", "0.23"}});
  const bool cont = sets.choice("hierarchy.activation", {"continuous", "discontinuous"}) == "continuous";
  const double np = sets.num("n_prime_max", 1, 1000), m0 = sets.num("m0", 0.01, 1.0);
  const UnilateralRun r = runPlanar3Unilateral(cont, np, m0, req.duration > 0 ? req.duration : 6.0);
  json s;
  s["activation"] = cont ? "continuous" : "discontinuous";
  s["tau_rate_max"] = r.tau_rate_max;
  s["tau_rate_design_bound"] = r.bound_max;
  s["tau_rate_over_bound_max"] = r.bound_ratio_max;
  s["within_bound_plus_10pct"] = r.bound_ratio_max <= 1.1;
  s["first_activation_s"] = num(r.first_activation);
  s["manipulability_min"] = r.manip_min;
  s["manipulability_final"] = r.final_manip;
  s["transitions"] = r.transitions;
  return {{"scenario", "planar3-unilateral"},
          {"description", "Sec. 4.4.3: singularity avoidance (m0 = 0.23) as unilateral primary task over a Cartesian impedance"},
          {"params", sets.params()},
          {"series", {{"t", r.t}, {"manipulability", r.manip}, {"activation", r.activation}, {"tau_rate", r.tau_rate}, {"tau_rate_bound", r.bound}}},
          {"summary", s}};
}

// ---- whole robot through the nodes ----------------------------------------------------------
struct WbRig {
  Model model;
  Plant plant;
  lcm::LCM lcm{"memq://"};
  std::unique_ptr<ControllerNode> cn;
  std::unique_ptr<PlantNode> pn;
  std::unique_ptr<lcm::LogFile> log;
  int64_t now_us = 0;
  chore_msgs::joint_command_t cmd_prev;
  bool have_cmd = false;
  double tau_rate = 0;  // max |dtau/dt| over joints of the last command
  std::vector<chore_msgs::controller_status_t> statuses;
  std::vector<double> tau_rate_at_status;
  double tau_rate_acc = 0;

  WbRig(const PlantParams& pp, const std::string& log_path) : model(loadUrdf(defaultUrdfPath())), plant(model, pp) {
    if (!lcm.good()) throw std::runtime_error("cannot create the in-process LCM (memq://)");
    if (!log_path.empty()) {
      log = std::make_unique<lcm::LogFile>(log_path, "w");
      if (!log->good()) throw UsageError("cannot write log file '" + log_path + "'");
    }
    cn = std::make_unique<ControllerNode>(lcm, model);
    pn = std::make_unique<PlantNode>(lcm, plant);
    lcm.subscribe(channels::kCommand, &WbRig::onCommand, this);
    lcm.subscribe(channels::kStatus, &WbRig::onStatus, this);
    lcm.subscribe(".*", &WbRig::onAny, this);
  }
  void onAny(const lcm::ReceiveBuffer* rb, const std::string& ch) { logMessage(log.get(), now_us, rb, ch); }
  void onCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::joint_command_t c;
    if (!wire::decode(c, rb->data, rb->data_size)) return;
    if (have_cmd && c.utime > cmd_prev.utime && c.tau.size() == cmd_prev.tau.size()) {
      const double dt = (c.utime - cmd_prev.utime) * 1e-6;
      double r = 0;
      for (size_t i = 3; i < c.tau.size(); ++i) r = std::max(r, std::abs(c.tau[i] - cmd_prev.tau[i]) / dt);
      tau_rate = r;
      tau_rate_acc = std::max(tau_rate_acc, r);
    }
    cmd_prev = c;
    have_cmd = true;
  }
  void onStatus(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::controller_status_t s;
    if (!wire::decode(s, rb->data, rb->data_size)) return;
    statuses.push_back(s);
    tau_rate_at_status.push_back(tau_rate_acc);
    tau_rate_acc = 0;
  }
  void configure(const ControllerConfig& c) {
    chore_msgs::controller_config_t m = configToMsg(c);
    m.utime = now_us;
    lcm.publish(channels::kConfig, &m);
  }
  void push(const std::string& link, const Eigen::Vector3d& f, double duration) {
    chore_msgs::plant_disturbance_t d{};
    d.utime = now_us;
    d.link = link;
    for (int i = 0; i < 3; ++i) d.force[i] = f[i];
    d.duration = duration;
    lcm.publish(channels::kDisturbance, &d);
  }
  // 1 kHz on sim time; before(t) runs before each cycle
  void run(double duration, const std::string& name, bool progress, const std::function<void(double)>& before) {
    const long steps = std::lround(duration / plant.params().dt);
    const bool tty = isatty(STDERR_FILENO);
    long next = 0;
    for (long k = 0; k <= steps; ++k) {
      const double t = k * plant.params().dt;
      now_us = std::llround(t * 1e6);
      if (before) before(t);
      pn->publishState();
      while (lcm.handleTimeout(0) > 0) {
      }
      if (k == steps) break;
      plant.step();
      if (progress && k >= next) {
        std::fprintf(stderr, "%s[%s] t = %5.2f / %.2f s%s", tty ? "\r" : "", name.c_str(), t, duration, tty ? "   " : "\n");
        next += tty ? 200 : std::max(1L, steps / 4);
      }
    }
    if (progress && tty) std::fprintf(stderr, "\n");
  }
  // series from the recorded status messages
  json series() const {
    json s = json::object();
    std::vector<double> t, e, dself, denv, trate, V, tmu, pmu;
    for (size_t i = 0; i < statuses.size(); ++i) {
      const auto& st = statuses[i];
      t.push_back(st.utime * 1e-6);
      tmu.push_back(st.tau_mu_norm);
      pmu.push_back(st.P_mu);
      e.push_back(st.tcp_pos_err[0]);
      dself.push_back(std::isfinite(st.d_min_self) ? st.d_min_self : 1.0);
      denv.push_back(std::isfinite(st.d_min_env) ? st.d_min_env : 1.0);
      trate.push_back(tau_rate_at_status[i]);
      V.push_back(st.V);
    }
    s["t"] = t;
    s["tcp_pos_err.right"] = e;
    s["d_min_sca"] = dself;
    s["d_min_env"] = denv;
    s["tau_rate_max"] = trate;
    s["V"] = V;
    s["tau_mu"] = tmu;
    s["P_mu"] = pmu;
    if (!statuses.empty()) {
      const auto& last = statuses.back();
      for (int l = 0; l < last.n_levels; ++l) {
        std::vector<double> S, Sd, le, r;
        for (const auto& st : statuses)
          if (st.n_levels == last.n_levels) S.push_back(st.S[l]), Sd.push_back(st.Sdot[l]), le.push_back(st.level_err[l]), r.push_back(st.level_r[l]);
        const std::string n = std::to_string(l + 1);
        s["S." + n] = S;
        s["Sdot." + n] = Sd;
        s["level_err." + n] = le;
        s["r." + n] = r;
      }
      for (int k = 0; k < last.n_tasks; ++k) {
        std::vector<double> tt, ta;
        for (const auto& st : statuses)
          if (st.n_tasks == last.n_tasks) tt.push_back(st.task_tau[k]), ta.push_back(st.task_activation[k]);
        s["task_tau." + last.task_name[k]] = tt;
        s["activation." + last.task_name[k]] = ta;
      }
    }
    return s;
  }
  std::string health() const { return statuses.empty() ? "no status" : statuses.back().message; }
};

CartesianTaskConfig holdRight(const Model& m, const VectorX& q, const Eigen::Vector3d& dp, double T, double k = 500) {
  Data d(m);
  forwardKinematics(m, d, q);
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  framePose(m, d, m.frameId("right_tcp"), R, p);
  CartesianTaskConfig t;
  t.k_tra.setConstant(k);
  t.ref_pos = p + dp;
  t.ref_quat = Eigen::Quaterniond(R);
  t.traj_duration = T;
  return t;
}

TaskSpec task(const std::string& name, const std::string& type, int level, std::map<std::string, double> p = {},
              const std::string& group = "") {
  TaskSpec s;
  s.name = name, s.type = type, s.level = level, s.params = std::move(p), s.group = group;
  return s;
}

// the whole robot at home, standing still, and a configuration with the base held
VectorX startAtHome(WbRig& rig) {
  const VectorX q0 = homePosture(rig.model);
  rig.plant.setState(q0, VectorX::Zero(rig.model.nq));
  return q0;
}

ControllerConfig fixedBaseConfig(double status_rate_hz = 100) {
  ControllerConfig c;
  c.config_id = 1;
  c.base_active = false;
  c.joint_damping = 0;
  c.status_rate_hz = status_rate_hz;
  return c;
}

json scaThrow(const SimRequest& req) {
  Sets sets("sca-throw", req.sets, {{"sca.damping_ratio", "0.7"}, {"sca.enabled", "true"}, {"throw_stiffness", "800"}, {"tau_mu", "false"}});
  const double xi = sets.num("sca.damping_ratio", 0, 2), kthrow = sets.num("throw_stiffness", 1, 2000);
  const bool on = sets.flag("sca.enabled");
  WbRig rig(PlantParams{}, req.log_path);
  const Model& m = rig.model;
  const VectorX q0 = startAtHome(rig);
  // The left hand thrown onto the right one (Table 3.1: F_max 25 N, d0 0.15 m): the left TCP's
  // Cartesian impedance steps to the right TCP's position, stiff and lightly damped; the right
  // hand holds its pose.
  ControllerConfig c = fixedBaseConfig(1000);
  // Sec. 3.1's experiment has no multi-level law: tau_mu (5.60) off unless asked for (with it,
  // the throw without the avoidance misses the right hand by 4 mm instead of reaching 8 mm into it)
  c.tau_mu = sets.flag("tau_mu");
  if (on) c.tasks.push_back(task("sca", "self_collision", 1, {{"f_max", 25}, {"d0", 0.15}, {"d1", 0.075}, {"damping_ratio", xi}}));
  const int l2 = on ? 2 : 1;
  {
    Data dd(m);
    forwardKinematics(m, dd, q0);
    Eigen::Matrix3d Rr, Rl;
    Eigen::Vector3d pr, pl;
    framePose(m, dd, m.frameId("right_tcp"), Rr, pr);
    framePose(m, dd, m.frameId("left_tcp"), Rl, pl);
    CartesianTaskConfig right;
    right.name = "cartesian_right", right.side = kRight, right.level = l2;
    right.ref_pos = pr, right.ref_quat = Eigen::Quaterniond(Rr);
    CartesianTaskConfig thr = right;
    thr.name = "throw", thr.side = kLeft;
    thr.k_tra.setConstant(kthrow);
    thr.k_rot.setConstant(20);
    thr.damping_ratio = 0.1;
    thr.ref_pos = pr;
    thr.ref_quat = Eigen::Quaterniond(Rl);
    c.cartesian = {right, thr};
  }
  c.tasks.push_back(task("torso", "torso_impedance", l2, {{"stiffness", 300}}));
  c.tasks.push_back(task("damping", "joint_damping", l2 + 1, {{"damping", 0.5}}, "upper"));
  bool sent = false;
  const double T = req.duration > 0 ? req.duration : 2.0;
  // an observer measures the true smallest distance of all pairs on the plant's state
  SelfCollision obs(rig.model);
  Data od(rig.model);
  double dmin = INFINITY;
  std::vector<double> dser;
  long k = 0;
  rig.run(T, "sca-throw", req.progress, [&](double) {
    if (!sent) rig.configure(c), sent = true;
    forwardKinematics(rig.model, od, rig.plant.q());
    double dm = INFINITY;  // between the two arms (left vs right volumes)
    for (const auto& pd : obs.distances(od))
      if (pd.a >= 0) {
        const std::string &na = rig.model.volumes[pd.a].name, &nb = rig.model.volumes[pd.b].name;
        const bool l = na.find("left") != std::string::npos || nb.find("left") != std::string::npos;
        const bool r = na.find("right") != std::string::npos || nb.find("right") != std::string::npos;
        if (l && r) dm = std::min(dm, pd.d);
      }
    dmin = std::min(dmin, dm);
    if (k++ % 10 == 0) dser.push_back(dm);
  });
  json series = rig.series();
  series["d_min_sca"] = dser;
  json s;
  s["damping_ratio"] = xi;
  s["sca_enabled"] = on;
  s["d_min"] = dmin;
  s["penetration_into_field"] = std::max(0.0, 0.15 - dmin);
  s["collision"] = dmin <= 0;
  s["health"] = rig.health();
  return {{"scenario", "sca-throw"},
          {"description", "Table 3.1: the left hand thrown onto the right one, self-collision avoidance on top"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

json tableUnilateral(const SimRequest& req) {
  Sets sets("table-unilateral", req.sets, {{"hierarchy.activation", "continuous"}, {"n_prime_max", "30"}});
  const bool cont = sets.choice("hierarchy.activation", {"continuous", "discontinuous"}) == "continuous";
  const double np = sets.num("n_prime_max", 1, 1000);
  WbRig rig(PlantParams{}, req.log_path);
  const Model& m = rig.model;
  const VectorX q0 = startAtHome(rig);
  // the table top below the right hand: the avoidance field (d0 = 0.1 m) is reached after 0.25 m
  Data d(m);
  forwardKinematics(m, d, q0);
  double zlow = INFINITY;
  for (const auto& v : m.volumes) {
    if (v.body < 0 || m.body_name[v.body].rfind("right_arm", 0) != 0) continue;
    for (const auto& pt : {v.a, v.b}) zlow = std::min(zlow, (d.op[v.body] + d.oR[v.body] * pt).z() - v.radius);
  }
  const double d0 = 0.1, d1 = d0 - 1.5 / np;
  if (d1 <= 0) throw UsageError("n_prime_max too small for d0 = 0.1 m: need > 15");
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  framePose(m, d, m.frameId("right_tcp"), R, p);
  const double ztop = zlow - 0.25 - d0;
  ControllerConfig c = fixedBaseConfig(1000);
  c.obstacles.push_back({"table", Eigen::Vector3d(p.x() + 0.15, p.y(), ztop - 0.02), Eigen::Vector3d(0.25, 0.3, 0.02), 0});
  c.tasks.push_back(task("table", "env_collision", 1,
                         {{"f_max", 40}, {"d0", d0}, {"d1", d1}, {"damping_ratio", 0.7}, {"discontinuous", cont ? 0.0 : 1.0}}));
  CartesianTaskConfig tcp = holdRight(m, q0, Eigen::Vector3d(0, 0, -0.3), 3.0, 800);
  tcp.level = 2;
  c.cartesian.push_back(tcp);
  c.tasks.push_back(task("posture", "joint_impedance", 3, {{"stiffness", 30}}, "upper"));
  c.tasks.push_back(task("damping", "joint_damping", 4, {{"damping", 1.0}}, "upper"));
  bool sent = false;
  rig.run(req.duration > 0 ? req.duration : 5.0, "table-unilateral", req.progress, [&](double t) {
    if (!sent && t >= 0.5) rig.configure(c), sent = true;
    if (!sent && t == 0) {
      ControllerConfig hold = c;
      hold.config_id = 9;
      hold.cartesian[0] = holdRight(m, q0, Eigen::Vector3d::Zero(), 0, 800);
      hold.cartesian[0].level = 2;
      rig.configure(hold);
    }
  });
  json series = rig.series();
  // (4.69) design bound: the transition adds at most N'_max |d_dot| |tau_2|; the rest of the
  // command changes as it does outside transitions
  const auto& st = rig.statuses;
  double rate_max = 0, rest_max = 0, trans_max = 0, dmin = INFINITY, first = NAN;
  int cart = -1;
  if (!st.empty())
    for (int k = 0; k < st.back().n_tasks; ++k) {
      if (st.back().task_name[k] == "cartesian_right") cart = k;
    }
  for (size_t i = 1; i < st.size(); ++i) {
    if (st[i].n_tasks != st[i - 1].n_tasks || cart < 0 || st[i].config_id != 1) continue;
    const double rate = rig.tau_rate_at_status[i];
    rate_max = std::max(rate_max, rate);
    const double dd = st[i].d_min_env, dp = st[i - 1].d_min_env;
    dmin = std::min(dmin, dd);
    const bool in_transition = std::isfinite(dd) && std::isfinite(dp) && (std::min(dd, dp) < d0) && (std::max(dd, dp) > d1);
    if (std::isnan(first) && std::isfinite(dd) && dd < d0) first = st[i].utime * 1e-6;
    if (in_transition) {
      const double ddot = std::abs(dd - dp) / ((st[i].utime - st[i - 1].utime) * 1e-6);
      trans_max = std::max(trans_max, np * ddot * st[i].task_tau[cart]);
    } else {
      rest_max = std::max(rest_max, rate);
    }
  }
  json s;
  s["activation"] = cont ? "continuous" : "discontinuous";
  s["tau_rate_max"] = rate_max;
  s["tau_rate_outside_transitions_max"] = rest_max;
  s["tau_rate_design_bound"] = trans_max + rest_max;
  s["within_bound_plus_10pct"] = rate_max <= 1.1 * (trans_max + rest_max);
  s["d_min_table"] = dmin;
  s["activation_time_s"] = num(first);
  s["final_tcp_error"] = st.empty() ? 0.0 : st.back().tcp_pos_err[0];
  s["health"] = rig.health();
  return {{"scenario", "table-unilateral"},
          {"description", "Fig. 4.20/4.21: TCP 0.3 m down toward a table, collision avoidance as unilateral primary task"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

json torsoWorkspace(const SimRequest& req) {
  Sets sets("torso-workspace", req.sets,
            {{"torso_workspace.enabled", "true"}, {"push_force", "40"}, {"torso_stiffness", "30"}, {"torso_workspace.tau_limit", "140"},
             {"torso_workspace.f_load", "0"}});
  const bool on = sets.flag("torso_workspace.enabled");
  const double F = sets.num("push_force", 0, 1000), kt = sets.num("torso_stiffness", 0, 5000);
  // the torque-limit lines' bound for joint 2 (3.48): Sec. 3.3.5's 230 Nm drive with a 90 Nm margin
  const double tau_limit = sets.num("torso_workspace.tau_limit", 1, 230);
  // the load the constraints assume at the torso centre point: 0, the weight the model's
  // torso_3 carries (387.5 N); Sec. 3.3.5's experiment specified 470 N
  const double f_load = sets.num("torso_workspace.f_load", 0, 5000);
  WbRig rig(PlantParams{}, req.log_path);
  const Model& m = rig.model;
  const VectorX q0 = startAtHome(rig);
  ControllerConfig c = fixedBaseConfig();
  int lvl = 1;
  if (on) c.tasks.push_back(task("torso_workspace", "torso_workspace", lvl++, {{"tau_limit", tau_limit}, {"f_load", f_load}}));
  c.tasks.push_back(task("arms", "joint_impedance", lvl, {{"stiffness", 80}}, "arms"));
  c.tasks.push_back(task("torso", "torso_impedance", lvl + 1, {{"stiffness", kt}, {"damping_ratio", 0.7}}));
  c.tasks.push_back(task("damping", "joint_damping", lvl + 2, {{"damping", 2.0}}, "upper"));
  const int t2 = m.coordId("torso_2"), t3 = m.coordId("torso_3");
  double tau2_max = 0, q2_max = -INFINITY, phi_max = -INFINITY;
  bool sent = false, pushed = false;
  rig.run(req.duration > 0 ? req.duration : 5.0, "torso-workspace", req.progress, [&](double t) {
    if (!sent) rig.configure(c), sent = true;
    if (!pushed && t >= 0.5) rig.push("torso_4_link", Eigen::Vector3d(F, 0, 0), 3.0), pushed = true;
    tau2_max = std::max(tau2_max, std::abs(rig.plant.tauApplied()[t2]));
    q2_max = std::max(q2_max, rig.plant.q()[t2]);
    phi_max = std::max(phi_max, rig.plant.q()[t2] + rig.plant.q()[t3]);
  });
  json series = rig.series();
  double err_max = 0;
  for (const auto& st : rig.statuses)
    for (int k = 0; k < st.n_tasks; ++k)
      if (st.task_name[k] == "torso_workspace") err_max = std::max(err_max, st.task_err[k]);
  json s;
  s["torso_workspace_enabled"] = on;
  s["push_force_N"] = F;
  s["torso_2_torque_max"] = tau2_max;
  s["torso_2_torque_saturated"] = tau2_max >= m.effort[t2] - 1e-6;  // the drive's limit
  // what the task was given (not measurements)
  s["settings"] = {{"torso_workspace.tau_limit_Nm", tau_limit}, {"torso_workspace.f_load_N", f_load}};
  s["torso_2_max_rad"] = q2_max;
  s["torso_2_plus_3_max_rad"] = phi_max;
  s["field_penetration_max_m"] = err_max;
  s["health"] = rig.health();
  return {{"scenario", "torso-workspace"},
          {"description", "Sec. 3.3.5: a push on the chest toward the torso's workspace boundaries"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

// the default hierarchy around the right TCP held where it is, with wholebody-trajectory's
// admittance (heavier and better damped than Table 5.2, as `step`'s)
ControllerConfig holdWithTheDefaultHierarchy(const Model& m, const VectorX& q0, bool tau_mu) {
  ControllerConfig c = defaultHierarchy(m, {holdRight(m, q0, Eigen::Vector3d::Zero(), 0, 500)});
  c.config_id = 1;
  c.adm_mass = Eigen::Vector3d(15, 15, 2.5);
  c.adm_damping = Eigen::Vector3d(250, 250, 20);
  c.tau_mu = tau_mu;
  return c;
}

json wholebodyTrajectory(const SimRequest& req) {
  Sets sets("wholebody-trajectory", req.sets, {{"distance", "1.0"}, {"duration_out", "4.0"}, {"tau_mu", "true"}});
  const double dist = sets.num("distance", 0, 3), Tout = sets.num("duration_out", 0.5, 30);
  WbRig rig(PlantParams{}, req.log_path);
  const Model& m = rig.model;
  const VectorX q0 = startAtHome(rig);
  const ControllerConfig c = holdWithTheDefaultHierarchy(m, q0, sets.flag("tau_mu"));
  ControllerConfig out = c, back = c;
  out.config_id = 2;
  out.cartesian[0] = holdRight(m, q0, Eigen::Vector3d(dist, 0, 0), Tout, 500);
  back.config_id = 3;
  back.cartesian[0] = holdRight(m, q0, Eigen::Vector3d(0, 0, 0), Tout, 500);
  int phase = 0;
  double base_x_max = 0, err_max = 0;
  const double T = req.duration > 0 ? req.duration : 2 * Tout + 3.0;
  rig.run(T, "wholebody-trajectory", req.progress, [&](double t) {
    if (phase == 0) rig.configure(c), phase = 1;
    if (phase == 1 && t >= 0.5) rig.configure(out), phase = 2;
    if (phase == 2 && t >= 0.5 + Tout + 0.5) rig.configure(back), phase = 3;
    base_x_max = std::max(base_x_max, rig.plant.q()[0]);
  });
  json series = rig.series();
  double dmin = INFINITY;
  std::map<std::string, double> peak;
  for (const auto& st : rig.statuses) {
    err_max = std::max(err_max, st.tcp_pos_err[0]);
    if (std::isfinite(st.d_min_self)) dmin = std::min(dmin, st.d_min_self);
    for (int k = 0; k < st.n_tasks; ++k) peak[st.task_name[k]] = std::max(peak[st.task_name[k]], st.task_tau[k]);
  }
  json s;
  s["levels"] = rig.statuses.empty() ? 0 : rig.statuses.back().n_levels;
  s["tcp_error_max"] = err_max;
  s["tcp_error_final"] = rig.statuses.empty() ? NAN : rig.statuses.back().tcp_pos_err[0];
  s["base_x_max"] = base_x_max;
  s["d_min_self"] = dmin;
  s["task_tau_peak"] = peak;
  s["health"] = rig.health();
  return {{"scenario", "wholebody-trajectory"},
          {"description", "Fig. 6.5: right TCP 1 m forward and back with the full default hierarchy"},
          {"params", sets.params()},
          {"series", series},
          {"summary", s}};
}

// Fig. 5.21-5.23 on the full robot: the default hierarchy (wholebody-trajectory's), the right
// TCP's reference steps at 0.5 s; the same run with tau_mu (5.60) on and off. Reported: the
// storage functions both ways and their largest difference, the largest rise of S_1 after the
// step (one status to the next: Sdot_1 <= 0 by (5.67) for the main task), |tau_mu| against the
// level-1 torque (the thesis: 1.8 Nm against 28.4 Nm), and the power tau_mu feeds in.
json tauMuComparison(const SimRequest& req) {
  Sets sets("tau-mu", req.sets, {{"step", "0.1"}});
  const double step = sets.num("step", 0, 0.5);
  json runs = json::object(), summary = json::object();
  std::vector<std::vector<double>> S[2];
  for (int on = 1; on >= 0; --on) {
    WbRig rig(PlantParams{}, on ? req.log_path : std::string());
    const Model& m = rig.model;
    const VectorX q0 = startAtHome(rig);
    const ControllerConfig c = holdWithTheDefaultHierarchy(m, q0, on != 0);
    ControllerConfig st = c;
    st.config_id = 2;
    st.cartesian[0] = holdRight(m, q0, Eigen::Vector3d(step, 0, 0), 0, 500);
    int phase = 0;
    const double T = req.duration > 0 ? req.duration : 3.0;
    rig.run(T, on ? "tau-mu (on)" : "tau-mu (off)", req.progress, [&](double t) {
      if (phase == 0) rig.configure(c), phase = 1;
      if (phase == 1 && t >= 0.5) rig.configure(st), phase = 2;
    });
    double mu_max = 0, l1_max = 0, p_max = 0, s1_rise = 0, s1_rise_sum = 0;
    const int L = rig.statuses.empty() ? 0 : rig.statuses.back().n_levels;
    S[on].assign(L, {});
    for (size_t i = 0; i < rig.statuses.size(); ++i) {
      const auto& s = rig.statuses[i];
      mu_max = std::max(mu_max, s.tau_mu_norm);
      if (s.n_levels > 0) l1_max = std::max(l1_max, s.level_tau[0]);
      p_max = std::max(p_max, std::abs(s.P_mu));
      for (int l = 0; l < L && l < s.n_levels; ++l) S[on][l].push_back(s.S[l]);
      // after the step's configuration took effect (0.52 s: the status of the next cycles)
      if (i > 0 && s.utime * 1e-6 > 0.52 && s.n_levels > 0 && rig.statuses[i - 1].n_levels > 0) {
        const double d = s.S[0] - rig.statuses[i - 1].S[0];
        if (d > 0) s1_rise = std::max(s1_rise, d), s1_rise_sum += d;
      }
    }
    const json ser = rig.series();
    json r;
    r["tau_mu_max_Nm"] = mu_max;
    r["level1_torque_max_Nm"] = l1_max;
    r["P_mu_max_abs_W"] = p_max;
    r["S1_max_rise_J"] = s1_rise;
    r["S1_rises_sum_J"] = s1_rise_sum;
    r["S1_after_step_J"] = ser.contains("S.1") && !ser["S.1"].empty() ? json(ser["S.1"].back()) : json(nullptr);
    r["tcp_error_final"] = rig.statuses.empty() ? NAN : rig.statuses.back().tcp_pos_err[0];
    r["health"] = rig.health();
    runs[on ? "on" : "off"] = {{"summary", r}, {"series", ser}};
    summary[on ? "tau_mu_on" : "tau_mu_off"] = r;
  }
  // the largest difference of each level's storage function between the two runs, against its peak
  json diff = json::array();
  for (size_t l = 0; l < S[0].size() && l < S[1].size(); ++l) {
    double dmax = 0, peak = 0;
    for (size_t i = 0; i < S[0][l].size() && i < S[1][l].size(); ++i)
      dmax = std::max(dmax, std::abs(S[1][l][i] - S[0][l][i])), peak = std::max(peak, S[1][l][i]);
    diff.push_back({{"level", l + 1}, {"max_abs_diff_J", dmax}, {"peak_J", peak}});
  }
  summary["S_difference_per_level"] = diff;
  summary["step_m"] = step;
  summary["health"] = runs["on"]["summary"]["health"];
  json series = runs["on"]["series"];
  for (const auto& [k, v] : runs["off"]["series"].items())
    if (k.rfind("S.", 0) == 0 || k == "tau_mu" || k == "t") series[k + ".off"] = v;
  return {{"scenario", "tau-mu"},
          {"description", "Fig. 5.21-5.23: the right TCP's reference steps; the default hierarchy with tau_mu (5.60) on and off"},
          {"params", sets.params()},
          {"series", series},
          {"summary", summary}};
}

// What the icr scenario records, either loop: the steering rates' peak in the omega phase
// (during the ramps at both ends the wheels turn at walking pace toward directions that small
// velocities dominate), the tracking errors, the ICR's distance to the wheel, 100 Hz series.
struct IcrRecord {
  explicit IcrRecord(double duration) : T(duration) {}
  double T;
  double steer_peak = 0, pos_err_max = 0, ang_err_max = 0, dmin = INFINITY, t_peak = 0;
  int w_peak = -1;
  std::vector<double> ts, pe, ae, dicr;
  std::array<std::vector<double>, 4> sr;
  // one 1 kHz step: k, t, the pose error (reference - base), the plant's steering rates
  void step(long k, double t, const Eigen::Vector3d& err, const Plant& plant) {
    if (t >= 0.8 && t <= T - 0.8)
      for (int w = 0; w < 4; ++w)
        if (std::abs(plant.steerRate(w)) > steer_peak) steer_peak = std::abs(plant.steerRate(w)), t_peak = t, w_peak = w;
    if (t > 0.05) {
      pos_err_max = std::max(pos_err_max, err.head<2>().norm());
      ang_err_max = std::max(ang_err_max, std::abs(err.z()));
    }
    if (k % 10 == 0) {
      ts.push_back(t);
      pe.push_back(err.head<2>().norm());
      ae.push_back(err.z());
      for (int w = 0; w < 4; ++w) sr[w].push_back(plant.steerRate(w));
    }
  }
  json result(const Sets& sets, bool on, double omega, const std::string& loop, const std::string& health) const {
    json series = {{"t", ts}, {"base_pos_err", pe}, {"base_ang_err", ae}, {"d_icr", dicr}};
    for (int w = 0; w < 4; ++w) series["steer_rate." + std::to_string(w)] = sr[w];
    json s;
    s["sap_enabled"] = on;
    s["omega_max"] = omega;
    s["steer_rate_peak"] = steer_peak;
    s["steer_rate_peak_time_s"] = t_peak;
    s["steer_rate_peak_wheel"] = w_peak;
    s["d_icr_min"] = dmin;
    s["base_pos_err_max"] = pos_err_max;
    s["base_ang_err_max_deg"] = ang_err_max * 180 / M_PI;
    s["within_7cm_15deg"] = pos_err_max <= 0.07 && ang_err_max <= 15 * M_PI / 180;
    s["loop"] = loop;
    if (!health.empty() || loop == "controller") s["health"] = health;
    return {{"scenario", "icr"},
            {"description", "Sec. 3.2.6: 2.1 rad/s base rotation whose ICR passes a wheel; platform singularity avoidance"},
            {"params", sets.params()},
            {"series", series},
            {"summary", s}};
  }
};

// icr with loop=controller: the same trajectory through the whole-body controller (nodes over
// memq://, the default plant with its base lag). The base follows a streamed joint-impedance
// reference (base.stiffness, 20 ms cubic segments) through the admittance (5.1), the upper
// body holds its posture; the avoidance is the platform_singularity task, which shapes the
// admittance's acceleration (3.31)-(3.36).
json icrThroughController(const SimRequest& req, const Sets& sets) {
  const bool on = sets.flag("sap.enabled");
  const double omega = sets.num("omega", 0.1, 5), d0 = sets.num("sap.d0", 0.01, 2), fmax = sets.num("sap.f_max", 0, 1000),
               gain = sets.num("sap.gain", 0, 10), kb = sets.num("base.stiffness", 1, 1e5);
  WbRig rig(PlantParams{}, req.log_path);
  const Model& m = rig.model;
  const VectorX q0 = startAtHome(rig);
  const auto wheels = wheelPositions(m);
  if (wheels.empty()) throw UsageError("the robot model has no wheel frames");
  const Eigen::Vector2d w0 = wheels[0];
  const double T = req.duration > 0 ? req.duration : 4.0, dt = rig.plant.params().dt, seg = 0.02;
  // reference: the ICR (base frame) moves along a line through wheel 0 while the base turns at
  // omega (smooth ramps at both ends); body twist from the ICR: v = (omega y, -omega x)
  auto twist_body = [&](double t) {
    const double s = std::clamp(t / 0.8, 0.0, 1.0), e = std::clamp((T - t) / 0.8, 0.0, 1.0);
    const double w = omega * s * s * (3 - 2 * s) * e * e * (3 - 2 * e);
    const Eigen::Vector2d dir = Eigen::Vector2d(-w0.y(), w0.x()).normalized();  // across the wheel's leg
    const Eigen::Vector2d icr = w0 + (0.8 - 1.6 * t / T) * dir;
    return Eigen::Vector3d(w * icr.y(), -w * icr.x(), w);
  };
  // the reference pose and its world twist on the 1 kHz grid, ahead of time (a segment's end)
  const long steps = std::lround(T / dt) + std::lround(seg / dt) + 1;
  std::vector<Eigen::Vector3d> refs(steps + 1), vrefs(steps + 1);
  refs[0] = q0.head<3>();
  for (long k = 0; k <= steps; ++k) {
    const Eigen::Vector3d tb = twist_body(std::min(k * dt, T));
    const double c = std::cos(refs[k].z()), s = std::sin(refs[k].z());
    vrefs[k] = Eigen::Vector3d(c * tb.x() - s * tb.y(), s * tb.x() + c * tb.y(), tb.z());
    if (k < steps) refs[k + 1] = refs[k] + dt * vrefs[k];
  }
  ControllerConfig c;
  c.config_id = 1;
  TaskSpec base, posture, sap;
  base.name = "base", base.type = "joint_impedance", base.group = "base", base.level = 1;
  base.params = {{"stiffness", kb}, {"damping_ratio", 1.0}, {"traj_duration", seg}};
  posture.name = "posture", posture.type = "joint_impedance", posture.group = "upper", posture.level = 2;
  posture.params = {{"stiffness", 200}, {"damping_ratio", 0.7}};
  sap.name = "sap", sap.type = "platform_singularity", sap.level = 1;
  sap.params = {{"f_max", fmax}, {"d0", d0}, {"gain", gain}};
  IcrRecord rec(T);
  long k = 0;
  size_t seen = 0;
  rig.run(T, "icr", req.progress, [&](double t) {
    if (k % std::lround(seg / dt) == 0) {  // the next segment: where the reference is at its end
      const long e = std::min(steps, k + std::lround(seg / dt));
      base.target = {refs[e].x(), refs[e].y(), refs[e].z(), vrefs[e].x(), vrefs[e].y(), vrefs[e].z()};
      c.tasks = {base, posture};
      if (on) c.tasks.push_back(sap);
      ++c.config_id;
      rig.configure(c);
    }
    const Eigen::Vector3d pose = rig.plant.q().head<3>();
    Eigen::Vector3d err = refs[k] - pose;
    err.z() = std::remainder(err.z(), 2 * M_PI);
    rec.step(k, t, err, rig.plant);
    // the ICR of the admittance's velocity (the base's command), as the avoidance computes it
    for (; seen < rig.statuses.size(); ++seen) {
      const auto& st = rig.statuses[seen];
      const Eigen::Vector3d v(st.base_vel_des[0], st.base_vel_des[1], st.base_vel_des[2]);
      const double d = platformSingularityAvoidance(v, pose.z(), wheels, 0, d0, 0).d;
      if (std::abs(v.z()) > 0.2) rec.dmin = std::min(rec.dmin, d);
      rec.dicr.push_back(std::isfinite(d) ? d : 10.0);
    }
    ++k;
  });
  return rec.result(sets, on, omega, "controller", rig.health());
}

// Sec. 3.2.6: the platform alone on a trajectory whose ICR passes a wheel at 2.1 rad/s; a
// kinematic base controller (feed-forward + return loop, Fig. 3.10) with the avoidance's
// acceleration (3.36) integrated into an offset that the return loop pulls back (loop=kinematic,
// the thesis's setup); loop=controller runs it through the whole-body controller.
json icr(const SimRequest& req) {
  Sets sets("icr", req.sets, {{"sap.enabled", "true"}, {"omega", "2.1"}, {"sap.d0", "0.12"}, {"sap.f_max", "40"}, {"sap.gain", "0.25"},
                              {"loop", "kinematic"}, {"base.stiffness", "600"}});
  const std::string loop = sets.v.at("loop");
  if (loop == "controller") return icrThroughController(req, sets);
  if (loop != "kinematic") throw UsageError("loop: expects kinematic or controller, got '" + loop + "'");
  const bool on = sets.flag("sap.enabled");
  const double omega = sets.num("omega", 0.1, 5), d0 = sets.num("sap.d0", 0.01, 2), fmax = sets.num("sap.f_max", 0, 1000),
               gain = sets.num("sap.gain", 0, 10);
  const Model m = loadUrdf(defaultUrdfPath());
  PlantParams pp;
  Plant plant(m, pp);
  const VectorX q0 = homePosture(m);
  plant.setState(q0, VectorX::Zero(m.nq));
  const auto wheels = wheelPositions(m);
  if (wheels.empty()) throw UsageError("the robot model has no wheel frames");
  const Eigen::Vector2d w0 = wheels[0];
  const double T = req.duration > 0 ? req.duration : 4.0, dt = pp.dt;
  // reference: the ICR (base frame) moves along a line through wheel 0 while the base turns at
  // omega (smooth ramps at both ends); body twist from the ICR: v = (omega y, -omega x)
  auto twist_body = [&](double t) {
    const double s = std::clamp(t / 0.8, 0.0, 1.0), e = std::clamp((T - t) / 0.8, 0.0, 1.0);
    const double w = omega * s * s * (3 - 2 * s) * e * e * (3 - 2 * e);
    const Eigen::Vector2d dir = Eigen::Vector2d(-w0.y(), w0.x()).normalized();  // across the wheel's leg
    const Eigen::Vector2d icr = w0 + (0.8 - 1.6 * t / T) * dir;
    return Eigen::Vector3d(w * icr.y(), -w * icr.x(), w);
  };
  Eigen::Vector3d ref = q0.head<3>(), offset = Eigen::Vector3d::Zero();
  VectorX tau = VectorX::Zero(m.nq);
  Data d(m);
  IcrRecord rec(T);
  const long steps = std::lround(T / dt);
  for (long k = 0; k <= steps; ++k) {
    const double t = k * dt;
    const Eigen::Vector3d tb = twist_body(t);
    const double c = std::cos(ref.z()), s = std::sin(ref.z());
    const Eigen::Vector3d vref(c * tb.x() - s * tb.y(), s * tb.x() + c * tb.y(), tb.z());
    const Eigen::Vector3d pose = plant.q().head<3>();
    Eigen::Vector3d err = ref - pose;
    err.z() = std::remainder(err.z(), 2 * M_PI);
    // return loop (Fig. 3.10) on the pose error, the avoidance's offset decays through it
    Eigen::Vector3d vcmd = vref + 4.0 * err + offset;
    if (on) {
      const SapResult r = platformSingularityAvoidance(vcmd, pose.z(), wheels, fmax, d0, gain);
      offset += dt * (r.rddot - 3.0 * offset);
      rec.dmin = std::min(rec.dmin, r.d);
      vcmd = vref + 4.0 * err + offset;
      if (k % 10 == 0) rec.dicr.push_back(std::isfinite(r.d) ? r.d : 10.0);
    } else {
      const SapResult r = platformSingularityAvoidance(vcmd, pose.z(), wheels, 0, d0, 0);
      rec.dmin = std::min(rec.dmin, r.d);
      if (k % 10 == 0) rec.dicr.push_back(std::isfinite(r.d) ? r.d : 10.0);
    }
    // the upper body holds its posture with gravity compensation
    computeGravity(m, d, plant.q());
    tau = d.g;
    for (int j = 3; j < m.nq; ++j) tau[j] += -200 * (plant.q()[j] - q0[j]) - 20 * plant.qd()[j];
    plant.setCommand(tau, vcmd, Eigen::Vector3d::Zero());
    plant.step();
    ref += dt * vref;
    rec.step(k, t, err, plant);
  }
  return rec.result(sets, on, omega, "kinematic", "");
}

}  // namespace

const std::vector<ScenarioInfo>& thesisScenarios() {
  static const std::vector<ScenarioInfo> s = {
      {"planar4-projectors", "planar 4-DOF (Fig. 4.1), Table 4.1 hierarchy, Table 4.2 gains: every projector variant", 4.0},
      {"planar4-stability", "multi-level compliance, Tables 5.4/5.5, --set sim=1|2|3 tau_mu=true|false", 5.0},
      {"planar3-unilateral", "Sec. 4.4.3 singularity avoidance as unilateral constraint, --set hierarchy.activation=continuous|discontinuous", 6.0},
      {"sca-throw", "Table 3.1: the left hand thrown onto the right one, --set sca.damping_ratio=0|0.7|1.0|1.3 tau_mu=false|true", 2.0},
      {"table-unilateral", "Fig. 4.20/4.21: TCP 0.3 m down toward a table, --set hierarchy.activation=...", 5.0},
      {"icr", "Sec. 3.2.6: 2.1 rad/s base rotation passing the ICR near a wheel, --set sap.enabled=true|false loop=kinematic|controller", 4.0},
      {"torso-workspace", "Sec. 3.3.5: a push moving the torso toward its workspace boundaries", 5.0},
      {"wholebody-trajectory", "Fig. 6.5: right TCP 1 m forward and back with the default hierarchy, --set tau_mu=true|false", 11.0},
      {"tau-mu", "Fig. 5.21-5.23: a step of the right TCP with the default hierarchy, tau_mu (5.60) on and off, --set step=0.1", 6.0},
  };
  return s;
}

bool isThesisScenario(const std::string& name) {
  for (const auto& s : thesisScenarios())
    if (s.name == name) return true;
  return false;
}

json runThesisScenario(const SimRequest& req) {
  const auto wall0 = std::chrono::steady_clock::now();
  json r;
  const std::string& n = req.scenario;
  if (n == "planar4-projectors") r = planar4Projectors(req);
  else if (n == "planar4-stability") r = planar4Stability(req);
  else if (n == "planar3-unilateral") r = planar3Unilateral(req);
  else if (n == "sca-throw") r = scaThrow(req);
  else if (n == "table-unilateral") r = tableUnilateral(req);
  else if (n == "icr") r = icr(req);
  else if (n == "torso-workspace") r = torsoWorkspace(req);
  else if (n == "wholebody-trajectory") r = wholebodyTrajectory(req);
  else if (n == "tau-mu") r = tauMuComparison(req);
  else throw UsageError("unknown scenario '" + n + "'");
  r["summary"]["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // the smallest storage function of each level the run recorded ((5.64) is >= 0)
  if (r.contains("series") && r["series"].is_object()) {
    json smin = json::array();
    for (int l = 1; r["series"].contains("S." + std::to_string(l)); ++l) {
      double m = INFINITY;
      for (const auto& v : r["series"]["S." + std::to_string(l)])
        if (v.is_number()) m = std::min(m, v.get<double>());
      smin.push_back(m);
    }
    if (!smin.empty()) r["summary"]["S_min_per_level"] = smin;
  }
  return r;
}

}  // namespace chore::cli
