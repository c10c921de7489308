#include "sim.hpp"
#include "chore/lcm_log.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <sstream>

#include "chore/bus.hpp"
#include "chore/executive.hpp"
#include "chore/nodes.hpp"
#include "faults.hpp"
#include "sim_thesis.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "chore/wire.hpp"

namespace chore::cli {

using nlohmann::json;

const std::vector<ScenarioInfo>& scenarios() {
  static std::vector<ScenarioInfo> s = {
      {"step", "right TCP reference jumps 0.2 m forward; k_tra 500 N/m, k_rot 100 Nm/rad, xi 0.7, base active (Fig. 6.4)", 4.0},
      {"phri", "a 40 N push on the right hand for 1 s, then release; Table 5.2 gains (Fig. 5.8)", 8.0},
      {"admittance-critical", "M_adm diag(3, 3, 1), D_adm diag(21, 21, 7) and a push (Fig. 5.9 vs 5.10)", 12.0},
      {"wall-contact", "tool reference 5 cm behind a wall, normal force limit +10 N (window row of Table 7.1)", 5.0},
  };
  static bool merged = false;
  if (!merged) {
    for (const auto& t : thesisScenarios()) s.push_back(t);
    merged = true;
  }
  return s;
}

namespace {

// Scenario-specific defaults, applied before the user's --set.
void scenarioDefaults(const std::string& name, SimParams& p) {
  if (name == "step") {
    p.k_tra.setConstant(500);
    p.k_rot.setConstant(100);
    // Table 5.2's light admittance (7.5 kg, 24 kg/s) leaves the base-spring mode at xi ~ 0.2:
    // the base coasts and the TCP overshoots ~8 cm. A heavier, well-damped admittance (max base
    // speed F/d = 0.4 m/s at 100 N, (5.5)) keeps the step within the torque limits.
    p.adm_mass = Eigen::Vector3d(15, 15, 2.5);
    p.adm_damping = Eigen::Vector3d(250, 250, 20);
    p.status_rate = 1000;  // per-cycle V for the passivity check
  } else if (name == "phri") {
    p.k_tra.setConstant(1000);  // Table 5.2
    p.k_rot.setConstant(100);
  } else if (name == "admittance-critical") {
    p.k_tra.setConstant(1000);
    p.k_rot.setConstant(100);
    p.adm_mass = Eigen::Vector3d(3, 3, 1);
    p.adm_damping = Eigen::Vector3d(21, 21, 7);
  } else if (name == "wall-contact") {
    // Window row of Table 7.1, tool x = surface normal. Its 100 N/m normal stiffness with a 5 cm
    // offset would give 5 N, below the 10 N limit this scenario is about; 500 N/m makes the force
    // limit the bound (Sec. 7.3), as intended.
    p.k_tra = Eigen::Vector3d(500, 500, 1000);
    p.k_rot = Eigen::Vector3d(500, 10, 10);
    p.force_lower = Eigen::Vector3d::Constant(-INFINITY);
    p.force_upper = Eigen::Vector3d(10, INFINITY, INFINITY);
    p.base_active = false;  // the admittance would drive the base into the wall (tau_r,ext = 0)
    p.event_time = 0.5;
    p.traj_duration = 1.5;
  }
}

struct Series {
  std::vector<std::string> order;
  std::map<std::string, json> data;
  void add(const std::string& k, json v) {
    auto it = data.find(k);
    if (it == data.end()) {
      order.push_back(k);
      it = data.emplace(k, json::array()).first;
    }
    it->second.push_back(std::move(v));
  }
  const json& operator[](const std::string& k) const { return data.at(k); }
};

// Observer node: turns state, command and status messages into series, and logs every message.
struct Recorder {
  lcm::LCM& lcm;
  chore_msgs::robot_state_t state;
  chore_msgs::joint_command_t cmd, cmd_prev;
  bool have_cmd = false;
  double tau_rate_max = 0;
  Series series;
  lcm::LogFile* log = nullptr;
  int64_t now_us = 0;
  long status_count = 0;
  int last_health = -1;
  std::string last_message;

  explicit Recorder(lcm::LCM& l) : lcm(l) {
    lcm.subscribe(channels::kState, &Recorder::onState, this);
    lcm.subscribe(channels::kCommand, &Recorder::onCommand, this);
    lcm.subscribe(channels::kStatus, &Recorder::onStatus, this);
    lcm.subscribe(".*", &Recorder::onAny, this);
  }
  void onAny(const lcm::ReceiveBuffer* rb, const std::string& ch) { logMessage(log, now_us, rb, ch); }
  long saturated_cycles = 0;
  std::vector<double> S_min;  // the smallest S_i of each level over the run
  void onState(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (!wire::decode(state, rb->data, rb->data_size)) return;
    // the plant applies the last command; a difference is a torque limit at work
    if (have_cmd && cmd.tau.size() == state.tau_measured.size()) {
      for (size_t i = 3; i < cmd.tau.size(); ++i)
        if (std::abs(cmd.tau[i] - state.tau_measured[i]) > 1e-9) {
          ++saturated_cycles;
          break;
        }
    }
  }
  void onCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (!wire::decode(cmd, rb->data, rb->data_size)) return;
    if (have_cmd && cmd.utime > cmd_prev.utime && cmd.tau.size() == cmd_prev.tau.size()) {
      const double dt = (cmd.utime - cmd_prev.utime) * 1e-6;
      for (size_t i = 0; i < cmd.tau.size(); ++i)
        tau_rate_max = std::max(tau_rate_max, std::abs(cmd.tau[i] - cmd_prev.tau[i]) / dt);
    }
    cmd_prev = cmd;
    have_cmd = true;
  }
  void onStatus(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::controller_status_t s;
    if (!wire::decode(s, rb->data, rb->data_size)) return;
    ++status_count;
    last_health = s.health;
    for (int l = 0; l < s.n_levels && l < 64; ++l) {
      if (static_cast<int>(S_min.size()) <= l) S_min.resize(l + 1, INFINITY);
      S_min[l] = std::min(S_min[l], s.S[l]);
    }
    last_message = s.message;
    const char* side[2] = {"right", "left"};
    series.add("t", s.utime * 1e-6);
    for (int k = 0; k < 2; ++k) {
      const std::string sfx = std::string(".") + side[k];
      series.add("tcp_pos_err" + sfx, s.tcp_pos_err[k]);
      series.add("tcp_rot_err" + sfx, s.tcp_rot_err[k]);
      series.add("tcp_pos" + sfx, json::array({s.tcp_pose[k][0], s.tcp_pose[k][1], s.tcp_pose[k][2]}));
      series.add("tcp_ref" + sfx, json::array({s.tcp_ref[k][0], s.tcp_ref[k][1], s.tcp_ref[k][2]}));
      // force the tool exerts on the environment, tool frame (the sensor measures the reverse)
      series.add("F_contact" + sfx, json::array({-state.ft_wrench[k][0], -state.ft_wrench[k][1], -state.ft_wrench[k][2]}));
      series.add("F_spring" + sfx, json::array({s.wrench_spring[k][0], s.wrench_spring[k][1], s.wrench_spring[k][2]}));
    }
    series.add("V", s.V);
    series.add("Vdot", s.Vdot);
    series.add("V_inc_max", s.V_inc_max);
    series.add("P_diss", s.P_diss);
    series.add("E_kin", s.E_kin);
    for (int l = 0; l < s.n_levels; ++l) {
      series.add("S." + std::to_string(l + 1), s.S[l]);
      series.add("Sdot." + std::to_string(l + 1), s.Sdot[l]);
    }
    if (state.q.size() >= 3) {
      series.add("base_pose", json::array({state.q[0], state.q[1], state.q[2]}));
      series.add("base_vel", json::array({state.qd[0], state.qd[1], state.qd[2]}));
    }
    series.add("base_vel_des", json::array({s.base_vel_des[0], s.base_vel_des[1], s.base_vel_des[2]}));
    series.add("tau", json(cmd.tau));
    series.add("tau_rate_max", tau_rate_max);
    series.add("health", s.health);
    tau_rate_max = 0;
  }
};

std::vector<double> scalars(const json& a) {
  std::vector<double> v;
  v.reserve(a.size());
  for (const auto& x : a) v.push_back(x.get<double>());
  return v;
}

double peakRssMb() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

// first time >= t0 after which f(i) holds for every later sample; NaN if never
double settleTime(const std::vector<double>& t, double t0, const std::function<bool(size_t)>& ok) {
  double ts = NAN;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t0) continue;
    if (ok(i)) {
      if (std::isnan(ts)) ts = t[i];
    } else {
      ts = NAN;
    }
  }
  return std::isnan(ts) ? NAN : ts - t0;
}

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json summarize(const std::string& name, const SimParams& p, const Series& s, const Eigen::Vector3d& tcp0) {
  json out;
  const auto t = scalars(s["t"]);
  const auto err = scalars(s["tcp_pos_err.right"]);
  const auto V = scalars(s["V"]);
  const auto Vinc = scalars(s["V_inc_max"]);
  const double te = p.event_time;
  double final_err = err.empty() ? NAN : err.back();
  out["final_pos_err"] = num(final_err);
  out["final_rot_err"] = num(s["tcp_rot_err.right"].empty() ? NAN : s["tcp_rot_err.right"].back().get<double>());
  double trm = 0;
  for (const auto& x : s["tau_rate_max"]) trm = std::max(trm, x.get<double>());
  out["tau_rate_max"] = trm;
  if (name == "step") {
    const Eigen::Vector3d target = tcp0 + Eigen::Vector3d(p.step, 0, 0);
    const double ts = settleTime(t, te, [&](size_t i) { return err[i] < 0.01; });
    double over = 0, vinc = -INFINITY;
    for (size_t i = 0; i < t.size(); ++i) {
      if (t[i] <= te + 1e-9) continue;
      const auto& pp = s["tcp_pos.right"][i];
      over = std::max(over, (pp[0].get<double>() - target.x()) * (p.step >= 0 ? 1 : -1));
      if (t[i] > te + p.traj_duration + 1e-6) vinc = std::max(vinc, Vinc[i]);
    }
    out["settle_time_1cm"] = num(ts);
    out["overshoot_m"] = over;
    out["overshoot_pct"] = std::abs(p.step) > 0 ? 100.0 * over / std::abs(p.step) : 0.0;
    out["V_increase_max_per_step"] = num(vinc);
    out["settled_within_0.5s"] = std::isfinite(ts) && ts <= 0.5;
  } else if (name == "phri" || name == "admittance-critical") {
    const double tr = te + p.push_duration;
    double dev = 0, vpeak = 0, vmax_late = 0, v5 = NAN, base_travel = 0;
    const auto& b0 = s["base_pose"].front();
    int sign_changes = 0;
    double last_sign = 0;
    // the oscillation after the release, from the base's x velocity: its frequency from the zero
    // crossings, its decay as the amplitude ratio one period apart (< 1: it decays); over the
    // half cycles whose peak exceeds 1 mm/s
    std::vector<double> cross, peak;
    double seg_peak = 0, prev_vx = NAN, prev_t = NAN;
    for (size_t i = 0; i < t.size(); ++i) {
      if (t[i] >= te && t[i] <= tr + 0.5) dev = std::max(dev, err[i]);
      if (t[i] >= te) vpeak = std::max(vpeak, V[i]);
      if (t[i] >= tr + 5.0) vmax_late = std::max(vmax_late, V[i]);
      if (std::isnan(v5) && t[i] >= tr + 5.0) v5 = V[i];
      const auto& b = s["base_pose"][i];
      base_travel = std::max(base_travel, std::hypot(b[0].get<double>() - b0[0].get<double>(), b[1].get<double>() - b0[1].get<double>()));
      if (t[i] > tr) {
        const double vx = s["base_vel"][i][0].get<double>();
        if (std::abs(vx) > 1e-3) {
          const double sg = vx > 0 ? 1 : -1;
          if (last_sign != 0 && sg != last_sign) ++sign_changes;
          last_sign = sg;
        }
        if (std::isfinite(prev_vx) && (vx > 0) != (prev_vx > 0)) {
          if (seg_peak > 1e-3) {
            cross.push_back(prev_t + (t[i] - prev_t) * prev_vx / (prev_vx - vx));
            peak.push_back(seg_peak);
          }
          seg_peak = 0;
        }
        seg_peak = std::max(seg_peak, std::abs(vx));
        prev_vx = vx, prev_t = t[i];
      }
    }
    out["max_deviation_m"] = dev;
    out["settle_time_after_release_1cm"] = num(settleTime(t, tr, [&](size_t i) { return err[i] < 0.01; }));
    out["base_travel_max_m"] = base_travel;
    out["V_peak"] = vpeak;
    out["V_release_plus_5s"] = num(v5);
    out["V_ratio_5s"] = num(vpeak > 0 ? v5 / vpeak : NAN);
    out["V_max_after_5s_ratio"] = vpeak > 0 && t.back() >= tr + 5.0 ? json(vmax_late / vpeak) : json(nullptr);
    out["base_vel_sign_changes_after_release"] = sign_changes;
    const size_t nc = cross.size();
    out["oscillation_hz"] = nc >= 3 ? json((nc - 1) / (2 * (cross.back() - cross.front()))) : json(nullptr);
    // (the first half cycle after the release is the push's own return: from the second on)
    if (peak.size() >= 4) {
      double lr = 0;
      for (size_t k = 1; k + 2 < peak.size(); ++k) lr += std::log(peak[k + 2] / peak[k]);
      out["oscillation_decay_per_period"] = std::exp(lr / static_cast<double>(peak.size() - 3));
    } else {
      out["oscillation_decay_per_period"] = nullptr;
    }
    out["oscillation_half_cycles"] = static_cast<int>(peak.size());
    out["converged"] = vpeak > 0 && std::isfinite(v5) && v5 < 0.01 * vpeak && vmax_late < 0.01 * vpeak;
  } else if (name == "wall-contact") {
    const double tend = t.empty() ? 0 : t.back();
    double sum = 0, fmin = INFINITY, fmax = -INFINITY, ftan = 0, fpeak = 0;
    int cnt = 0;
    double t_contact = NAN;
    for (size_t i = 0; i < t.size(); ++i) {
      const auto& f = s["F_contact.right"][i];
      const double fn = f[0].get<double>(), fy = f[1].get<double>(), fz = f[2].get<double>();
      fpeak = std::max(fpeak, fn);
      if (std::isnan(t_contact) && fn > 0.1) t_contact = t[i];
      if (t[i] >= tend - 1.0) {
        sum += fn;
        ++cnt;
        fmin = std::min(fmin, fn);
        fmax = std::max(fmax, fn);
        ftan = std::max(ftan, std::hypot(fy, fz));
      }
    }
    out["normal_force_steady_mean"] = num(cnt ? sum / cnt : NAN);
    out["normal_force_steady_min"] = num(fmin);
    out["normal_force_steady_max"] = num(fmax);
    out["tangential_force_steady_max"] = num(cnt ? ftan : NAN);
    out["normal_force_peak"] = fpeak;
    out["contact_time"] = num(t_contact);
    out["force_limit"] = p.force_upper.x();
  }
  return out;
}

}  // namespace

json runSim(const SimRequest& req) {
  if (isThesisScenario(req.scenario)) return runThesisScenario(req);
  const ScenarioInfo* info = nullptr;
  for (const auto& s : scenarios())
    if (s.name == req.scenario) info = &s;
  if (!info) {
    std::string known;
    for (const auto& s : scenarios()) known += (known.empty() ? "" : ", ") + s.name;
    throw UsageError("unknown scenario '" + req.scenario + "' (known: " + known + ")");
  }
  SimParams p;
  scenarioDefaults(info->name, p);
  for (const auto& a : req.sets) applySet(p, a);
  const double duration = req.duration >= 0 ? req.duration : info->duration;
  if (!std::isfinite(duration) || duration <= 0 || duration > 3600)
    throw UsageError("--duration must be in (0, 3600] s");

  const Model model = loadUrdf(req.urdf.empty() ? defaultUrdfPath() : req.urdf);
  if (model.n_base != 3 || model.frameId("right_tcp") < 0 || model.frameId("left_tcp") < 0)
    throw UsageError("URDF '" + model.urdf_path + "' lacks the planar base (base_x, base_y, base_theta) or the right_tcp/left_tcp frames");

  // ---- faults (chore run's settings; a home's world offsets need a home)
  FaultSpec faults;
  if (!req.faults.empty()) {
    faults = parseFaults(req.faults);
    if (!faults.world.empty()) throw UsageError("--faults: world offsets need a home (chore run --faults); chore sim has none");
    if (faults.mass_error > 0 && p.perturb_seed > 0)
      throw UsageError("--faults: masses are off by the fault setting or by plant.perturb_seed, not both");
    if (faults.seed == 0) faults.seed = 1;
  }
  // ---- the plant, with its own (optionally perturbed) copy of the model
  Model plant_model = model;
  if (p.perturb_seed > 0) perturbModel(plant_model, static_cast<unsigned>(p.perturb_seed), p.mass_error, p.com_shift);
  if (faults.mass_error > 0) perturbModel(plant_model, static_cast<unsigned>(faults.seed), faults.mass_error, 0.0);
  PlantParams pp;
  pp.base_lag = p.base_lag;
  pp.contact_stiffness = p.contact_stiffness;
  pp.contact_damping = p.contact_damping;
  pp.friction = p.friction;
  pp.torque_limits = p.torque_limits;
  Plant plant(plant_model, pp);
  Tool tool;
  tool.mass = p.tool_mass;
  tool.com = Eigen::Vector3d(p.tool_length / 2, 0, 0);
  tool.tip = Eigen::Vector3d(p.tool_length, 0, 0);
  tool.tip_radius = p.tool_radius;
  plant.attachTool(kRight, tool);
  Surface floor;
  floor.name = "floor";
  plant.addSurface(floor);

  const VectorX q0 = homePosture(model);
  plant.setState(q0, VectorX::Zero(model.nq));
  Data d(model);
  forwardKinematics(model, d, q0);
  Eigen::Matrix3d R0;
  Eigen::Vector3d p0;
  framePose(model, d, model.frameId("right_tcp"), R0, p0);
  // the controlled point: the tool's working point, the surface of its tip along TCP x
  const Eigen::Vector3d tool_tip(p.tool_length + p.tool_radius, 0, 0);
  p0 += R0 * tool_tip;

  if (info->name == "wall-contact") {
    Surface wall;
    wall.name = "wall";
    wall.normal = -Eigen::Vector3d::UnitX();  // facing the robot
    wall.point = Eigen::Vector3d(p0.x() + p.wall_gap, 0, 0);
    plant.addSurface(wall);
  }

  // ---- the controller configuration the scenario starts with: hold the right TCP
  ControllerConfig cfg;
  cfg.config_id = 1;
  CartesianTaskConfig task;
  task.name = "cartesian_right";
  task.side = kRight;
  task.k_tra = p.k_tra;
  task.k_rot = p.k_rot;
  task.damping_ratio = p.damping_ratio;
  task.wrench_lower << p.force_lower, p.torque_lower;
  task.wrench_upper << p.force_upper, p.torque_upper;
  task.ref_pos = p0;
  task.ref_quat = Eigen::Quaterniond(R0);
  cfg.cartesian.push_back(task);
  cfg.joint_damping = p.joint_damping;
  cfg.damping_floor = p.damping_floor;
  cfg.base_active = p.base_active;
  cfg.adm_mass = p.adm_mass;
  cfg.adm_damping = p.adm_damping;
  cfg.coupling_compensation = p.coupling_compensation;
  cfg.gravity_compensation = p.gravity_compensation;
  cfg.gravity_identification = p.gravity_identification;
  cfg.status_rate_hz = p.status_rate;
  cfg.tool_mass[kRight] = p.tool_mass;
  cfg.tool_com[kRight] = tool.com;
  cfg.tool_tip[kRight] = tool_tip;
  {
    const std::string why = validateConfig(cfg, model);
    if (!why.empty()) throw UsageError("invalid controller parameters: " + why);
  }

  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw std::runtime_error("cannot create the in-process LCM (memq://)");
  std::unique_ptr<lcm::LogFile> log;
  if (!req.log_path.empty()) {
    log = std::make_unique<lcm::LogFile>(req.log_path, "w");
    if (!log->good()) throw UsageError("cannot write log file '" + req.log_path + "'");
  }
  Bus bus(lcm);
  {
    std::string why;
    if (!bus.setFaults(faults.transport, faults.seed, &why)) throw UsageError("--faults: " + why);
  }
  ControllerNode ctrl_node(bus, model);
  PlantNode plant_node(bus, plant);
  if (faults.sensors.any()) {
    SensorFaults sf = faults.sensors;
    sf.seed = faults.seed;
    plant_node.setSensorFaults(sf);
  }
  Recorder rec(lcm);
  rec.log = log.get();

  auto publishConfig = [&](const ControllerConfig& c) {
    chore_msgs::controller_config_t m = configToMsg(c);
    m.utime = rec.now_us;
    bus.publish(channels::kConfig, &m);
  };
  auto drain = [&] {
    while (lcm.handleTimeout(0) > 0) {
    }
  };

  // ---- scenario events on simulated time
  struct Event {
    double t;
    std::function<void()> fire;
    bool done = false;
  };
  std::vector<Event> events;
  events.push_back({0.0, [&] { publishConfig(cfg); }});
  if (info->name == "step") {
    events.push_back({p.event_time, [&] {
                        ControllerConfig c = cfg;
                        c.config_id = 2;
                        c.cartesian[0].ref_pos = p0 + Eigen::Vector3d(p.step, 0, 0);
                        c.cartesian[0].traj_duration = p.traj_duration;
                        publishConfig(c);
                      }});
  } else if (info->name == "phri" || info->name == "admittance-critical") {
    events.push_back({p.event_time, [&] {
                        chore_msgs::plant_disturbance_t dm{};
                        dm.version = chore_msgs::plant_disturbance_t::VERSION;
                        dm.utime = rec.now_us;
                        dm.link = "right_tcp";
                        dm.force[0] = p.push_force;
                        dm.duration = p.push_duration;
                        bus.publish(channels::kDisturbance, &dm);
                      }});
  } else if (info->name == "wall-contact") {
    events.push_back({p.event_time, [&] {
                        ControllerConfig c = cfg;
                        c.config_id = 2;
                        // tool tip reference wall_offset behind the wall surface
                        c.cartesian[0].ref_pos = p0 + Eigen::Vector3d(p.wall_gap + p.wall_offset, 0, 0);
                        c.cartesian[0].traj_duration = p.traj_duration;
                        publishConfig(c);
                      }});
  }

  const auto wall0 = std::chrono::steady_clock::now();
  const long steps = std::lround(duration / pp.dt);
  const bool tty = isatty(STDERR_FILENO);
  long next_progress = 0;
  for (long k = 0; k <= steps; ++k) {
    const double t = k * pp.dt;
    rec.now_us = std::llround(t * 1e6);
    for (auto& e : events)
      if (!e.done && t + 1e-9 >= e.t) {
        e.fire();
        e.done = true;
      }
    bus.advance(rec.now_us);  // late messages due by now go out
    plant_node.publishState();
    drain();
    if (k == steps) break;
    plant.step();
    if (req.progress && k >= next_progress) {
      const auto& er = rec.series.data.count("tcp_pos_err.right") ? rec.series["tcp_pos_err.right"] : json::array();
      const auto& Vs = rec.series.data.count("V") ? rec.series["V"] : json::array();
      std::fprintf(stderr, "%s[%s] t = %5.2f / %.2f s  |e| = %6.2f cm  V = %8.4f J%s", tty ? "\r" : "",
                   info->name.c_str(), t, duration, er.empty() ? 0.0 : 100 * er.back().get<double>(),
                   Vs.empty() ? 0.0 : Vs.back().get<double>(), tty ? "   " : "\n");
      next_progress += tty ? 100 : std::max(1L, steps / 4);
    }
  }
  if (req.progress && tty) std::fprintf(stderr, "\n");
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  json out;
  out["scenario"] = info->name;
  out["description"] = info->description;
  out["duration_s"] = duration;
  json params = json::object();
  for (const auto& pi : paramRegistry()) params[pi.key] = formatValue(p, pi);
  out["params"] = params;
  json series = json::object();
  for (const auto& k : rec.series.order) series[k] = rec.series[k];
  out["series"] = series;
  json summary = summarize(info->name, p, rec.series, p0);
  summary["sim_time_s"] = duration;
  summary["wall_time_s"] = wall_s;
  summary["real_time_factor"] = duration / std::max(wall_s, 1e-9);
  summary["controller_cycles"] = ctrl_node.cycles();
  summary["torque_saturated_cycles"] = rec.saturated_cycles;
  summary["dropped_messages"] = ctrl_node.droppedMessages() + plant_node.droppedMessages();
  summary["final_health"] = rec.last_health;
  summary["final_health_message"] = rec.last_message;
  summary["peak_rss_mb"] = peakRssMb();
  summary["S_min_per_level"] = rec.S_min;
  out["summary"] = summary;
  long states_delivered = -1;
  if (!req.faults.empty()) {
    out["faults"] = faultsJson(faults);
    for (const auto& [ch, c] : bus.counters())
      if (ch == channels::kState) states_delivered = c.delivered - c.corrupted;
    out["transport"] = transportReport(bus);
  }
  // A run that diverged or never ran has failed (exit 1): the controller's last word was
  // non-finite output, its oscillation after a push grew (phri, admittance-critical: the
  // amplitude one period on larger), or it ran fewer than 90 % of the cycles (its states dropped).
  // (with transport faults: of the states the transport delivered intact)
  const long expected = states_delivered >= 0 ? states_delivered : static_cast<long>(std::floor(duration * 1000.0)) + 1;
  const json& decay = summary.contains("oscillation_decay_per_period") ? summary["oscillation_decay_per_period"] : json();
  const bool grows = decay.is_number() && decay.get<double>() > 1.0;
  char grows_msg[128] = "";
  if (grows)
    std::snprintf(grows_msg, sizeof grows_msg, "the run diverged: the oscillation after the push grows %.2f times a period (%.2f Hz)",
                  decay.get<double>(), summary["oscillation_hz"].get<double>());
  std::string failure;
  if (rec.last_health == chore_msgs::controller_status_t::HEALTH_NUMERIC)
    failure = "the run diverged: " + (rec.last_message.empty() ? std::string("non-finite control output") : rec.last_message);
  else if (grows)
    failure = grows_msg;
  else if (ctrl_node.cycles() < 0.9 * expected)
    failure = "the controller ran " + std::to_string(ctrl_node.cycles()) + " of " + std::to_string(expected) + " cycles (" +
              std::to_string(ctrl_node.droppedMessages() + plant_node.droppedMessages()) + " messages dropped)";
  out["success"] = failure.empty();
  if (!failure.empty()) out["failure"] = failure;
  return out;
}

std::string summaryTable(const json& r) {
  std::ostringstream o;
  o << "scenario " << r["scenario"].get<std::string>() << ": " << r["description"].get<std::string>() << "\n";
  for (const auto& [k, v] : r["summary"].items()) {
    char buf[160];
    if (v.is_number_float())
      std::snprintf(buf, sizeof buf, "  %-36s %.6g\n", k.c_str(), v.get<double>());
    else
      std::snprintf(buf, sizeof buf, "  %-36s %s\n", k.c_str(), v.dump().c_str());
    o << buf;
  }
  return o.str();
}

}  // namespace chore::cli
