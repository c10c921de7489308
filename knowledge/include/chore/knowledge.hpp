// The object knowledge base (thesis Sec. 7.1, Table 7.1): tools, targets and chores with their
// controller parameterizations, in an SQLite file that several processes read and edit safely.
//
// Everything is an entity (a tool, a target or a chore) with typed parameters addressed by
// dotted keys, "wipe_window.cartesian.stiffness.translational". Every edit is one transaction,
// validated as a whole before it commits and recorded in an audit table that `undo` reverts.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "chore/controller.hpp"

namespace chore::kb {

// A tool's tcp_rpy (roll, pitch, yaw about the TCP's x, y, z [rad]) as the rotation from the
// TCP frame to the controlled frame: Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Quaterniond tcpRotation(const std::vector<double>& rpy);
// The joints of a chore's work_posture, in its order: torso_1..3, right_arm_1..7.
const std::vector<std::string>& workPostureJoints();

class KbError : public std::runtime_error {
 public:
  enum Kind { Input, Locked, ReadOnly, Io };
  KbError(Kind k, const std::string& what) : std::runtime_error(what), kind(k) {}
  Kind kind;
};

// A parameter value: a number, a vector of numbers (+-inf where the schema allows), a string or
// a list of strings.
struct Value {
  enum Type { Number, Vector, String, List } type = Number;
  double num = 0;
  std::vector<double> vec;
  std::string str;
  std::vector<std::string> list;
  nlohmann::json toJson() const;  // infinities as "inf" / "-inf"
  static Value fromJson(const nlohmann::json& j);
  std::string text() const;       // for people: 100, [100, 500, inf], window_wiper, [a, b]
  bool operator==(const Value& o) const { return toJson() == o.toJson(); }
};

// One parameter of the schema: what a key means, its unit, default and rule.
struct ParamSpec {
  std::string kind;  // "tool", "target" or "chore"
  std::string key;   // dotted path below the entity
  Value::Type type;
  int dim = 0;       // vector length
  std::string unit;  // "-" for none
  Value def;
  double min = -INFINITY, max = INFINITY;
  bool allow_inf = false;
  std::string ref;   // "tool": a tool name; "target_class": a class of some target;
                     // "task": controller task names; "step": plan steps; "actuator"
  std::string doc;
};
const std::vector<ParamSpec>& schema();
const std::vector<std::string>& knownTasks();      // controller task types (Ch. 3, 4, 6)
const std::vector<std::string>& knownSteps();      // symbolic plan steps
const std::vector<std::string>& knownActuators();  // right_arm, left_arm, torso, base, neck

struct Entity {
  std::string name, kind, cls, description;
  std::map<std::string, Value> params;
  const Value& at(const std::string& key) const;
};

struct AuditRow {
  long id = 0, txn = 0;
  std::string time, user, key, old_value, new_value, unit;
  bool undone = false;
};

// A chore resolved for the executive: plan template, actuators, hierarchy and everything the
// controller needs, validated.
struct ResolvedChore {
  std::string chore, tool, target_class;
  std::vector<std::string> targets;  // entities of target_class
  std::vector<std::string> steps, actuators, hierarchy;
  std::map<std::string, Value> params;
  // The controller configuration the core controller runs today: the Cartesian impedance of the
  // chore at the tool's working point (one arm: right; both arms: right and left), gains and
  // limits, base admittance on when the base is an actuator. References are the executive's.
  ControllerConfig controllerConfig() const;
};

class KnowledgeBase {
 public:
  // $CHORE_HOME/kb.sqlite, else ~/.local/share/chore/kb.sqlite
  static std::string defaultPath();
  static int latestSchemaVersion();
  // Opens (creating, migrating and on creation seeding) the database. path may be an SQLite
  // URI ("file:kb.sqlite?mode=ro"). Busy waits up to $CHORE_KB_BUSY_MS (default 5000) ms.
  explicit KnowledgeBase(const std::string& path);
  // For migration tests: create a database at an older schema version, without seeding.
  static void createAtVersion(const std::string& path, int version);
  ~KnowledgeBase();

  int schemaVersion() const;
  const std::string& path() const;
  std::vector<Entity> list(const std::string& cls = "") const;
  Entity get(const std::string& name) const;
  std::pair<Value, std::string> getKey(const std::string& dotted) const;  // value, unit
  // key/value-text pairs, applied and validated as one transaction; returns the changed keys
  std::vector<std::string> set(const std::vector<std::pair<std::string, std::string>>& edits);
  void add(const std::string& name, const std::string& kind, const std::string& cls,
           const std::map<std::string, std::string>& params = {});
  void remove(const std::string& name);
  void rename(const std::string& from, const std::string& to);
  nlohmann::json exportJson() const;
  // Replaces the listed entities (and only those); returns a description of the changes.
  std::vector<std::string> importJson(const nlohmann::json& doc, bool dry_run);
  std::vector<std::string> validate() const;  // every problem found, empty when valid
  std::vector<AuditRow> history(const std::string& name = "") const;
  std::string undo();  // reverts the latest edit that is not undone; returns what it did
  ResolvedChore resolve(const std::string& chore) const;
  // The chore that uses `tool` (empty: any) on `target` (a target's name or a target class);
  // KbError(Input) naming the candidates when none or several match.
  ResolvedChore resolveFor(const std::string& tool, const std::string& target) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Parse "100", "100 N/m", "inf", "100,500,1000", "[100, 500, inf] N/m", "a,b" against a spec.
Value parseValue(const ParamSpec& spec, const std::string& text);

}  // namespace chore::kb
