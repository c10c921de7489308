// `chore kb`: list, show, get, set, add, remove, rename, export, import, validate, history, undo.
#include <algorithm>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "chore/knowledge.hpp"
#include "cli_util.hpp"
#include "kb_import.hpp"

namespace chore::cli {

using nlohmann::json;
using namespace chore::kb;

namespace {

const char* kKbHelp =
    "usage: chore kb [--kb FILE] [--json FILE|-] COMMAND ...\n"
    "\n"
    "  list [--class C]                 objects and chores (C: a class or a kind)\n"
    "  show NAME                        every parameter of NAME with its unit\n"
    "  get KEY                          one value, KEY = NAME.PARAM (dotted)\n"
    "  set KEY VALUE [KEY VALUE]...     one transaction; VALUE may carry its unit, inf allowed (KEY=VALUE too)\n"
    "  add NAME --kind tool|target|chore --class C [--set PARAM=VALUE]...\n"
    "  remove NAME | rename OLD NEW\n"
    "  export [--format json|yaml] FILE  (- for stdout)\n"
    "  import FILE [--dry-run]           replaces the entities the file lists, validated whole\n"
    "  validate                         exit 0 when valid, 1 with the problems\n"
    "  keys                             every key: type, unit, range, default, meaning\n"
    "  history [NAME|NAME.PARAM] [--limit N|--all]   the edits, newest first (the last 20)\n"
    "  undo [N]                         reverts the last N edits (1), exactly\n"
    "\n"
    "The database is $CHORE_HOME/kb.sqlite, else ~/.local/share/chore/kb.sqlite, created and\n"
    "seeded (Table 7.1's clean_mug, wipe_window, sweep_floor and the home's objects) on first use.\n"
    "Keys, units and defaults: chore kb keys.\n";

json nestParams(const Entity& e) {
  json out = json::object();
  for (const auto& [k, v] : e.params) {
    std::string unit = "-";
    for (const auto& s : schema())
      if (s.kind == e.kind && s.key == k) unit = s.unit;
    json* node = &out;
    std::stringstream ss(k);
    std::string part;
    std::vector<std::string> parts;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    for (size_t i = 0; i + 1 < parts.size(); ++i) node = &(*node)[parts[i]];
    (*node)[parts.back()] = {{"value", v.toJson()}, {"unit", unit}};
  }
  return out;
}

// ---- YAML <-> JSON (infinities as .inf) -------------------------------------------------------
void emitYaml(YAML::Emitter& y, const json& j) {
  if (j.is_object()) {
    y << YAML::BeginMap;
    for (const auto& [k, v] : j.items()) {
      y << YAML::Key << k << YAML::Value;
      emitYaml(y, v);
    }
    y << YAML::EndMap;
  } else if (j.is_array()) {
    y << YAML::Flow << YAML::BeginSeq;
    for (const auto& v : j) emitYaml(y, v);
    y << YAML::EndSeq;
  } else if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf")
      y << ".inf";
    else if (s == "-inf")
      y << "-.inf";
    else
      y << YAML::DoubleQuoted << s;
  } else if (j.is_number_integer()) {
    y << j.get<long>();
  } else if (j.is_number()) {
    // shortest text that reads back to the same double
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, j.get<double>());
    std::string t(buf, r.ptr);
    if (t.find_first_of(".e") == std::string::npos) t += ".0";
    y << t;
  } else if (j.is_boolean()) {
    y << j.get<bool>();
  } else {
    y << YAML::Null;
  }
}

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw UsageError("cannot read '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string formatRow(const std::string& a, const std::string& b, const std::string& c) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "  %-40s %-34s %s\n", a.c_str(), b.c_str(), c.c_str());
  return buf;
}

}  // namespace

int cmdKb(int argc, char** argv) {
  std::string kb_path = KnowledgeBase::defaultPath(), json_path, cmd;
  std::vector<std::string> args;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kKbHelp;
      return 0;
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (cmd.empty() && !a.empty() && a[0] != '-') {
      cmd = a;
    } else {
      args.push_back(a);
    }
  }
  if (cmd.empty()) {
    std::cerr << kKbHelp;
    return 2;
  }
  auto out = [&](const json& j, const std::string& text) {
    if (!json_path.empty()) writeJson(json_path, j);
    if (json_path != "-") std::cout << text;
  };
  auto takeFlag = [&](const std::string& flag) {
    for (size_t i = 0; i < args.size(); ++i)
      if (args[i] == flag) {
        args.erase(args.begin() + i);
        return true;
      }
    return false;
  };
  auto takeOption = [&](const std::string& flag) -> std::string {
    for (size_t i = 0; i < args.size(); ++i)
      if (args[i] == flag) {
        if (i + 1 >= args.size()) throw UsageError(flag + " needs a value");
        const std::string v = args[i + 1];
        args.erase(args.begin() + i, args.begin() + i + 2);
        return v;
      }
    return "";
  };
  auto noMoreOptions = [&] {
    for (const auto& a : args)
      if (!a.empty() && a[0] == '-' && a != "-" && a.find_first_not_of("-.0123456789") != std::string::npos)
        throw UsageError("chore kb " + cmd + ": unknown option '" + a + "'");
  };
  auto expectArgs = [&](size_t n, const char* what) {
    if (args.size() != n) throw UsageError(std::string("usage: chore kb ") + cmd + " " + what);
  };

  if (cmd == "keys") {  // no database needed
    json j = json::array();
    std::string text;
    for (const auto& s : schema()) {
      j.push_back({{"kind", s.kind}, {"key", s.key}, {"unit", s.unit}, {"default", s.def.toJson()}, {"doc", s.doc}});
      text += formatRow(s.kind + "." + s.key, s.def.text() + " " + s.unit, s.doc);
    }
    out(j, text);
    return 0;
  }

  KnowledgeBase kb(kb_path);
  if (cmd == "list") {
    const std::string cls = takeOption("--class");
    noMoreOptions();
    expectArgs(0, "[--class C]");
    json j = json::array();
    std::string text;
    for (const auto& e : kb.list(cls)) {
      j.push_back({{"name", e.name}, {"kind", e.kind}, {"class", e.cls}, {"description", e.description}});
      char buf[256];
      std::snprintf(buf, sizeof buf, "%-16s %-7s %-10s %s\n", e.name.c_str(), e.kind.c_str(), e.cls.c_str(), e.description.c_str());
      text += buf;
    }
    out(j, text);
  } else if (cmd == "show") {
    expectArgs(1, "NAME");
    const Entity e = kb.get(args[0]);
    json j = {{"name", e.name}, {"kind", e.kind}, {"class", e.cls}, {"description", e.description}, {"params", nestParams(e)}};
    std::string text = e.name + " (" + e.kind + ", " + e.cls + ")" + (e.description.empty() ? "" : ": " + e.description) + "\n";
    for (const auto& [k, v] : e.params) {
      std::string unit = "-";
      for (const auto& s : schema())
        if (s.kind == e.kind && s.key == k) unit = s.unit;
      text += formatRow(k, v.text(), unit == "-" ? "" : unit);
    }
    out(j, text);
  } else if (cmd == "get") {
    expectArgs(1, "KEY");
    const auto [v, unit] = kb.getKey(args[0]);
    out({{"key", args[0]}, {"value", v.toJson()}, {"unit", unit}}, v.text() + (unit == "-" ? "" : " " + unit) + "\n");
  } else if (cmd == "set") {
    // KEY VALUE pairs, or KEY=VALUE (as --set elsewhere); each argument one or the other
    std::vector<std::pair<std::string, std::string>> edits;
    for (size_t i = 0; i < args.size();) {
      const size_t eq = args[i].find('=');
      if (eq != std::string::npos && eq > 0 && args[i].find(' ') == std::string::npos) {
        edits.emplace_back(args[i].substr(0, eq), args[i].substr(eq + 1));
        i += 1;
      } else if (i + 1 < args.size()) {
        edits.emplace_back(args[i], args[i + 1]);
        i += 2;
      } else {
        throw UsageError("usage: chore kb set KEY VALUE [KEY VALUE]... (or KEY=VALUE ...): '" + args[i] + "' has no value");
      }
    }
    if (edits.empty()) throw UsageError("usage: chore kb set KEY VALUE [KEY VALUE]... (or KEY=VALUE ...)");
    std::vector<std::pair<std::string, std::string>> before;
    for (const auto& [k, _] : edits) before.emplace_back(k, kb.getKey(k).first.text());
    const auto changed = kb.set(edits);
    json j = json::array();
    std::string text;
    for (const auto& [k, old] : before) {
      const auto [v, unit] = kb.getKey(k);
      j.push_back({{"key", k}, {"old", old}, {"new", v.toJson()}, {"unit", unit}});
      text += k + ": " + old + " -> " + v.text() + (unit == "-" ? "" : " " + unit) + "\n";
    }
    if (changed.empty()) text += "(no change)\n";
    out(j, text);
  } else if (cmd == "add") {
    const std::string kind = takeOption("--kind"), cls = takeOption("--class");
    std::map<std::string, std::string> params;
    for (std::string s; !(s = takeOption("--set")).empty();) {
      const auto eq = s.find('=');
      if (eq == std::string::npos) throw UsageError("--set expects PARAM=VALUE, got '" + s + "'");
      params[s.substr(0, eq)] = s.substr(eq + 1);
    }
    noMoreOptions();
    expectArgs(1, "NAME --kind tool|target|chore --class C [--set PARAM=VALUE]...");
    if (kind.empty() || cls.empty()) throw UsageError("chore kb add: --kind and --class are required");
    kb.add(args[0], kind, cls, params);
    out({{"added", args[0]}}, "added " + args[0] + "\n");
  } else if (cmd == "remove") {
    expectArgs(1, "NAME");
    kb.remove(args[0]);
    out({{"removed", args[0]}}, "removed " + args[0] + "\n");
  } else if (cmd == "rename") {
    expectArgs(2, "OLD NEW");
    kb.rename(args[0], args[1]);
    out({{"renamed", args[0]}, {"to", args[1]}}, "renamed " + args[0] + " to " + args[1] + "\n");
  } else if (cmd == "export") {
    std::string format = takeOption("--format");
    expectArgs(1, "[--format json|yaml] FILE");
    const std::string file = args[0];
    if (format.empty()) format = (file.size() > 5 && (file.rfind(".yaml") == file.size() - 5 || file.rfind(".yml") == file.size() - 4)) ? "yaml" : "json";
    if (format != "json" && format != "yaml") throw UsageError("--format must be json or yaml");
    const json doc = kb.exportJson();
    std::string text;
    if (format == "json") {
      text = doc.dump(2) + "\n";
    } else {
      YAML::Emitter y;
      emitYaml(y, doc);
      text = std::string(y.c_str()) + "\n";
    }
    if (file == "-") {
      std::cout << text;
    } else {
      const std::string tmp = file + ".tmp";
      {
        std::ofstream f(tmp);
        if (!f) throw UsageError("cannot write '" + file + "'");
        f << text;
        if (!f) throw UsageError("failed writing '" + file + "'");
      }
      std::rename(tmp.c_str(), file.c_str());  // never a half-written export
      std::cerr << "exported " << doc["entities"].size() << " entities to " << file << "\n";
    }
  } else if (cmd == "import") {
    const bool dry = takeFlag("--dry-run");
    noMoreOptions();
    expectArgs(1, "FILE [--dry-run]");
    const json doc = parseImport(readFile(args[0]), args[0]);
    const auto changed = kb.importJson(doc, dry);
    std::string t = (dry ? "would change " : "changed ") + std::to_string(changed.size()) + " keys\n";
    for (const auto& c : changed) t += "  " + c + "\n";
    out({{"dry_run", dry}, {"changed", changed}}, t);
  } else if (cmd == "validate") {
    expectArgs(0, "");
    const auto problems = kb.validate();
    std::string t = problems.empty() ? "valid\n" : "";
    for (const auto& p : problems) t += p + "\n";
    out({{"valid", problems.empty()}, {"problems", problems}}, t);
    return problems.empty() ? 0 : 1;
  } else if (cmd == "history") {
    // newest first, the last 20 unless --limit N or --all (the ~230 seeding rows came first)
    const bool all = takeFlag("--all");
    const std::string lim = takeOption("--limit");
    long limit = all ? -1 : 20;
    if (!lim.empty()) {
      char* end = nullptr;
      limit = std::strtol(lim.c_str(), &end, 10);
      if (*end != '\0' || limit < 1 || limit > 1000000) throw UsageError("--limit: expects a count from 1 to 1000000");
    }
    noMoreOptions();
    if (args.size() > 1) throw UsageError("usage: chore kb history [NAME|NAME.PARAM] [--limit N|--all]");
    std::vector<AuditRow> rows = kb.history(args.empty() ? "" : args[0]);
    if (rows.empty() && !args.empty()) {
      // nothing recorded: say so, and refuse what names nothing
      const std::string n = args[0];
      const auto dot = n.find('.');
      if (dot == std::string::npos) kb.get(n);
      else kb.getKey(n);
    }
    const size_t total = rows.size();
    std::reverse(rows.begin(), rows.end());
    if (limit > 0 && rows.size() > static_cast<size_t>(limit)) rows.resize(static_cast<size_t>(limit));
    json j = json::array();
    std::string t;
    if (total == 0) t = "no edits recorded\n";
    for (const auto& r : rows) {
      j.push_back({{"id", r.id}, {"txn", r.txn}, {"time", r.time}, {"user", r.user}, {"key", r.key},
                   {"old", r.old_value}, {"new", r.new_value}, {"unit", r.unit}, {"undone", r.undone}});
      t += std::to_string(r.txn) + "  " + r.time + "  " + r.user + "  " + r.key + ": " +
           (r.old_value.empty() ? "(none)" : r.old_value) + " -> " + (r.new_value.empty() ? "(none)" : r.new_value) +
           (r.unit == "-" || r.unit.empty() ? "" : " " + r.unit) + (r.undone ? "  [undone]" : "") + "\n";
    }
    if (rows.size() < total) t += "(the newest " + std::to_string(rows.size()) + " of " + std::to_string(total) + "; --all for every one)\n";
    out(j, t);
  } else if (cmd == "undo") {
    // undo [N]: the last N edits, newest first
    long n = 1;
    if (args.size() == 1) {
      char* end = nullptr;
      n = std::strtol(args[0].c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 1000) throw UsageError("usage: chore kb undo [N]  (N: how many edits, 1 to 1000)");
      args.clear();
    }
    expectArgs(0, "[N]");
    json done = json::array();
    std::string t;
    for (long k = 0; k < n; ++k) {
      const std::string what = kb.undo();
      done.push_back(what);
      t += what + "\n";
    }
    out({{"undo", n == 1 ? json(done[0]) : done}}, t);
  } else {
    throw UsageError("chore kb: unknown command '" + cmd + "' (see chore kb --help)");
  }
  return 0;
}

}  // namespace chore::cli
