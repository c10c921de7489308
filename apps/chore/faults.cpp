#include "faults.hpp"
#include "cli_util.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "chore/channels.hpp"
#include "chore/error.hpp"
#include "chore/text.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

constexpr size_t kMaxBytes = 64 * 1024;
constexpr int kMaxDepth = 8;
constexpr size_t kMaxItems = 64;

// a JSON object read key by key: every key it has must be read (unknown keys are refused)
struct Obj {
  const json& j;
  std::string where;
  std::set<std::string> seen;
  Obj(const json& jj, std::string w) : j(jj), where(std::move(w)) {
    if (!j.is_object()) throw UsageError(where + ": expects an object");
  }
  bool has(const char* k) {
    seen.insert(k);
    return j.contains(k);
  }
  double num(const char* k, double lo, double hi, double def, const char* unit = "") {
    if (!has(k)) return def;
    const json& v = j.at(k);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo || v.get<double>() > hi)
      throw UsageError(where + "." + k + ": expects a number in [" + shortNumber(lo) + ", " + shortNumber(hi) + "]" + unit);
    return v.get<double>();
  }
  std::string str(const char* k) {
    if (!has(k)) return "";
    const json& v = j.at(k);
    if (!v.is_string() || v.get<std::string>().size() > 200) throw UsageError(where + "." + k + ": expects a name (at most 200 characters)");
    return v.get<std::string>();
  }
  std::vector<double> nums(const char* k, size_t n, double lo, double hi, const char* unit = "") {
    if (!has(k)) return {};
    const json& v = j.at(k);
    std::vector<double> out;
    if (v.is_array() && v.size() == n)
      for (const auto& x : v)
        if (x.is_number() && std::isfinite(x.get<double>()) && x.get<double>() >= lo && x.get<double>() <= hi) out.push_back(x.get<double>());
    if (out.size() != n)
      throw UsageError(where + "." + k + ": expects " + std::to_string(n) + " numbers in [" + shortNumber(lo) + ", " + shortNumber(hi) + "]" + unit);
    return out;
  }
  const json& list(const char* k) {
    static const json empty = json::array();
    if (!has(k)) return empty;
    const json& v = j.at(k);
    if (!v.is_array() || v.size() > kMaxItems) throw UsageError(where + "." + k + ": expects a list of at most " + std::to_string(kMaxItems));
    return v;
  }
  void done() {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (!seen.count(it.key())) {
        std::string known;
        for (const auto& s : seen) known += (known.empty() ? "" : ", ") + s;
        throw UsageError(where + ": unknown key '" + printable(it.key(), 40) + "' (known: " + known + ")");
      }
  }
};

ChannelFaults ruleFrom(const json& j, const std::string& where) {
  Obj o(j, where);
  ChannelFaults f;
  f.channel = o.has("channel") ? o.str("channel") : "*";
  if (f.channel.empty()) throw UsageError(where + ".channel: expects a channel name or *");
  f.drop = o.num("drop", 0, 1, 0);
  f.duplicate = o.num("duplicate", 0, 1, 0);
  f.corrupt = o.num("corrupt", 0, 1, 0);
  f.reorder = o.num("reorder", 0, 1, 0);
  const std::vector<double> d = o.nums("delay_ms", 2, 0, 60000, " ms");
  if (!d.empty()) {
    if (d[0] > d[1]) throw UsageError(where + ".delay_ms: expects [min, max] with min <= max");
    f.delay_min = d[0] * 1e-3, f.delay_max = d[1] * 1e-3;
  }
  f.after = o.num("after_s", 0, 1e6, 0, " s");
  f.until = o.num("until_s", 0, 1e6, INFINITY, " s");
  if (f.until <= f.after) throw UsageError(where + ": until_s must come after after_s");
  o.done();
  return f;
}

json ruleJson(const ChannelFaults& f) {
  json j = {{"channel", f.channel}};
  if (f.drop > 0) j["drop"] = f.drop;
  if (f.duplicate > 0) j["duplicate"] = f.duplicate;
  if (f.corrupt > 0) j["corrupt"] = f.corrupt;
  if (f.reorder > 0) j["reorder"] = f.reorder;
  if (f.delay_max > 0) j["delay_ms"] = {f.delay_min * 1e3, f.delay_max * 1e3};
  if (f.after > 0) j["after_s"] = f.after;
  if (std::isfinite(f.until)) j["until_s"] = f.until;
  return j;
}

json presetJson(const std::string& name) {
  const json world4 = {channels::kState, channels::kCommand, channels::kStatus, channels::kContacts};
  if (name == "none") return {{"name", "none"}};
  if (name == "loss10")
    return {{"name", name},
            {"transport", {{{"channel", channels::kState}, {"drop", 0.1}}, {{"channel", channels::kStatus}, {"drop", 0.1}}}}};
  if (name == "jitter") {
    json t = json::array();
    for (const auto& c : world4) t.push_back({{"channel", c}, {"delay_ms", {2, 5}}});
    return {{"name", name}, {"transport", t}};
  }
  if (name == "ft_noise") return {{"name", name}, {"sensors", {{"ft_force_noise_N", 0.5}, {"ft_force_bias_N", 1.0}}}};
  if (name == "offset3cm") return {{"name", name}, {"world", {{{"object", "target"}, {"distance_m", 0.03}}}}};
  if (name == "mass10") return {{"name", name}, {"masses", {{"error", 0.1}}}};
  if (name == "command_loss") return {{"name", name}, {"transport", {{{"channel", channels::kCommand}, {"drop", 0.1}}}}};
  if (name == "planner_slow") return {{"name", name}, {"planner", {{"delay_s", {2, 5}}}}};
  if (name == "planner_crash") return {{"name", name}, {"planner", {{"crash_at_s", 20}}}};
  return nullptr;
}

}  // namespace

const char* kFaultPresetHelp =
    "  none           no fault\n"
    "  loss10         10 % of the robot states and controller status messages lost\n"
    "  jitter         robot state, joint command, status and contact messages delayed 2-5 ms (uniform)\n"
    "  ft_noise       wrist F/T: 0.5 N noise per axis and a 1 N bias\n"
    "  offset3cm      the target 3 cm off its place in the home description (direction from the seed)\n"
    "  mass10         the plant's link masses off by up to +-10 %\n"
    "  command_loss   10 % of the joint commands lost\n"
    "  planner_slow   every plan answered 2-5 s late (sim time)\n"
    "  planner_crash  the planner answers nothing after 20 s\n";

std::vector<std::string> faultPresetNames() {
  return {"none", "loss10", "jitter", "ft_noise", "offset3cm", "mass10", "command_loss", "planner_slow", "planner_crash"};
}

FaultSpec faultsFromJson(const json& j, const std::string& where) {
  Obj o(j, where);
  FaultSpec f;
  f.name = o.has("name") ? o.str("name") : "custom";
  f.seed = static_cast<uint64_t>(o.num("seed", 0, 4294967295.0, 0));  // 0: the mission's
  if (o.has("seed") && j["seed"].get<double>() != std::floor(j["seed"].get<double>()))
    throw UsageError(where + ".seed: expects a whole number (0: the mission's seed)");
  const json& tr = o.list("transport");
  for (size_t k = 0; k < tr.size(); ++k) f.transport.push_back(ruleFrom(tr[k], where + ".transport[" + std::to_string(k) + "]"));
  if (o.has("sensors")) {
    Obj s(j["sensors"], where + ".sensors");
    f.sensors.q_noise = s.num("q_noise", 0, 1, 0, " rad or m");
    f.sensors.qd_noise = s.num("qd_noise", 0, 10, 0, " rad/s or m/s");
    f.sensors.q_bias = s.num("q_bias", 0, 1, 0, " rad or m");
    f.sensors.ft_force_noise = s.num("ft_force_noise_N", 0, 100, 0, " N");
    f.sensors.ft_force_bias = s.num("ft_force_bias_N", 0, 100, 0, " N");
    f.sensors.ft_torque_noise = s.num("ft_torque_noise_Nm", 0, 100, 0, " Nm");
    f.sensors.ft_torque_bias = s.num("ft_torque_bias_Nm", 0, 100, 0, " Nm");
    s.done();
  }
  const json& wl = o.list("world");
  for (size_t k = 0; k < wl.size(); ++k) {
    Obj w(wl[k], where + ".world[" + std::to_string(k) + "]");
    WorldOffset x;
    x.object = w.str("object");
    if (x.object.empty()) throw UsageError(w.where + ".object: expects an object of the home, or target");
    const std::vector<double> off = w.nums("offset_m", 3, -1, 1, " m");
    if (!off.empty()) x.offset = Eigen::Vector3d(off[0], off[1], off[2]);
    x.distance = w.num("distance_m", 0, 1, 0, " m");
    x.yaw = w.num("yaw_rad", -M_PI, M_PI, 0, " rad");
    if (!off.empty() && x.distance > 0) throw UsageError(w.where + ": offset_m or distance_m, not both");
    w.done();
    f.world.push_back(x);
  }
  if (o.has("masses")) {
    Obj m(j["masses"], where + ".masses");
    f.mass_error = m.num("error", 0, 0.5, 0);
    m.done();
  }
  if (o.has("planner")) {
    Obj p(j["planner"], where + ".planner");
    ChannelFaults r;
    r.channel = channels::kPlanResponse;
    r.drop = p.num("no_answer", 0, 1, 0);
    const std::vector<double> d = p.nums("delay_s", 2, 0, 60, " s");
    if (!d.empty()) {
      if (d[0] > d[1]) throw UsageError(p.where + ".delay_s: expects [min, max] with min <= max");
      r.delay_min = d[0], r.delay_max = d[1];
    }
    if (p.has("crash_at_s")) {
      if (r.drop > 0 || r.delay_max > 0) throw UsageError(p.where + ": crash_at_s stands alone (after it nothing is answered)");
      r.after = p.num("crash_at_s", 0, 1e6, 0, " s");
      r.drop = 1;
    }
    p.done();
    f.transport.push_back(r);  // a rule on the planner's answers
  }
  o.done();
  std::string why;
  if (!Bus::validate(f.transport, &why)) throw UsageError(where + ": " + printable(why, 120));
  return f;
}

FaultSpec parseFaults(const std::string& text) {
  if (const json p = presetJson(text); !p.is_null()) return faultsFromJson(p, "fault preset " + text);
  std::string body, where;
  if (!text.empty() && text.front() == '{') {
    body = text, where = "--faults";
  } else {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(text, ec)) {
      std::string names;
      for (const auto& n : faultPresetNames()) names += (names.empty() ? "" : ", ") + n;
      throw UsageError("--faults: '" + printable(text, 80) + "' is neither a preset (" + names + ") nor a file");
    }
    if (std::filesystem::file_size(text, ec) > kMaxBytes) throw UsageError("fault file '" + printable(text, 80) + "' is larger than 64 KiB");
    std::ifstream f(text, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    body = ss.str(), where = "fault file '" + printable(text, 80) + "'";
  }
  if (body.size() > kMaxBytes) throw UsageError(where + ": larger than 64 KiB");
  json j;
  std::string why;
  if (!parseJsonBounded(body, kMaxDepth, &j, &why)) throw UsageError(where + why);
  return faultsFromJson(j, where);
}

json faultsJson(const FaultSpec& f) {
  json j = {{"name", f.name}, {"seed", f.seed}};
  if (!f.transport.empty()) {
    j["transport"] = json::array();
    for (const auto& t : f.transport) j["transport"].push_back(ruleJson(t));
  }
  const SensorFaults& s = f.sensors;
  if (s.any())
    j["sensors"] = {{"q_noise", s.q_noise}, {"qd_noise", s.qd_noise}, {"q_bias", s.q_bias}, {"ft_force_noise_N", s.ft_force_noise},
                    {"ft_force_bias_N", s.ft_force_bias}, {"ft_torque_noise_Nm", s.ft_torque_noise}, {"ft_torque_bias_Nm", s.ft_torque_bias}};
  if (!f.world.empty()) {
    j["world"] = json::array();
    for (const auto& w : f.world) {
      json x = {{"object", w.object}};
      if (w.distance > 0) x["distance_m"] = w.distance;
      else x["offset_m"] = {w.offset.x(), w.offset.y(), w.offset.z()};
      if (w.yaw != 0) x["yaw_rad"] = w.yaw;
      j["world"].push_back(x);
    }
  }
  if (f.mass_error > 0) j["masses"] = {{"error", f.mass_error}};
  return j;
}

json applyWorldFaults(home::Home& h, const FaultSpec& f, const std::string& target) {
  json moved = json::array();
  std::mt19937_64 rng(f.seed ^ 0x77f1d0ull);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (const auto& w : f.world) {
    const std::string name = w.object == "target" ? target : w.object;
    const home::Object* o = h.object(name);
    if (!o) throw UsageError("fault: the home '" + h.name + "' has no object '" + printable(name) + "'");
    std::string solid = o->solid;
    if (solid.empty() && o->cls == "floor") {  // the furniture the sweep works around
      double best = INFINITY;
      for (const auto& b : h.solids)
        if (b.kind != "wall" && (b.center.head<2>() - o->position.head<2>()).norm() < best) {
          best = (b.center.head<2>() - o->position.head<2>()).norm();
          solid = b.name;
        }
    }
    const double a = angle(rng);
    Eigen::Vector3d d = w.offset;
    if (w.distance > 0) d = w.distance * (solid.empty() ? o->normal : Eigen::Vector3d(std::cos(a), std::sin(a), 0));
    json entry = {{"object", name}, {"offset_m", {d.x(), d.y(), d.z()}}, {"yaw_rad", w.yaw}};
    if (!solid.empty()) {
      for (auto& b : h.solids)
        if (b.name == solid) b.center += d, b.yaw += w.yaw;
      entry["moved"] = solid;
    } else {  // a pane in front of its wall (behind the wall's face it would change nothing)
      home::Solid pane;
      pane.name = name + "_pane";
      pane.kind = "object";
      const double out = d.dot(o->normal);
      const Eigen::Vector3d n = o->normal.normalized();
      const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(n).normalized();
      pane.yaw = std::atan2(along.y(), along.x()) + w.yaw;
      pane.size = Eigen::Vector3d(o->size.x(), std::max(out, 0.0), o->size.y());
      // from the wall's face (the window's position) out to `out` in front of it, shifted along
      // the wall as d is
      pane.center = o->position + (d - out * n) + 0.5 * std::max(out, 0.0) * n;
      if (out > 1e-4) h.unmapped.push_back(pane);
      entry["moved"] = out > 1e-4 ? pane.name : "nothing (the offset lies in or behind the wall)";
    }
    o = nullptr;
    moved.push_back(entry);
  }
  return moved;
}

}  // namespace chore::cli
