#include "chore/executive.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <deque>
#include <functional>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_set>

#include "chore/channels.hpp"
#include "chore/config_msg.hpp"
#include "chore/controller.hpp"
#include "chore/error.hpp"
#include "chore/coverage.hpp"
#include "chore/home_world.hpp"
#include "chore/learned_world.hpp"
#include "chore/knowledge.hpp"
#include "chore/lcm_log.hpp"
#include "chore/model.hpp"
#include "chore/mission_plan.hpp"
#include "chore/monitor.hpp"
#include "chore/plan_api.hpp"
#include "chore/planner.hpp"
#include "chore/policy.hpp"
#include "chore/text.hpp"
#include "chore/tool_paths.hpp"
#include "chore/wire.hpp"
#include "chore_msgs/contact_sensor_t.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/mission_command_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/plan_request_t.hpp"
#include "chore_msgs/plan_response_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/robot_state_t.hpp"

namespace chore {

using nlohmann::json;
using Eigen::Vector3d;


json transportReport(const Bus& bus) {
  json tr = json::object();
  for (const auto& [ch, c] : bus.counters())
    if (c.dropped + c.duplicated + c.corrupted + c.delayed + c.reordered + c.overflow > 0)
      tr[ch] = {{"sent", c.sent}, {"delivered", c.delivered}, {"dropped", c.dropped}, {"duplicated", c.duplicated},
                {"corrupted", c.corrupted}, {"delayed", c.delayed}, {"reordered", c.reordered}, {"overflow", c.overflow}};
  return tr;
}

// ---- the mission ------------------------------------------------------------------------
namespace {

Vector3d v3(const kb::Value& v) { return Vector3d(v.vec[0], v.vec[1], v.vec[2]); }
Vector3d jv3(const json& a) { return Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()); }

double peakRssMb() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

struct Waypoint {
  double t;
  Vector3d ref, contact, base;
  Eigen::Quaterniond q;
  bool in_contact;
  bool rest = false;  // reached at rest (quintic), not streamed at constant velocity
  int panel = 0;      // a window in panels: the placement it is wiped from
};

// the working tool's contact sphere at its TCP (the plant's tool tip) [m]
constexpr double kTipRadius = 0.02;

// v with `digits` decimals, for reasons people read
std::string num(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// A base pose's rate from the poses dt apart around it (x, y, heading the short way): a streamed
// path's velocity at a waypoint, from its neighbours
Vector3d poseRate(const Vector3d& before, const Vector3d& after, double dt) {
  Vector3d v = after - before;
  v.z() = std::remainder(v.z(), 2 * M_PI);
  return v / dt;
}

class Mission {
 public:
  Mission(const MissionRequest& req, const ParsedCommand& pc)
      : req_(req),
        kbp_(req.kb_path.empty() ? kb::KnowledgeBase::defaultPath() : req.kb_path),
        home_held_(loadHomeFile(req.home_path)),
        home_(*home_held_),
        model_(loadUrdf(defaultUrdfPath())),
        lcm_(*req.lcm),
        own_bus_(req.bus ? nullptr : std::make_unique<Bus>(*req.lcm)),
        bus_(req.bus ? *req.bus : *own_bus_),
        lockstep_(req.lockstep) {
    if (!lcm_.good()) throw std::runtime_error("the executive's LCM is not good");
    kb::KnowledgeBase kb(kbp_);
    rc_ = kb.resolve(pc.chore);
    plan_ = exec::planMission(rc_.steps, pc.chore);
    rc_.targets = targetsOf(home_, rc_.target_class);
    target_name_ = pc.target;
    target_ = targetEntity(targetIn(home_, pc.target, rc_.target_class));
    tool_ = kb.get(rc_.tool);
    storageFor(home_, rc_.tool);  // the home says where the tool hangs
    chore_ = pc.chore;
    auto P = [&](const char* k) { return rc_.params.at(k).num; };
    tol_ = P("monitor.position_tolerance");
    stall_T_ = P("monitor.stall_time");
    hold_err_ = rc_.params.count("monitor.hold_error") ? P("monitor.hold_error") : 0.0;
    conflict_ratio_ = P("monitor.conflict_ratio");
    force_sat_T_ = P("monitor.force_saturation_time");
    max_retries_ = static_cast<int>(P("monitor.max_retries"));
    contact_loss_T_ = P("monitor.contact_loss_time");
    contact_min_ = P("monitor.contact_force_min");
    locate_margin_ = rc_.params.count("locate.margin") ? P("locate.margin") : 0.0;
    press_scale_max_ = rc_.params.count("monitor.stiffness_scale_max") ? P("monitor.stiffness_scale_max") : 4.0;
    self_min_ = rc_.params.count("monitor.self_collision_min") ? P("monitor.self_collision_min") : 0.0;
    drive_force_max_ = rc_.params.count("monitor.drive_force_max") ? P("monitor.drive_force_max") : 0.0;
    drive_posture_stop_ = rc_.params.count("monitor.drive_posture_stop") ? P("monitor.drive_posture_stop") : 0.0;
    remember_drive_contacts_ = !rc_.params.count("monitor.remember_drive_contacts") || P("monitor.remember_drive_contacts") > 0.5;
    // the force-limited translational axis of the tool frame (Table 7.1: window x, floor z)
    for (int i = 0; i < 3 && press_axis_ < 0; ++i)
      if (std::isfinite(rc_.params.at("cartesian.force_limit.upper").vec[i]) || std::isfinite(rc_.params.at("cartesian.force_limit.lower").vec[i]))
        press_axis_ = i;
    watchdog_ = P("monitor.watchdog");
    force_limit_ = rc_.params.at("cartesian.force_limit.upper").vec[0];
    if (rc_.target_class == "floor") force_limit_ = -rc_.params.at("cartesian.force_limit.lower").vec[2];
    exec::MonitorParams mp;
    mp.position_tolerance = tol_, mp.stall_time = stall_T_, mp.conflict_ratio = conflict_ratio_, mp.force_saturation_time = force_sat_T_;
    mp.contact_loss_time = contact_loss_T_, mp.contact_force_min = contact_min_, mp.force_limit = force_limit_;
    mp.self_collision_min = self_min_, mp.watchdog = watchdog_, mp.drive_force_max = drive_force_max_, mp.drive_posture_stop = drive_posture_stop_;
    for (const auto& v : model_.volumes) robot_info_.volumes.push_back(v.name);
    robot_info_.coords.assign(model_.coord_name.begin(), model_.coord_name.end());
    robot_info_.lower.assign(model_.lower.data(), model_.lower.data() + model_.nq);
    robot_info_.upper.assign(model_.upper.data(), model_.upper.data() + model_.nq);
    robot_info_.first_joint = model_.n_base;
    mon_ = std::make_unique<exec::Monitor>(mp, robot_info_);
    if (!req.log_path.empty()) {
      log_ = std::make_unique<lcm::LogFile>(req.log_path, "w");
      if (!log_->good()) throw UsageError("cannot write log file '" + req.log_path + "'");
      // a mission writes ~1 MB of log a simulated second: 1 MiB writes instead of 4 KiB ones
      std::setvbuf(log_->getFilePtr(), nullptr, _IOFBF, size_t(1) << 20);
    }
    if (log_) subs_.push_back(lcm_.subscribe(".*", &Mission::onAny, this));
    if (!lockstep_) subs_.push_back(lcm_.subscribe(channels::kMissionCommand, &Mission::onCommand, this));  // chore send
    if (lockstep_ && lockstep_->delivers()) {
      // the recorded inputs arrive through the executive's input port, in the log's order
      lockstep_->attach([this](const std::string& ch, const uint8_t* d, int n) { deliver(ch, d, n); });
    } else {
      subs_.push_back(lcm_.subscribe(channels::kStatus, &Mission::onStatus, this));
      subs_.push_back(lcm_.subscribe(channels::kState, &Mission::onState, this));
      subs_.push_back(lcm_.subscribe(channels::kCommand, &Mission::onJointCommand, this));
      subs_.push_back(lcm_.subscribe(channels::kPlanResponse, &Mission::onPlan, this));
      subs_.push_back(lcm_.subscribe(channels::kContacts, &Mission::onContacts, this));
    }
  }
  ~Mission() {
    for (auto* sub : subs_) lcm_.unsubscribe(sub);
  }

  json run();

 private:
  // where the robot stands to take the tool from its storage (home_world's pickupPose)
  Vector3d pickupPose() { return chore::pickupPose(home_, model_, tool_, currentMap()); }
  // The hand that takes the tool is near where it hangs (within the tool's grasp_tolerance),
  // or the fetch fails with the distance.
  bool graspReached() {
    const Vector3d hang = storageFor(home_, rc_.tool).tools.at(rc_.tool);
    Data d(model_);
    forwardKinematics(model_, d, qMeas());
    Eigen::Matrix3d R;
    Vector3d p;
    const std::string grasp = tool_.at("grasp").str;
    framePose(model_, d, model_.frameId(grasp == "left" ? "left_tcp" : "right_tcp"), R, p);
    const double dist = (p - hang).norm(), tol = tool_.params.count("grasp_tolerance") ? tool_.at("grasp_tolerance").num : 0.3;
    if (dist <= tol) {
      grasp_distance_ = dist;
      return true;
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, "the hand is %.2f m from where the %s hangs (grasp_tolerance %.2f m)", dist, rc_.tool.c_str(), tol);
    event("decision", {{"action", "hold and stop"}, {"reason", buf}});
    return failed(buf);
  }
  // ---- LCM
  // one received message, as LCM would hand it to the subscription of its channel
  void deliver(const std::string& ch, const uint8_t* data, int n) {
    lcm::ReceiveBuffer rb;
    rb.data = const_cast<uint8_t*>(data);
    rb.data_size = static_cast<uint32_t>(n);
    rb.recv_utime = now_us_;
    if (ch == channels::kState) onState(&rb, ch);
    else if (ch == channels::kStatus) onStatus(&rb, ch);
    else if (ch == channels::kCommand) onJointCommand(&rb, ch);
    else if (ch == channels::kContacts) onContacts(&rb, ch);
    else if (ch == channels::kPlanResponse) onPlan(&rb, ch);
  }
  void sent() {
    if (lockstep_) lockstep_->notePublished();
  }
  void onAny(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    if (req_.log_rate > 0 && (ch == channels::kState || ch == channels::kCommand)) {  // decimated
      int64_t& next = ch == channels::kState ? next_state_log_us_ : next_command_log_us_;
      if (now_us_ < next) return;
      next = now_us_ + static_cast<int64_t>(std::llround(1e6 / req_.log_rate)) - 500;  // (half a cycle of slack)
    }
    logMessage(log_.get(), now_us_, rb, ch);
  }
  int64_t next_state_log_us_ = 0, next_command_log_us_ = 0;
  void onStatus(const lcm::ReceiveBuffer* rb, const std::string&) {
    if (!wire::decode(status_, rb->data, rb->data_size)) return;
    findings_.clear();
    mon_->status(status_, state_.q, t_, expectation(), findings_);
    handle(findings_);
    if (!monitoring_) return;
    // the surface's coverage, where the wrist sensor measures contact
    const double t = status_.utime * 1e-6;
    if (coverage_on_ && mon_->lastForce() >= contact_min_)
      cov_.stamp(cov_.done, tcpMeas());
    // the progress line at 4 Hz (the coverage fraction walks the raster)
    if (t < next_line_t_) return;
    next_line_t_ = t + 0.25;
    char buf[160];
    std::snprintf(buf, sizeof buf, "err %5.1f cm  F %5.1f N  S1 %7.3f J  coverage %5.1f %%", 100 * mon_->lastError(), mon_->lastForce(),
                  mon_->lastS(), coverage_on_ ? 100 * cov_.fraction() : 0.0);
    progress_line_ = buf;
  }
  // what the step in progress expects, for the monitor
  exec::Expectation expectation() const {
    exec::Expectation e;
    e.phase = phase_name_;
    e.phase_t0 = phase_t0_;
    e.driving = phase_name_ == "fetch_tool" || phase_name_ == "drive" || phase_name_ == "stow_tool";
    e.cartesian = monitoring_;
    e.in_contact = in_contact_expected_;
    e.stroke = stroke_;
    e.drive_stop_armed = !drive_stop_pending_ && !drive_stopping_;
    e.task = chore_;
    e.normal = surface_n_;
    // a cup: the force its inner wall exerts on the tool points toward its axis
    if (rc_.target_class == "mug") e.toward_axis = true, e.axis_point = v3(target_.at("position"));
    return e;
  }
  // the monitor's findings, published in their order, with what each sets going
  void handle(const std::vector<exec::Finding>& fs) {
    using exec::Detection;
    for (const exec::Finding& f : fs) {
      switch (f.type) {
        case Detection::DriveForceLimit:
        case Detection::DrivePostureForced:
          // the drive reacts (protectiveStop)
          drive_stop_pending_ = true;
          drive_stop_cause_ = exec::name(f.type);
          drive_stop_detail_ = f.detail;
          break;
        case Detection::ContactLost:
          press_pending_ = true;  // the Cartesian phase reacts (pressHarder)
          break;
        case Detection::PlantSilent:
          plant_silent_ = true;
          break;
        case Detection::ObstacleSensed:
          // the learned world takes it where it is new; reported only then
          if (!world_.sense(f.at)) continue;
          break;
        default:
          break;
      }
      event(exec::name(f.type), f.detail);
    }
  }
  std::vector<exec::Finding> findings_;
  int jointAtStop() const { return exec::jointAtStop(robot_info_, state_.q); }
  void onState(const lcm::ReceiveBuffer* rb, const std::string&) {
    // decoded into a kept message (its arrays keep their storage), taken only when whole
    chore_msgs::robot_state_t& m = state_in_;
    if (!wire::decode(m, rb->data, rb->data_size) || m.n != model_.nq || static_cast<int>(m.q.size()) != model_.nq) return;
    std::swap(state_, m);
    ++states_;
    if (!lockstep_) {  // another process's plant sets the clock
      now_us_ = state_.utime;
      t_ = state_.utime * 1e-6;
    }
  }
  void onJointCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    // the stamp is the utime of the state the controller answered
    if (!wire::decode(cmd_, rb->data, rb->data_size)) return;
    mon_->heard(cmd_.utime * 1e-6);
  }
  // the robot's configuration as the plant last reported it
  VectorX qMeas() const {
    VectorX q = VectorX::Zero(model_.nq);
    for (int i = 0; i < model_.nq && i < static_cast<int>(state_.q.size()); ++i) q[i] = state_.q[i];
    return q;
  }
  // chore send while the mission runs: stop or status
  void onCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::mission_command_t c;
    if (!wire::decode(c, rb->data, rb->data_size)) return;
    std::string t = c.text;
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char x) { return std::tolower(x); });
    t.erase(0, t.find_first_not_of(" \t"));
    t.erase(t.find_last_not_of(" \t") + 1);
    if (t == "stop") {
      if (stop_requested_ && c.mission_id == stop_from_) {  // chore send repeating it: its answer was lost
        publishOnly("stop_requested", {{"for", c.mission_id}});
        return;
      }
      stop_requested_ = true;
      stop_from_ = c.mission_id;
      event("stop_requested", {{"for", c.mission_id}});
    } else if (t == "status") {
      publishOnly("status", {{"state", "running"}, {"command", req_.command}, {"mission_id", req_.mission_id}, {"t", t_ - t_start_},
                             {"phase", phase_name_}, {"progress", progress_line_}, {"for", c.mission_id}});
    }
  }
  // on CHORE_MISSION_EVENT, not kept in the mission's lists (event() keeps them)
  void publishOnly(const std::string& type, const json& detail) {
    chore_msgs::mission_event_t m{};
    m.version = chore_msgs::mission_event_t::VERSION;
    m.utime = now_us_;
    m.seq = static_cast<int64_t>(events_.size());
    m.mission_id = req_.mission_id;
    m.type = type;
    m.phase = phase_name_;
    m.detail_json = detail.dump();
    bus_.publish(channels::kEvent, &m);
    sent();
  }
  // contacts of the arm and body (not the tool tip) that the map does not explain
  void onContacts(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::contact_sensor_t c;
    if (!wire::decode(c, rb->data, rb->data_size)) return;
    findings_.clear();
    mon_->contacts(c, expectation(), [this](const Vector3d& x) { return currentMap().columnOccupied(x.x(), x.y(), x.z() - 0.05, x.z() + 0.05); },
                   findings_);
    handle(findings_);
  }
  // unexplained contacts near the stall become obstacles in the executive's map (sent with every
  // plan request): the next placement keeps the arm clear of them
  int learnObstacles() {
    const planner::Map& current = currentMap();
    const int added =
        world_.learn(mon_->recentContacts(), [&](const Vector3d& p) { return current.columnOccupied(p.x(), p.y(), p.z() - 0.05, p.z() + 0.05); });
    if (added > 0) map_cache_.reset();  // the planner hears of them with every request (obstacles)
    return added;
  }
  // the unmapped objects a drive met, for the base planner's map
  int learnDriveContacts() {
    std::vector<Vector3d> met = mon_->takeDriveUnmapped();
    if (!remember_drive_contacts_) met.clear();
    return world_.rememberDrive(met);
  }
  // the planner's map as the executive knows it (the scene, or the user's, plus what it learned)
  MapSpec mapSpec() const {
    MapSpec m(req_.map_path);
    m.home = req_.home_path;
    m.read = req_.map_options;
    m.learned = world_.learned();
    return m;
  }
  const planner::Map& currentMap() {
    if (!map_cache_) map_cache_ = std::make_unique<planner::Map>(loadMapOrScene(mapSpec()));
    return *map_cache_;
  }
  void setMap(chore_msgs::plan_request_t& r) const {
    r.map = req_.map_path;
    r.home = req_.home_path;
    const json mo = home::beliefOptionsJson(req_.map_options);
    r.map_options = mo.empty() ? "" : mo.dump();
    r.obstacles.clear();
    for (const auto& b : world_.learned()) r.obstacles.push_back({b.center.x(), b.center.y(), b.center.z(), b.size.x(), b.size.y(), b.size.z()});
    if (r.kind == "base")
      for (const auto& b : world_.met()) r.obstacles.push_back({b.center.x(), b.center.y(), b.center.z(), b.size.x(), b.size.y(), b.size.z()});
    r.n_obstacles = static_cast<int32_t>(r.obstacles.size());
  }
  void onPlan(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::plan_response_t r;
    if (!wire::decode(r, rb->data, rb->data_size)) return;
    if (r.request_id == pending_id_) plan_resp_ = r, have_plan_ = true;
  }
  void event(const std::string& type, const json& detail) {
    json e = {{"t", t_ - t_start_}, {"type", type}, {"phase", phase_name_}, {"detail", detail}};
    events_.push_back(e);
    publishOnly(type, detail);
    if (type != "phase" && type != "fault_injected" && type != "stop_requested") {
      if (type == "decision") decisions_.push_back(e); else detections_.push_back(e);
    }
    if (req_.progress) {
      std::fprintf(stderr, "%s[%7.2f s] %-10s %s\n", tty_ ? "\r" : "", t_ - t_start_, phase_name_.c_str(), eventInWords(type, detail).c_str());
    }
  }
  // The chore's first tool plan, asked for ahead (plan_request_t::prepare): the planner works on
  // it while the robot fetches the tool; planTool's request, the same one, gets it then. Sent
  // after the mission's first answer (which starts the planner's random sequence), unanswered.
  chore_msgs::plan_request_t toolRequest() const {
    chore_msgs::plan_request_t r{};
    r.kind = "tool";
    r.chore = chore_;
    r.target = target_name_;
    return r;
  }
  void prepareToolPlan() {
    chore_msgs::plan_request_t r = toolRequest();
    r.version = chore_msgs::plan_request_t::VERSION;
    r.utime = now_us_;
    r.request_id = 0;
    r.seed = req_.seed;
    setMap(r);
    r.n_avoid = 0;
    r.prepare = 1;
    bus_.publish(channels::kPlanRequest, &r);
    sent();
  }
  // planner request through LCM; the service answers within the same dispatch
  json plan(chore_msgs::plan_request_t r, std::string* why) {
    why->clear();
    r.version = chore_msgs::plan_request_t::VERSION;
    r.utime = now_us_;
    r.request_id = ++request_id_;
    if (r.seed == 0) r.seed = req_.seed;  // a retry asks with a seed of its own
    setMap(r);
    r.n_avoid = static_cast<int32_t>(r.avoid.size());
    pending_id_ = r.request_id;
    have_plan_ = false;
    const auto w0 = std::chrono::steady_clock::now();
    bus_.publish(channels::kPlanRequest, &r);
    sent();
    if (lockstep_) {  // in process the service answers within the same dispatch; a replay has the recorded answer
      lockstep_->untilPlanResponse(lcm_, [this] { return have_plan_; });
      // a late answer (the transport holds it): the world goes on, the robot holding under its
      // configuration, until it comes or the plan timeout passes
      const double t0 = t_;
      while (!have_plan_ && t_ - t0 < req_.plan_timeout) {
        if (!settle(0.01)) break;
        lockstep_->untilPlanResponse(lcm_, [this] { return have_plan_; });
      }
      if (!have_plan_ && t_ - t0 >= req_.plan_timeout) *why = "no answer from the planner within " + std::to_string(static_cast<int>(req_.plan_timeout)) + " s";
    } else {  // another process: wait up to a minute of wall time
      while (!have_plan_ && std::chrono::steady_clock::now() - w0 < std::chrono::seconds(60)) lcm_.handleTimeout(100);
    }
    planning_wall_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    if (!have_plan_) {
      if (why->empty()) *why = "no answer from the planner";
      return nullptr;
    }
    if (plan_resp_.status != chore_msgs::plan_response_t::STATUS_OK) {
      *why = plan_resp_.reason.empty() ? "planner status " + std::to_string(plan_resp_.status) : plan_resp_.reason;
      return nullptr;
    }
    return json::parse(plan_resp_.result_json);
  }

  // ---- controller configurations
  ControllerConfig baseConfig() {
    ControllerConfig c = rc_.controllerConfig();
    if (!holding_) c.tool_mass = {0, 0}, c.tool_com = {Vector3d::Zero(), Vector3d::Zero()}, c.tool_tip = {Vector3d::Zero(), Vector3d::Zero()},
                   c.tool_rot = {Eigen::Quaterniond::Identity(), Eigen::Quaterniond::Identity()};
    c.config_id = ++config_id_;
    c.status_rate_hz = 100;
    c.base_active = true;
    return c;
  }
  // drive: the base follows the path, the upper body holds its posture
  // A heading target as the same angle nearest the measured heading: the base's joint impedance
  // does not wrap, and a path's headings may jump by 2 pi (atan2) or run past pi (a turn).
  // (Sent raw, a drive whose path crosses +-pi turned the base a full circle.)
  double unwrapHeading(double th) const {
    const double now = state_.q.size() > 2 ? state_.q[2] : 0.0;
    return now + std::remainder(th - now, 2 * M_PI);
  }
  // (posture_override: the upper body's target in q's layout; null: the carrying posture, or
  // home without a tool)
  // (posture_T: the upper body reaches its target over that time; 0: at once)
  // (end_vel: the base's velocity at base_target, a streamed path's; null: at rest there)
  void sendDrive(const Vector3d& base_target, double T, const VectorX* posture_override = nullptr, double posture_T = 0,
                 const Vector3d* end_vel = nullptr) {
    ControllerConfig c = baseConfig();
    c.cartesian.clear();
    c.tasks.clear();
    TaskSpec b;
    b.name = "base", b.type = "joint_impedance", b.level = 1, b.group = "base";
    b.params = {{"stiffness", 1500}, {"damping_ratio", 1.0}, {"traj_duration", T}};
    b.target = {base_target.x(), base_target.y(), unwrapHeading(base_target.z())};
    if (end_vel && T > 0) b.target.insert(b.target.end(), {end_vel->x(), end_vel->y(), end_vel->z()});
    TaskSpec post;
    post.name = "posture", post.type = "joint_impedance", post.level = 2, post.group = "upper";
    post.params = {{"stiffness", 150}, {"damping_ratio", 0.7}};
    const VectorX& posture = posture_override ? *posture_override : holding_ ? q_carry_ : q_home_;
    // (0: over a time from the largest joint's way at 1 rad/s, at most 2 s: a posture sent as a
    // step is a torque step of the joints' stiffness times their way)
    if (posture_T <= 0 && state_.q.size() == static_cast<size_t>(model_.nq)) {
      double far = 0;
      for (int k = 3; k < model_.nq; ++k) far = std::max(far, std::abs(posture[k] - state_.q[k]));
      if (far > 0.02) posture_T = std::min(2.0, far / 1.0);
    }
    if (posture_T > 0) post.params["traj_duration"] = posture_T;
    for (int k = 3; k < model_.nq; ++k) post.target.push_back(posture[k]);
    TaskSpec d;
    d.name = "joint_damping", d.type = "joint_damping", d.level = 3, d.group = "upper";
    c.tasks = {b, post, d};
    publish(c);
  }
  // work: the chore's hierarchy with the Cartesian reference, the base kept near its pose
  // (base_vel: the base's velocity at base, on a streamed path; zero: at rest there)
  void sendWork(const Vector3d& ref, const Eigen::Quaterniond& q, double T, const Vector3d& base, double base_T, bool linear = false,
                const Vector3d& base_vel = Vector3d::Zero()) {
    ControllerConfig c = baseConfig();
    std::vector<CartesianTaskConfig> keep;
    for (auto& ct : c.cartesian) {
      if (ct.side == kRight) {
        ct.ref_pos = ref;
        ct.ref_quat = q;
        ct.traj_duration = T;
        ct.traj_linear = linear;
        if (press_axis_ >= 0) ct.k_tra[press_axis_] *= press_scale_;
        keep.push_back(ct);
      } else if (rc_.target_class == "mug") {  // the left hand holds still
        ct.ref_pos = left_hold_p_;
        ct.ref_quat = left_hold_q_;
        keep.push_back(ct);
      }
    }
    c.cartesian = keep;
    // the joint impedance pulls the torso and the tool arm toward the chore's working posture
    // (the planner's IK keeps to it too, so its checks see the arm where this holds it), reached
    // from the carrying posture over 2 s; the other joints keep the carrying posture (without a
    // tool in hand, the chore's own posture targets)
    if (holding_) {
      VectorX q = q_carry_;
      const std::vector<double>& wp = rc_.params.at("work_posture").vec;
      for (size_t k = 0; k < wp.size(); ++k) q[work_coords_[k]] = wp[k];
      for (auto& t : c.tasks)
        if (t.type == "joint_impedance" && t.group == "upper") {
          t.target.assign(q.data() + 3, q.data() + model_.nq);
          t.params["traj_duration"] = 2.0;
        }
    }
    for (const auto& b : obstacles_) c.obstacles.push_back({b.name, b.center, 0.5 * b.size, b.yaw});
    // objects the map did not have and the robot touched: environment collision avoidance right
    // below the task keeps the body off them (in the task's null space)
    if (!world_.learned().empty() || !world_.sensed().empty()) {
      for (const auto* list : {&world_.learned(), &world_.sensed()})
        for (const auto& b : *list) c.obstacles.push_back({b.name, b.center, 0.5 * b.size, b.yaw});
      // (below the self-collision avoidance where the chore has one: pushed off a wall end, the
      // arm was driven into the body above it, a wrist into the base or the chest)
      int lvl = 2;
      for (const auto& t : c.tasks)
        if (t.type == "self_collision") lvl = std::max(lvl, t.level + 1);
      for (auto& t : c.tasks) t.level += t.level >= lvl;
      for (auto& t : c.cartesian) t.level += t.level >= lvl;
      TaskSpec e;
      e.name = "env_collision_learned", e.type = "env_collision", e.level = lvl;
      const double d0 = rc_.params.at("environment_collision.d0").num;
      e.params = {{"f_max", rc_.params.at("environment_collision.force_max").num}, {"d0", d0}, {"d1", 0.5 * d0}};
      c.tasks.push_back(e);
    }
    // On the floor the base follows the strokes' base poses (a joint impedance on the top
    // level with the Cartesian task). At a window or a mug it holds still: with no force sensing
    // on the base (tau_r,ext = 0) the contact force would drive the admittance into the surface,
    // and a stiff base spring on the top level still let 18 N reach the window (14 N held).
    const bool base_moves = rc_.target_class == "floor";
    TaskSpec b;
    b.name = "base", b.type = "joint_impedance", b.group = "base";
    b.level = 1;
    b.params = {{"stiffness", 2000.0}, {"damping_ratio", 1.0}, {"traj_duration", base_moves ? base_T : 0.0}};
    b.target = {base.x(), base.y(), unwrapHeading(base.z())};
    if (base_moves && base_T > 0) b.target.insert(b.target.end(), {base_vel.x(), base_vel.y(), base_vel.z()});
    c.tasks.push_back(b);
    if (!base_moves) {
      c.base_active = false;
      c.tasks.pop_back();
    }
    publish(c);
  }
  // Contact lost while the path is in contact: double the stiffness along the force-limited axis
  // (the reference lies behind the surface: the spring then pushes harder), within the bound.
  // The watch is re-armed after a raise: contact still lost after another monitor.contact_loss_time
  // raises again. Lost at the bound with the tool off the surface (further than
  // monitor.position_tolerance from its plane, on a stroke), pressing cannot bring it back from
  // here: a stall, and the base is re-placed as for a local minimum. (Below the force threshold
  // but at the surface, it is kept: the coverage check wipes the missed poses again.)
  void pressHarder() {
    press_pending_ = false;
    if (press_axis_ < 0) return;
    const double k = rc_.params.at("cartesian.stiffness.translational").vec[press_axis_];
    const double gap = surfaceGap();
    exec::Situation sit{exec::Detection::ContactLost, stepOf(phase_name_)};
    sit.at_bound = press_scale_ >= press_scale_max_;
    sit.off_surface = stroke_ && mon_->contactLost() && gap > tol_;
    const exec::Reaction r = exec::react(sit);
    if (r != exec::Reaction::RaiseStiffness) {
      const bool stop = r == exec::Reaction::StopPath;
      event("decision", {{"action", stop ? "stop the path: the tool is held off the surface" : "keep the stiffness"},
                         {"cause", "contact_lost"}, {"reason", "at its bound"}, {"stiffness_N_per_m", k * press_scale_},
                         {"bound_factor", press_scale_max_}, {"off_surface_m", std::isfinite(gap) ? json(gap) : json(nullptr)}});
      if (stop && !mon_->stalled()) mon_->stall("contact_lost");
      return;
    }
    const double from = press_scale_;
    press_scale_ = std::min(press_scale_max_, 2 * press_scale_);
    event("decision", {{"action", "raise the stiffness along the force-limited axis"}, {"cause", "contact_lost"},
                       {"axis", std::string(1, "xyz"[press_axis_])}, {"from_N_per_m", k * from}, {"to_N_per_m", k * press_scale_},
                       {"bound_factor", press_scale_max_}});
    mon_->rearmContactLoss();  // the raise gets its own time
  }
  // The surface `d` further along its normal than it was taken to be: its plane, and every
  // waypoint of the approach, the path and the retreat
  void shiftSurface(double d) {
    moveTarget(d * surface_n_);
    mon_->rearmStall();
  }
  // the target and the tool's motions moved by d
  void moveTarget(const Vector3d& d) {
    kb::Value& pos = target_.params.at("position");
    for (int i = 0; i < 3; ++i) pos.vec[i] += d[i];
    for (auto* list : {&approach_, &path_, &retreat_})
      for (auto& w : *list) w.ref += d, w.contact += d;
  }
  // the TCP's distance in front of a plane target (window, floor) along its normal [m]; NaN for a mug
  double surfaceGap() const {
    if (rc_.target_class == "mug") return NAN;
    const Vector3d p = tcpMeas();
    return (p - v3(target_.at("position"))).dot(surface_n_);
  }
  static bool has(const std::vector<std::string>& v, const char* x) { return std::find(v.begin(), v.end(), x) != v.end(); }
  void publish(const ControllerConfig& c) {
    chore_msgs::controller_config_t m = configToMsg(c);
    m.utime = now_us_;
    bus_.publish(channels::kConfig, &m);
    sent();
    last_config_ = c;
  }
  void toolMessage(bool attach) {
    const std::string grasp = tool_.at("grasp").str;
    for (int side : {kRight, kLeft}) {
      if (!(grasp == "both" || grasp == sideName(side))) continue;
      chore_msgs::plant_tool_t m{};
      m.utime = now_us_;
      m.side = side;
      m.attach = attach;
      m.mass = (grasp == "both" ? 0.5 : 1.0) * tool_.at("mass").num;
      const Vector3d com = v3(tool_.at("com")), tip = v3(tool_.at("tcp_offset"));
      for (int i = 0; i < 3; ++i) m.com[i] = com[i], m.tip[i] = tip[i];
      m.tip_radius = side == kRight ? kTipRadius : 0.0;
      bus_.publish(channels::kTool, &m);
    sent();
    }
  }

  // Before grasping, the right hand turns from its home orientation so that the tool (hand to
  // working point) will point along its carry_direction (base frame; a broom stands head down):
  // the hand stays where the home posture has it and turns by the smallest rotation, in the
  // carrying posture the driving footprint holds (planner::carryPosture), reached as a joint
  // target with the base held. The posture reached is the one the drives hold while the tool is
  // carried (a broom held forward would sweep a 1.8 m circle when the base turns).
  bool carryPose(const Vector3d& base) {
    q_carry_ = q_home_;
    const Vector3d dir = tool_.params.count("carry_direction") ? v3(tool_.at("carry_direction")) : Vector3d::UnitX();
    VectorX q;
    if (!planner::carryPosture(model_, q_home_, v3(tool_.at("tcp_offset")), dir, &q)) return true;  // the home orientation carries it
    q.head<3>() = base;
    event("decision", {{"action", "turn the hand to grasp and carry the tool"}, {"tool", rc_.tool},
                       {"carry_direction", {dir.x(), dir.y(), dir.z()}}});
    sendDrive(base, 0.5, &q, 3.0);
    if (!settle(3.5)) return false;
    q_carry_ = qMeas();
    return true;
  }

  // the step a phase runs (the policy's)
  static exec::Step stepOf(const std::string& phase) {
    using exec::Step;
    if (phase == "fetch_tool") return Step::Fetch;
    if (phase == "stow_tool") return Step::Stow;
    if (phase == "approach") return Step::Approach;
    if (phase == "execute") return Step::Execute;
    if (phase == "rewipe") return Step::Rewipe;
    if (phase == "retreat") return Step::Retreat;
    return Step::Drive;
  }
  // the detection a stopped path names (monitor stallCause)
  static exec::Detection stallDetection(const std::string& cause) {
    if (cause == "conflict") return exec::Detection::Conflict;
    if (cause == "contact_lost") return exec::Detection::ContactLost;
    return exec::Detection::LocalMinimum;
  }

  // ---- phases
  // ---- the steps (the mission plan's; each returns whether the mission goes on)
  bool fetchTool();
  bool driveToWork();
  bool placeBase();
  bool approachSurface();
  bool execute();
  bool retreatFromSurface();
  bool stowTool();
  // the tool plan (placement, path, approach, retreat) from the planner; replan: the placement again
  bool planTool(bool replan);
  void buildCoverage();
  bool locateCup();
  // the target, the tool's motions and the coverage raster moved by d (a cup found elsewhere)
  void shiftTarget(const Vector3d& d) {
    moveTarget(d);
    buildCoverage();
  }
  // the measured TCP (the tool tip's centre) and the wrist sensor's force on the tool, world frame
  Vector3d tcpMeas() const { return Vector3d(status_.tcp_pose[0][0], status_.tcp_pose[0][1], status_.tcp_pose[0][2]); }
  Vector3d toolForce() const {
    const Eigen::Quaterniond q(status_.tcp_pose[0][3], status_.tcp_pose[0][4], status_.tcp_pose[0][5], status_.tcp_pose[0][6]);
    return q.normalized() * Vector3d(status_.wrench_estimate[0][0], status_.wrench_estimate[0][1], status_.wrench_estimate[0][2]);
  }
  exec::MissionPlan plan_;
  json plan_tool_;                                   // the planner's answer
  std::vector<Waypoint> approach_, path_, retreat_;  // its motions as waypoints
  Vector3d place_ = Vector3d::Zero();                // the base's placement
  std::vector<Vector3d> failed_bases_;               // placements a stall left
  bool approach_stalled_ = false;                    // the approach stopped: execute re-places first

  bool drivePhase(const std::string& name, const Vector3d& goal, int attempt = 0);
  bool protectiveStop(const std::string& name, const Vector3d& goal, const json& traj, size_t k, double dt_seg, int attempt);
  bool cartesianPhase(const std::string& name, const std::vector<Waypoint>& wps, size_t start, size_t* stalled_at);
  bool settle(double T);
  bool rewipe(const std::vector<Waypoint>& path);
  // A window in panels: the tool off the surface (15 cm out), the base driven to the placement of
  // w's panel; the caller brings the tool onto the surface there.
  bool movePanel(const Waypoint& w) {
    event("decision", {{"action", "move the base to the next panel"}, {"panel", w.panel}, {"base", {w.base.x(), w.base.y(), w.base.z()}}});
    if (!backOff(w.q, qMeas().head<3>())) return false;
    if (!drivePhase("drive", w.base)) return false;
    cur_panel_ = w.panel;
    return true;
  }
  // The tool 15 cm off the surface along its normal, held with orientation q, the base at base;
  // monitoring off (a re-placement and a panel change start so)
  bool backOff(const Eigen::Quaterniond& q, const Vector3d& base) {
    monitoring_ = false;
    in_contact_expected_ = stroke_ = false;
    Data d(model_);
    forwardKinematics(model_, d, qMeas());
    Eigen::Matrix3d R;
    Vector3d p;
    framePose(model_, d, model_.frameId("right_tcp"), R, p);
    sendWork(p + 0.15 * surface_n_, q, 1.0, base, 1.0);
    return settle(1.5);
  }
  // Onto the surface at w from the base at place: 10 cm off it, then slowly onto it (an approach
  // phase of its own); the execute phase `phase` goes on after it
  bool approachAt(const Waypoint& w, const Vector3d& place, const std::string& phase) {
    const Vector3d off = w.contact + 0.10 * surface_n_;
    std::vector<Waypoint> to = {{0.0, off, off, place, w.q, false}, {5.0, w.contact, w.contact, place, w.q, false}};
    size_t at = 0;
    if (!cartesianPhase("approach", to, 0, &at)) return false;
    phaseEnd(true);
    phaseBegin(phase);
    return true;
  }
  void step();  // one 1 kHz cycle of the whole system
  bool waitForState();
  bool warned_no_plant_ = false;
  bool failed(const std::string& why) {
    if (failure_.empty()) failure_ = why;
    return false;
  }
  // contacts after a drive's end but still in its phase (the hand turning the broom at the tool
  // corner, the tool set down after the stow drive) go into that phase's peaks in the summary
  void mergePeaks() {
    if (mon_->peaks().empty() || phases_.empty() || phases_.back()["name"] != phase_name_) return;
    json& pk = phases_.back()["contact_peaks_N"];
    for (const auto& [v, f] : mon_->peaks())
      if (!pk.contains(v) || pk[v].get<double>() < f) pk[v] = f;
  }
  void phaseBegin(const std::string& n) {
    mergePeaks();
    phase_name_ = n;
    phase_open_ = true;
    progress_line_.clear();  // the last phase's ("driving 99 %") is not this one's
    drive_stop_pending_ = false;
    mon_->phaseBegin();
    phase_t0_ = t_;
    event("phase", {{"name", n}, {"status", "start"}});
  }
  void phaseEnd(bool ok, const json& detail = json::object()) {
    json d = detail;
    // the phase's body contacts (the drive_contact and work_contact events name each volume
    // once, at its first 10 N)
    if (!mon_->peaks().empty()) d["contact_peaks_N"] = mon_->peaks();
    d["name"] = phase_name_;
    d["status"] = ok ? "done" : "failed";
    d["duration_s"] = t_ - phase_t0_;
    event("phase", d);
    phase_open_ = false;
    progress_line_.clear();
    json entry = {{"name", phase_name_}, {"status", ok ? "done" : "failed"}, {"start_s", phase_t0_ - t_start_}, {"end_s", t_ - t_start_}};
    for (auto it = d.begin(); it != d.end(); ++it)  // the phase's end figures
      if (!entry.contains(it.key()) && it.key() != "duration_s") entry[it.key()] = it.value();
    phases_.push_back(entry);
  }

  const MissionRequest& req_;
  std::string kbp_;
  const std::shared_ptr<const home::Home> home_held_;  // held for the mission's life
  const home::Home& home_;
  double grasp_distance_ = NAN;  // the hand from where the tool hung as it took it [m]
  Model model_;
  lcm::LCM& lcm_;
  std::unique_ptr<Bus> own_bus_;  // without req.bus: a fault-free bus of its own
  Bus& bus_;                      // what the executive publishes goes through it
  Lockstep* lockstep_;  // the world in lockstep; null: the plant, controller and planner are other processes
  std::vector<lcm::Subscription*> subs_;
  std::unique_ptr<lcm::LogFile> log_;
  kb::ResolvedChore rc_;
  kb::Entity target_, tool_;
  std::string chore_, target_name_;
  VectorX q_, q_home_, q_carry_;  // measured; home posture; posture while carrying the tool
  std::vector<int> work_coords_;  // the coordinates of the chore's work_posture
  double t_ = 0;
  int64_t now_us_ = 0;
  long steps_ = 0, states_ = 0;
  long stop_from_ = 0;  // the command that asked for the stop
  bool stop_requested_ = false, plant_silent_ = false, killed_ = false, pulled_ = false, press_pending_ = false;
  static constexpr double kPullForce = 15, kPullTime = 3;  // [N], [s]: more than the spring's force limit (10 N at the window)
  // [N], [s]: the tool caught, against the way it goes, harder than the tangential springs hold
  // within monitor.hold_error (500 and 1000 N/m at the window: 12 and 6 cm)
  static constexpr double kSnagForce = 60, kSnagTime = 6;
  bool snagged_ = false;
  Vector3d seg_dir_ = Vector3d::Zero();  // the streamed reference's direction on the current segment
  double press_scale_ = 1, press_scale_max_ = 4, self_min_ = 0;
  int press_axis_ = -1;
  chore_msgs::controller_status_t status_;
  chore_msgs::robot_state_t state_, state_in_;
  chore_msgs::joint_command_t cmd_;
  exec::RobotInfo robot_info_;
  std::unique_ptr<exec::Monitor> mon_;  // typed detections from the status, contact and state streams
  chore_msgs::plan_response_t plan_resp_;
  bool have_plan_ = false;
  int64_t pending_id_ = -1, request_id_ = 0;
  long config_id_ = 0;
  ControllerConfig last_config_;
  bool holding_ = false;
  std::vector<planner::SceneBox> obstacles_;  // the map near the base, for environment collision
  bool remember_drive_contacts_ = true;  // monitor.remember_drive_contacts
  // protective stop of a drive: a body volume pressed by an object the map does not hold with
  // more than monitor.drive_force_max; set in onContacts, handled by the drive
  bool drive_stop_pending_ = false, drive_stopping_ = false, drive_moving_ = false;
  double drive_force_max_ = 0;  // 0: off
  double drive_posture_stop_ = 0;  // [s] 0: off
  std::string drive_stop_cause_ = "drive_force_limit";
  json drive_stop_detail_;
  exec::LearnedWorld world_;  // what the map did not hold: sensed while working, learned at stalls, met by drives
  std::unique_ptr<planner::Map> map_cache_;  // mapSpec() built (reset when it changes)
  Vector3d left_hold_p_ = Vector3d::Zero();
  Eigen::Quaterniond left_hold_q_ = Eigen::Quaterniond::Identity();
  // monitor state
  double tol_, stall_T_, conflict_ratio_, force_sat_T_, contact_loss_T_, contact_min_, watchdog_, force_limit_;
  int max_retries_;
  bool monitoring_ = false, in_contact_expected_ = false, stroke_ = false;
  double hold_err_ = 0;   // monitor.hold_error
  double locate_margin_ = 0;  // locate.margin
  int holds_ = 0;         // streamed waypoints the path waited at
  double hold_time_ = 0;  // and the time it waited [s]
  bool panel_switch_ = false;  // cartesianPhase stopped at the next panel of a window in panels
  int cur_panel_ = 0;          // the panel the base stands at
  exec::Coverage cov_;
  bool coverage_on_ = false;
  Vector3d surface_n_ = Vector3d::UnitZ();
  // results
  std::string phase_name_ = "init", failure_;
  double phase_t0_ = 0;
  json events_ = json::array(), detections_ = json::array(), decisions_ = json::array(), phases_ = json::array();
  int replans_ = 0;
  double planning_wall_ = 0;
  json replan_list_ = json::array();
  bool tty_ = isatty(STDERR_FILENO);
  double next_progress_ = 0, next_progress_event_ = 0, t_start_ = 0, next_line_t_ = 0;
  std::string progress_line_;
  bool phase_open_ = false;  // between phaseBegin and phaseEnd
};

void Mission::step() {
  if (req_.kill_controller_at > 0 && !killed_ && t_ >= req_.kill_controller_at && lockstep_) {
    lockstep_->stopController();  // fault injection: the controller node dies
    killed_ = true;
    event("fault_injected", {{"what", "controller node stopped"}});
  }
  if (req_.pull_tool_at > 0 && !pulled_ && t_ >= req_.pull_tool_at && lockstep_) {
    // fault injection: someone pulls the tool off its surface (along the surface's normal)
    pulled_ = true;
    chore_msgs::plant_disturbance_t dm{};
    dm.version = chore_msgs::plant_disturbance_t::VERSION;
    dm.utime = now_us_;
    dm.link = "right_tcp";
    for (int i = 0; i < 3; ++i) dm.force[i] = kPullForce * surface_n_[i];
    dm.duration = kPullTime;
    bus_.publish(channels::kDisturbance, &dm);
    sent();
    event("fault_injected", {{"what", "the tool pulled off its surface"}, {"force_N", kPullForce}, {"for_s", kPullTime}});
  }
  if (req_.snag_tool_at > 0 && !snagged_ && t_ >= req_.snag_tool_at && stroke_ && seg_dir_.norm() > 0.5 && lockstep_) {
    // fault injection: the tool catches on something on a stroke (a force against its way)
    snagged_ = true;
    chore_msgs::plant_disturbance_t dm{};
    dm.version = chore_msgs::plant_disturbance_t::VERSION;
    dm.utime = now_us_;
    dm.link = "right_tcp";
    for (int i = 0; i < 3; ++i) dm.force[i] = -kSnagForce * seg_dir_[i];
    dm.duration = kSnagTime;
    bus_.publish(channels::kDisturbance, &dm);
    sent();
    event("fault_injected", {{"what", "the tool snagged on its stroke"}, {"force_N", kSnagForce}, {"for_s", kSnagTime},
                             {"against", {seg_dir_.x(), seg_dir_.y(), seg_dir_.z()}}});
  }
  if (lockstep_) {  // the world's messages of this cycle, on the simulated clock
    now_us_ = std::llround(t_ * 1e6);
    lockstep_->step(lcm_);
    ++steps_;
    t_ = steps_ * lockstep_->dt();
  } else if (!waitForState() && !stop_requested_) {
    findings_.clear();
    mon_->noState(t_ - t_start_, 5, findings_);
    handle(findings_);
  }
  // the watchdog: nothing from the controller (1 kHz commands, status) for its time
  findings_.clear();
  mon_->clock(t_, t_start_, findings_);
  handle(findings_);
  if (!lockstep_ && t_ >= next_progress_event_) {  // for chore send
    next_progress_event_ = t_ + 0.5;
    publishOnly("progress", {{"t", t_ - t_start_}, {"phase", phase_name_}, {"line", progress_line_}});
  }
  if (req_.progress && t_ >= next_progress_ && !progress_line_.empty()) {
    next_progress_ = t_ + (tty_ ? 0.25 : 5.0);
    std::fprintf(stderr, "%s[%7.2f s] %-10s %s%s", tty_ ? "\r" : "", t_ - t_start_, phase_name_.c_str(), progress_line_.c_str(),
                 tty_ ? "      " : "\n");
  }
}

// the next robot state from another process's plant (which runs on its own clock)
bool Mission::waitForState() {
  const long n0 = states_;
  const auto w0 = std::chrono::steady_clock::now();
  while (states_ == n0) {
    if (lcm_.handleTimeout(100) < 0) return false;
    if (stop_requested_) return false;  // chore send stop ends the wait at once
    // the first state: said after 2 s, on the terminal and to chore send
    if (states_ == 0 && !warned_no_plant_ && std::chrono::steady_clock::now() - w0 > std::chrono::seconds(2)) {
      warned_no_plant_ = true;
      const char* line = "waiting for the plant's first state (is chore node plant running?)";
      if (req_.progress) std::fprintf(stderr, "[%7.2f s] %-10s %s\n", 0.0, phase_name_.c_str(), line);
      publishOnly("progress", {{"t", 0.0}, {"phase", phase_name_}, {"line", line}});
    }
    if (std::chrono::steady_clock::now() - w0 > std::chrono::seconds(5)) return false;
  }
  return true;
}

bool Mission::settle(double T) {
  // whole cycles: T / dt of them (a plain t < t_end took one more now and then, from rounding:
  // a streamed segment then ended a cycle before the next began)
  const double t_end = t_ + T - 0.5 * (lockstep_ ? lockstep_->dt() : 1e-3);
  while (t_ < t_end) {
    step();
    if (mon_->silent()) return failed("controller silent");
    if (plant_silent_) return failed("plant silent (no robot state for 5 s of wall time)");
    if (stop_requested_) return failed("stopped by the user");
    if (mon_->selfCollided()) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "self-collision: the robot's closest volumes %.1f cm apart (limit %.1f cm)", 100 * mon_->minSelfDistance(),
                    100 * mon_->params().self_collision_min);
      return failed(buf);
    }
    if (lockstep_ && lockstep_->aborted()) return failed("replay: diverged from the log");
    if (drive_stop_pending_ && drive_moving_) break;  // the drive reacts at once
  }
  return true;
}

// A drive pressed against an unknown object: hold, back 0.5 s along the path, learn the
// object from the contacts, and plan the rest of the drive around it, up to monitor.max_retries
// times; else hold safely and stop.
bool Mission::protectiveStop(const std::string& name, const Vector3d& goal, const json& traj, size_t k, double dt_seg,
                             int attempt) {
  drive_stop_pending_ = false;
  drive_stopping_ = true;
  drive_moving_ = false;
  const Vector3d here = qMeas().head<3>();
  sendDrive(here, 0.0);
  const size_t nback = static_cast<size_t>(std::ceil(0.5 / std::max(dt_seg, 1e-3)));
  const Vector3d back = jv3(traj[k > nback ? k - nback : 0]["pose"]);
  exec::Situation sit{drive_stop_cause_ == "drive_posture_forced" ? exec::Detection::DrivePostureForced : exec::Detection::DriveForceLimit,
                      stepOf(name), exec::Path::Either};
  sit.attempts = attempt, sit.max_retries = max_retries_;
  const bool again = exec::react(sit) == exec::Reaction::ProtectiveStop;
  json d = {{"action", again ? "protective stop: back off along the path and plan the rest around the contact"
                                              : "hold safely and stop"},
            {"contact", drive_stop_detail_}, {"attempt", attempt + 1}};
  bool ok = settle(0.2);
  if (ok && again) {
    d["back_to"] = {back.x(), back.y(), back.z()};
    event("decision", d);
    sendDrive(back, 1.0);
    ok = settle(1.5);
  } else if (ok) {
    event("decision", d);
  }
  drive_stopping_ = false;
  if (!ok) return false;
  const int learned = learnObstacles();
  char buf[200];
  if (drive_stop_cause_ == "drive_posture_forced")
    std::snprintf(buf, sizeof buf, "protective stop: %s forced to its end stop while %s was pressed with %.0f N by an object the map does not hold",
                  drive_stop_detail_.value("joint", std::string("?")).c_str(), drive_stop_detail_.value("volume", std::string("?")).c_str(),
                  drive_stop_detail_.value("force_N", 0.0));
  else
    std::snprintf(buf, sizeof buf, "protective stop: %s pressed with %.0f N (limit %.0f N) by an object the map does not hold",
                  drive_stop_detail_.value("volume", std::string("?")).c_str(), drive_stop_detail_.value("force_N", 0.0), drive_force_max_);
  if (!again) {
    phaseEnd(false);
    return failed(buf);
  }
  phaseEnd(false, {{"stopped", buf}, {"obstacles_learned", learned}});
  ++replans_;
  replan_list_.push_back({{"t", t_ - t_start_}, {"cause", drive_stop_cause_}, {"phase", name}, {"obstacles_learned", learned}});
  return drivePhase(name, goal, attempt + 1);
}

bool Mission::drivePhase(const std::string& name, const Vector3d& goal, int attempt) {
  phaseBegin(name);
  // No drive with an upper-body joint at its end stop: after a protective stop the torso can stay
  // folded over (blocked seed 6: torso_2 at 1.60 rad against its 1.57 rad stop after the stow
  // drive pushed the arms along the unmapped chair), and driving on so took the chest, head and
  // arms into the kitchen table with up to 785 N. The posture gets 3 s in place to come back;
  // where it does not, the robot holds and the mission fails.
  if (const int at = jointAtStop(); at >= 0) {
    event("decision", {{"action", "recover the posture in place before driving"}, {"joint", model_.coord_name[at]}, {"q_rad", state_.q[at]}});
    sendDrive(qMeas().head<3>(), 0.0);
    if (!settle(3.0)) return false;
    if (const int still = jointAtStop(); still >= 0) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s stays at its end stop (%.2f rad) and the posture does not come back: the robot holds instead of driving",
                    model_.coord_name[still].c_str(), state_.q[still]);
      phaseEnd(false);
      return failed(buf);
    }
  }
  chore_msgs::plan_request_t r{};
  r.kind = "base";
  r.chore = holding_ ? chore_ : std::string();  // the footprint carries the tool
  r.has_start = 1;
  const VectorX q0 = qMeas();
  for (int i = 0; i < 3; ++i) r.start[i] = q0[i], r.goal[i] = goal[i];
  // headings in [-pi, pi] for the planner (the base's own may have wound up over the strokes)
  r.start[2] = std::remainder(q0[2], 2 * M_PI), r.goal[2] = std::remainder(goal[2], 2 * M_PI);
  r.has_goal = 1;
  std::string why;
  json p = plan(r, &why);
  if (name == "fetch_tool" && !p.is_null() && std::find(rc_.steps.begin(), rc_.steps.end(), "drive") != rc_.steps.end())
    prepareToolPlan();
  // A floor tool after its last stroke (the broom held forward, its head 10 cm up) where the drive
  // starts free: the carrying posture is taken in place, the base still, before it drives. Taken
  // while driving, the head swept sideways as the base set off, onto a low table's corner (46 N)
  // or a wall; in place it comes back along its own shaft, which the strokes keep clear. (Not a
  // window's wiper: swung in place it pressed its own pane, 22-48 N in four generated homes.)
  // (Where the start is in collision and the broom cannot back out held as it is, below, the same
  // in place before it backs out: swung while backing out, it met the furniture beside it, 38 N.)
  auto carryInPlace = [&]() {
    if (!(holding_ && rc_.target_class == "floor" && name == "stow_tool")) return true;
    double off = 0;
    for (int k = 3; k < model_.nq; ++k) off = std::max(off, std::abs(q0[k] - q_carry_[k]));
    if (off <= 0.1) return true;
    event("decision", {{"action", "take the carrying posture before driving"}, {"posture_off_rad", off}});
    sendDrive(q0.head<3>(), 0.0);
    return settle(2.5);
  };
  const bool start_blocked = p.is_null() && (why.find("start is in collision") != std::string::npos || why.find("no path") != std::string::npos);
  if (!start_blocked && !carryInPlace()) return false;
  // the nearest pose around c (behind it first: 0.15-0.6 m, eight directions, same heading) that
  // gives a plan with it as the request's start or goal (xy); the request is left as it was
  // when none does
  auto planAround = [&](const Vector3d& c, double* xy, Vector3d* at, const std::function<bool(const Vector3d&)>& ok = nullptr) {
    json found;
    for (const Vector3d& x : posesAround(c)) {
      *at = x;
      if (ok && !ok(*at)) continue;
      xy[0] = at->x(), xy[1] = at->y();
      std::string w;
      found = plan(r, &w);
      // searching a start (xy is the request's start): one the planner takes, short of a goal
      // it does not, will do (the goal's own pose is then staged below)
      if (found.is_null() && xy == &r.start[0] && w.find("goal is in collision") != std::string::npos) found = {{"start_only", true}};
      if (!found.is_null()) break;
    }
    if (found.is_null()) xy[0] = c.x(), xy[1] = c.y();
    return found;
  };
  // The base ended a floor stroke closer to the furniture than the driving footprint allows (the
  // strokes check the platform alone), or the arms stand around an obstacle the robot learned
  // where it works (no path out): back out first, straight, to the nearest pose (behind first)
  // from which the planner finds a path.
  // A floor tool (the broom after its last stroke, lifted 10 cm) backs out held as it is, to the
  // nearest such pose where the head's straight way (its centre and both ends) keeps 1.5 cm from
  // the map, and takes the carrying posture there: taken while backing out, seed 1's broom
  // swung from the last stroke, beside the coffee table's corner, along the table's side and
  // onto its top (57 N); held while backing out straight behind, it slid along the table's side.
  if (p.is_null() && (why.find("start is in collision") != std::string::npos || why.find("no path") != std::string::npos)) {
    const Vector3d s0 = q0.head<3>();
    Vector3d esc = s0;
    const bool floor_tool = holding_ && rc_.target_class == "floor";
    const Vector3d tip = tcpMeas();
    const Eigen::Quaterniond q_tip(status_.tcp_pose[0][3], status_.tcp_pose[0][4], status_.tcp_pose[0][5], status_.tcp_pose[0][6]);
    const Vector3d half = floor_tool ? Vector3d(0.5 * tool_.at("footprint").vec[0] * (q_tip.normalized() * Vector3d::UnitY())) : Vector3d::Zero();
    auto headClear = [&](const Vector3d& to) {
      const Vector3d d((to - s0).x(), (to - s0).y(), 0.0);
      const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / 0.02)));
      constexpr double m = 0.015;
      for (int i = 0; i <= n; ++i) {
        // the margin from 1.5 cm of the way on (the last stroke may end closer: the head moves away)
        const double mi = d.norm() * i / n >= m ? m : 0.0;
        for (const Vector3d& c : {Vector3d(tip + d * (double(i) / n)), Vector3d(tip + d * (double(i) / n) + half), Vector3d(tip + d * (double(i) / n) - half)})
          for (const auto& o : {Vector3d(0, 0, 0), Vector3d(mi, 0, 0), Vector3d(-mi, 0, 0), Vector3d(0, mi, 0), Vector3d(0, -mi, 0)})
            if (currentMap().columnOccupied(c.x() + o.x(), c.y() + o.y(), std::max(0.0, c.z() - m), c.z() + m)) return false;
      }
      return true;
    };
    // and the body, held as it is, keeps clear of the map on that way (seed 3's last stroke ends
    // facing south by the east wall, the torso twisted: backing out north-east took the left
    // elbow into the wall, 77 N)
    std::unique_ptr<planner::VolumeChecker> body;
    if (floor_tool) body = std::make_unique<planner::VolumeChecker>(model_, currentMap());
    auto wayClear = [&](const Vector3d& to) {
      if (!headClear(to)) return false;
      const int n = std::max(1, static_cast<int>(std::ceil((to - s0).head<2>().norm() / 0.02)));
      VectorX q = q0;
      for (int i = 1; i <= n; ++i) {
        q.head<3>() = s0 + (to - s0) * (double(i) / n);
        if (!body->free(q)) return false;
      }
      return true;
    };
    json pe = floor_tool ? planAround(s0, r.start, &esc, wayClear) : json();
    const bool held = !pe.is_null();
    if (pe.is_null()) pe = planAround(s0, r.start, &esc);
    if (!pe.is_null() && !held && !carryInPlace()) return false;
    if (!pe.is_null()) {
      const double T = std::max(1.0, (esc - s0).head<2>().norm() / 0.15);
      event("decision", {{"action", "back out before driving"}, {"reason", why}, {"to", {esc.x(), esc.y(), esc.z()}},
                         {"posture", held ? "held, then the carrying posture" : "the carrying posture"}});
      sendDrive(esc, T, held ? &q0 : nullptr);
      if (!settle(T + 0.5)) return false;
      if (held) {
        sendDrive(esc, 0.0);
        if (!settle(2.0)) return false;
      }
      if (pe.contains("start_only")) {
        why = "goal is in collision";
      } else {
        p = pe;
      }
    }
  }
  // The goal is closer to the furniture than the driving footprint (arms in the carrying
  // posture) allows: a floor stroke's base pose, which is checked with the platform and the
  // arm's working posture. Drive to the nearest pose before it the planner finds a path to,
  // then straight on to the goal, slowly.
  Vector3d stage = goal;
  bool staged = false;
  if (p.is_null() && why.find("goal is in collision") != std::string::npos) {
    const json ps = planAround(goal, r.goal, &stage);
    if (!ps.is_null()) {
      event("decision", {{"action", "drive to a pose before the goal, then straight on"}, {"reason", why}, {"to", {stage.x(), stage.y(), stage.z()}}});
      p = ps;
      staged = true;
    }
  }
  auto retryPlan = [&](int retry) {
    exec::Situation ps{exec::Detection::PlannerFailed, stepOf(name), exec::Path::Either};
    ps.attempts = retry, ps.max_retries = max_retries_;
    return exec::react(ps) == exec::Reaction::RetryPlan;
  };
  for (int retry = 0; p.is_null() && retryPlan(retry); ++retry) {
    findings_.clear(), exec::Monitor::planned("base", why, findings_), handle(findings_);
    event("decision", {{"action", "retry the base plan"}, {"attempt", retry + 2}});
    r.seed = req_.seed + retry + 1;
    p = plan(r, &why);
  }
  if (p.is_null()) {
    findings_.clear(), exec::Monitor::planned("base", why, findings_), handle(findings_);
    phaseEnd(false);
    return failed("planner failed: " + why);
  }
  const auto& traj = p["trajectory"];
  const double dt_seg = traj.size() > 1 ? traj[1]["t"].get<double>() - traj[0]["t"].get<double>() : 0.1;
  drive_moving_ = true;
  for (size_t k = 1; k < traj.size(); ++k) {
    const Vector3d target = jv3(traj[k]["pose"]);
    // the path's velocity at the waypoint, from its neighbours (at rest at the last one): the
    // segments join with one velocity
    const Vector3d v = k + 1 < traj.size() ? poseRate(jv3(traj[k - 1]["pose"]), jv3(traj[k + 1]["pose"]),
                                                      traj[k + 1]["t"].get<double>() - traj[k - 1]["t"].get<double>())
                                           : Vector3d::Zero();
    sendDrive(target, dt_seg, nullptr, 0, &v);
    char buf[96];
    std::snprintf(buf, sizeof buf, "driving %3.0f %%", 100.0 * k / traj.size());
    progress_line_ = buf;
    if (!settle(dt_seg)) {
      drive_moving_ = false;
      return false;
    }
    if (drive_stop_pending_) return protectiveStop(name, goal, traj, k, dt_seg, attempt);
  }
  // A floor tool's first stroke: its base pose is checked with the arm's working posture, not
  // the carrying one (beside the south wall, the carrying posture's right elbow, turned out to
  // hold the broom head down, lies 0.6 m to the base's right: 46 N on the wall at the end of the
  // straight stretch). The drive ends before it, and the work phase takes the base the rest of
  // the way as it does from stroke to stroke, the arm going over to the working posture with
  // the tool on its way to the first (lifted) pose.
  if (staged && holding_ && rc_.target_class == "floor" && name == "drive") {
    drive_moving_ = false;
    Vector3d e = qMeas().head<3>() - stage;
    e.z() = std::remainder(e.z(), 2 * M_PI);
    event("decision", {{"action", "stop before the first stroke's pose: the work phase takes the base on"},
                       {"at", {stage.x(), stage.y(), stage.z()}}, {"goal", {goal.x(), goal.y(), goal.z()}}});
    phaseEnd(true, {{"path_length_m", p["length"]}, {"final_error_m", e.head<2>().norm()}, {"final_heading_error_rad", std::abs(e.z())}, {"stopped_before_goal_m", (goal - stage).head<2>().norm()}});
    return true;
  }
  if (staged) {
    const double T = std::max(1.0, (goal - stage).head<2>().norm() / 0.15);
    sendDrive(goal, T);
    if (!settle(T)) {
      drive_moving_ = false;
      return false;
    }
    if (drive_stop_pending_) return protectiveStop(name, goal, traj, traj.size() - 1, dt_seg, attempt);
  }
  sendDrive(goal, 0.0);
  // settle at the goal
  for (int k = 0; k < 40; ++k) {
    if (!settle(0.1)) {
      drive_moving_ = false;
      return false;
    }
    if (drive_stop_pending_) return protectiveStop(name, goal, traj, traj.size() - 1, dt_seg, attempt);
    Vector3d e = qMeas().head<3>() - goal;
    e.z() = std::remainder(e.z(), 2 * M_PI);
    if (e.head<2>().norm() < 0.02 && std::abs(e.z()) < 0.03) break;
  }
  drive_moving_ = false;
  Vector3d e = qMeas().head<3>() - goal;
  e.z() = std::remainder(e.z(), 2 * M_PI);
  // objects the map does not hold that pressed the body on the way: later drives go round them
  // (the base planner's map holds them; the placement and the work keep to what a stall
  // learns, since a drive's contacts lie where the carrying posture went, not the work's)
  const int met = learnDriveContacts();
  if (met > 0) event("decision", {{"action", "keep later drives off the objects this drive met"}, {"obstacles", met}});
  phaseEnd(true, {{"path_length_m", p["length"]}, {"final_error_m", e.head<2>().norm()}, {"final_heading_error_rad", std::abs(e.z())}});
  return true;
}

// follows the waypoints with the Cartesian reference; stops early on a local minimum or
// conflict and reports where
bool Mission::cartesianPhase(const std::string& name, const std::vector<Waypoint>& wps, size_t start, size_t* stalled_at) {
  if (start == 0 && !(phase_open_ && phase_name_ == name)) phaseBegin(name);  // (execute begins its phase itself)
  monitoring_ = true;
  mon_->rearmStall();
  for (size_t k = start; k < wps.size(); ++k) {
    // the next panel of a window in panels: the caller moves the base first
    if (k > start && wps[k].panel != wps[k - 1].panel) {
      in_contact_expected_ = stroke_ = false;
      panel_switch_ = true;
      *stalled_at = k;
      return false;
    }
    // the time from the previous waypoint to this one
    const double T = k > 0 ? wps[k].t - wps[k - 1].t : 0.5;
    const double cycle = lockstep_ ? lockstep_->dt() : 1e-3;
    double seg = std::max(T, cycle);
    if (k == start) {
      // from wherever the tool is now: at most 0.1 m/s and 0.4 rad/s
      const Vector3d p = tcpMeas();
      const Eigen::Quaterniond q(status_.tcp_pose[0][3], status_.tcp_pose[0][4], status_.tcp_pose[0][5], status_.tcp_pose[0][6]);
      seg = std::max({seg, 1.0, (p - wps[k].ref).norm() / 0.1, q.angularDistance(wps[k].q) / 0.4});
    }
    seg = cycle * std::round(seg / cycle);  // whole cycles: the segment ends on the cycle the next begins
    // on the surface (the error along its normal is the press, the force limit holds) when the
    // waypoint is; in contact, for the contact-loss watch, only on a segment that runs on the
    // surface: the descent from a lifted pose touches down somewhere along it, not from its start
    // (the first segment of the phase starts wherever the tool is: on the surface if in contact)
    in_contact_expected_ = wps[k].in_contact && (name == "execute" || name == "rewipe");
    stroke_ = in_contact_expected_ && (k == start ? mon_->lastForce() >= contact_min_ : wps[k - 1].in_contact);
    // the first segment from rest (quintic), then a streamed path at constant velocity
    seg_dir_ = k > start ? Vector3d(wps[k].ref - wps[k - 1].ref) : Vector3d::Zero();
    seg_dir_ = seg_dir_.norm() > 1e-6 ? Vector3d(seg_dir_.normalized()) : Vector3d::Zero();
    // a streamed path's base goes on through the waypoint at the path's velocity there (from the
    // neighbours' poses and times), unless the path rests there or ends
    const bool linear = k > start && !wps[k].rest;
    Vector3d base_vel = Vector3d::Zero();
    if (linear && k + 1 < wps.size() && !wps[k + 1].rest && wps[k + 1].panel == wps[k].panel && wps[k + 1].t > wps[k - 1].t)
      base_vel = poseRate(wps[k - 1].base, wps[k + 1].base, wps[k + 1].t - wps[k - 1].t);
    sendWork(wps[k].ref, wps[k].q, seg, wps[k].base, seg, linear, base_vel);
    if (!settle(seg)) return false;
    // the streamed path waits while the tool lags its reference (held back by something): the
    // reference does not run on past a blocked tool, which comes to rest against what holds it,
    // and the local-minimum watch (error above tolerance, S and E_kin not falling) sees it; the
    // wait ends when the tool catches up (below tolerance), on a detection, or after the stall
    // time and 2 s more
    if (hold_err_ > 0 && k > start && mon_->lastError() > hold_err_ && !mon_->stalled()) {
      const double t0 = t_, e0 = mon_->lastError();
      while (mon_->lastError() > tol_ && !mon_->stalled() && t_ - t0 < stall_T_ + 2.0)
        if (!settle(0.01)) return false;
      ++holds_;
      hold_time_ += t_ - t0;
      if (t_ - t0 > 0.5)
        event("path_hold", {{"waypoint", k}, {"error_m", e0}, {"for_s", t_ - t0}, {"stalled", mon_->stalled()}});
    }
    if (name == "execute" || name == "rewipe") {
      char buf[64];
      std::snprintf(buf, sizeof buf, " | path %3.0f %%", 100.0 * (k + 1) / wps.size());
      progress_line_ += buf;
    }
    if (press_pending_ && !mon_->stalled()) pressHarder();
    if (mon_->stalled()) {
      *stalled_at = k;
      return false;
    }
  }
  // converge at the last waypoint
  for (int i = 0; i < 20 && !mon_->stalled(); ++i) {
    if (!settle(0.1)) return false;
    Vector3d e(status_.tcp_pose[0][0] - status_.tcp_ref[0][0], status_.tcp_pose[0][1] - status_.tcp_ref[0][1],
               status_.tcp_pose[0][2] - status_.tcp_ref[0][2]);
    if (in_contact_expected_) e -= e.dot(surface_n_) * surface_n_;
    if (e.norm() < tol_) break;
  }
  if (mon_->stalled()) {
    *stalled_at = wps.size() - 1;
    return false;
  }
  in_contact_expected_ = stroke_ = false;
  *stalled_at = wps.size();
  return true;
}

// A coverage gap after the path: the path's poses whose footprint fell mostly on cells without
// measured contact are wiped again, run by run (lift 5 cm, over, down at 2 cm/s, the poses,
// lift), up to monitor.max_retries passes while the coverage of the planned footprint stays below
// monitor.coverage_min. (The poses of the plan, not a new pattern from the planner.)
bool Mission::rewipe(const std::vector<Waypoint>& path) {
  const double need = rc_.params.count("monitor.coverage_min") ? rc_.params.at("monitor.coverage_min").num : 0.95;
  for (int pass = 0;; ++pass) {
    const double cov = cov_.fraction();
    std::vector<exec::Finding> gap;  // (the decision below reports it)
    if (exec::Monitor::coverage(cov, need, gap)) return true;
    exec::Situation sit{exec::Detection::CoverageGap, exec::Step::Rewipe, exec::Path::Either};
    sit.attempts = pass, sit.max_retries = max_retries_;
    if (exec::react(sit) != exec::Reaction::WipeAgain) break;
    // the poses whose footprint missed 30 % of its cells or more; where the gaps are scattered
    // thinner than that (a mug's wall: a cell here and there), those that missed any
    std::vector<char> miss(path.size(), 0);
    size_t n_miss = 0;
    for (double share : {0.3, 1e-9}) {
      for (size_t k = 0; k < path.size(); ++k) {
        if (!path[k].in_contact) continue;
        std::unordered_set<long> cells;
        cov_.stamp(cells, path[k].contact);
        size_t missing = 0;
        for (long c : cells) missing += cov_.planned.count(c) && !cov_.done.count(c);
        if (missing > 0 && missing >= share * cells.size()) miss[k] = 1, ++n_miss;
      }
      if (n_miss > 0) break;
    }
    // runs of missed poses (gaps of up to 3 poses bridged)
    std::vector<std::pair<size_t, size_t>> runs;
    for (size_t k = 0; k < path.size(); ++k) {
      if (!miss[k]) continue;
      if (!runs.empty() && k <= runs.back().second + 4 && path[k].in_contact && path[k].panel == path[runs.back().second].panel)
        runs.back().second = k;
      else runs.push_back({k, k});
    }
    if (runs.empty()) return true;
    json jr = json::array();
    for (const auto& [a, b] : runs) jr.push_back({a, b});
    event("decision", {{"action", "wipe the missed areas again"}, {"cause", "coverage_gap"}, {"coverage_of_planned", cov},
                       {"needed", need}, {"pass", pass + 1}, {"poses", n_miss}, {"runs", jr}});
    for (const auto& [a, b] : runs) {
      if (path[a].panel != cur_panel_ && !movePanel(path[a])) return false;
      std::vector<Waypoint> wps;
      const Vector3d here = tcpMeas();
      const Vector3d lift = here + 0.05 * surface_n_, over = path[a].contact + 0.05 * surface_n_;
      double t = 0;
      wps.push_back({t, lift, lift, path[a].base, path[a].q, false});
      t += 1.0 + (over - lift).norm() / 0.1;
      wps.push_back({t, over, over, path[a].base, path[a].q, false});
      t += 0.05 / 0.02;
      wps.push_back({t, path[a].contact, path[a].contact, path[a].base, path[a].q, false});
      for (size_t k = a; k <= b; ++k) {
        t += k == a ? 1.5 : path[k].t - path[k - 1].t;
        wps.push_back(path[k]);
        wps.back().t = t;
      }
      const Vector3d up = path[b].contact + 0.05 * surface_n_;
      wps.push_back({t + 1.0, up, up, path[b].base, path[b].q, false});
      // lift, over, down and the press behind the surface at rest; the run itself streamed
      for (size_t i = 0; i < 4; ++i) wps[i].rest = true;
      wps.back().rest = true;
      size_t at = 0;
      const bool done = cartesianPhase("rewipe", wps, 0, &at);
      phaseEnd(done, {{"poses", b - a + 1}, {"coverage_of_planned", cov_.fraction()}});
      if (!done) return failure_.empty();  // stuck: keep what is wiped (a failure stays one)
    }
  }
  return true;
}

bool Mission::planTool(bool replan) {
    phaseBegin(replan ? "replan" : "plan");
    chore_msgs::plan_request_t r = toolRequest();
    for (const auto& b : failed_bases_) r.avoid.push_back({b.x(), b.y(), b.z()});
    std::string why;
    plan_tool_ = plan(r, &why);
    if (plan_tool_.is_null()) {
      findings_.clear(), exec::Monitor::planned("tool", why, findings_), handle(findings_);
      phaseEnd(false);
      return failed("planner failed: " + why);
    }
    approach_.clear(), path_.clear(), retreat_.clear();
    const auto& P = plan_tool_["path"];
    auto quat = [](const json& a) { return Eigen::Quaterniond(a[0].get<double>(), a[1].get<double>(), a[2].get<double>(), a[3].get<double>()); };
    for (const auto& pz : P)
      path_.push_back({pz["t"].get<double>(), jv3(pz["reference"]), jv3(pz["contact"]), jv3(pz["base"]), quat(pz["quat"]), pz["in_contact"].get<bool>(),
                      false, pz.value("panel", 0)});
    if (plan_tool_["placement"].contains("base")) place_ = jv3(plan_tool_["placement"]["base"]);
    else if (!path_.empty()) place_ = path_.front().base;
    // the octree around the working place as boxes for the controller (environment collision)
    obstacles_ = currentMap().obstacleBoxes(place_.head<2>(), 1.5);
    // not the chore's own object: the brush works inside the mug, collision avoidance would keep
    // it out (the octree's boxes lying within the target's extent are dropped)
    if (rc_.target_class == "mug") {
      const Vector3d tc = v3(target_.at("position")), ts = v3(target_.at("size"));
      obstacles_.erase(std::remove_if(obstacles_.begin(), obstacles_.end(),
                                      [&](const planner::SceneBox& b) {
                                        return ((b.center - tc).cwiseAbs().array() <= (0.5 * ts.array() + 0.03)).all();
                                      }),
                       obstacles_.end());
    }
    const double speed = rc_.params.at("path.speed").num;
    auto motion = [&](const json& m, std::vector<Waypoint>& out, bool approaching) {
      if (m.is_null()) return;
      double t = 0;
      Vector3d prev = jv3(m["points"][0]);
      const size_t npts = m["points"].size();
      // A guarded approach: the tool stops and settles for 1 s (the soft normal stiffness lets it
      // lag centimetres behind a moving reference, then hit at speed), then goes on slowly
      // (2 cm/s). Onto a surface that is the whole way from the ready point: a pane standing 3 cm
      // proud of the map (the pre-contact's 5 cm stand-off less the tip's 2 cm) was met at the
      // end of the fast piece, 10.3 N against the window's 10 N. Into a cup, the last piece
      // (over the cup the tool is clear of it).
      const size_t guard_from = rc_.target_class == "mug" ? npts - 1 : 1;
      for (size_t i = 0; i < npts; ++i) {
        const Vector3d p = jv3(m["points"][i]);
        const Waypoint& ref = approaching ? path_.front() : path_.back();
        const bool guarded = approaching && i > 0 && i >= guard_from;
        if (guarded && i == guard_from) {
          t += 1.0;
          out.push_back({t, prev, prev, ref.base, ref.q, false});
        }
        t += (p - prev).norm() / (guarded ? std::min(speed, 0.02) : speed);
        prev = p;
        out.push_back({t, p, p, ref.base, ref.q, false});
      }
    };
    if (plan_tool_.contains("approach")) motion(plan_tool_["approach"], approach_, true);
    if (plan_tool_.contains("retreat")) motion(plan_tool_["retreat"], retreat_, false);
    // a base that moves with the strokes (the floor) has no planned retreat: the tool comes up
    // 10 cm off the surface where it is, at rest (without it the broom stayed pressed into the
    // floor toward the last stroke's reference, 5 cm below, until the drive took it along)
    if (!plan_tool_.contains("retreat") && !path_.empty() && path_.back().in_contact) {
      const Waypoint& e = path_.back();
      const Vector3d up = e.contact + 0.1 * surface_n_;
      retreat_.push_back({0.0, e.contact, e.contact, e.base, e.q, false});
      retreat_.push_back({1.0, up, up, e.base, e.q, false, true});
    }
    // coverage raster on the surface (kept across replans: what was wiped stays wiped)
    if (replan) {
      phaseEnd(true, {{"placement", plan_tool_["placement"]}, {"poses", path_.size()}});
      return true;
    }
    buildCoverage();
    const auto& sz = target_.at("size").vec;
    phaseEnd(true, {{"placement", plan_tool_["placement"]},
                    {"poses", path_.size()},
                    {"planned_coverage", plan_tool_["coverage"]},
                    {"surface",
                     {{"center", {cov_.c.x(), cov_.c.y(), cov_.c.z()}},
                      {"normal", {cov_.n.x(), cov_.n.y(), cov_.n.z()}},
                      {"u", {cov_.u.x(), cov_.u.y(), cov_.u.z()}},
                      {"v", {cov_.v.x(), cov_.v.y(), cov_.v.z()}},
                      {"size", sz.size() >= 2 ? json({sz[0], sz[1]}) : json(nullptr)},
                      {"footprint_m", 2 * cov_.radius},
                      // a cup's inner wall (the raster unrolled round its axis): the report draws no plane map of it
                      {"cylinder_radius_m", cov_.cyl_radius > 0 ? json(cov_.cyl_radius) : json(nullptr)}}}});
    return true;
}

// the coverage raster of the target's surface and the path's planned footprint on it (nothing
// wiped yet)
void Mission::buildCoverage() {
  cov_ = exec::Coverage();
  cov_.n = surface_n_;
  cov_.c = v3(target_.at("position"));
  cov_.u = std::abs(surface_n_.z()) > 0.9 ? Vector3d::UnitX() : Vector3d(Vector3d::UnitZ().cross(surface_n_).normalized());
  cov_.v = surface_n_.cross(cov_.u);
  cov_.radius = 0.5 * tool_.at("footprint").vec[0];
  if (rc_.target_class == "mug") cov_.cyl_radius = 0.5 * target_.at("size").vec[0];
  for (size_t k = 1; k < path_.size(); ++k)
    if (path_[k].in_contact && path_[k - 1].in_contact && path_[k].panel == path_[k - 1].panel)
      cov_.plannedSegment(path_[k - 1].contact, path_[k].contact);
}

// the step fetch_tool
bool Mission::fetchTool() {
  bool ok = true;
  const Vector3d at = pickupPose();
  ok = drivePhase("fetch_tool", at);
  if (ok) ok = carryPose(at);
  if (ok) ok = graspReached();
  if (ok) {
    toolMessage(true);
    holding_ = true;
    sendDrive(at, 0.0);
    ok = settle(1.0);
    event("decision", {{"action", "grasped the tool"}, {"tool", rc_.tool}, {"hand_from_hang_point_m", grasp_distance_}});
  }
  return ok;
}

// the step drive
bool Mission::driveToWork() {
  bool ok = true;
  ok = planTool(false);
  if (ok) ok = drivePhase("drive", place_);
  return ok;
}

// the step place_base
bool Mission::placeBase() {
  bool ok = true;
  // the drive ends on the placement; check it
  phaseBegin("place_base");
  Vector3d e = qMeas().head<3>() - place_;
  e.z() = std::remainder(e.z(), 2 * M_PI);
  phaseEnd(true, {{"base", {qMeas()[0], qMeas()[1], qMeas()[2]}}, {"error_m", e.head<2>().norm()}});
  return ok;
}

// A cup found by touch, before the tool goes in (locate.margin > 0): the brush enters with a
// centimetre or two to spare, less than the map's cells and less than a cup may have been moved.
// Its outside is probed at half height from either side across the line from the base (each
// probe starts locate.margin beyond where the home has it and moves in at 3 cm/s until the
// wrist sensor, tared at rest, feels the side push back), then from the near side on the line
// through the centre the two found. Two opposite contacts on one line lie symmetric about the
// centre whatever the cup's distance from that line; the near one gives the other coordinate,
// the cup's radius and the tip's being known. The target, the tool's motions and the coverage
// raster move to the cup found.
bool Mission::locateCup() {
  phaseBegin("locate");
  monitoring_ = false;  // the probes' contacts are the phase's purpose
  in_contact_expected_ = stroke_ = false;
  const Vector3d c0 = v3(target_.at("position")), sz = v3(target_.at("size"));
  const double m = locate_margin_, h = 0.5 * sz.z(), top = c0.z() + h;
  const double rho = 0.5 * sz.x() + kTipRadius;  // the tip's centre from the axis when it touches the side
  // half height, the tip clear of what the cup stands on and below the rim
  const double z_probe = std::clamp(c0.z(), c0.z() - h + kTipRadius + 0.01, std::max(c0.z() - h + kTipRadius + 0.01, top - kTipRadius));
  const double z_safe = top + kTipRadius + 0.03;  // over the rim with 3 cm to spare
  const double force = std::max(2.0, 2 * contact_min_);
  const Eigen::Quaterniond q = approach_.back().q;
  Eigen::Vector2d fd = (c0 - place_).head<2>();
  fd = fd.norm() > 1e-6 ? Eigen::Vector2d(fd.normalized()) : Eigen::Vector2d::UnitX();
  const Vector3d f(fd.x(), fd.y(), 0), l(-fd.y(), fd.x(), 0);  // away from the base; across
  auto moveTo = [&](const Vector3d& p, double v_max) {  // quintic: its peak speed 1.875 times the mean
    const double T = std::max(0.5, 1.875 * (p - tcpMeas()).norm() / v_max);
    sendWork(p, q, T, place_, T);
    return settle(T + 0.3);
  };
  auto fail = [&](const std::string& why) {
    phaseEnd(false);
    return failed(why);
  };
  json probes = json::array();
  // from `from` (at z_probe) along d until the side pushes back: 1 and the tip's centre there, 0
  // nothing within the travel, -1 the run failed (the reason set)
  auto probe = [&](const Vector3d& from, const Vector3d& d, Vector3d* hit) {
    const Vector3d now = tcpMeas();
    if (now.z() < z_safe - 0.01 && !moveTo(Vector3d(now.x(), now.y(), z_safe), 0.15)) return -1;
    if (!moveTo(Vector3d(from.x(), from.y(), z_safe), 0.15) || !moveTo(from, 0.1) || !settle(0.3)) return -1;
    if (tcpMeas().z() > from.z() + 0.01) {  // held on the way down (a sensor's bias would not tell)
      failed("locate: the tool met something on its way down beside where the home has the cup (held " +
             num(100 * (tcpMeas().z() - from.z()), 1) + " cm above its probing height)");
      return -1;
    }
    const Vector3d tare = toolForce();
    const double L = 2 * m + 0.01, T = 1.875 * L / 0.03;
    sendWork(from + L * d, q, T, place_, T);
    for (const double t0 = t_; t_ - t0 < T + 0.5;) {
      if (!settle(0.002)) return -1;
      const Vector3d fw = toolForce() - tare;
      if (-fw.dot(d) >= force) {
        *hit = tcpMeas();
        probes.push_back({{"from", {from.x(), from.y(), from.z()}}, {"direction", {d.x(), d.y()}}, {"hit", {hit->x(), hit->y(), hit->z()}},
                          {"force_N", -fw.dot(d)}});
        sendWork(*hit - 0.01 * d, q, 0.5, place_, 0.5);  // off the side again
        return settle(0.7) ? 1 : -1;
      }
    }
    return 0;
  };
  const Vector3d a(c0.x(), c0.y(), z_probe);
  Vector3d h1, h2, h3;
  const std::string none = "locate: the cup is not within " + num(100 * m, 0) + " cm of where the home has it (no contact ";
  int r = probe(a - (rho + m) * l, l, &h1);
  if (r <= 0) return r < 0 ? fail(failure_) : fail(none + "from one side)");
  r = probe(a + (rho + m) * l, -l, &h2);
  if (r <= 0) return r < 0 ? fail(failure_) : fail(none + "from the other side)");
  const double cl = 0.5 * (h1 + h2).dot(l);
  const Vector3d a2 = a + (cl - a.dot(l)) * l;
  r = probe(a2 - (rho + m) * f, f, &h3);
  if (r <= 0) return r < 0 ? fail(failure_) : fail(none + "from the near side)");
  const double cf = h3.dot(f) + rho;
  const Vector3d c(cl * l.x() + cf * f.x(), cl * l.y() + cf * f.y(), c0.z());
  // the side contacts' distance from the centre found: the cup's radius and the tip's if it is
  // the cup they touched
  const double half_chord = 0.5 * (h2 - h1).dot(l), e = (a - c).dot(f), rho_side = std::hypot(half_chord, e);
  const Vector3d d = c - c0;
  // up beside the cup, then over its centre (a straight line would cut the rim)
  if (!moveTo(Vector3d(tcpMeas().x(), tcpMeas().y(), z_safe), 0.15) || !moveTo(Vector3d(c.x(), c.y(), z_safe), 0.15)) return fail(failure_);
  if (std::abs(rho_side - rho) > 0.01)
    return fail("locate: the probes disagree: the side contacts lie " + num(100 * rho_side, 1) + " cm from the centre they give, the cup's side " +
                num(100 * rho, 1) + " cm (something else touched?)");
  event("decision", {{"action", "found the cup by touch"}, {"offset_m", {d.x(), d.y()}}, {"distance_m", d.norm()}});
  shiftTarget(d);
  phaseEnd(true, {{"offset_m", {d.x(), d.y()}}, {"distance_m", d.norm()}, {"side_radius_m", rho_side}, {"probes", probes}});
  return true;
}

// the step approach
bool Mission::approachSurface() {
  bool ok = true;
  if (rc_.target_class == "mug") {
    Eigen::Matrix3d R;
    Data d(model_);
    forwardKinematics(model_, d, qMeas());
    framePose(model_, d, model_.frameId("left_tcp"), R, left_hold_p_);
    left_hold_q_ = Eigen::Quaterniond(R);
  }
  size_t at = 0;
  if (rc_.target_class == "mug" && locate_margin_ > 0 && approach_.size() >= 2) {
    // over the cup (the approach up to its pre-contact point), the cup found by touch, then in
    const std::vector<Waypoint> over(approach_.begin(), approach_.end() - 1);
    ok = cartesianPhase("approach", over, 0, &at);
    phaseEnd(ok);
    if (!ok || !locateCup()) return false;
    const std::vector<Waypoint> in(approach_.end() - 2, approach_.end());
    ok = cartesianPhase("approach", in, 0, &at);
  } else {
    ok = cartesianPhase("approach", approach_, 0, &at);
  }
  // Held on the way in by a contact in front of where the home puts the surface (a pane that
  // stands proud, a table higher than drawn): the tool is on the surface, which is where it
  // touched it. Its plane, the path and the retreat move there along the normal, and the
  // approach is done.
  // (the TCP, the tool tip's centre, rests a tip radius in front of the surface it touches)
  const double gap = surfaceGap() - kTipRadius;
  if (!ok && failure_.empty() && mon_->stalled() && std::isfinite(gap) && gap > tol_ && gap < 0.15 &&
      mon_->lastForce() >= contact_min_) {
    event("decision", {{"action", "register the surface where the tool touched it"}, {"in_front_of_map_m", gap},
                       {"contact_force_N", mon_->lastForce()}});
    shiftSurface(gap);
    ok = true;
  }
  phaseEnd(ok);
  // stuck on the way to the surface: the execute step re-places the base first
  if (!ok && failure_.empty() &&
      exec::react({stallDetection(mon_->stallCause()), exec::Step::Approach, exec::Path::Stopped, false, 0, 1}) ==
          exec::Reaction::ReplaceBase)
    approach_stalled_ = true, ok = true;
  return ok;
}

// the step execute
bool Mission::execute() {
  bool ok = true;
  coverage_on_ = true;
  size_t at = 0;
  size_t start = 0;
  int retries = 0;
  phaseBegin("execute");
  bool need_replan = approach_stalled_;
  while (true) {
    if (!need_replan) {
      const bool done = cartesianPhase("execute", path_, start, &at);
      if (done) break;
    }
    need_replan = false;
    if (panel_switch_ && failure_.empty()) {  // a window in panels: on to the next one
      panel_switch_ = false;
      const std::string exec_phase = phase_name_;
      if (!movePanel(path_[at])) { ok = false; break; }
      place_ = path_[at].base;
      if (!approachAt(path_[at], place_, exec_phase)) { ok = false; break; }
      start = at;
      continue;
    }
    if (!failure_.empty()) {
      ok = false;
      break;
    }
    // On the floor the base moves with the strokes, there is no placement to change: a stroke
    // that gets stuck is left and the sweep goes on at the next one (the coverage check
    // afterwards sweeps the missed floor again)
    // (a floor whose approach stalled has a placement to change)
    exec::Situation sit{stallDetection(mon_->stallCause()), exec::Step::Execute, exec::Path::Stopped};
    sit.floor = rc_.target_class == "floor" && !approach_stalled_;
    sit.attempts = retries;
    sit.max_retries = max_retries_;
    const exec::Reaction reaction = exec::react(sit);
    if (reaction == exec::Reaction::SkipStroke) {
      size_t k = std::min(at + 1, path_.size());
      while (k < path_.size() && path_[k].in_contact) ++k;
      const std::string cause = mon_->stallCause().empty() ? "stalled" : mon_->stallCause();
      event("decision", {{"action", "skip to the next stroke"}, {"cause", cause}, {"stuck_at_pose", at}, {"resume_at_pose", k}});
      ++replans_;
      replan_list_.push_back({{"t", t_ - t_start_}, {"cause", cause}, {"skipped_poses", k - at}});
      if (k >= path_.size()) break;
      start = k;
      continue;
    }
    // a local minimum or conflict at the TCP: re-place the base and replan
    if (reaction != exec::Reaction::ReplaceBase) {
      event("decision", {{"action", "hold and stop"}, {"reason", "still stuck after " + std::to_string(retries) + " replans"}});
      ok = failed("stuck at path pose " + std::to_string(at) + " after " + std::to_string(retries) + " replans");
      break;
    }
    ++retries;
    const std::string cause = mon_->stallCause().empty() ? "approach stalled" : mon_->stallCause();
    failed_bases_.push_back(place_);
    const int learned = learnObstacles();
    json boxes = json::array();
    for (const auto& b : world_.learned()) boxes.push_back({b.center.x(), b.center.y(), b.center.z()});
    event("decision", {{"action", "re-place the base and replan"}, {"cause", cause}, {"failed_base", {place_.x(), place_.y(), place_.z()}},
                       {"resume_at_pose", at}, {"obstacles_learned", learned}, {"learned_at", boxes}});
    // back off the surface, re-plan the placement avoiding this one, drive, approach, resume
    const std::string exec_phase = phase_name_;
    if (!backOff(path_[at].q, place_)) { ok = false; break; }
    if (!planTool(true)) { ok = false; break; }
    // the placement of the panel it resumes in (a window in panels; else the one placement)
    start = at > 2 ? at - 2 : 0;
    if (start < path_.size()) place_ = path_[start].base, cur_panel_ = path_[start].panel;
    ++replans_;
    replan_list_.push_back({{"t", t_ - t_start_}, {"cause", cause}, {"new_base", {place_.x(), place_.y(), place_.z()}}});
    // a placement the base cannot drive to (the driving footprint is larger than the
    // platform the placement checks): try the next one
    bool drove = drivePhase("drive", place_);
    auto nextPlacement = [&](int k) {
      exec::Situation ps{exec::Detection::PlannerFailed, exec::Step::Replace, exec::Path::Either};
      ps.attempts = k, ps.max_retries = max_retries_;
      return exec::react(ps) == exec::Reaction::NextPlacement;
    };
    for (int k = 0; !drove && nextPlacement(k) && failure_.rfind("planner failed", 0) == 0; ++k) {
      failure_.clear();
      failed_bases_.push_back(place_);
      event("decision", {{"action", "try the next placement"}, {"reason", "no base path to it"}});
      if (!planTool(true)) break;
      if (start < path_.size()) place_ = path_[start].base, cur_panel_ = path_[start].panel;
      drove = drivePhase("drive", place_);
    }
    if (!drove) { ok = false; break; }
    // approach the pose to resume at (a little before the one where it got stuck)
    if (!approachAt(path_[start], place_, exec_phase)) { ok = false; break; }
  }
  if (ok) phaseEnd(true, {{"coverage", cov_.fraction() * plan_tool_.value("coverage", 1.0)}});
  else phaseEnd(false);
  if (ok) ok = rewipe(path_);
  // a chore whose tool did not reach its surface is not done: below the minimum coverage of
  // the planned footprint after the passes, the mission fails with the figure
  if (ok) {
    const double need = rc_.params.count("monitor.coverage_min") ? rc_.params.at("monitor.coverage_min").num : 0.95;
    if (cov_.fraction() < need) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "coverage %.1f %% of the planned path, below the chore's minimum %.0f %% (monitor.coverage_min)",
                    100 * cov_.fraction(), 100 * need);
      event("decision", {{"action", "hold and stop"}, {"reason", buf}});
      ok = failed(buf);
    }
  }
  coverage_on_ = false;
  return ok;
}

// the step retreat
bool Mission::retreatFromSurface() {
  bool ok = true;
  size_t at = 0;
  ok = cartesianPhase("retreat", retreat_, 0, &at);
  monitoring_ = false;
  const Vector3d e(status_.tcp_pose[0][0] - status_.tcp_ref[0][0], status_.tcp_pose[0][1] - status_.tcp_ref[0][1],
                   status_.tcp_pose[0][2] - status_.tcp_ref[0][2]);
  phaseEnd(ok, {{"final_error_m", e.norm()}, {"contact_force_N", mon_->lastForce()}});
  // stuck while backing off: the chore is done; the drive to the storage takes the arm along
  if (!ok && failure_.empty() &&
      exec::react({stallDetection(mon_->stallCause()), exec::Step::Retreat, exec::Path::Stopped}) == exec::Reaction::LeaveUnfinished) {
    event("decision", {{"action", "leave the retreat unfinished and drive on"}, {"reason", mon_->stallCause()}});
    ok = true;
  }
  return ok;
}

// the step stow_tool
bool Mission::stowTool() {
  bool ok = true;
  const Vector3d at = pickupPose();
  ok = drivePhase("stow_tool", at);
  if (ok) {
    toolMessage(false);
    holding_ = false;
    // the upper body back to its home posture over 3 s, as it left it (carryPose): at once, the
    // joint springs asked for 190 Nm in a cycle on the wrist after the broom's carrying posture
    sendDrive(at, 0.0, nullptr, 3.0);
    ok = settle(3.5);
    event("decision", {{"action", "stowed the tool"}, {"tool", rc_.tool}});
  }
  return ok;
}

json Mission::run() {
  const auto wall0 = std::chrono::steady_clock::now();
  q_home_ = homePosture(model_);
  work_coords_.clear();
  for (const auto& j : kb::workPostureJoints()) work_coords_.push_back(model_.coordId(j));
  q_carry_ = q_home_;
  if (lockstep_) {
    // until the first robot state (a transport that delays or drops it: a configuration sent
    // before it would hold the robot at a pose never measured, the origin and a zero posture)
    step();
    while (states_ == 0 && t_ < 1.0) step();
    if (states_ == 0) failure_ = "no robot state within 1 s of simulated time";
  } else if (!waitForState()) {
    if (stop_requested_) {
      failure_ = "stopped by the user";
    } else {
      failure_ = "no robot state on the LCM network within 5 s (is chore node plant running?)";
      findings_.clear();
      mon_->noState(0, 5, findings_);
      handle(findings_);
    }
  }
  t_start_ = lockstep_ ? 0.0 : t_;
  next_progress_ = t_;
  // hold where it stands until the first status arrives (where it stands: a state came; a hold
  // at a pose never measured would drive the base to the origin once a plant comes up)
  if (failure_.empty()) sendDrive(qMeas().head<3>(), 0.0);
  bool ok = failure_.empty() && settle(0.2);
  const Vector3d n = v3(target_.at("surface_normal"));
  surface_n_ = n.norm() > 0 ? Vector3d(n.normalized()) : Vector3d::UnitZ();

  for (const exec::StepKind k : plan_.steps) {
    if (!ok) break;
    switch (k) {
      case exec::StepKind::FetchTool: ok = fetchTool(); break;
      case exec::StepKind::Drive: ok = driveToWork(); break;
      case exec::StepKind::PlaceBase: ok = placeBase(); break;
      case exec::StepKind::Approach: ok = approachSurface(); break;
      case exec::StepKind::Execute: ok = execute(); break;
      case exec::StepKind::Retreat: ok = retreatFromSurface(); break;
      case exec::StepKind::StowTool: ok = stowTool(); break;
    }
    // the limit counts beyond the tool path's own duration (a floor takes longer than a window)
    const double limit = req_.time_limit + (plan_tool_.is_object() ? plan_tool_.value("duration", 0.0) : 0.0);
    if (t_ - t_start_ > limit) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "mission time limit %.0f s exceeded (%.0f s + the tool path's %.0f s)", limit, req_.time_limit,
                    limit - req_.time_limit);
      ok = failed(buf);
    }
  }
  // a chore that broke its safety limit has failed, however the steps went: the contact force
  // beyond the chore's limit + 5 % (the summary said "EXCEEDED" and the mission "done", exit 0)
  const double max_force = mon_->maxForce(), max_force_t = mon_->maxForceTime() - t_start_;
  const std::string max_force_phase = mon_->maxForcePhase();
  if (ok && std::isfinite(force_limit_) && max_force > 1.05 * force_limit_) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "the contact force reached %.2f N at %.2f s (%s), beyond the chore's limit %g N + 5 %%", max_force,
                  max_force_t, max_force_phase.c_str(), force_limit_);
    ok = false;
    failure_ = buf;
  }
  if (!ok && failure_.empty()) failure_ = "a phase failed";
  if (!ok) {
    // hold safely: stop the base where it is, upper body in its posture
    monitoring_ = false;
    // (no state heard: nothing to hold, and a hold at a pose never measured would send the base
    // to the origin once a plant comes up)
    if (states_ > 0) {
      sendDrive(qMeas().head<3>(), 0.0);
      if (!plant_silent_) settle(0.5);
    }
    event("decision", {{"action", "hold safely"}, {"reason", failure_}});
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (req_.progress && tty_) std::fprintf(stderr, "\n");
  json out;
  out["success"] = ok;
  out["command"] = req_.command;
  out["chore"] = chore_;
  out["target"] = target_name_;
  out["variant"] = req_.variant;
  out["seed"] = req_.seed;
  out["reason"] = ok ? "" : failure_;
  mergePeaks();
  out["phases"] = phases_;
  out["detections"] = detections_;
  out["decisions"] = decisions_;
  out["replans"] = replans_;
  out["replan_list"] = replan_list_;
  out["coverage"] = cov_.fraction() * (plan_tool_.is_null() ? 1.0 : plan_tool_.value("coverage", 1.0));
  out["coverage_of_planned"] = cov_.fraction();
  out["max_contact_force"] = max_force;
  out["max_contact_force_at"] = {{"t", max_force_t}, {"phase", max_force_phase}};
  out["force_limit"] = std::isfinite(force_limit_) ? json(force_limit_) : json(nullptr);
  // the issue's bound: the normal contact force within the chore's limit + 5 %
  out["force_limit_kept"] = std::isfinite(force_limit_) ? json(max_force <= 1.05 * force_limit_) : json(nullptr);
  out["d_min_self"] = std::isfinite(mon_->minSelfDistance()) ? json(mon_->minSelfDistance()) : json(nullptr);  // over the mission [m]
  const double sim = t_ - t_start_;
  out["sim_time_s"] = sim;
  if (!req_.faults.is_null()) {
    out["faults"] = req_.faults;
    const json tr = transportReport(bus_);
    if (!tr.empty()) out["transport"] = tr;
  }
  // the plant's limits, as its last state counted them
  out["plant_safety"] = {{"torque_rate_violations", state_.tau_rate_count}, {"torque_limit_commands", state_.tau_limit_count},
                         {"max_torque_rate_Nm_per_s", state_.tau_rate_max}, {"command_timeouts", state_.command_timeouts},
                         // the controller's output limiter, as its last status counted it
                         {"rate_limited_commands", status_.tau_rate_limited},
                         {"max_requested_torque_rate_Nm_per_s", status_.tau_rate_requested_max}};
  out["sim_start_s"] = t_start_;
  out["wall_time_s"] = wall;
  out["real_time_factor"] = sim / std::max(wall, 1e-9);
  out["planning_wall_time_s"] = planning_wall_;
  out["simulation_real_time_factor"] = sim / std::max(wall - planning_wall_, 1e-9);
  out["mission_id"] = req_.mission_id;
  out["processes"] = lockstep_ && !lockstep_->delivers() ? "one (memq://)" : "executive alone; plant, controller, planner elsewhere";
  out["peak_rss_mb"] = peakRssMb();
  out["exit_code"] = ok ? 0 : 1;
  out["log"] = req_.log_path;
  if (req_.log_rate > 0) out["log_rate_hz"] = req_.log_rate;
  out["contact_force_min"] = contact_min_;
  out["kill_controller_at"] = req_.kill_controller_at;
  out["pull_tool_at"] = req_.pull_tool_at;
  out["snag_tool_at"] = req_.snag_tool_at;
  out["path_holds"] = {{"count", holds_}, {"time_s", hold_time_}};
  if (lockstep_) out["plant_integrator"] = req_.integrator;
  out["kb"] = kbp_;
  if (!req_.kb_edits.empty()) out["kb_edits"] = {{"base", req_.kb_base}, {"set", req_.kb_edits}};
  out["map"] = req_.map_path;
  if (const json mo = home::beliefOptionsJson(req_.map_options); !mo.empty()) out["map_options"] = mo;
  out["home"] = {{"name", home_.name}, {"path", req_.home_path}, {"digest", home_.digest}};
  // the end of the mission on the bus and in the log (chore send, chore inspect and replay read
  // it): the outcome, a function of command, seed and inputs. This machine's wall-clock figures
  // stay out of it, so that the same command and seed give the same log to the byte.
  json logged = out;
  for (const char* k : {"wall_time_s", "real_time_factor", "planning_wall_time_s", "simulation_real_time_factor", "peak_rss_mb"})
    logged.erase(k);
  publishOnly("summary", logged);
  for (int k = 0; k < 1000 && lcm_.handleTimeout(0) > 0; ++k) {  // delivered (and logged) now
  }
  return out;
}

}  // namespace

ParsedCommand checkMission(const MissionRequest& req) {
  const std::shared_ptr<const home::Home> home_held = loadHomeFile(req.home_path);
  const home::Home& home = *home_held;
  checkVariant(home, req.variant);
  kb::KnowledgeBase kb(req.kb_path.empty() ? kb::KnowledgeBase::defaultPath() : req.kb_path);
  const ParsedCommand pc = parseCommand(req.command, kb, home);
  if (pc.kind != "chore") throw UsageError("\"" + req.command + "\" needs a running mission: use chore send with chore serve");
  exec::planMission(kb.resolve(pc.chore).steps, pc.chore);  // the chore's template makes a plan
  return pc;
}

json runMission(const MissionRequest& req) {
  if (!req.lcm) throw std::logic_error("runMission: the executive needs its LCM (req.lcm)");
  const ParsedCommand pc = checkMission(req);
  Mission m(req, pc);
  return m.run();
}

}  // namespace chore
