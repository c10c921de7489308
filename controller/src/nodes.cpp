#include "chore/nodes.hpp"

#include <climits>
#include <cmath>
#include <random>
#include <vector>

#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/contact_sensor_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "chore/wire.hpp"

namespace chore {

chore_msgs::controller_config_t configToMsg(const ControllerConfig& c) {
  chore_msgs::controller_config_t m{};
  m.version = chore_msgs::controller_config_t::VERSION;
  m.config_id = c.config_id;
  m.n_cartesian = static_cast<int32_t>(c.cartesian.size());
  for (const auto& t : c.cartesian) {
    chore_msgs::cartesian_task_t ct{};
    ct.name = t.name;
    ct.frame = sideName(t.side);
    ct.active = t.active;
    ct.level = t.level;
    for (int i = 0; i < 3; ++i) {
      ct.k_tra[i] = t.k_tra[i];
      ct.k_rot[i] = t.k_rot[i];
      ct.ref_pos[i] = t.ref_pos[i];
    }
    for (int i = 0; i < 6; ++i) {
      ct.wrench_lower[i] = t.wrench_lower[i];
      ct.wrench_upper[i] = t.wrench_upper[i];
    }
    ct.ref_quat[0] = t.ref_quat.w();
    ct.ref_quat[1] = t.ref_quat.x();
    ct.ref_quat[2] = t.ref_quat.y();
    ct.ref_quat[3] = t.ref_quat.z();
    ct.damping_ratio = t.damping_ratio;
    ct.traj_duration = t.traj_duration;
    ct.traj_linear = t.traj_linear ? 1 : 0;
    ct.force_feedback = t.force_feedback;
    ct.force_feedback_i = t.force_feedback_i;
    m.cartesian.push_back(ct);
  }
  m.joint_damping = c.joint_damping;
  m.damping_floor = c.damping_floor;
  m.base_active = c.base_active;
  for (int i = 0; i < 3; ++i) {
    m.adm_mass[i] = c.adm_mass[i];
    m.adm_damping[i] = c.adm_damping[i];
  }
  m.coupling_compensation = c.coupling_compensation;
  m.tau_mu = c.tau_mu;
  m.gravity_compensation = c.gravity_compensation;
  m.gravity_identification = c.gravity_identification;
  m.status_rate_hz = c.status_rate_hz;
  for (int s = 0; s < 2; ++s) {
    m.tool_mass[s] = c.tool_mass[s];
    for (int i = 0; i < 3; ++i) {
      m.tool_com[s][i] = c.tool_com[s][i];
      m.tool_tip[s][i] = c.tool_tip[s][i];
    }
    m.tool_rot[s][0] = c.tool_rot[s].w();
    for (int i = 0; i < 3; ++i) m.tool_rot[s][1 + i] = c.tool_rot[s].vec()[i];
  }
  m.projector = c.projector;
  m.transition_time = c.transition_time;
  for (const auto& t : c.tasks) {
    chore_msgs::task_spec_t ts{};
    ts.name = t.name;
    ts.type = t.type;
    ts.level = t.level;
    ts.active = t.active;
    ts.group = t.group;
    ts.side = sideName(t.side);
    for (const auto& [k, v] : t.params) {
      ts.keys.push_back(k);
      ts.values.push_back(v);
    }
    ts.n_params = static_cast<int32_t>(ts.keys.size());
    ts.target = t.target;
    ts.n_target = static_cast<int32_t>(t.target.size());
    m.tasks.push_back(ts);
  }
  m.n_tasks = static_cast<int32_t>(m.tasks.size());
  for (const auto& b : c.obstacles) {
    chore_msgs::box_obstacle_t bo{};
    bo.name = b.name;
    for (int i = 0; i < 3; ++i) bo.center[i] = b.center[i], bo.half[i] = b.half[i];
    bo.yaw = b.yaw;
    m.obstacles.push_back(bo);
  }
  m.n_obstacles = static_cast<int32_t>(m.obstacles.size());
  return m;
}

bool configFromMsg(const chore_msgs::controller_config_t& m, ControllerConfig* c, std::string* why) {
  if (m.version != chore_msgs::controller_config_t::VERSION) {
    *why = "config version " + std::to_string(m.version) + " not supported (expected " +
           std::to_string(chore_msgs::controller_config_t::VERSION) + ")";
    return false;
  }
  ControllerConfig o;
  o.config_id = m.config_id;
  for (const auto& ct : m.cartesian) {
    CartesianTaskConfig t;
    t.name = ct.name;
    if (ct.frame == "right")
      t.side = kRight;
    else if (ct.frame == "left")
      t.side = kLeft;
    else {
      *why = "cartesian task '" + ct.name + "': unknown frame '" + ct.frame + "' (right or left)";
      return false;
    }
    t.active = ct.active != 0;
    t.level = ct.level;
    for (int i = 0; i < 3; ++i) {
      t.k_tra[i] = ct.k_tra[i];
      t.k_rot[i] = ct.k_rot[i];
      t.ref_pos[i] = ct.ref_pos[i];
    }
    for (int i = 0; i < 6; ++i) {
      t.wrench_lower[i] = ct.wrench_lower[i];
      t.wrench_upper[i] = ct.wrench_upper[i];
    }
    t.ref_quat = Eigen::Quaterniond(ct.ref_quat[0], ct.ref_quat[1], ct.ref_quat[2], ct.ref_quat[3]);
    t.damping_ratio = ct.damping_ratio;
    t.traj_duration = ct.traj_duration;
    t.traj_linear = ct.traj_linear != 0;
    t.force_feedback = ct.force_feedback;
    t.force_feedback_i = ct.force_feedback_i;
    o.cartesian.push_back(t);
  }
  o.joint_damping = m.joint_damping;
  o.damping_floor = m.damping_floor;
  o.base_active = m.base_active != 0;
  for (int i = 0; i < 3; ++i) {
    o.adm_mass[i] = m.adm_mass[i];
    o.adm_damping[i] = m.adm_damping[i];
  }
  o.coupling_compensation = m.coupling_compensation != 0;
  o.tau_mu = m.tau_mu != 0;
  o.gravity_compensation = m.gravity_compensation != 0;
  o.gravity_identification = m.gravity_identification != 0;
  o.status_rate_hz = m.status_rate_hz;
  for (int s = 0; s < 2; ++s) {
    o.tool_mass[s] = m.tool_mass[s];
    o.tool_com[s] = Eigen::Vector3d(m.tool_com[s][0], m.tool_com[s][1], m.tool_com[s][2]);
    o.tool_tip[s] = Eigen::Vector3d(m.tool_tip[s][0], m.tool_tip[s][1], m.tool_tip[s][2]);
    const Eigen::Quaterniond r(m.tool_rot[s][0], m.tool_rot[s][1], m.tool_rot[s][2], m.tool_rot[s][3]);
    o.tool_rot[s] = r.coeffs().isZero(0.0) ? Eigen::Quaterniond::Identity() : r;  // all zero: TCP axes
  }
  o.projector = m.projector;
  o.transition_time = m.transition_time;
  for (const auto& ts : m.tasks) {
    TaskSpec t;
    t.name = ts.name;
    t.type = ts.type;
    t.level = ts.level;
    t.active = ts.active != 0;
    t.group = ts.group;
    if (ts.side == "right" || ts.side.empty())
      t.side = kRight;
    else if (ts.side == "left")
      t.side = kLeft;
    else {
      *why = "task '" + ts.name + "': unknown side '" + ts.side + "' (right or left)";
      return false;
    }
    for (int i = 0; i < ts.n_params; ++i) {
      if (t.params.count(ts.keys[i])) {
        *why = "task '" + ts.name + "': parameter '" + ts.keys[i] + "' given twice";
        return false;
      }
      t.params[ts.keys[i]] = ts.values[i];
    }
    t.target = ts.target;
    o.tasks.push_back(t);
  }
  for (const auto& b : m.obstacles) {
    BoxObstacle bo;
    bo.name = b.name;
    bo.center = Eigen::Vector3d(b.center[0], b.center[1], b.center[2]);
    bo.half = Eigen::Vector3d(b.half[0], b.half[1], b.half[2]);
    bo.yaw = b.yaw;
    o.obstacles.push_back(bo);
  }
  *c = o;
  return true;
}

// ---------------------------------------------------------------------------------------
struct ControllerNode::Impl {
  std::unique_ptr<Bus> own_bus;  // given an LCM: a fault-free bus of its own
  Bus& bus;
  lcm::LCM& lcm;
  WholeBodyController ctrl;
  const int n;
  chore_msgs::robot_state_t state;
  chore_msgs::joint_command_t cmd;
  chore_msgs::controller_status_t status;
  std::vector<uint8_t> buf;
  VectorX q, qd;
  bool have_state = false;
  bool pending_config = false;
  ControllerConfig pending;
  long dropped = 0, cycles = 0, commands = 0, statuses = 0;
  // the output limiter: the largest change per command [Nm] (inf: none), the joints it applies to
  double tau_step = INFINITY, rate_requested_max = 0;
  const int n_base;
  bool have_cmd = false;
  long rate_limited = 0;
  double t_cmd = 0;
  double next_status_t = 0, V_last = 0, V_inc_max = 0;
  bool have_V = false;
  int8_t health = chore_msgs::controller_status_t::HEALTH_NO_CONFIG;
  std::string health_msg = "no configuration received";
  std::array<Vector6d, 2> ft;  // the wrist F/T, low-passed (for the force feedback and the status)
  bool have_ft = false;
  double t_ft = 0;
  static constexpr double kFtFilter = 0.01;  // [s] the F/T filter's time constant
  std::vector<lcm::Subscription*> subs;

  Impl(lcm::LCM* l, Bus* b, const Model& model)
      : own_bus(b ? nullptr : std::make_unique<Bus>(*l)), bus(b ? *b : *own_bus), lcm(bus.lcm()), ctrl(model), n(model.nq), n_base(model.n_base) {
    state.q.reserve(n);
    state.qd.reserve(n);
    state.tau_measured.reserve(n);
    cmd.version = chore_msgs::joint_command_t::VERSION;
    cmd.n = n;
    cmd.tau.assign(n, 0.0);
    status.version = chore_msgs::controller_status_t::VERSION;
    status.message.reserve(256);
    status.d_min_self = status.d_min_env = status.d_icr = INFINITY;
    status.self_pair[0] = status.self_pair[1] = -1;
    resizeStatus(0, 0);
    buf.resize(64 * 1024);
    q = qd = VectorX::Zero(n);
    for (auto& w : ft) w.setZero();
    subs.push_back(lcm.subscribe(channels::kState, &Impl::onState, this));
    subs.push_back(lcm.subscribe(channels::kConfig, &Impl::onConfig, this));
  }

  // per-level and per-task arrays: sized when a configuration is applied, not in the cycle
  void resizeStatus(int levels, size_t tasks) {
    status.n_levels = levels;
    for (auto* v : {&status.S, &status.Sdot, &status.level_V, &status.level_err, &status.activation, &status.level_r,
                    &status.level_tau})
      v->assign(levels, 0.0);
    status.n_tasks = static_cast<int32_t>(tasks);
    status.task_name.assign(tasks, std::string());
    status.task_level.assign(tasks, 0);
    status.task_rows.assign(tasks, 0);
    for (auto* v : {&status.task_activation, &status.task_err, &status.task_tau}) v->assign(tasks, 0.0);
    const auto& o = ctrl.output();
    for (size_t k = 0; k < tasks && k < o.tasks.size(); ++k) {
      status.task_name[k] = o.tasks[k].name ? *o.tasks[k].name : "";
      status.task_level[k] = o.tasks[k].level;
    }
  }

  void applyConfig(const ControllerConfig& cfg) {
    std::string why;
    if (ctrl.configure(cfg, state.utime * 1e-6, q, &why)) {
      health = chore_msgs::controller_status_t::HEALTH_OK;
      health_msg.clear();
      resizeStatus(ctrl.output().n_levels, ctrl.output().tasks.size());
    } else {
      // keep running the last good configuration and say why
      health = ctrl.configured() ? chore_msgs::controller_status_t::HEALTH_CONFIG_REJECTED
                                 : chore_msgs::controller_status_t::HEALTH_NO_CONFIG;
      health_msg = "config " + std::to_string(cfg.config_id) + " rejected: " + why;
    }
  }

  void onConfig(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::controller_config_t msg;
    if (!wire::decode(msg, rb->data, rb->data_size)) {
      ++dropped;
      return;
    }
    ControllerConfig cfg;
    std::string why;
    if (!configFromMsg(msg, &cfg, &why)) {
      health = ctrl.configured() ? chore_msgs::controller_status_t::HEALTH_CONFIG_REJECTED
                                 : chore_msgs::controller_status_t::HEALTH_NO_CONFIG;
      health_msg = "config rejected: " + why;
      return;
    }
    if (!have_state) {
      pending = cfg;
      pending_config = true;
      return;
    }
    applyConfig(cfg);
  }

  // The 1 kHz path: decode into preallocated storage, compute, encode into a preallocated buffer.
  void onState(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (!wire::decode(state, rb->data, rb->data_size) || state.n != n ||
        static_cast<int>(state.q.size()) != n || state.version != chore_msgs::robot_state_t::VERSION) {
      ++dropped;
      return;
    }
    for (int i = 0; i < n; ++i) {
      q[i] = state.q[i];
      qd[i] = state.qd[i];
    }
    if (!q.allFinite() || !qd.allFinite()) {
      ++dropped;
      return;
    }
    have_state = true;
    if (pending_config) {
      pending_config = false;
      applyConfig(pending);
    }
    const double t = state.utime * 1e-6;
    // the wrist F/T low-passed (first order, kFtFilter), as a force-torque sensor's own filter
    // does, for the force feedback and the status: a sample's noise is the sensor's, not the
    // contact's (raw, 0.5 N of noise through the feedback made 1870 commands of the window
    // mission faster than 1 Nm/ms, against 48; the filter's lag raises the force peak ~0.2 N)
    const double h = have_ft ? std::clamp(t - t_ft, 0.0, 0.1) : 0.0;
    const double alpha = have_ft ? h / (kFtFilter + h) : 1.0;
    for (int s = 0; s < 2; ++s) {
      Vector6d raw;
      for (int i = 0; i < 6; ++i) {
        raw[i] = state.ft_wrench[s][i];
        if (std::isfinite(raw[i])) ft[s][i] += alpha * (raw[i] - ft[s][i]);
      }
      ctrl.setMeasuredWrench(s, ft[s]);
    }
    have_ft = true;
    t_ft = t;
    const ControllerOutput& o = ctrl.update(t, q, qd);
    ++cycles;
    cmd.utime = state.utime;
    cmd.state_seq = state.seq;
    limitRate(o.tau, t);
    for (int i = 0; i < 3; ++i) {
      cmd.base_vel[i] = o.base_vel[i];
      cmd.base_acc[i] = o.base_acc[i];
    }
    const int len = cmd.encode(buf.data(), 0, static_cast<int>(buf.size()));
    if (len > 0 && bus.publish(channels::kCommand, buf.data(), len) == 0) ++commands;
    if (have_V) V_inc_max = std::max(V_inc_max, o.V - V_last);
    V_last = o.V;
    have_V = true;
    if (t + 1e-9 >= next_status_t) {
      publishStatus(o, t);
      const double rate = ctrl.configured() ? ctrl.config().status_rate_hz : 100.0;
      next_status_t = t + 1.0 / rate - 1e-7;
      V_inc_max = -INFINITY;
    }
  }

  // The command's torques from the control law's, each joint's change since the last command cut
  // to tau_step (the base's coordinates are the admittance's, not torques).
  void limitRate(const VectorX& tau, double t) {
    bool limited = false;
    for (int i = 0; i < n; ++i) {
      double v = tau[i];
      if (!std::isfinite(v)) v = have_cmd ? cmd.tau[i] : 0.0;  // (the law outputs zero on non-finite values)
      if (have_cmd && i >= n_base) {
        const double d = v - cmd.tau[i];
        if (t > t_cmd) rate_requested_max = std::max(rate_requested_max, std::abs(d) / (t - t_cmd));
        if (std::abs(d) > tau_step) {
          v = cmd.tau[i] + std::copysign(tau_step, d);
          limited = true;
        }
      }
      cmd.tau[i] = v;
    }
    rate_limited += limited;
    have_cmd = true;
    t_cmd = t;
  }

  void publishStatus(const ControllerOutput& o, double t) {
    status.utime = state.utime;
    status.config_id = ctrl.configured() ? ctrl.config().config_id : -1;
    status.health = o.finite ? health : chore_msgs::controller_status_t::HEALTH_NUMERIC;
    status.message = o.finite ? health_msg : "non-finite control output: holding with gravity compensation";
    status.cycles = cycles;
    status.dropped_messages = dropped;
    status.tau_rate_limited = rate_limited;
    status.tau_rate_requested_max = rate_requested_max;
    for (int s = 0; s < 2; ++s) {
      for (int i = 0; i < 7; ++i) {
        status.tcp_pose[s][i] = o.tcp_pose[s][i];
        status.tcp_ref[s][i] = o.tcp_ref[s][i];
      }
      status.tcp_pos_err[s] = o.pos_err[s];
      status.tcp_rot_err[s] = o.rot_err[s];
      for (int i = 0; i < 6; ++i) {
        status.wrench_spring[s][i] = o.wrench_spring[s][i];
        status.wrench_estimate[s][i] = ft[s][i];  // wrist F/T sensor, low-passed
      }
    }
    const int nl = std::min<int>(status.n_levels, o.n_levels);
    for (int l = 0; l < nl; ++l) {
      const LevelStatus& ls = o.levels[l];
      status.S[l] = ls.S;
      status.Sdot[l] = ls.Sdot;
      status.level_V[l] = ls.V;
      status.level_err[l] = ls.err;
      status.activation[l] = ls.activation;
      status.level_r[l] = ls.r;
      status.level_tau[l] = ls.tau_norm;
    }
    const int nt = std::min<int>(status.n_tasks, static_cast<int>(o.tasks.size()));
    for (int k = 0; k < nt; ++k) {
      status.task_activation[k] = o.tasks[k].activation;
      status.task_err[k] = o.tasks[k].err;
      status.task_tau[k] = o.tasks[k].tau_norm;
      status.task_rows[k] = o.tasks[k].rows;
    }
    status.d_min_self = o.d_min_self;
    status.self_pair[0] = o.self_pair[0], status.self_pair[1] = o.self_pair[1];
    status.d_min_env = o.d_min_env;
    status.gravity_id_samples = o.gravity_id_samples;
    status.gravity_id_correction = o.gravity_id_correction;
    for (int s = 0; s < 2; ++s) status.manipulability[s] = o.manipulability[s];
    status.icr[0] = o.icr.x();
    status.icr[1] = o.icr.y();
    status.d_icr = o.d_icr;
    for (int w = 0; w < 4; ++w) status.steer_rate[w] = state.steer_rate[w];
    status.storage_kind = o.V_is_level_sum ? chore_msgs::controller_status_t::STORAGE_LEVEL_SUM
                                           : chore_msgs::controller_status_t::STORAGE_SUPERPOSITION;
    status.tau_mu_norm = o.tau_mu_norm;
    for (int s = 0; s < 2; ++s) status.ff_tank[s] = o.ff_tank[s];
    status.ff_tank_limited = o.ff_tank_limited;
    status.P_mu = o.P_mu;
    status.V = o.V;
    status.Vdot = o.Vdot;
    status.V_inc_max = std::isfinite(V_inc_max) ? V_inc_max : 0.0;
    status.P_diss = o.P_diss;
    status.E_kin = o.E_kin;
    for (int i = 0; i < 3; ++i) status.base_vel_des[i] = o.base_vel_des[i];
    const int len = status.encode(buf.data(), 0, static_cast<int>(buf.size()));
    if (len > 0 && bus.publish(channels::kStatus, buf.data(), len) == 0) ++statuses;
  }
};

ControllerNode::ControllerNode(lcm::LCM& lcm, const Model& model) : impl_(std::make_unique<Impl>(&lcm, nullptr, model)) {}
ControllerNode::ControllerNode(Bus& bus, const Model& model) : impl_(std::make_unique<Impl>(nullptr, &bus, model)) {}
ControllerNode::~ControllerNode() {
  for (auto* s : impl_->subs) impl_->lcm.unsubscribe(s);
}
void ControllerNode::setTorqueRateLimit(double rate, double period) {
  impl_->tau_step = rate > 0 && period > 0 ? rate * period : INFINITY;
}
long ControllerNode::rateLimited() const { return impl_->rate_limited; }
long ControllerNode::droppedMessages() const { return impl_->dropped; }
long ControllerNode::cycles() const { return impl_->cycles; }
long ControllerNode::commandsPublished() const { return impl_->commands; }
long ControllerNode::statusPublished() const { return impl_->statuses; }
const WholeBodyController& ControllerNode::controller() const { return impl_->ctrl; }

// ---------------------------------------------------------------------------------------
struct PlantNode::Impl {
  std::unique_ptr<Bus> own_bus;
  Bus& bus;
  lcm::LCM& lcm;
  Plant& plant;
  const int n;
  chore_msgs::robot_state_t state;
  chore_msgs::joint_command_t cmd;
  std::vector<uint8_t> buf;
  VectorX tau;
  long dropped = 0, seq = 0, contacts_sent = 0;
  int64_t cmd_seq = -1;
  bool have_cmd = false;
  SensorFaults sf;
  std::mt19937_64 rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  VectorX q_bias;
  std::array<Eigen::Vector3d, 2> f_bias{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}, m_bias{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};

  void setSensorFaults(const SensorFaults& f) {
    sf = f;
    rng.seed(f.seed ^ 0x5e45035ull);
    q_bias = VectorX::Zero(n);
    std::uniform_int_distribution<int> sign(0, 1);
    for (int i = 0; i < n; ++i) q_bias[i] = f.q_bias * (sign(rng) ? 1.0 : -1.0);
    auto direction = [&] {
      Eigen::Vector3d d;
      do d = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
      while (d.norm() < 1e-6);
      return Eigen::Vector3d(d.normalized());
    };
    for (int s = 0; s < 2; ++s) f_bias[s] = f.ft_force_bias * direction(), m_bias[s] = f.ft_torque_bias * direction();
  }
  std::vector<lcm::Subscription*> subs;

  Impl(lcm::LCM* l, Bus* b, Plant& p)
      : own_bus(b ? nullptr : std::make_unique<Bus>(*l)), bus(b ? *b : *own_bus), lcm(bus.lcm()), plant(p), n(p.model().nq) {
    state.version = chore_msgs::robot_state_t::VERSION;
    state.n = n;
    state.q.assign(n, 0.0);
    state.qd.assign(n, 0.0);
    state.tau_measured.assign(n, 0.0);
    cmd.tau.reserve(n);
    buf.resize(16 * 1024);
    tau = VectorX::Zero(n);
    subs.push_back(lcm.subscribe(channels::kCommand, &Impl::onCommand, this));
    subs.push_back(lcm.subscribe(channels::kDisturbance, &Impl::onDisturbance, this));
    subs.push_back(lcm.subscribe(channels::kTool, &Impl::onTool, this));
  }

  void onTool(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::plant_tool_t m{};
    if (!wire::decode(m, rb->data, rb->data_size) || (m.side != 0 && m.side != 1)) {
      ++dropped;
      return;
    }
    if (!m.attach) {
      plant.detachTool(m.side);
      return;
    }
    Tool t;
    t.mass = m.mass;
    t.com = Eigen::Vector3d(m.com[0], m.com[1], m.com[2]);
    t.tip = Eigen::Vector3d(m.tip[0], m.tip[1], m.tip[2]);
    t.tip_radius = m.tip_radius;
    if (!std::isfinite(t.mass) || t.mass < 0 || !t.com.allFinite() || !t.tip.allFinite() || !std::isfinite(t.tip_radius) ||
        t.tip_radius < 0) {
      ++dropped;
      return;
    }
    plant.attachTool(m.side, t);
  }

  void onCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (!wire::decode(cmd, rb->data, rb->data_size) || cmd.n != n ||
        static_cast<int>(cmd.tau.size()) != n || cmd.version != chore_msgs::joint_command_t::VERSION) {
      ++dropped;
      return;
    }
    for (int i = 0; i < n; ++i) tau[i] = cmd.tau[i];
    const Eigen::Vector3d v(cmd.base_vel[0], cmd.base_vel[1], cmd.base_vel[2]);
    const Eigen::Vector3d a(cmd.base_acc[0], cmd.base_acc[1], cmd.base_acc[2]);
    if (!tau.allFinite() || !v.allFinite() || !a.allFinite()) {
      ++dropped;
      return;
    }
    plant.setCommand(tau, v, a);
    have_cmd = true;
    cmd_seq = cmd.state_seq;
  }

  void onDisturbance(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::plant_disturbance_t d;
    if (!wire::decode(d, rb->data, rb->data_size)) {
      ++dropped;
      return;
    }
    const int f = plant.model().frameId(d.link);
    const Eigen::Vector3d force(d.force[0], d.force[1], d.force[2]), pt(d.point[0], d.point[1], d.point[2]);
    if (f < 0 || plant.model().frames[f].body < 0 || !force.allFinite() || !pt.allFinite() ||
        !std::isfinite(d.duration) || d.duration < 0) {
      ++dropped;
      return;
    }
    const Frame& fr = plant.model().frames[f];
    const Eigen::Vector3d p_body = fr.placement.r + fr.placement.E.transpose() * pt;
    plant.addPush(fr.body, p_body, force, plant.time() + d.duration);
  }

  bool publish() {
    state.utime = static_cast<int64_t>(std::llround(plant.time() * 1e6));
    state.seq = seq++;
    for (int i = 0; i < n; ++i) {
      state.q[i] = plant.q()[i];
      state.qd[i] = plant.qd()[i];
      state.tau_measured[i] = plant.tauApplied()[i];
    }
    for (int s = 0; s < 2; ++s) {
      const Vector6d w = plant.tcpWrench(s);
      for (int i = 0; i < 6; ++i) state.ft_wrench[s][i] = w[i];
    }
    if (sf.any()) {  // what the sensors make of it
      for (int i = 0; i < n; ++i) {
        state.q[i] += q_bias[i] + sf.q_noise * gauss(rng);
        state.qd[i] += sf.qd_noise * gauss(rng);
      }
      for (int s = 0; s < 2; ++s)
        for (int i = 0; i < 3; ++i) {
          state.ft_wrench[s][i] += f_bias[s][i] + sf.ft_force_noise * gauss(rng);
          state.ft_wrench[s][3 + i] += m_bias[s][i] + sf.ft_torque_noise * gauss(rng);
        }
    }
    for (int w = 0; w < 4; ++w) {
      state.steer[w] = plant.steerAngle(w);
      state.steer_rate[w] = plant.steerRate(w);
    }
    const PlantSafety& ps = plant.safety();
    auto count = [](long v) { return static_cast<int32_t>(std::min<long>(v, INT32_MAX)); };
    state.tau_limit_count = count(ps.tau_limit_count);
    state.tau_rate_count = count(ps.tau_rate_count);
    state.tau_rate_max = ps.tau_rate_max;
    state.command_timeouts = count(ps.command_timeouts);
    const int len = state.encode(buf.data(), 0, static_cast<int>(buf.size()));
    const bool sent = len > 0 && bus.publish(channels::kState, buf.data(), len) == 0;
    // contact sensing at 100 Hz while there is contact
    if (seq % 10 == 0 && !plant.contacts().empty()) {
      chore_msgs::contact_sensor_t c{};
      c.utime = state.utime;
      for (const auto& ci : plant.contacts()) {
        c.volume.push_back(plant.contactVolumeName(ci.volume));
        c.point.push_back({ci.point_w.x(), ci.point_w.y(), ci.point_w.z()});
        c.force.push_back({ci.force_w.x(), ci.force_w.y(), ci.force_w.z()});
      }
      c.n = static_cast<int32_t>(c.volume.size());
      if (bus.publish(channels::kContacts, &c) == 0) ++contacts_sent;
    }
    return sent;
  }
};

PlantNode::PlantNode(lcm::LCM& lcm, Plant& plant) : impl_(std::make_unique<Impl>(&lcm, nullptr, plant)) {}
PlantNode::PlantNode(Bus& bus, Plant& plant) : impl_(std::make_unique<Impl>(nullptr, &bus, plant)) {}
PlantNode::~PlantNode() {
  for (auto* s : impl_->subs) impl_->lcm.unsubscribe(s);
}
bool PlantNode::publishState() { return impl_->publish(); }
void PlantNode::setSensorFaults(const SensorFaults& f) { impl_->setSensorFaults(f); }
long PlantNode::contactsPublished() const { return impl_->contacts_sent; }
long PlantNode::droppedMessages() const { return impl_->dropped; }
bool PlantNode::haveCommand() const { return impl_->have_cmd; }
int64_t PlantNode::lastStateSeq() const { return impl_->seq - 1; }
int64_t PlantNode::lastCommandSeq() const { return impl_->cmd_seq; }

}  // namespace chore
