// What every knowledge-base key means: type, unit, documented default, rule.
#include <cctype>
#include <cstring>
#include <cmath>
#include <sstream>

#include "chore/knowledge.hpp"

namespace chore::kb {

using nlohmann::json;

namespace {

json numJson(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

double numFromJson(const json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf" || s == "+inf" || s == ".inf") return INFINITY;
    if (s == "-inf" || s == "-.inf") return -INFINITY;
  }
  throw KbError(KbError::Input, "expected a number, got " + j.dump());
}

Value mkNum(double v) {
  Value x;
  x.type = Value::Number;
  x.num = v;
  return x;
}
Value mkVec(std::vector<double> v) {
  Value x;
  x.type = Value::Vector;
  x.vec = std::move(v);
  return x;
}
Value mkStr(const std::string& s) {
  Value x;
  x.type = Value::String;
  x.str = s;
  return x;
}
Value mkLst(std::vector<std::string> l) {
  Value x;
  x.type = Value::List;
  x.list = std::move(l);
  return x;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\n") - b + 1);
}

}  // namespace

json Value::toJson() const {
  switch (type) {
    case Number:
      return numJson(num);
    case Vector: {
      json a = json::array();
      for (double v : vec) a.push_back(numJson(v));
      return a;
    }
    case String:
      return str;
    case List:
      return list;
  }
  return nullptr;
}

Value Value::fromJson(const json& j) {
  if (j.is_number() || (j.is_string() && (j == "inf" || j == "-inf" || j == "+inf"))) return mkNum(numFromJson(j));
  if (j.is_string()) return mkStr(j.get<std::string>());
  if (j.is_array()) {
    bool all_num = !j.empty(), all_str = true;
    for (const auto& e : j) {
      const bool isnum = e.is_number() || (e.is_string() && (e == "inf" || e == "-inf" || e == "+inf"));
      all_num &= isnum;
      all_str &= e.is_string();
    }
    if (all_num) {
      std::vector<double> v;
      for (const auto& e : j) v.push_back(numFromJson(e));
      return mkVec(v);
    }
    if (all_str) return mkLst(j.get<std::vector<std::string>>());
  }
  throw KbError(KbError::Input, "unsupported value " + j.dump());
}

std::string Value::text() const {
  auto n = [](double v) {
    if (std::isinf(v)) return std::string(v > 0 ? "inf" : "-inf");
    std::ostringstream o;
    o << v;
    return o.str();
  };
  switch (type) {
    case Number:
      return n(num);
    case Vector: {
      std::string s = "[";
      for (size_t i = 0; i < vec.size(); ++i) s += (i ? ", " : "") + n(vec[i]);
      return s + "]";
    }
    case String:
      return str;
    case List: {
      std::string s = "[";
      for (size_t i = 0; i < list.size(); ++i) s += (i ? ", " : "") + list[i];
      return s + "]";
    }
  }
  return "";
}

const std::vector<std::string>& knownTasks() {
  // the controller's task library (thesis Ch. 3 and 4, default hierarchy Ch. 6)
  static const std::vector<std::string> t = {
      "cartesian_impedance",    "joint_impedance",         "joint_damping",
      "end_stops",              "singularity_avoidance",   "self_collision_avoidance",
      "environment_collision_avoidance", "torso_workspace", "platform_singularity_avoidance"};
  return t;
}

const std::vector<std::string>& knownSteps() {
  static const std::vector<std::string> s = {"fetch_tool", "drive", "place_base", "approach",
                                             "execute", "retreat", "stow_tool"};
  return s;
}

const std::vector<std::string>& knownActuators() {
  static const std::vector<std::string> a = {"right_arm", "left_arm", "torso", "base", "neck"};
  return a;
}

const std::vector<ParamSpec>& schema() {
  const double inf = INFINITY;
  using V = Value;
  static const std::vector<ParamSpec> s = {
      // ---- tools
      {"tool", "mass", V::Number, 0, "kg", mkNum(0.3), 0, 20, false, "", "tool mass"},
      {"tool", "com", V::Vector, 3, "m", mkVec({0.1, 0, 0}), -2, 2, false, "", "centre of mass in the TCP frame"},
      {"tool", "tcp_offset", V::Vector, 3, "m", mkVec({0.2, 0, 0}), -2, 2, false, "",
       "working point of the tool in the hand's TCP frame (the controlled frame)"},
      {"tool", "tcp_rpy", V::Vector, 3, "rad", mkVec({0, 0, 0}), -3.15, 3.15, false, "",
       "axes of the controlled frame in the hand's TCP frame: roll, pitch, yaw about the TCP's x, y, z (Table 7.1's "
       "stiffnesses and force limits act along them)"},
      {"tool", "footprint", V::Vector, 2, "m", mkVec({0.1, 0.02}), 0.001, 2, false, "", "contact footprint: width, length"},
      {"tool", "grasp", V::String, 0, "-", mkStr("right"), 0, 0, false, "hand", "hand that holds it: right, left or both"},
      {"tool", "storage", V::String, 0, "-", mkStr(""), 0, 0, false, "target_or_empty",
       "unused: the home description says which storage holds the tool and where it hangs"},
      {"tool", "carry_direction", V::Vector, 3, "-", mkVec({1, 0, 0}), -1, 1, false, "",
       "where the tool points (from the hand toward its working point) in the base frame when it is grasped "
       "and carried: 1,0,0 forward; a broom stands head down, 0,0,-1"},
      {"tool", "pickup_turn", V::Number, 0, "rad", mkNum(0), -3.15, 3.15, false, "",
       "the base's heading where it picks the tool up, turned this much counterclockwise from facing the "
       "storage: room for the arm as it turns the hand to carry the tool"},
      {"tool", "pickup_distance", V::Number, 0, "m", mkNum(1.0), 0.3, 3, false, "",
       "where no heading puts the hand over the tool's hang point with the robot free, the base stands this far "
       "from the storage (facing it) and the grasp check says how far the hand is"},
      {"tool", "grasp_tolerance", V::Number, 0, "m", mkNum(0.3), 0.01, 3, false, "",
       "the grasping hand must be this near the point where the home hangs the tool, or the fetch fails: the "
       "base stands with the hand over the hang point, and the hand stays where the home posture holds it (1.25 m "
       "up) as it turns to take the tool, so a tool hung at 1.0 m is 0.25 m below it"},
      {"tool", "shaft_radius", V::Number, 0, "m", mkNum(0.02), 0, 0.2, false, "",
       "radius of the tool's shaft, the straight line from the hand to the working point: the floor strokes' "
       "planner keeps it clear of the map (a broom reaching past a wall end or over a table)"},
      // ---- targets
      {"target", "position", V::Vector, 3, "m", mkVec({0, 0, 0}), -100, 100, false, "", "position in the home (world)"},
      {"target", "yaw", V::Number, 0, "rad", mkNum(0), -7, 7, false, "", "heading about world z"},
      {"target", "size", V::Vector, 3, "m", mkVec({0.1, 0.1, 0.1}), 0, 50, false, "",
       "extent: surfaces width, height (or length), thickness; objects x, y, z"},
      {"target", "surface_normal", V::Vector, 3, "-", mkVec({0, 0, 1}), -1, 1, false, "unit",
       "outward unit normal of the working surface (world)"},
      // ---- chores
      {"chore", "tool", V::String, 0, "-", mkStr(""), 0, 0, false, "tool", "the tool this chore uses"},
      {"chore", "target_class", V::String, 0, "-", mkStr(""), 0, 0, false, "target_class",
       "class of the home's objects it works on (one with a tool-path pattern: window, floor, mug)"},
      {"chore", "steps", V::List, 0, "-", mkLst(knownSteps()), 0, 0, false, "step", "action template: ordered symbolic steps"},
      {"chore", "actuators", V::List, 0, "-", mkLst({"right_arm", "torso", "base"}), 0, 0, false, "actuator",
       "actuators used (Table 7.1)"},
      {"chore", "hierarchy", V::List, 0, "-", mkLst({"cartesian_impedance", "joint_impedance"}), 0, 0, false, "task",
       "controller tasks, top priority first (Table 7.1)"},
      {"chore", "cartesian.stiffness.translational", V::Vector, 3, "N/m", mkVec({500, 500, 500}), 0, 1e5, false, "",
       "tool-frame x y z"},
      {"chore", "cartesian.stiffness.rotational", V::Vector, 3, "Nm/rad", mkVec({50, 50, 50}), 0, 1e4, false, "",
       "tool-frame x y z"},
      {"chore", "cartesian.damping_ratio", V::Number, 0, "-", mkNum(0.7), 0, 2, false, "", "Double Diagonalization"},
      {"chore", "cartesian.force_limit.lower", V::Vector, 3, "N", mkVec({-inf, -inf, -inf}), -inf, 0, true, "",
       "lower spring force limit per tool axis (-inf: none)"},
      {"chore", "cartesian.force_limit.upper", V::Vector, 3, "N", mkVec({inf, inf, inf}), 0, inf, true, "",
       "upper spring force limit per tool axis (inf: none)"},
      {"chore", "cartesian.force_feedback", V::Number, 0, "-", mkNum(2.0), 0, 20, false, "",
       "wrist-sensor feedback on the force above a force limit: proportional gain (0: the saturated spring alone)"},
      {"chore", "cartesian.force_feedback_i", V::Number, 0, "1/s", mkNum(60), 0, 1000, false, "",
       "its integral gain"},
      {"chore", "cartesian.torque_limit.lower", V::Vector, 3, "Nm", mkVec({-inf, -inf, -inf}), -inf, 0, true, "", ""},
      {"chore", "cartesian.torque_limit.upper", V::Vector, 3, "Nm", mkVec({inf, inf, inf}), 0, inf, true, "", ""},
      {"chore", "joint_impedance.stiffness", V::Number, 0, "Nm/rad", mkNum(30), 0, 1e4, false, "", "spring on q - q_des"},
      {"chore", "joint_impedance.damping_ratio", V::Number, 0, "-", mkNum(0.7), 0, 2, false, "", ""},
      {"chore", "work_posture", V::Vector, 10, "rad", mkVec({0, 0.15, 0.30, -0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236}),
       -3.2, 3.2, false, "",
       "torso_1..3 and right_arm_1..7 while working: the joint impedance's target there, and the posture the "
       "planner's IK keeps to in the task's null space, so that its collision checks see the arm where the "
       "controller holds it (default: the home posture)"},
      {"chore", "path.body_clearance", V::Number, 0, "m", mkNum(0.05), 0, 0.3, false, "",
       "floor strokes: the robot's volumes (arms, torso, head) kept this far from the map at the planned postures; the "
       "controller's torso and arms hold postures a few cm from the planner's IK, and a shoulder that passed a wall end "
       "in the plan met it in the mission"},
      {"chore", "path.hand_clearance", V::Number, 0, "m", mkNum(0), 0, 0.2, false, "",
       "extra clearance of the tool hand and wrist from the map at the path's contact poses (floor): a broom pressed "
       "on the floor turns about its head, the hand sits lower than the plan's IK has it"},
      {"chore", "joint_damping", V::Number, 0, "Nm s/rad", mkNum(2), 0, 1e3, false, "", "upper-body joint damping"},
      {"chore", "end_stops.stiffness", V::Number, 0, "Nm/rad", mkNum(200), 0, 1e5, false, "", "(3.58)-(3.59)"},
      {"chore", "end_stops.margin", V::Number, 0, "rad", mkNum(0.1), 0, 1, false, "", "activation distance to the limit"},
      {"chore", "singularity_avoidance.threshold", V::Number, 0, "-", mkNum(0.03), 0, 1, false, "",
       "manipulability m_kin,0 below which the potential (3.56) acts"},
      {"chore", "singularity_avoidance.gain", V::Number, 0, "Nm", mkNum(1), 0, 1e3, false, "", ""},
      {"chore", "self_collision.force_max", V::Number, 0, "N", mkNum(25), 0, 1e3, false, "", "F_max (Table 3.1)"},
      {"chore", "self_collision.d0", V::Number, 0, "m", mkNum(0.15), 0.001, 1, false, "", "activation distance (Table 3.1)"},
      {"chore", "self_collision.damping_ratio", V::Number, 0, "-", mkNum(0.7), 0, 2, false, "", "(3.11)-(3.23)"},
      {"chore", "environment_collision.force_max", V::Number, 0, "N", mkNum(50), 0, 1e3, false, "", ""},
      {"chore", "environment_collision.d0", V::Number, 0, "m", mkNum(0.2), 0.001, 2, false, "", ""},
      {"chore", "reference_offset", V::Number, 0, "m", mkNum(0.05), 0, 0.5, false, "",
       "reference behind the surface, so that the force limit bounds the contact force (Sec. 7.3)"},
      {"chore", "path.lane_spacing", V::Number, 0, "m", mkNum(0.1), 0.001, 2, false, "", "distance between lanes"},
      {"chore", "path.overlap", V::Number, 0, "-", mkNum(0.2), 0, 0.9, false, "", "fraction of the footprint overlapped"},
      {"chore", "path.speed", V::Number, 0, "m/s", mkNum(0.1), 0.001, 2, false, "", "tool speed along the path"},
      {"chore", "path.acceleration", V::Number, 0, "m/s^2", mkNum(0.2), 0.01, 10, false, "",
       "along the path: the tool slows into corners (at rest at 90 degrees)"},
      {"chore", "monitor.position_tolerance", V::Number, 0, "m", mkNum(0.02), 0, 1, false, "", "converged below this"},
      {"chore", "monitor.stall_time", V::Number, 0, "s", mkNum(2), 0.01, 600, false, "",
       "T: local minimum when the error stays above tolerance while S_i and E_kin stop falling"},
      {"chore", "monitor.hold_error", V::Number, 0, "m", mkNum(0.04), 0, 1, false, "",
       "a streamed path waits at its waypoint while the tool lags it by more than this (0: never), so that a blocked tool comes to rest and the local-minimum watch sees it"},
      {"chore", "monitor.conflict_ratio", V::Number, 0, "-", mkNum(0.2), 0, 1, false, "",
       "a level is starved when r_i = |tau_i^p| / |tau_i| stays below this for T"},
      {"chore", "cartesian.force_headroom", V::Number, 0, "-", mkNum(0.1), 0, 0.5, false, "",
       "the controller holds the contact force this fraction below cartesian.force_limit, the bound a chore may not pass (by more than 5 %): room for the contact's dynamics, the force sensor's noise and the transport's delays"},
      {"chore", "monitor.force_saturation_time", V::Number, 0, "s", mkNum(3), 0.01, 600, false, "",
       "force limit saturated longer than this is a detection"},
      {"chore", "monitor.max_retries", V::Number, 0, "-", mkNum(2), 0, 20, false, "integer", "replans before giving up"},
      {"chore", "monitor.contact_loss_time", V::Number, 0, "s", mkNum(0.5), 0.01, 600, false, "",
       "no contact force while the path is in contact for this long is a contact loss"},
      {"chore", "monitor.contact_force_min", V::Number, 0, "N", mkNum(1), 0, 100, false, "",
       "contact counts (and covers the surface) above this normal force"},
      {"chore", "monitor.coverage_min", V::Number, 0, "-", mkNum(0.95), 0, 1, false, "",
       "after the path: below this fraction of the planned footprint the missed areas are wiped again"},
      {"chore", "monitor.stiffness_scale_max", V::Number, 0, "-", mkNum(4), 1, 100, false, "",
       "contact lost: the executive doubles the stiffness along the force-limited axis, up to this factor"},
      {"chore", "monitor.watchdog", V::Number, 0, "s", mkNum(0.1), 0.002, 10, false, "",
       "controller silent when no status arrives for this long (sim time)"},
      {"chore", "monitor.self_collision_min", V::Number, 0, "m", mkNum(0), 0, 0.5, false, "",
       "self-collision: the controller's closest pair of robot volumes nearer than this (0: they overlap) holds the robot and ends the mission"},
      {"chore", "monitor.drive_force_max", V::Number, 0, "N", mkNum(0), 0, 1000, false, "",
       "protective stop (0: off): a drive whose body is pressed harder than this by an object the map does not hold stops, backs off and plans around it"},
      {"chore", "monitor.remember_drive_contacts", V::Number, 0, "-", mkNum(1), 0, 1, false, "integer",
       "1: an object the map does not hold that pressed the body on a drive (over 10 N) goes into the base planner's map, so later drives go round it; 0: only a stall or a protective stop learns it"},
      {"chore", "gravity.identify", V::Number, 0, "-", mkNum(1), 0, 1, false, "integer",
       "1: the controller identifies its gravity model's link masses and centres of mass where the robot rests (the torque that holds each new posture against the model's gravity) and corrects its gravity compensation by them: with masses 10 % off, a few Nm of model error drive the hierarchy's soft null space (a sweep's torso and wrist into the base); 0: the nominal model"},
      {"chore", "locate.margin", V::Number, 0, "m", mkNum(0), 0, 0.2, false, "",
       "a cup (a target the tool works inside) is found by touch before the tool goes in: its outside probed from either side and from the near side, each probe starting this far beyond where the home puts it, so that it finds a cup up to this far off (0: the home's pose is trusted)"},
      {"chore", "monitor.drive_posture_stop", V::Number, 0, "s", mkNum(0.1), 0, 10, false, "",
       "protective stop (0: off): a drive in which a joint is held at its end stop this long while an object the map does not hold presses the body (within 1 s) stops, backs off and plans around it"},
  };
  return s;
}

namespace {
// Other units a value may carry, per the key's unit, with the factor to the key's ("18 cm/s" for
// a speed in m/s). Tried before the key's own, longest first: "cm/s" also ends in "m/s".
struct AltUnit {
  const char *unit, *alt;
  double mul, div;  // value in the key's unit = value * mul / div (18 cm/s: 18 / 100, exactly 0.18)
};
constexpr AltUnit kAltUnits[] = {
    {"m/s", "cm/s", 1, 100},    {"m/s", "mm/s", 1, 1000}, {"m/s^2", "cm/s^2", 1, 100}, {"m", "cm", 1, 100},    {"m", "mm", 1, 1000},
    {"rad", "deg", M_PI, 180}, {"s", "ms", 1, 1000},     {"N/m", "N/cm", 100, 1},    {"N/m", "N/mm", 1000, 1}, {"kg", "g", 1, 1000},
};
bool endsWith(const std::string& s, const std::string& t) { return s.size() > t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0; }
}  // namespace

Value parseValue(const ParamSpec& spec, const std::string& text0) {
  std::string text = trim(text0);
  const std::string where = spec.key + ": ";
  // strip the unit if given (another unit of the same kind is converted)
  double mul = 1, div = 1;
  bool alt = false;
  for (const AltUnit& a : kAltUnits)
    if (spec.unit == a.unit && endsWith(text, a.alt)) {
      const std::string rest = trim(text.substr(0, text.size() - std::strlen(a.alt)));
      // the number before it, not a longer unit's tail ("mm" of "18mm" is not "m")
      if (!rest.empty() && (std::isdigit(static_cast<unsigned char>(rest.back())) || rest.back() == 'f' || rest.back() == ']')) {
        text = rest, mul = a.mul, div = a.div, alt = true;
        break;
      }
    }
  if (!alt && spec.unit != "-" && endsWith(text, spec.unit)) text = trim(text.substr(0, text.size() - spec.unit.size()));
  if (!text.empty() && text.front() == '[' && text.back() == ']') text = text.substr(1, text.size() - 2);
  std::vector<std::string> items;
  {
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) items.push_back(trim(item));
    if (text.empty()) items.clear();
  }
  auto number = [&](const std::string& s) -> double {
    if (s == "inf" || s == "+inf" || s == "∞") return INFINITY;
    if (s == "-inf" || s == "-∞") return -INFINITY;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') {
      // a value with another unit than the key's
      throw KbError(KbError::Input, where + "'" + s + "' is not a number" +
                                        (spec.unit != "-" ? " in " + spec.unit : ""));
    }
    return v;
  };
  switch (spec.type) {
    case Value::Number:
      if (items.size() != 1) throw KbError(KbError::Input, where + "expects one value, got '" + text0 + "'");
      return mkNum(number(items[0]) * mul / div);
    case Value::Vector: {
      std::vector<double> v;
      for (const auto& i : items) v.push_back(number(i) * mul / div);
      // one value for a per-axis key is refused, not copied to every axis (300 for the
      // stiffness (100, 500, 1000) lost its per-axis design without a word)
      if (v.size() == 1 && spec.dim > 1) {
        std::string all;
        for (int k = 0; k < spec.dim; ++k) all += (k ? ", " : "") + items[0];
        throw KbError(KbError::Input, where + "expects " + std::to_string(spec.dim) + " values, one per axis; for the same on every axis give '" +
                                          all + "'");
      }
      if (static_cast<int>(v.size()) != spec.dim)
        throw KbError(KbError::Input, where + "expects " + std::to_string(spec.dim) + " values, got " + std::to_string(v.size()));
      return mkVec(v);
    }
    case Value::String:
      return mkStr(text);
    case Value::List:
      return mkLst(items);
  }
  return Value{};
}

}  // namespace chore::kb
