#include <algorithm>
#include "chore/knowledge.hpp"
#include "chore/text.hpp"

#include <sqlite3.h>
#include <pwd.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <regex>
#include <set>

namespace chore::kb {

using nlohmann::json;
using State = std::map<std::string, Entity>;

const Value& Entity::at(const std::string& key) const {
  const auto it = params.find(key);
  if (it == params.end()) throw KbError(KbError::Input, "'" + name + "' has no key '" + key + "'");
  return it->second;
}

namespace {

// ---- schema migrations: index k brings version k to k + 1 ----------------------------------
const std::vector<std::string>& migrations() {
  static const std::vector<std::string> m = {
      // 0 -> 1: entities and their typed parameters
      "CREATE TABLE entities(name TEXT PRIMARY KEY, kind TEXT NOT NULL, class TEXT NOT NULL);"
      "CREATE TABLE params(entity TEXT NOT NULL REFERENCES entities(name) ON DELETE CASCADE ON UPDATE CASCADE,"
      " key TEXT NOT NULL, value TEXT NOT NULL, unit TEXT NOT NULL, PRIMARY KEY(entity, key));",
      // 1 -> 2: the audit trail
      "CREATE TABLE audit(id INTEGER PRIMARY KEY AUTOINCREMENT, txn INTEGER NOT NULL, time TEXT NOT NULL,"
      " user TEXT NOT NULL, key TEXT NOT NULL, old_value TEXT, new_value TEXT, unit TEXT,"
      " undone INTEGER NOT NULL DEFAULT 0);",
      // 2 -> 3: descriptions, undo bookkeeping, an index for history NAME
      "ALTER TABLE entities ADD COLUMN description TEXT NOT NULL DEFAULT '';"
      "ALTER TABLE audit ADD COLUMN undo_of INTEGER;"
      "CREATE INDEX audit_key ON audit(key);",
  };
  return m;
}

const ParamSpec* findSpec(const std::string& kind, const std::string& key) {
  for (const auto& s : schema())
    if (s.kind == kind && s.key == key) return &s;
  return nullptr;
}

// For an unknown key of a kind: the nearest known ones by edit distance (a typo), else where
// to find them all (the 48 keys of a chore on one line were no help).
std::string keysOf(const std::string& kind, const std::string& key = "") {
  auto distance = [](const std::string& a, const std::string& b) {
    std::vector<size_t> d(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) d[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      size_t diag = d[0];
      d[0] = i;
      for (size_t j = 1; j <= b.size(); ++j) {
        const size_t up = d[j];
        d[j] = std::min({d[j] + 1, d[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
        diag = up;
      }
    }
    return d[b.size()];
  };
  size_t n = 0, best = SIZE_MAX;
  for (const auto& s : schema())
    if (s.kind == kind) ++n, best = std::min(best, distance(key, s.key));
  std::string near;
  if (!key.empty() && best <= std::max<size_t>(2, key.size() / 4))
    for (const auto& s : schema())
      if (s.kind == kind && distance(key, s.key) == best) near += (near.empty() ? "" : ", ") + s.key;
  const std::string all = "chore kb keys lists the " + std::to_string(n) + " keys of a " + kind;
  return near.empty() ? all : "did you mean " + near + "? " + all;
}

bool validName(const std::string& n) { return std::regex_match(n, std::regex("[a-z][a-z0-9_]{0,63}")); }

std::string nowIso() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const int ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

std::string userName() {
  for (const char* v : {"CHORE_USER", "USER", "LOGNAME"})
    if (const char* u = std::getenv(v); u && *u) return u;
  if (const passwd* pw = getpwuid(getuid())) return pw->pw_name;
  return "unknown";
}

// ---- validation of a whole state ------------------------------------------------------------
std::vector<std::string> validateState(const State& st) {
  std::vector<std::string> errs;
  std::set<std::string> target_classes;
  for (const auto& [n, e] : st)
    if (e.kind == "target") target_classes.insert(e.cls);
  for (const auto& [name, e] : st) {
    const std::string who = printable(e.kind) + " '" + printable(name) + "': ";
    if (!validName(name)) errs.push_back(who + "name must match [a-z][a-z0-9_]* (at most 64 characters)");
    // text goes into the audit table and JSON output as it is: UTF-8 only
    if (!validUtf8(e.description)) errs.push_back(who + "description is not valid UTF-8");
    for (const auto& [k, v] : e.params) {
      bool ok = validUtf8(k) && (v.type != Value::String || validUtf8(v.str));
      for (const auto& x : v.list) ok = ok && validUtf8(x);
      if (!ok) errs.push_back(who + "'" + printable(k) + "' is not valid UTF-8");
    }
    if (e.kind != "tool" && e.kind != "target" && e.kind != "chore") {
      errs.push_back(who + "kind must be tool, target or chore");
      continue;
    }
    if (e.cls.empty() || !validName(e.cls)) errs.push_back(who + "class must match [a-z][a-z0-9_]*");
    for (const auto& [k, v] : e.params)
      if (!findSpec(e.kind, k)) errs.push_back(who + "unknown key '" + printable(k) + "' (" + keysOf(e.kind, k) + ")");
    for (const auto& sp : schema()) {
      if (sp.kind != e.kind) continue;
      const std::string key = name + "." + sp.key;
      const auto it = e.params.find(sp.key);
      if (it == e.params.end()) {
        errs.push_back(key + ": missing");
        continue;
      }
      const Value& v = it->second;
      if (v.type != sp.type) {
        errs.push_back(key + ": wrong type");
        continue;
      }
      auto checkNum = [&](double x) {
        if (std::isnan(x)) return errs.push_back(key + ": NaN is not a value"), false;
        if (std::isinf(x) && !sp.allow_inf) return errs.push_back(key + ": must be finite"), false;
        if (x < sp.min || x > sp.max) {
          std::ostringstream o;
          o << key << ": " << v.text() << " outside [" << sp.min << ", " << sp.max << "] " << sp.unit;
          return errs.push_back(o.str()), false;
        }
        return true;
      };
      if (v.type == Value::Number) {
        if (checkNum(v.num) && sp.ref == "integer" && v.num != std::floor(v.num)) errs.push_back(key + ": must be an integer");
      } else if (v.type == Value::Vector) {
        if (static_cast<int>(v.vec.size()) != sp.dim)
          errs.push_back(key + ": expects " + std::to_string(sp.dim) + " values");
        else
          for (double x : v.vec)
            if (!checkNum(x)) break;
        if (sp.ref == "unit" && v.vec.size() == 3) {
          const double nrm = std::sqrt(v.vec[0] * v.vec[0] + v.vec[1] * v.vec[1] + v.vec[2] * v.vec[2]);
          if (std::abs(nrm - 1) > 1e-6) errs.push_back(key + ": must be a unit vector");
        }
      } else if (v.type == Value::List) {
        const std::vector<std::string>* known = sp.ref == "task" ? &knownTasks()
                                                : sp.ref == "step" ? &knownSteps()
                                                : sp.ref == "actuator" ? &knownActuators()
                                                                       : nullptr;
        std::set<std::string> seen;
        if (v.list.empty()) errs.push_back(key + ": must not be empty");
        for (const auto& x : v.list) {
          if (known && std::find(known->begin(), known->end(), x) == known->end()) {
            std::string all;
            for (const auto& k : *known) all += (all.empty() ? "" : ", ") + k;
            errs.push_back(key + ": unknown " + sp.ref + " '" + x + "' (known: " + all + ")");
          }
          if (!seen.insert(x).second)
            errs.push_back(key + ": '" + x + "' appears twice" + (sp.ref == "task" ? " (duplicate priority)" : ""));
        }
      } else if (v.type == Value::String) {
        if (sp.ref == "tool") {
          const auto t = st.find(v.str);
          if (t == st.end() || t->second.kind != "tool") errs.push_back(key + ": tool '" + v.str + "' does not exist");
        } else if (sp.ref == "target_class") {
          // the classes a chore can work on (a tool-path pattern each), and those of targets an
          // older database still lists
          static const std::set<std::string> patterned = {"window", "floor", "mug"};
          if (!patterned.count(v.str) && !target_classes.count(v.str))
            errs.push_back(key + ": no tool-path pattern for class '" + v.str + "' (window, floor, mug)");
        } else if (sp.ref == "target_or_empty") {
          if (!v.str.empty() && (!st.count(v.str) || st.at(v.str).kind != "target"))
            errs.push_back(key + ": target '" + v.str + "' does not exist");
        } else if (sp.ref == "hand") {
          if (v.str != "right" && v.str != "left" && v.str != "both") errs.push_back(key + ": must be right, left or both");
        }
      }
    }
    if (e.kind == "chore") {
      for (const char* lim : {"cartesian.force_limit", "cartesian.torque_limit"}) {
        const auto lo = e.params.find(std::string(lim) + ".lower"), hi = e.params.find(std::string(lim) + ".upper");
        if (lo == e.params.end() || hi == e.params.end() || lo->second.vec.size() != 3 || hi->second.vec.size() != 3) continue;
        for (int i = 0; i < 3; ++i)
          if (lo->second.vec[i] > hi->second.vec[i])
            errs.push_back(name + "." + lim + ": lower > upper on axis " + "xyz"[i]);
      }
    }
  }
  return errs;
}

// ---- a thin sqlite3 wrapper -----------------------------------------------------------------
KbError sqlError(sqlite3* db, int rc, const std::string& what);

struct Stmt {
  sqlite3_stmt* s = nullptr;
  sqlite3* db;
  Stmt(sqlite3* d, const std::string& sql) : db(d) {
    const int rc = sqlite3_prepare_v2(d, sql.c_str(), -1, &s, nullptr);
    if (rc != SQLITE_OK) throw sqlError(d, rc, "read");
  }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s, i, v.c_str(), -1, SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bindNull(int i) {
    sqlite3_bind_null(s, i);
    return *this;
  }
  Stmt& bind(int i, long v) {
    sqlite3_bind_int64(s, i, v);
    return *this;
  }
  bool step();
  std::string text(int i) const {
    const unsigned char* t = sqlite3_column_text(s, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  bool isNull(int i) const { return sqlite3_column_type(s, i) == SQLITE_NULL; }
  long integer(int i) const { return sqlite3_column_int64(s, i); }
};

KbError sqlError(sqlite3* db, int rc, const std::string& what) {
  const std::string msg = sqlite3_errmsg(db);
  if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED)
    return KbError(KbError::Locked, "knowledge base is locked by another process (" + what + ")");
  if (rc == SQLITE_READONLY || (rc & 0xff) == SQLITE_READONLY)
    return KbError(KbError::ReadOnly, "knowledge base is read-only (" + what + ")");
  if (rc == SQLITE_NOTADB || rc == SQLITE_CORRUPT)
    return KbError(KbError::Io, "knowledge base is not a valid SQLite database (" + what + "): " + msg);
  return KbError(KbError::Io, "knowledge base: " + what + ": " + msg);
}

bool Stmt::step() {
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  throw sqlError(db, rc, "statement");
}

void exec(sqlite3* db, const std::string& sql, const std::string& what) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  if (err) sqlite3_free(err);
  if (rc != SQLITE_OK) throw sqlError(db, rc, what);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
struct KnowledgeBase::Impl {
  sqlite3* db = nullptr;
  std::string path;
  int version = 0;

  ~Impl() {
    if (db) sqlite3_close(db);
  }

  int readVersion() {
    Stmt q(db, "SELECT count(*) FROM sqlite_master WHERE type='table' AND name='schema_version'");
    q.step();
    if (q.integer(0) == 0) return 0;
    Stmt v(db, "SELECT version FROM schema_version");
    return v.step() ? static_cast<int>(v.integer(0)) : 0;
  }

  void migrateTo(int target) {
    int v = readVersion();
    if (v == 0) exec(db, "CREATE TABLE schema_version(version INTEGER NOT NULL); INSERT INTO schema_version VALUES(0);", "create");
    for (; v < target; ++v) {
      exec(db, migrations()[v], "migration to version " + std::to_string(v + 1));
      exec(db, "UPDATE schema_version SET version=" + std::to_string(v + 1), "migration");
    }
  }

  State load() {
    State st;
    {
      Stmt q(db, "SELECT name, kind, class, description FROM entities");
      while (q.step()) st[q.text(0)] = Entity{q.text(0), q.text(1), q.text(2), q.text(3), {}};
    }
    Stmt q(db, "SELECT entity, key, value FROM params");
    while (q.step()) {
      auto it = st.find(q.text(0));
      if (it == st.end()) continue;
      try {
        it->second.params[q.text(1)] = Value::fromJson(json::parse(q.text(2)));
      } catch (const std::exception&) {
        throw KbError(KbError::Io, "knowledge base: stored value of " + q.text(0) + "." + q.text(1) + " is unreadable");
      }
    }
    return st;
  }

  State snapshot() {
    exec(db, "BEGIN", "read");
    try {
      State st = load();
      exec(db, "COMMIT", "read");
      return st;
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }

  static std::string entityMeta(const Entity& e) {
    return json{{"kind", e.kind}, {"class", e.cls}, {"description", e.description}}.dump();
  }

  // Writes the difference between a and b, audited as one transaction. Returns the changed keys.
  std::vector<std::string> writeDiff(const State& a, const State& b, long undo_of) {
    long txn = 1;
    {
      Stmt q(db, "SELECT coalesce(max(txn), 0) + 1 FROM audit");
      q.step();
      txn = q.integer(0);
    }
    const std::string time = nowIso(), user = userName();
    std::vector<std::string> changed;
    auto audit = [&](const std::string& key, const std::string* oldv, const std::string* newv, const std::string& unit) {
      Stmt q(db, "INSERT INTO audit(txn, time, user, key, old_value, new_value, unit, undo_of) VALUES(?,?,?,?,?,?,?,?)");
      q.bind(1, txn).bind(2, time).bind(3, user).bind(4, key).bind(7, unit);
      oldv ? q.bind(5, *oldv) : q.bindNull(5);
      newv ? q.bind(6, *newv) : q.bindNull(6);
      undo_of > 0 ? q.bind(8, undo_of) : q.bindNull(8);
      q.step();
      changed.push_back(key);
    };
    auto unitOf = [](const Entity& e, const std::string& k) {
      const ParamSpec* s = findSpec(e.kind, k);
      return s ? s->unit : std::string("-");
    };
    // removed entities (params first, then the entity)
    for (const auto& [n, e] : a) {
      if (b.count(n)) continue;
      for (const auto& [k, v] : e.params) {
        const std::string ov = v.toJson().dump();
        audit(n + "." + k, &ov, nullptr, unitOf(e, k));
      }
      const std::string om = entityMeta(e);
      audit(n + ".@entity", &om, nullptr, "-");
      Stmt(db, "DELETE FROM entities WHERE name=?").bind(1, n).step();
    }
    for (const auto& [n, e] : b) {
      const auto ai = a.find(n);
      const std::string nm = entityMeta(e);
      if (ai == a.end()) {
        Stmt(db, "INSERT INTO entities(name, kind, class, description) VALUES(?,?,?,?)").bind(1, n).bind(2, e.kind).bind(3, e.cls).bind(4, e.description).step();
        audit(n + ".@entity", nullptr, &nm, "-");
      } else if (entityMeta(ai->second) != nm) {
        const std::string om = entityMeta(ai->second);
        Stmt(db, "UPDATE entities SET kind=?, class=?, description=? WHERE name=?").bind(1, e.kind).bind(2, e.cls).bind(3, e.description).bind(4, n).step();
        audit(n + ".@entity", &om, &nm, "-");
      }
      for (const auto& [k, v] : e.params) {
        const std::string nv = v.toJson().dump();
        const std::string unit = unitOf(e, k);
        const Entity* old = ai == a.end() ? nullptr : &ai->second;
        const auto oi = old ? old->params.find(k) : e.params.end();
        if (old && oi != old->params.end()) {
          const std::string ov = oi->second.toJson().dump();
          if (ov == nv) continue;
          Stmt(db, "UPDATE params SET value=?, unit=? WHERE entity=? AND key=?").bind(1, nv).bind(2, unit).bind(3, n).bind(4, k).step();
          audit(n + "." + k, &ov, &nv, unit);
        } else {
          Stmt(db, "INSERT INTO params(entity, key, value, unit) VALUES(?,?,?,?)").bind(1, n).bind(2, k).bind(3, nv).bind(4, unit).step();
          audit(n + "." + k, nullptr, &nv, unit);
        }
      }
      if (ai != a.end())
        for (const auto& [k, v] : ai->second.params) {
          if (e.params.count(k)) continue;
          const std::string ov = v.toJson().dump();
          Stmt(db, "DELETE FROM params WHERE entity=? AND key=?").bind(1, n).bind(2, k).step();
          audit(n + "." + k, &ov, nullptr, unitOf(ai->second, k));
        }
    }
    return changed;
  }

  // One validated, audited write transaction: edit() changes a copy of the current state.
  // undo_of (read after edit() ran): the transaction this one undoes, 0 for none.
  std::vector<std::string> mutate(const std::function<void(State&)>& edit, bool dry_run = false,
                                  const long* undo_of = nullptr) {
    const int rc = sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) throw sqlError(db, rc, "begin edit");
    try {
      const State before = load();
      State after = before;
      edit(after);
      const auto errs = validateState(after);
      if (!errs.empty()) throw KbError(KbError::Input, errs.front() + (errs.size() > 1 ? " (and " + std::to_string(errs.size() - 1) + " more)" : ""));
      std::vector<std::string> changed = writeDiff(before, after, undo_of ? *undo_of : 0);
      if (dry_run) {
        exec(db, "ROLLBACK", "dry run");
      } else {
        const int c = sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
        if (c != SQLITE_OK) throw sqlError(db, c, "commit");
      }
      return changed;
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
};

namespace {

Entity newEntity(const std::string& name, const std::string& kind, const std::string& cls) {
  Entity e{name, kind, cls, "", {}};
  for (const auto& s : schema())
    if (s.kind == kind) e.params[s.key] = s.def;
  return e;
}

void setText(Entity& e, const std::string& key, const std::string& text) {
  const ParamSpec* sp = findSpec(e.kind, key);
  if (!sp) throw KbError(KbError::Input, "unknown key '" + e.name + "." + key + "' (" + keysOf(e.kind, key) + ")");
  e.params[key] = parseValue(*sp, text);
}

void seed(State& st) {
  auto add = [&](const std::string& name, const std::string& kind, const std::string& cls, const std::string& desc,
                 const std::vector<std::pair<std::string, std::string>>& kv) {
    Entity e = newEntity(name, kind, cls);
    e.description = desc;
    for (const auto& [k, v] : kv) setText(e, k, v);
    st[name] = e;
  };
  // the objects (windows, floors, mugs, the tool storage) are the home's: data/homes/*.json
  // tools
  add("window_wiper", "tool", "wiper", "squeegee with a 30 cm blade",
      {{"mass", "0.4"}, {"com", "0.10,0,0"}, {"tcp_offset", "0.20,0,0"}, {"footprint", "0.30,0.02"}, {"grasp", "right"}});
  // the broom's handle runs along the hand's x axis; the controlled frame is pitched 45 deg up
  // from it: with the handle 45 deg down, Table 7.1's frame (x along the stroke, z up: the force
  // limit on z bounds the downward force)
  add("broom", "tool", "broom", "broom with a 40 cm head, 1.1 m from the hand",
      {{"mass", "1.2"}, {"com", "0.6,0,0"}, {"tcp_offset", "1.10,0,0"}, {"tcp_rpy", "0,-0.785398,0"}, {"footprint", "0.40,0.06"}, {"grasp", "both"},
       {"carry_direction", "0,0,-1"}, {"pickup_turn", "0.4"}});
  add("mug_brush", "tool", "brush", "bottle brush for mugs",
      {{"mass", "0.15"}, {"com", "0.08,0,0"}, {"tcp_offset", "0.18,0,0"}, {"footprint", "0.04,0.04"}, {"grasp", "right"}});
  // chores, Table 7.1 (tool coordinates x, y, z)
  add("clean_mug", "chore", "cleaning", "clean the mug (Table 7.1)",
      {{"tool", "mug_brush"}, {"target_class", "mug"},
       {"actuators", "right_arm,left_arm,torso"},
       {"hierarchy", "cartesian_impedance,joint_impedance,end_stops,singularity_avoidance"},
       {"cartesian.stiffness.translational", "400,400,800"}, {"cartesian.stiffness.rotational", "30,30,60"},
       {"cartesian.force_limit.lower", "-20,-20,-20"}, {"cartesian.force_limit.upper", "20,20,20"},
       {"reference_offset", "0.02"}, {"path.lane_spacing", "0.02"}, {"path.overlap", "0.5"}, {"path.speed", "0.05"},
       // the brush enters the cup with 1.5 cm to spare, less than a map cell: it finds the cup
       // by touch first, anywhere within 4 cm of where the home has it
       {"locate.margin", "0.04"},
       // a mug is done at 90 % of its planned wall: the brush's 1 cm cells along the rim and the
       // bottom edge are touched below the contact threshold in most homes (92-96 % reached)
       {"monitor.coverage_min", "0.90"}});
  add("wipe_window", "chore", "wiping", "wipe the window (Table 7.1)",
      {{"tool", "window_wiper"}, {"target_class", "window"},
       {"actuators", "right_arm,torso,base"},
       {"hierarchy", "cartesian_impedance,self_collision_avoidance,singularity_avoidance,joint_impedance,end_stops"},
       {"cartesian.stiffness.translational", "100,500,1000"}, {"cartesian.stiffness.rotational", "500,10,10"},
       {"cartesian.force_limit.lower", "-inf,-inf,-inf"}, {"cartesian.force_limit.upper", "10,inf,inf"},
       {"reference_offset", "0.15"}, {"path.lane_spacing", "0.24"}, {"path.overlap", "0.2"}, {"path.speed", "0.15"},
       {"path.acceleration", "0.15"}});
  add("sweep_floor", "chore", "sweeping", "sweep the floor (Table 7.1)",
      {{"tool", "broom"}, {"target_class", "floor"},
       {"actuators", "right_arm,left_arm,torso,base"},
       {"hierarchy", "cartesian_impedance,self_collision_avoidance,joint_impedance,end_stops,singularity_avoidance"},
       {"cartesian.stiffness.translational", "1000,500,300"}, {"cartesian.stiffness.rotational", "200,10,500"},
       {"cartesian.force_limit.lower", "-inf,-inf,-10"}, {"cartesian.force_limit.upper", "inf,inf,inf"},
       {"reference_offset", "0.05"}, {"path.lane_spacing", "0.32"}, {"path.overlap", "0.2"}, {"path.speed", "0.3"},
       // the posture the controller settles in on the strokes (the sweep's log, seed 1: torso
       // twisted 0.61 rad and bent 1.1 rad over the broom); with the home posture, the plan's IK
       // had the torso straight while the controller's was twisted, and the left arm checked
       // clear of the north wall pressed into it (196-407 N)
       {"work_posture", "0.61,0.27,1.10,-1.19,1.79,-1.20,1.09,0.16,-1.64,0.31"}, {"path.hand_clearance", "0.03"}});
}

json entityJson(const Entity& e) {
  json params = json::object();
  for (const auto& [k, v] : e.params) {
    const ParamSpec* s = findSpec(e.kind, k);
    params[k] = {{"value", v.toJson()}, {"unit", s ? s->unit : "-"}};
  }
  return {{"kind", e.kind}, {"class", e.cls}, {"description", e.description}, {"params", params}};
}

// An entity of the file, applied over base (the stored entity, or defaults for a new one).
Entity entityFromJson(const std::string& name, const json& j, const Entity* base) {
  if (!j.is_object()) throw KbError(KbError::Input, "import: entity '" + name + "' must be an object");
  for (const char* f : {"kind", "class", "params"})
    if (!j.contains(f)) throw KbError(KbError::Input, "import: entity '" + name + "' lacks '" + f + "'");
  if (!j["kind"].is_string() || !j["class"].is_string() || !j["params"].is_object())
    throw KbError(KbError::Input, "import: entity '" + name + "': kind and class must be strings, params an object");
  Entity e = base && base->kind == j["kind"].get<std::string>() ? *base
                                                                  : newEntity(name, j["kind"].get<std::string>(), j["class"].get<std::string>());
  e.cls = j["class"].get<std::string>();
  if (j.contains("description")) {
    if (!j["description"].is_string()) throw KbError(KbError::Input, "import: '" + name + "'.description must be a string");
    e.description = j["description"].get<std::string>();
  }
  for (const auto& [k, p] : j["params"].items()) {
    const ParamSpec* s = findSpec(e.kind, k);
    if (!s) throw KbError(KbError::Input, "import: unknown key '" + name + "." + k + "'");
    json v = p;
    if (p.is_object()) {
      if (!p.contains("value")) throw KbError(KbError::Input, "import: '" + name + "." + k + "' lacks a value");
      if (p.contains("unit") && p["unit"] != s->unit)
        throw KbError(KbError::Input, "import: '" + name + "." + k + "' is in " + p["unit"].dump() + ", the knowledge base keeps " + s->unit);
      v = p["value"];
    }
    try {
      e.params[k] = Value::fromJson(v);
    } catch (const KbError& err) {
      throw KbError(KbError::Input, "import: '" + name + "." + k + "': " + err.what());
    }
  }
  return e;
}

}  // namespace

std::string KnowledgeBase::defaultPath() {
  if (const char* h = std::getenv("CHORE_HOME"); h && *h) return std::string(h) + "/kb.sqlite";
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.local/share/chore/kb.sqlite";
}

int KnowledgeBase::latestSchemaVersion() { return static_cast<int>(migrations().size()); }

static sqlite3* openDb(const std::string& path) {
  const bool uri = path.rfind("file:", 0) == 0;
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_URI;
  if (!uri) {
    const std::filesystem::path p(path);
    if (p.has_parent_path()) {
      std::error_code ec;
      std::filesystem::create_directories(p.parent_path(), ec);
    }
    if (std::filesystem::exists(p) && access(path.c_str(), W_OK) != 0) flags = SQLITE_OPEN_READONLY;
  }
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    if (db) sqlite3_close(db);
    throw KbError(KbError::Io, "cannot open knowledge base '" + path + "': " + msg);
  }
  int busy = 5000;
  if (const char* b = std::getenv("CHORE_KB_BUSY_MS"); b && *b) busy = std::max(0, std::atoi(b));
  sqlite3_busy_timeout(db, busy);
  sqlite3_exec(db, "PRAGMA foreign_keys=ON", nullptr, nullptr, nullptr);
  return db;
}

KnowledgeBase::KnowledgeBase(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.path = path;
  I.db = openDb(path);
  const int latest = latestSchemaVersion();
  I.version = I.readVersion();
  if (I.version > latest)
    throw KbError(KbError::Io, "knowledge base '" + path + "' has schema version " + std::to_string(I.version) +
                                   ", newer than this chore (" + std::to_string(latest) + ")");
  if (I.version < latest) {
    // create or migrate in one write transaction; another process may have done it meanwhile
    const int rc = sqlite3_exec(I.db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) throw sqlError(I.db, rc, "open '" + path + "'");
    try {
      const int v = I.readVersion();
      const bool fresh = v == 0;
      I.migrateTo(latest);
      if (fresh) {
        State st;
        seed(st);
        const auto errs = validateState(st);
        if (!errs.empty()) throw KbError(KbError::Io, "seed data invalid: " + errs.front());
        I.writeDiff({}, st, 0);
      }
      exec(I.db, "COMMIT", "migration");
    } catch (...) {
      sqlite3_exec(I.db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    I.version = latest;
  }
  sqlite3_exec(I.db, "PRAGMA journal_mode=WAL", nullptr, nullptr, nullptr);  // fails harmlessly read-only
  // Keys this version of chore knows but the file lacks (an older database) get their
  // documented defaults (the seeded objects: their seeded values), in one audited transaction.
  auto missing = [](const State& st) {
    for (const auto& [n, e] : st)
      for (const auto& sp : schema())
        if (sp.kind == e.kind && !e.params.count(sp.key)) return true;
    return false;
  };
  if (missing(I.snapshot())) {
    const int rc = sqlite3_exec(I.db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) throw sqlError(I.db, rc, "fill defaults in '" + path + "'");
    try {
      const State before = I.load();
      State after = before;
      State seeded;  // the objects chore seeds get their seeded value, the others the default
      seed(seeded);
      for (auto& [n, e] : after)
        for (const auto& sp : schema()) {
          if (sp.kind != e.kind || e.params.count(sp.key)) continue;
          const auto si = seeded.find(n);
          const bool own = si != seeded.end() && si->second.kind == e.kind && si->second.cls == e.cls;
          e.params[sp.key] = own ? si->second.params.at(sp.key) : sp.def;
        }
      I.writeDiff(before, after, 0);
      exec(I.db, "COMMIT", "fill defaults");
    } catch (...) {
      sqlite3_exec(I.db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
}

void KnowledgeBase::createAtVersion(const std::string& path, int version) {
  sqlite3* db = openDb(path);
  Impl I;
  I.db = db;
  I.path = path;
  exec(db, "BEGIN IMMEDIATE", "create");
  I.migrateTo(version);
  exec(db, "COMMIT", "create");
}

KnowledgeBase::~KnowledgeBase() = default;
int KnowledgeBase::schemaVersion() const { return impl_->version; }
const std::string& KnowledgeBase::path() const { return impl_->path; }

std::vector<Entity> KnowledgeBase::list(const std::string& cls) const {
  std::vector<Entity> out;
  for (const auto& [n, e] : impl_->snapshot())
    if (cls.empty() || e.cls == cls || e.kind == cls) out.push_back(e);
  return out;
}

Entity KnowledgeBase::get(const std::string& name) const {
  const State st = impl_->snapshot();
  const auto it = st.find(name);
  if (it == st.end()) {
    std::string known;
    for (const auto& [n, e] : st) known += (known.empty() ? "" : ", ") + n;
    throw KbError(KbError::Input, "unknown object '" + name + "' (known: " + known + ")");
  }
  return it->second;
}

std::pair<Value, std::string> KnowledgeBase::getKey(const std::string& dotted) const {
  const auto dot = dotted.find('.');
  if (dot == std::string::npos) throw KbError(KbError::Input, "key '" + dotted + "' must be OBJECT.PARAM");
  const Entity e = get(dotted.substr(0, dot));
  const std::string k = dotted.substr(dot + 1);
  const ParamSpec* s = findSpec(e.kind, k);
  if (!s) throw KbError(KbError::Input, "unknown key '" + dotted + "' (" + keysOf(e.kind, k) + ")");
  return {e.at(k), s->unit};
}

std::vector<std::string> KnowledgeBase::set(const std::vector<std::pair<std::string, std::string>>& edits) {
  if (edits.empty()) throw KbError(KbError::Input, "set: nothing to set");
  return impl_->mutate([&](State& st) {
    for (const auto& [dotted, text] : edits) {
      const auto dot = dotted.find('.');
      if (dot == std::string::npos) throw KbError(KbError::Input, "key '" + dotted + "' must be OBJECT.PARAM");
      const std::string name = dotted.substr(0, dot);
      const auto it = st.find(name);
      if (it == st.end()) throw KbError(KbError::Input, "unknown object '" + name + "'");
      setText(it->second, dotted.substr(dot + 1), text);
    }
  });
}

void KnowledgeBase::add(const std::string& name, const std::string& kind, const std::string& cls,
                        const std::map<std::string, std::string>& params) {
  impl_->mutate([&](State& st) {
    if (st.count(name)) throw KbError(KbError::Input, "'" + name + "' exists already");
    if (kind != "tool" && kind != "target" && kind != "chore") throw KbError(KbError::Input, "kind must be tool, target or chore");
    Entity e = newEntity(name, kind, cls);
    for (const auto& [k, v] : params) setText(e, k, v);
    st[name] = e;
  });
}

void KnowledgeBase::remove(const std::string& name) {
  impl_->mutate([&](State& st) {
    if (!st.erase(name)) throw KbError(KbError::Input, "unknown object '" + name + "'");
  });
}

void KnowledgeBase::rename(const std::string& from, const std::string& to) {
  impl_->mutate([&](State& st) {
    const auto it = st.find(from);
    if (it == st.end()) throw KbError(KbError::Input, "unknown object '" + from + "'");
    if (st.count(to)) throw KbError(KbError::Input, "'" + to + "' exists already");
    Entity e = it->second;
    e.name = to;
    st.erase(it);
    st[to] = e;
    // references by name follow the rename
    for (auto& [n, x] : st)
      for (auto& [k, v] : x.params) {
        const ParamSpec* s = findSpec(x.kind, k);
        if (s && (s->ref == "tool" || s->ref == "target_or_empty") && v.type == Value::String && v.str == from) v.str = to;
      }
  });
}

json KnowledgeBase::exportJson() const {
  json ents = json::object();
  for (const auto& [n, e] : impl_->snapshot()) ents[n] = entityJson(e);
  return {{"format", "chore-kb"}, {"schema_version", impl_->version}, {"entities", ents}};
}

std::vector<std::string> KnowledgeBase::importJson(const json& doc, bool dry_run) {
  if (!doc.is_object() || !doc.contains("entities") || !doc["entities"].is_object())
    throw KbError(KbError::Input, "import: expected an object with 'entities' (as chore kb export writes)");
  if (doc.contains("format") && doc["format"] != "chore-kb") throw KbError(KbError::Input, "import: not a chore-kb file");
  // every key and string UTF-8 (the audit table and JSON output keep them as they are), walked
  // without recursion
  std::vector<const json*> todo = {&doc};
  while (!todo.empty()) {
    const json* j = todo.back();
    todo.pop_back();
    if (j->is_string() && !validUtf8(j->get_ref<const std::string&>()))
      throw KbError(KbError::Input, "import: the text '" + printable(j->get_ref<const std::string&>()) + "' is not valid UTF-8");
    if (j->is_object())
      for (const auto& [k, v] : j->items()) {
        if (!validUtf8(k)) throw KbError(KbError::Input, "import: the key '" + printable(k) + "' is not valid UTF-8");
        todo.push_back(&v);
      }
    if (j->is_array())
      for (const auto& v : *j) todo.push_back(&v);
  }
  return impl_->mutate(
      [&](State& st) {
        for (const auto& [n, j] : doc["entities"].items()) {
          const auto it = st.find(n);
          st[n] = entityFromJson(n, j, it == st.end() ? nullptr : &it->second);
        }
      },
      dry_run);
}

std::vector<std::string> KnowledgeBase::validate() const { return validateState(impl_->snapshot()); }

std::vector<AuditRow> KnowledgeBase::history(const std::string& name) const {
  std::vector<AuditRow> out;
  // an object's rows (NAME.*), or one key's (NAME.PARAM)
  Stmt q(impl_->db, name.empty() ? "SELECT id, txn, time, user, key, old_value, new_value, unit, undone FROM audit ORDER BY id"
                                 : "SELECT id, txn, time, user, key, old_value, new_value, unit, undone FROM audit "
                                   "WHERE key LIKE ? ESCAPE '\\' OR key = ? ORDER BY id");
  if (!name.empty()) {
    std::string pat;
    for (char c : name) {
      if (c == '%' || c == '_' || c == '\\') pat += '\\';
      pat += c;
    }
    q.bind(1, pat + ".%");
    q.bind(2, name);
  }
  while (q.step())
    out.push_back({q.integer(0), q.integer(1), q.text(2), q.text(3), q.text(4), q.isNull(5) ? "" : q.text(5),
                   q.isNull(6) ? "" : q.text(6), q.text(7), q.integer(8) != 0});
  return out;
}

std::string KnowledgeBase::undo() {
  Impl& I = *impl_;
  long txn = 0;
  std::string summary;
  std::vector<std::tuple<std::string, bool, std::string>> rows;  // key, had old, old value
  I.mutate([&](State& st) {
    {
      Stmt q(I.db, "SELECT max(txn) FROM audit WHERE undone=0 AND undo_of IS NULL");
      if (!q.step() || q.isNull(0)) throw KbError(KbError::Input, "undo: nothing to undo");
      txn = q.integer(0);
    }
    Stmt q(I.db, "SELECT key, old_value IS NOT NULL, old_value FROM audit WHERE txn=? ORDER BY id DESC");
    q.bind(1, txn);
    while (q.step()) rows.emplace_back(q.text(0), q.integer(1) != 0, q.text(2));
    // entity rows first (re-create before params), then params
    for (int pass = 0; pass < 2; ++pass)
      for (const auto& [key, had, oldv] : rows) {
        const auto dot = key.find('.');
        const std::string name = key.substr(0, dot), k = key.substr(dot + 1);
        const bool is_entity = k == "@entity";
        if ((pass == 0) != is_entity) continue;
        if (is_entity) {
          if (!had) {
            st.erase(name);
          } else {
            const json m = json::parse(oldv);
            Entity& e = st[name];
            e.name = name;
            e.kind = m["kind"];
            e.cls = m["class"];
            e.description = m.value("description", "");
          }
        } else {
          auto it = st.find(name);
          if (it == st.end()) continue;  // its entity was removed by this undo
          if (had)
            it->second.params[k] = Value::fromJson(json::parse(oldv));
          else
            it->second.params.erase(k);
        }
      }
    Stmt(I.db, "UPDATE audit SET undone=1 WHERE txn=?").bind(1, txn).step();
  }, false, &txn);
  summary = "undid edit " + std::to_string(txn) + " (" + std::to_string(rows.size()) + " change" + (rows.size() == 1 ? "" : "s") + ")";
  return summary;
}

const std::vector<std::string>& workPostureJoints() {
  static const std::vector<std::string> j = {"torso_1",     "torso_2",     "torso_3",     "right_arm_1", "right_arm_2",
                                             "right_arm_3", "right_arm_4", "right_arm_5", "right_arm_6", "right_arm_7"};
  return j;
}

Eigen::Quaterniond tcpRotation(const std::vector<double>& rpy) {
  if (rpy.size() != 3) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
      .normalized();
}

ResolvedChore KnowledgeBase::resolve(const std::string& chore) const {
  const State st = impl_->snapshot();
  const auto it = st.find(chore);
  if (it == st.end() || it->second.kind != "chore") {
    std::string known;
    for (const auto& [n, e] : st)
      if (e.kind == "chore") known += (known.empty() ? "" : ", ") + n;
    throw KbError(KbError::Input, "unknown chore '" + chore + "' (known: " + known + ")");
  }
  const auto errs = validateState(st);
  for (const auto& e : errs)
    if (e.find(chore) != std::string::npos) throw KbError(KbError::Input, "chore '" + chore + "' is invalid: " + e);
  const Entity& c = it->second;
  ResolvedChore r;
  r.chore = chore;
  r.tool = c.at("tool").str;
  r.target_class = c.at("target_class").str;
  for (const auto& [n, e] : st)
    if (e.kind == "target" && e.cls == r.target_class) r.targets.push_back(n);
  r.steps = c.at("steps").list;
  r.actuators = c.at("actuators").list;
  r.hierarchy = c.at("hierarchy").list;
  r.params = c.params;
  for (const auto& [k, v] : st.at(r.tool).params) r.params["tool." + k] = v;
  return r;
}

ResolvedChore KnowledgeBase::resolveFor(const std::string& tool, const std::string& target) const {
  const State st = impl_->snapshot();
  std::string cls = target;
  const auto t = st.find(target);
  if (t != st.end()) {
    if (t->second.kind != "target") throw KbError(KbError::Input, "'" + target + "' is a " + t->second.kind + ", not a target");
    cls = t->second.cls;
  }
  std::vector<std::string> hits;
  std::string all;
  for (const auto& [n, e] : st) {
    if (e.kind != "chore") continue;
    all += (all.empty() ? "" : ", ") + n;
    if (e.at("target_class").str == cls && (tool.empty() || e.at("tool").str == tool)) hits.push_back(n);
  }
  if (hits.empty())
    throw KbError(KbError::Input, "no chore uses " + (tool.empty() ? std::string("any tool") : "tool '" + tool + "'") +
                                      " on '" + target + "' (chores: " + all + ")");
  if (hits.size() > 1) {
    std::string c;
    for (const auto& h : hits) c += (c.empty() ? "" : ", ") + h;
    throw KbError(KbError::Input, "'" + target + "' is ambiguous: " + c);
  }
  ResolvedChore r = resolve(hits.front());
  if (t != st.end()) r.targets = {target};  // the named target first and only
  return r;
}

ControllerConfig ResolvedChore::controllerConfig() const {
  auto v3 = [&](const std::string& k) {
    const auto& v = params.at(k).vec;
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  auto has = [&](const char* a) { return std::find(actuators.begin(), actuators.end(), a) != actuators.end(); };
  ControllerConfig c;
  c.gravity_identification = !params.count("gravity.identify") || params.at("gravity.identify").num > 0.5;
  const std::string grasp = params.at("tool.grasp").str;
  for (int side : {kRight, kLeft}) {
    if (!has(side == kRight ? "right_arm" : "left_arm")) continue;
    CartesianTaskConfig t;
    t.name = chore + "_" + sideName(side);
    t.side = side;
    t.k_tra = v3("cartesian.stiffness.translational");
    t.k_rot = v3("cartesian.stiffness.rotational");
    t.damping_ratio = params.at("cartesian.damping_ratio").num;
    // the controller's force limits: the chore's, less the headroom (the chore's limit is what a
    // mission is judged by)
    const double keep = 1.0 - (params.count("cartesian.force_headroom") ? params.at("cartesian.force_headroom").num : 0.0);
    t.wrench_lower << keep * v3("cartesian.force_limit.lower"), v3("cartesian.torque_limit.lower");
    t.wrench_upper << keep * v3("cartesian.force_limit.upper"), v3("cartesian.torque_limit.upper");
    if (params.count("cartesian.force_feedback")) t.force_feedback = params.at("cartesian.force_feedback").num;
    if (params.count("cartesian.force_feedback_i")) t.force_feedback_i = params.at("cartesian.force_feedback_i").num;
    c.cartesian.push_back(t);
    const bool holds = grasp == "both" || grasp == sideName(side);
    if (holds) {
      const double share = grasp == "both" ? 0.5 : 1.0;
      c.tool_mass[side] = share * params.at("tool.mass").num;
      c.tool_com[side] = v3("tool.com");
      c.tool_tip[side] = v3("tool.tcp_offset");
      if (params.count("tool.tcp_rpy")) c.tool_rot[side] = tcpRotation(params.at("tool.tcp_rpy").vec);
    }
  }
  c.base_active = has("base");
  c.joint_damping = params.at("joint_damping").num;
  // the chore's hierarchy, top first, one level per entry (Table 7.1), as controller tasks
  auto num = [&](const char* k) { return params.at(k).num; };
  auto task = [&](const std::string& name, const std::string& type, int level, const std::string& group = "",
                  int side = kRight) {
    TaskSpec t;
    t.name = name, t.type = type, t.level = level, t.group = group, t.side = side;
    if (type == "joint_impedance")
      t.params = {{"stiffness", num("joint_impedance.stiffness")}, {"damping_ratio", num("joint_impedance.damping_ratio")}};
    else if (type == "end_stops")
      t.params = {{"stiffness", num("end_stops.stiffness")}, {"margin", std::max(1e-3, num("end_stops.margin"))}};
    else if (type == "singularity")
      t.params = {{"m0", std::max(1e-4, num("singularity_avoidance.threshold"))}};
    else if (type == "self_collision")
      t.params = {{"f_max", num("self_collision.force_max")}, {"d0", num("self_collision.d0")},
                  {"d1", 0.5 * num("self_collision.d0")}, {"damping_ratio", num("self_collision.damping_ratio")}};
    else if (type == "env_collision")
      t.params = {{"f_max", num("environment_collision.force_max")}, {"d0", num("environment_collision.d0")},
                  {"d1", 0.5 * num("environment_collision.d0")}};
    c.tasks.push_back(t);
  };
  int level = 0;
  for (const auto& h : hierarchy) {
    ++level;
    if (h == "cartesian_impedance") {
      for (auto& t : c.cartesian) t.level = level;
      if (c.cartesian.empty()) --level;
    } else if (h == "joint_impedance") {
      task("joint_impedance", "joint_impedance", level, "upper");
    } else if (h == "joint_damping") {
      task("joint_damping", "joint_damping", level, "upper");
    } else if (h == "end_stops") {
      task("end_stops", "end_stops", level, "upper");
    } else if (h == "singularity_avoidance") {
      int n = 0;
      for (int side : {kRight, kLeft})
        if (has(side == kRight ? "right_arm" : "left_arm"))
          task(std::string("singularity_") + sideName(side), "singularity", level, "", side), ++n;
      if (n == 0) --level;
    } else if (h == "self_collision_avoidance") {
      task("self_collision", "self_collision", level);
    } else if (h == "environment_collision_avoidance") {
      task("env_collision", "env_collision", level);
    } else if (h == "torso_workspace") {
      task("torso_workspace", "torso_workspace", level);
    } else if (h == "platform_singularity_avoidance") {
      if (has("base")) task("platform_singularity", "platform_singularity", 1);
      --level;
    }
  }
  return c;
}

}  // namespace chore::kb
