#include "replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <set>

#include "chore/knowledge.hpp"
#include "chore/nodes.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/plan_request_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "cli_util.hpp"
#include "inspect.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"
#include "log_reader.hpp"
#include "mission_cmd.hpp"
#include "sim_host.hpp"
#include "chore/planner_service.hpp"
#include "chore/wire.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

// fields that depend on the machine or the run, not on the executive's decisions
const std::set<std::string> kMasked = {"wall_time_s", "real_time_factor", "planning_wall_time_s", "simulation_real_time_factor",
                                       "peak_rss_mb", "log", "kb", "processes", "map"};

json masked(json j) {
  if (j.is_object()) {
    json o = json::object();
    for (auto& [k, v] : j.items())
      if (!kMasked.count(k)) o[k] = masked(v);
    return o;
  }
  if (j.is_array()) {
    for (auto& v : j) v = masked(v);
  }
  return j;
}

json v3j(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

json configJson(const chore_msgs::controller_config_t& m) {
  ControllerConfig c;
  std::string why;
  if (!configFromMsg(m, &c, &why)) return {{"undecodable", why}};
  json o = {{"utime", m.utime},
            {"config_id", c.config_id},
            {"projector", c.projector},
            {"transition_time", c.transition_time},
            {"base_active", c.base_active},
            {"joint_damping", c.joint_damping},
            {"tool_mass", c.tool_mass},
            {"cartesian", json::array()},
            {"tasks", json::array()},
            {"obstacles", json::array()}};
  for (const auto& t : c.cartesian)
    o["cartesian"].push_back({{"name", t.name},
                              {"side", t.side},
                              {"level", t.level},
                              {"active", t.active},
                              {"k_tra", v3j(t.k_tra)},
                              {"k_rot", v3j(t.k_rot)},
                              {"damping_ratio", t.damping_ratio},
                              {"wrench_lower", std::vector<double>(t.wrench_lower.data(), t.wrench_lower.data() + 6)},
                              {"wrench_upper", std::vector<double>(t.wrench_upper.data(), t.wrench_upper.data() + 6)},
                              {"ref_pos", v3j(t.ref_pos)},
                              {"ref_quat", {t.ref_quat.w(), t.ref_quat.x(), t.ref_quat.y(), t.ref_quat.z()}},
                              {"traj_duration", t.traj_duration},
                              {"traj_linear", t.traj_linear},
                              {"force_feedback", t.force_feedback},
                              {"force_feedback_i", t.force_feedback_i}});
  for (const auto& t : c.tasks)
    o["tasks"].push_back({{"name", t.name}, {"type", t.type}, {"level", t.level}, {"active", t.active}, {"group", t.group},
                          {"params", t.params}, {"target", t.target}});
  for (const auto& b : c.obstacles) o["obstacles"].push_back({{"name", b.name}, {"center", v3j(b.center)}, {"half", v3j(b.half)}, {"yaw", b.yaw}});
  return o;
}

json planRequestJson(const chore_msgs::plan_request_t& r) {
  json avoid = json::array();
  for (const auto& a : r.avoid) avoid.push_back({a[0], a[1], a[2]});
  json obstacles = json::array();
  for (const auto& o : r.obstacles) obstacles.push_back({o[0], o[1], o[2], o[3], o[4], o[5]});
  return {{"utime", r.utime}, {"request_id", r.request_id}, {"kind", r.kind}, {"chore", r.chore}, {"target", r.target},
          {"start", r.has_start ? json({r.start[0], r.start[1], r.start[2]}) : json(nullptr)},
          {"goal", r.has_goal ? json({r.goal[0], r.goal[1], r.goal[2]}) : json(nullptr)},
          {"seed", r.seed}, {"map", r.map}, {"avoid", avoid}, {"obstacles", obstacles}};
}

json toolJson(const chore_msgs::plant_tool_t& t) {
  return {{"utime", t.utime}, {"side", t.side}, {"attach", t.attach}, {"mass", t.mass}, {"com", {t.com[0], t.com[1], t.com[2]}},
          {"tip", {t.tip[0], t.tip[1], t.tip[2]}}, {"tip_radius", t.tip_radius}};
}

// what an executive output says, comparable; null for records that are not outputs
json outputJson(const std::string& ch, const uint8_t* data, int len, bool* undecodable) {
  *undecodable = false;
  if (ch == channels::kEvent) {
    chore_msgs::mission_event_t e;
    if (!wire::decode(e, data, len)) return *undecodable = true, json(nullptr);
    if (e.type == "progress" || e.type == "status" || e.type == "rejected") return nullptr;
    json d = json::parse(e.detail_json, nullptr, false);
    return {{"utime", e.utime}, {"type", e.type}, {"phase", e.phase}, {"detail", d.is_discarded() ? json(e.detail_json) : masked(d)}};
  }
  if (ch == channels::kConfig) {
    chore_msgs::controller_config_t m;
    if (!wire::decode(m, data, len)) return *undecodable = true, json(nullptr);
    return configJson(m);
  }
  if (ch == channels::kPlanRequest) {
    chore_msgs::plan_request_t m;
    if (!wire::decode(m, data, len)) return *undecodable = true, json(nullptr);
    return planRequestJson(m);
  }
  if (ch == channels::kTool) {
    chore_msgs::plant_tool_t m;
    if (!wire::decode(m, data, len)) return *undecodable = true, json(nullptr);
    return toolJson(m);
  }
  return nullptr;
}

bool isOutputChannel(const std::string& ch) {
  return ch == channels::kEvent || ch == channels::kConfig || ch == channels::kPlanRequest || ch == channels::kTool;
}
bool isInputChannel(const std::string& ch) {
  return ch == channels::kState || ch == channels::kStatus || ch == channels::kCommand || ch == channels::kContacts ||
         ch == channels::kPlanResponse;
}

// the first path where two JSON values differ ("" when equal)
std::string firstDiff(const json& a, const json& b, const std::string& path, json* ra, json* rb) {
  if (a.type() != b.type() && !(a.is_number() && b.is_number())) {
    *ra = a, *rb = b;
    return path.empty() ? "/" : path;
  }
  if (a.is_object()) {
    std::set<std::string> keys;
    for (auto& [k, v] : a.items()) keys.insert(k);
    for (auto& [k, v] : b.items()) keys.insert(k);
    for (const auto& k : keys) {
      if (!a.contains(k) || !b.contains(k)) {
        *ra = a.contains(k) ? a[k] : json("(absent)");
        *rb = b.contains(k) ? b[k] : json("(absent)");
        return path + "/" + k;
      }
      const std::string d = firstDiff(a[k], b[k], path + "/" + k, ra, rb);
      if (!d.empty()) return d;
    }
    return "";
  }
  if (a.is_array()) {
    for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      const std::string d = firstDiff(a[i], b[i], path + "/" + std::to_string(i), ra, rb);
      if (!d.empty()) return d;
    }
    if (a.size() != b.size()) {
      *ra = a.size(), *rb = b.size();
      return path + "/length";
    }
    return "";
  }
  if (a != b) {
    *ra = a, *rb = b;
    return path.empty() ? "/" : path;
  }
  return "";
}

struct Output {
  std::string channel;
  json j;
};

// The log as the executive's recorded world: inputs fed in their logged order, outputs compared.
class LogReplay : public Lockstep {
 public:
  LogReplay(const std::string& path, lcm::LCM& lcm) : lr_(path) {
    for (const char* ch : {channels::kEvent, channels::kConfig, channels::kPlanRequest, channels::kTool})
      subs_.push_back(lcm.subscribe(ch, &LogReplay::onAny, this));
    lcm_ = &lcm;
    // the recorded outputs, in order
    LogRecord r;
    while (lr_.next(&r)) {
      const std::string ch = r.channelName();
      if (!isOutputChannel(ch)) continue;
      bool bad = false;
      json j = outputJson(ch, r.data, r.data_len, &bad);
      if (bad) continue;
      if (j.is_null()) continue;
      if (ch == channels::kEvent && j["type"] == "summary") {  // unmasked: the run's settings
        chore_msgs::mission_event_t e;
        wire::decode(e, r.data, r.data_len);
        summary_ = json::parse(e.detail_json, nullptr, false);
      }
      recorded_.push_back({ch, j});
    }
    damage_ = lr_.damage();
    lr_.rewind();
  }
  ~LogReplay() override {
    for (auto* s : subs_) lcm_->unsubscribe(s);
  }

  void attach(std::function<void(const std::string&, const uint8_t*, int)> deliver) override { deliver_ = std::move(deliver); }
  void notePublished() override { ++pending_; }
  bool delivers() const override { return true; }
  void step(lcm::LCM& lcm) override { walk(lcm, false); }
  double dt() const override { return missionPlantParams().dt; }  // the recorded mission's cycle
  void untilPlanResponse(lcm::LCM& lcm, const std::function<bool()>&) override { walk(lcm, true); }
  bool aborted() const override { return !divergence_.is_null(); }

  void finish() {
    drain(*lcm_);
    if (divergence_.is_null() && produced_ < recorded_.size())
      diverge(recorded_[produced_].j.value("utime", 0L), recorded_[produced_].channel, "(missing)", recorded_[produced_].j,
              "the replayed mission ended without it");
  }
  const json& divergence() const { return divergence_; }
  const json& summary() const { return summary_; }
  size_t recordedOutputs() const { return recorded_.size(); }
  size_t comparedOutputs() const { return std::min(produced_, recorded_.size()); }
  const std::map<std::string, long>& comparedByChannel() const { return by_channel_; }
  const std::string& damage() const { return damage_; }
  long inputsFed() const { return fed_; }

 private:
  // dispatch what the executive published (memq: one message per handle call)
  void drain(lcm::LCM& lcm) {
    while (pending_ > 0) {
      --pending_;
      if (lcm.handleTimeout(0) <= 0) pending_ = 0;
    }
  }
  void diverge(int64_t utime, const std::string& ch, const std::string& field, const json& rec, const json& rep) {
    if (!divergence_.is_null()) return;
    divergence_ = {{"t", utime * 1e-6}, {"channel", ch}, {"field", field}, {"recorded", rec}, {"replayed", rep}, {"output_index", produced_}};
  }
  // everything the executive publishes (the fed inputs come back too: skipped)
  void onAny(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    if (!isOutputChannel(ch)) return;
    bool bad = false;
    const json j = outputJson(ch, static_cast<const uint8_t*>(rb->data), static_cast<int>(rb->data_size), &bad);
    if (j.is_null()) return;
    if (produced_ >= recorded_.size()) {
      diverge(j.value("utime", 0L), ch, "(extra)", "the log has no more outputs", j);
      ++produced_;
      return;
    }
    const Output& want = recorded_[produced_];
    json ra, rb2;
    if (want.channel != ch) {
      diverge(j.value("utime", 0L), ch, "(channel)", want.channel + ": " + want.j.dump().substr(0, 200), j);
    } else {
      const std::string d = firstDiff(want.j, j, "", &ra, &rb2);
      if (!d.empty()) diverge(j.value("utime", 0L), ch, d, ra, rb2);
    }
    ++by_channel_[ch];
    ++produced_;
  }
  // feed recorded inputs in order: a step's batch ends before the next robot state; a plan
  // request's before the next state after its response. A recorded output is passed only once
  // the executive has produced it (so inputs never overtake the decisions they followed).
  void walk(lcm::LCM& lcm, bool until_plan) {
    drain(lcm);
    bool state = false, plan = false;
    while (divergence_.is_null()) {
      if (!have_peek_) {
        if (!lr_.next(&peek_)) {
          if (!state && !until_plan) diverge(0, "(log)", "(end)", "the log ends here", "the replayed mission goes on");
          if (until_plan && !plan) diverge(0, channels::kPlanResponse, "(end)", "the log ends here", "waiting for a plan");
          return;
        }
        have_peek_ = true;
        out_pos_ += isOutputRecord(peek_);
      }
      const std::string ch = peek_.channelName();
      if (isInputChannel(ch)) {
        const bool is_state = ch == channels::kState;
        if (is_state && (state || (until_plan && plan))) return;
        if (until_plan && is_state && !plan) {
          diverge(peek_.timestamp, channels::kPlanResponse, "(missing)", "no plan response recorded here", "a plan request");
          return;
        }
        deliver_(ch, peek_.data, peek_.data_len);
        ++fed_;
        have_peek_ = false;
        drain(lcm);  // what the executive published in turn, compared
        state |= is_state;
        plan |= ch == channels::kPlanResponse;
        if (until_plan && plan) return;
      } else if (isOutputRecord(peek_)) {
        if (out_pos_ <= produced_) {
          have_peek_ = false;  // produced (and compared) already
        } else {
          if (!state && !until_plan) {
            diverge(peek_.timestamp, ch, "(missing)", recorded_[produced_].j, "the replayed executive went on without it");
          }
          return;
        }
      } else {
        have_peek_ = false;
      }
    }
  }
  bool isOutputRecord(const LogRecord& r) {
    const std::string ch = r.channelName();
    if (!isOutputChannel(ch)) return false;
    if (ch != channels::kEvent) return true;
    chore_msgs::mission_event_t e;
    if (!wire::decode(e, r.data, r.data_len)) return false;
    return !(e.type == "progress" || e.type == "status" || e.type == "rejected");
  }

  LogReader lr_;
  LogRecord peek_;
  bool have_peek_ = false;
  size_t out_pos_ = 0;   // recorded outputs up to and including the peeked record
  size_t produced_ = 0;  // outputs the replayed executive produced (and we compared)
  long fed_ = 0, pending_ = 0;
  std::function<void(const std::string&, const uint8_t*, int)> deliver_;
  std::vector<Output> recorded_;
  std::map<std::string, long> by_channel_;
  json divergence_ = nullptr, summary_ = nullptr;
  std::string damage_;
  lcm::LCM* lcm_ = nullptr;
  std::vector<lcm::Subscription*> subs_;
};


json outcome(const json& s) {
  json phases = json::array(), det = json::array();
  for (const auto& p : s["phases"]) phases.push_back(p["name"].get<std::string>() + ":" + p["status"].get<std::string>());
  for (const auto& d : s["detections"]) det.push_back(d["type"]);
  return {{"success", s["success"]}, {"reason", s["reason"]}, {"replans", s["replans"]}, {"coverage", s["coverage"]},
          {"max_contact_force", s["max_contact_force"]}, {"phases", phases}, {"detections", det}, {"sim_time_s", s["sim_time_s"]}};
}

}  // namespace

std::string tempKbWithEdits(const std::string& base, const std::vector<std::string>& sets) {
  // a unique name in TMPDIR (or /tmp)
  std::string tmpl = (std::filesystem::temp_directory_path() / "chore_kb_XXXXXX.sqlite").string();
  const int fd = mkstemps(tmpl.data(), 7);
  if (fd < 0) throw UsageError("cannot create a temporary copy of the knowledge base in " + std::filesystem::temp_directory_path().string());
  close(fd);
  const std::string path = tmpl;
  {
    std::ifstream in(base, std::ios::binary);
    if (!in) throw UsageError("cannot read the knowledge base '" + base + "'");
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << in.rdbuf();
    if (!out) throw UsageError("cannot write '" + path + "'");
  }
  try {
    std::vector<std::pair<std::string, std::string>> edits;
    for (const auto& s : sets) {
      const auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0) throw UsageError("--set: expects NAME.PARAM=VALUE, got '" + s + "'");
      edits.push_back({s.substr(0, eq), s.substr(eq + 1)});
    }
    kb::KnowledgeBase kb(path);
    kb.set(edits);
  } catch (...) {  // a refused edit leaves no copy behind
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
    throw;
  }
  return path;
}

void removeTempKb(const std::string& path) {
  if (path.empty()) return;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
}


json replayLog(const ReplayRequest& req) {
  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw std::runtime_error("cannot create the in-process LCM (memq://)");
  LogReplay src(req.log_path, lcm);
  const json& s = src.summary();
  if (!s.is_object())
    throw UsageError("'" + req.log_path + "' has no mission summary (truncated, or not a chore run log)" +
                     (src.damage().empty() ? "" : ": " + src.damage()));
  if (s.value("processes", "") != "one (memq://)")
    throw UsageError("'" + req.log_path + "' comes from a multi-process run: replay re-drives chore run logs (use chore inspect)");
  MissionRequest mr;
  mr.command = s.value("command", "");
  mr.seed = s.value("seed", 1u);
  mr.variant = s.value("variant", "");
  mr.kill_controller_at = s.value("kill_controller_at", 0.0);
  mr.pull_tool_at = s.value("pull_tool_at", 0.0);
  mr.snag_tool_at = s.value("snag_tool_at", 0.0);
  mr.integrator = s.value("plant_integrator", "rk4");  // logs from before the choice: RK4
  parseIntegrator(mr.integrator);
  if (s.value("log_rate_hz", 0.0) > 0) {
    char b[200];
    std::snprintf(b, sizeof b, "the log keeps the robot state at %g Hz (chore run --log-rate): replay needs every message (chore inspect reads it)",
                  s["log_rate_hz"].get<double>());
    throw UsageError(b);
  }
  std::string kb = req.kb_path;
  std::vector<std::string> sets = req.sets;
  if (kb.empty() && s.contains("kb_edits")) {
    // a mission run with --set: the same copy of its knowledge base, then this replay's edits
    kb = s["kb_edits"].value("base", "");
    std::vector<std::string> recorded;
    for (const auto& e : s["kb_edits"].value("set", json::array())) recorded.push_back(e.get<std::string>());
    sets.insert(sets.begin(), recorded.begin(), recorded.end());
    mr.kb_base = kb;
    mr.kb_edits = recorded;
  }
  if (kb.empty()) kb = s.value("kb", "");
  if (kb.empty() || access(kb.c_str(), R_OK) != 0) kb = kb::KnowledgeBase::defaultPath();
  // the edited copy goes when this returns or throws (a failed replay left them in /tmp)
  struct TempKb {
    std::string path;
    ~TempKb() {
      if (path.empty()) return;
      for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
    }
  } temp_kb;
  if (!sets.empty()) kb = temp_kb.path = tempKbWithEdits(kb, sets);
  mr.kb_path = kb;
  mr.map_path = s.value("map", "");
  if (s.contains("map_options")) mr.map_options = home::parseBeliefOptions(s["map_options"], "the log's summary");
  mr.home_path = recordedHomePath(s, req.home_path, req.home_path.empty() ? ": give the home it ran in with --home FILE" : "");
  mr.progress = false;
  mr.lcm = &lcm;
  mr.lockstep = &src;
  const auto w0 = std::chrono::steady_clock::now();
  const json replayed = runMission(mr);
  src.finish();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double sim = replayed["sim_time_s"].get<double>();
  json out = {{"log", req.log_path},
              {"command", mr.command},
              {"kb", kb},
              {"sets", req.sets},
              {"identical", src.divergence().is_null()},
              {"first_divergence", src.divergence()},
              {"compared", {{"outputs", src.comparedOutputs()}, {"recorded_outputs", src.recordedOutputs()},
                            {"by_channel", src.comparedByChannel()}, {"inputs_fed", src.inputsFed()}}},
              {"sim_time_s", sim},
              {"replay_wall_time_s", wall},
              {"speed_x", sim / std::max(wall, 1e-9)}};
  if (!src.damage().empty()) out["damage"] = src.damage();
  if (req.resimulate) {
    MissionRequest rr = mr;
    rr.progress = req.progress;
    const json again = runInProcess(rr);
    const json a = outcome(s), b = outcome(again);
    json ra, rb;
    const std::string d = firstDiff(a, b, "", &ra, &rb);
    out["resimulation"] = {{"same_outcome", d.empty()}, {"recorded", a}, {"resimulated", b},
                           {"first_difference", d.empty() ? json(nullptr) : json({{"field", d}, {"recorded", ra}, {"resimulated", rb}})}};
  }
  return out;
}

// ---- chore diff --------------------------------------------------------------------------------
json diffLogs(const std::string& pa, const std::string& pb) {
  InspectRequest ia, ib;
  ia.log_path = pa, ib.log_path = pb;
  ia.with_series = ib.with_series = true;
  const json A = inspectLog(ia), B = inspectLog(ib);
  const json& sa = A["mission"];
  const json& sb = B["mission"];
  if (!sa.is_object() || !sb.is_object()) throw UsageError("both logs need a complete mission (a summary event)");
  json diffs = json::array();
  auto add = [&](int rank, const std::string& what, const json& a, const json& b, const std::string& note) {
    diffs.push_back({{"rank", rank}, {"what", what}, {"a", a}, {"b", b}, {"note", note}});
  };
  // 1 outcome
  if (sa["success"] != sb["success"] || sa["reason"] != sb["reason"])
    add(1, "outcome", {{"success", sa["success"]}, {"reason", sa["reason"]}}, {{"success", sb["success"]}, {"reason", sb["reason"]}}, "");
  // 2 decisions: replans first, then the first decision that differs (aligned in order)
  auto decisions = [](const json& s) {
    json d = json::array();
    for (const auto& e : s["decisions"]) d.push_back(e);
    return d;
  };
  const json da = decisions(sa), db = decisions(sb);
  // the inputs that differ, apart from the outcome's differences (the seed of two otherwise equal
  // runs is what explains the rest)
  json inputs = json::object();
  for (const char* k : {"command", "seed", "variant", "home"})
    if (sa.value(k, json()) != sb.value(k, json())) inputs[k] = {sa.value(k, json()), sb.value(k, json())};
  if (sa["replans"] != sb["replans"]) {
    const json& more = sa["replans"].get<int>() > sb["replans"].get<int>() ? sa : sb;
    std::string note;
    if (!more["replan_list"].empty()) {
      const json& r0 = more["replan_list"][0];
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s replanned at %.2f s, cause %s", &more == &sa ? "A" : "B", r0["t"].get<double>(),
                    r0["cause"].get<std::string>().c_str());
      note = buf;
    }
    add(2, "replans", sa["replan_list"], sb["replan_list"], note);
  }
  for (size_t i = 0; i < std::max(da.size(), db.size()); ++i) {
    const json a = i < da.size() ? da[i]["detail"]["action"] : json(nullptr), b = i < db.size() ? db[i]["detail"]["action"] : json(nullptr);
    if (a != b) {
      add(3, "decision " + std::to_string(i + 1), i < da.size() ? da[i] : json(nullptr), i < db.size() ? db[i] : json(nullptr),
          "the first decision that differs");
      break;
    }
  }
  // 4 detections by type
  std::map<std::string, std::pair<int, int>> det;
  for (const auto& d : sa["detections"]) ++det[d["type"].get<std::string>()].first;
  for (const auto& d : sb["detections"]) ++det[d["type"].get<std::string>()].second;
  for (const auto& [k, n] : det)
    if (n.first != n.second) add(4, "detections: " + k, n.first, n.second, "count");
  // 5 coverage, force
  const double ca = sa["coverage"].get<double>(), cb = sb["coverage"].get<double>();
  if (std::abs(ca - cb) > 1e-3) add(5, "coverage", ca, cb, "fraction of the surface");
  const double fa = sa["max_contact_force"].get<double>(), fb = sb["max_contact_force"].get<double>();
  if (std::abs(fa - fb) > 0.05) add(5, "max_contact_force", fa, fb, "N");
  // 6 phases, aligned by name and occurrence
  std::map<std::string, int> occ_a, occ_b;
  std::map<std::string, json> pa_map, pb_map;
  std::vector<std::string> order;
  for (const auto& p : sa["phases"]) {
    const std::string k = p["name"].get<std::string>() + "#" + std::to_string(++occ_a[p["name"].get<std::string>()]);
    pa_map[k] = p;
    order.push_back(k);
  }
  for (const auto& p : sb["phases"]) {
    const std::string k = p["name"].get<std::string>() + "#" + std::to_string(++occ_b[p["name"].get<std::string>()]);
    pb_map[k] = p;
    if (!pa_map.count(k)) order.push_back(k);
  }
  for (const auto& k : order) {
    const json a = pa_map.count(k) ? pa_map[k] : json(nullptr), b = pb_map.count(k) ? pb_map[k] : json(nullptr);
    if (a.is_null() || b.is_null()) {
      add(6, "phase " + k, a, b, a.is_null() ? "only in B" : "only in A");
      continue;
    }
    const double dA = a["end_s"].get<double>() - a["start_s"].get<double>(), dB = b["end_s"].get<double>() - b["start_s"].get<double>();
    if (a["status"] != b["status"]) add(6, "phase " + k + " status", a["status"], b["status"], "");
    else if (std::abs(dA - dB) > 0.5) add(7, "phase " + k + " duration", dA, dB, "s");
  }
  // 8 storage-function curves per level: the largest gap at the same time
  const json& SA = A["series"];
  const json& SB = B["series"];
  for (auto& [k, va] : SA.items()) {
    if (k.rfind("S.", 0) != 0 || !SB.contains(k)) continue;
    const auto& ta = va["t"];
    const auto& ya = va["y"];
    const auto& tb = SB[k]["t"];
    const auto& yb = SB[k]["y"];
    double gap = 0, at = 0;
    size_t j = 0;
    for (size_t i = 0; i < ta.size(); ++i) {
      while (j + 1 < tb.size() && tb[j + 1].get<double>() <= ta[i].get<double>()) ++j;
      if (tb.empty()) break;
      const double g = std::abs(ya[i].get<double>() - yb[j].get<double>());
      if (g > gap) gap = g, at = ta[i].get<double>();
    }
    if (gap > 1e-3) {
      // each log's value where they lie furthest apart
      double a_at = NAN, b_at = NAN;
      for (size_t i = 0; i < ta.size(); ++i)
        if (ta[i].get<double>() == at) a_at = ya[i].get<double>();
      for (size_t i = 0; i < tb.size() && tb[i].get<double>() <= at; ++i) b_at = yb[i].get<double>();
      char buf[96];
      std::snprintf(buf, sizeof buf, "J at %.2f s, where they lie furthest apart (%.3g J)", at, gap);
      add(8, "storage function " + k, a_at, b_at, buf);
    }
  }
  std::stable_sort(diffs.begin(), diffs.end(), [](const json& x, const json& y) { return x["rank"].get<int>() < y["rank"].get<int>(); });
  return {{"a", pa}, {"b", pb}, {"a_command", sa["command"]}, {"b_command", sb["command"]}, {"a_variant", sa["variant"]},
          {"b_variant", sb["variant"]}, {"inputs_differ", inputs}, {"identical_outcome", diffs.empty()},
          {"first_difference", diffs.empty() ? json(nullptr) : diffs[0]}, {"differences", diffs}};
}

// ---- CLI ---------------------------------------------------------------------------------------
namespace {
const char* kReplayHelp =
    "usage: chore replay LOG [--check] [--kb FILE] [--set NAME.PARAM=VALUE]... [--resimulate] [--json FILE|-]\n"
    "\n"
    "Re-drives the executive from a chore run log: the recorded robot states, controller status,\n"
    "joint commands, contact sensing and planner answers are fed to it in their logged order on\n"
    "sim time, and every detection, decision, controller configuration, plan request and tool\n"
    "command it makes is compared with the recorded one: \"identical\", or the first divergence\n"
    "(sim time, channel, field, recorded vs replayed). --kb/--set replay against changed\n"
    "knowledge-base values (a copy is edited) to see which decision changes first. --resimulate\n"
    "also re-runs the mission from its command and seed against the simulator and compares\n"
    "outcomes. --check: exit 1 unless identical (and, with --resimulate, the same outcome).\n";
const char* kDiffHelp =
    "usage: chore diff LOG_A LOG_B [--json FILE|-]\n"
    "\n"
    "Compares two missions, aligned by phase, most important first: outcome, replans and\n"
    "decisions, detections, coverage and contact force, phases (status, duration), storage-function\n"
    "curves per level. Exit 0 (the report is the result).\n";
}  // namespace

int cmdReplay(int argc, char** argv) {
  ReplayRequest req;
  std::string json_path;
  bool check = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kReplayHelp;
      return 0;
    } else if (a == "--check") {
      check = true;
    } else if (a == "--kb") {
      req.kb_path = needValue(i, argc, argv);
    } else if (a == "--home") {
      req.home_path = needValue(i, argc, argv);
    } else if (a == "--set") {
      req.sets.push_back(needValue(i, argc, argv));
    } else if (a == "--resimulate") {
      req.resimulate = true;
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--quiet") {
      req.progress = false;
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore replay: unknown option '" + a + "' (see chore replay --help)");
    } else if (req.log_path.empty()) {
      req.log_path = a;
    } else {
      throw UsageError("chore replay: one log at a time");
    }
  }
  if (req.log_path.empty()) {
    std::cerr << kReplayHelp;
    return 2;
  }
  const json r = replayLog(req);
  FILE* out = json_path == "-" ? stderr : stdout;
  std::fprintf(out, "replay of %s (\"%s\"): %s\n", req.log_path.c_str(), r["command"].get<std::string>().c_str(),
               r["identical"].get<bool>() ? "identical" : "DIVERGES");
  std::fprintf(out, "  %ld of %ld recorded outputs compared (%s), %ld inputs fed; %.1f s of sim time in %.2f s (%.0fx)\n",
               r["compared"]["outputs"].get<long>(), r["compared"]["recorded_outputs"].get<long>(), r["compared"]["by_channel"].dump().c_str(),
               r["compared"]["inputs_fed"].get<long>(), r["sim_time_s"].get<double>(), r["replay_wall_time_s"].get<double>(),
               r["speed_x"].get<double>());
  if (!r["first_divergence"].is_null()) {
    const json& d = r["first_divergence"];
    std::string rec = d["recorded"].dump(), rep = d["replayed"].dump();
    if (rec.size() > 300) rec = rec.substr(0, 300) + "...";
    if (rep.size() > 300) rep = rep.substr(0, 300) + "...";
    std::fprintf(out, "  first divergence at %.3f s on %s, field %s:\n    recorded %s\n    replayed %s\n", d["t"].get<double>(),
                 d["channel"].get<std::string>().c_str(), d["field"].get<std::string>().c_str(), rec.c_str(), rep.c_str());
  }
  bool same = true;
  if (r.contains("resimulation")) {
    const json& s = r["resimulation"];
    same = s["same_outcome"].get<bool>();
    std::fprintf(out, "  resimulation: %s%s\n", same ? "same outcome" : "DIFFERENT outcome: ",
                 same ? "" : s["first_difference"].dump().c_str());
  }
  if (!json_path.empty()) writeJson(json_path, r);
  if (!check) return 0;
  return r["identical"].get<bool>() && same ? 0 : 1;
}

int cmdDiff(int argc, char** argv) {
  std::string a, b, json_path;
  for (int i = 2; i < argc; ++i) {
    const std::string x = argv[i];
    if (x == "--help" || x == "-h") {
      std::cout << kDiffHelp;
      return 0;
    } else if (x == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (!x.empty() && x[0] == '-') {
      throw UsageError("chore diff: unknown option '" + x + "' (see chore diff --help)");
    } else if (a.empty()) {
      a = x;
    } else if (b.empty()) {
      b = x;
    } else {
      throw UsageError("chore diff: two logs");
    }
  }
  if (b.empty()) {
    std::cerr << kDiffHelp;
    return 2;
  }
  const json r = diffLogs(a, b);
  FILE* out = json_path == "-" ? stderr : stdout;
  std::fprintf(out, "A: %s (\"%s\"%s)\nB: %s (\"%s\"%s)\n", a.c_str(), r["a_command"].get<std::string>().c_str(),
               r["a_variant"].get<std::string>().empty() ? "" : (", " + r["a_variant"].get<std::string>()).c_str(), b.c_str(),
               r["b_command"].get<std::string>().c_str(),
               r["b_variant"].get<std::string>().empty() ? "" : (", " + r["b_variant"].get<std::string>()).c_str());
  for (const auto& [k, v] : r["inputs_differ"].items())
    std::fprintf(out, "input %-10s A %s | B %s\n", k.c_str(), readable(v[0]).dump().c_str(), readable(v[1]).dump().c_str());
  if (r["differences"].empty()) std::fprintf(out, "no differences in outcome, decisions, detections, coverage, force or phases\n");
  int k = 0;
  for (const auto& d : r["differences"]) {
    std::string av = readable(d["a"]).dump(), bv = readable(d["b"]).dump();
    if (av.size() > 120) av = av.substr(0, 120) + "...";
    if (bv.size() > 120) bv = bv.substr(0, 120) + "...";
    std::fprintf(out, "%2d. %-34s A %s | B %s%s%s\n", ++k, d["what"].get<std::string>().c_str(), av.c_str(), bv.c_str(),
                 d["note"].get<std::string>().empty() ? "" : "  -- ", d["note"].get<std::string>().c_str());
  }
  if (!json_path.empty()) writeJson(json_path, r);
  return 0;
}

}  // namespace chore::cli

namespace chore::cli {

// A mission of about 10 minutes (the window wiped at 9 mm/s), its log inspected and replayed
// three times each: medians against the targets (inspect <= 2 s, replay >= 100x real time).
int benchLogs(const std::string& json_path) {
  const std::string kb = "/tmp/chore_bench_logs_kb_" + std::to_string(getpid()) + ".sqlite";
  const std::string log = "/tmp/chore_bench_logs_" + std::to_string(getpid()) + ".lcm";
  {
    std::ifstream in(kb::KnowledgeBase::defaultPath(), std::ios::binary);
    std::ofstream out(kb, std::ios::binary | std::ios::trunc);
    out << in.rdbuf();
  }
  kb::KnowledgeBase(kb).set({{"wipe_window.path.speed", "0.009"}});
  MissionRequest mr;
  mr.command = "wipe the window";
  mr.kb_path = kb;
  mr.log_path = log;
  mr.progress = false;
  std::fprintf(stderr, "chore bench logs: running a ~10 minute mission (the window at 9 mm/s) ...\n");
  const json m = runInProcess(mr);
  const double sim = m["sim_time_s"].get<double>();
  std::ifstream f(log, std::ios::binary | std::ios::ate);
  const double mb = f.tellg() / 1e6;
  std::vector<double> insp, rep, speed;
  bool identical = true;
  for (int k = 0; k < 3; ++k) {
    InspectRequest ir;
    ir.log_path = log;
    const auto w0 = std::chrono::steady_clock::now();
    inspectLog(ir);
    insp.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
    ReplayRequest rr;
    rr.log_path = log;
    rr.kb_path = kb;
    rr.progress = false;
    const json r = replayLog(rr);
    identical &= r["identical"].get<bool>();
    rep.push_back(r["replay_wall_time_s"].get<double>());
    speed.push_back(r["speed_x"].get<double>());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const json out = {{"benchmark", "logs"},
                    {"mission", {{"success", m["success"]}, {"sim_time_s", sim}, {"wall_time_s", m["wall_time_s"]}, {"log_mb", mb}}},
                    {"inspect_wall_s", {{"median", median(insp)}, {"runs", insp}}},
                    {"replay_wall_s", {{"median", median(rep)}, {"runs", rep}}},
                    {"replay_speed_x", {{"median", median(speed)}, {"runs", speed}}},
                    {"replay_identical", identical},
                    {"targets", {{"inspect_wall_s_for_10_min", 2.0}, {"replay_speed_x", 100}}}};
  std::printf("chore bench logs: a %.0f s mission (%s), log %.0f MB\n", sim, m["success"].get<bool>() ? "done" : "FAILED", mb);
  std::printf("  inspect: median %.2f s (target <= 2 s for 10 minutes)\n", median(insp));
  std::printf("  replay:  median %.2f s, %.0fx real time (target >= 100x), %s\n", median(rep), median(speed),
              identical ? "identical" : "DIVERGED");
  if (!json_path.empty()) writeJson(json_path, out);
  std::remove(log.c_str());
  std::remove(kb.c_str());
  return 0;
}

}  // namespace chore::cli
