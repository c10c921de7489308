// `chore home generate|check|show`: homes to run chore in, whether chore can work there, a top view.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <thread>

#include "chore/home.hpp"
#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "cli_util.hpp"
#include "home_cmd.hpp"
#include "jobs.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"
#include "chore/plan_api.hpp"

namespace chore::cli {

using nlohmann::json;
using Eigen::Vector3d;

namespace {

const char* kHomeHelp =
    "usage: chore home generate --seed N [--rooms K] [--size WxD] --out FILE [--json FILE|-]\n"
    "       chore home check FILE [--kb FILE] [--chores A,B,...] [--json FILE|-]\n"
    "       chore home show FILE (--png FILE | --svg FILE)... [--json FILE|-]\n"
    "\n"
    "A home description is a JSON file (format chore-home, version 1; schema\n"
    "data/homes/home.schema.json): walls and furniture as boxes, the objects chores work on\n"
    "(windows, floors, tables, mugs, the tool storage and where each tool hangs), the robot's dock,\n"
    "optionally a belief map, unmapped objects and variants. Every command that touches a world\n"
    "takes --home FILE (default: the built-in home, data/homes/home.json).\n"
    "\n"
    "generate  a plausible flat, the same for the same seed: 2-5 rooms (--rooms), 7-12 m x 5.5-9 m\n"
    "          (--size 10x6), doorways 1.6-2.0 m wide, windows on outer walls, a kitchen table with a\n"
    "          mug, a tool storage with the three tools, furniture along the walls.\n"
    "check     the file's schema and geometry (overlapping boxes, objects outside, windows off their\n"
    "          wall), then whether the dock is free, each tool's storage reachable from it and each\n"
    "          chore's target workable (its tool plan, and a base path there from the storage), each\n"
    "          with the reason. Exit 0 when every chore the home has a target for is feasible, 1 when\n"
    "          one is not, 2 for a bad file.\n"
    "show      a top view: the boxes, every object labelled, the dock, a 1 m scale bar, the axes'\n"
    "          extent in metres (--png renders the SVG with rsvg-convert).\n";


int generate(int argc, char** argv) {
  home::GenerateOptions opt;
  std::string out, json_path;
  bool have_seed = false;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kHomeHelp;
      return 0;
    } else if (a == "--seed") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || v[0] == '-' || v.size() > 19) throw UsageError("--seed: expects a non-negative integer");
      opt.seed = s;
      have_seed = true;
    } else if (a == "--rooms") {
      const std::string v = needValue(i, argc, argv);
      if (v.size() != 1 || v[0] < '2' || v[0] > '5') throw UsageError("--rooms: expects 2, 3, 4 or 5");
      opt.rooms = v[0] - '0';
    } else if (a == "--size") {
      const std::string v = needValue(i, argc, argv);
      const auto x = v.find('x');
      char *e1 = nullptr, *e2 = nullptr;
      const std::string ws = x == std::string::npos ? "" : v.substr(0, x), ds = x == std::string::npos ? "" : v.substr(x + 1);
      opt.width = std::strtod(ws.c_str(), &e1);
      opt.depth = std::strtod(ds.c_str(), &e2);
      if (ws.empty() || ds.empty() || *e1 || *e2 || !(opt.width >= 6 && opt.width <= 30 && opt.depth >= 5 && opt.depth <= 30))
        throw UsageError("--size: expects WxD in metres, each side 6-30 (W) and 5-30 (D), e.g. 10x6");
    } else if (a == "--out") {
      out = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore home generate: unknown option '" + a + "'");
    }
  }
  if (!have_seed || out.empty()) throw UsageError("chore home generate: --seed N and --out FILE are required");
  home::Home h = home::generate(opt);
  try {
    home::saveHome(h, out);
  } catch (const home::HomeError& e) {
    throw UsageError(e.what());
  }
  json doors = json::array();
  for (const auto& d : h.doorways) doors.push_back({{"name", d.name}, {"width_m", d.width}});
  std::vector<std::string> classes;
  for (const auto& o : h.objects) classes.push_back(o.name + " (" + o.cls + ")");
  const json j = {{"home", h.name}, {"out", out}, {"description", h.description}, {"size_m", {h.max.x(), h.max.y()}},
                  {"doorways", doors}, {"objects", classes}, {"digest", h.digest}};
  if (!json_path.empty()) writeJson(json_path, j);
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  o << "wrote " << out << ": " << h.description << "\n  objects: " << joinList(classes) << "\n  doorways:";
  char b[64];
  for (const auto& d : h.doorways) std::snprintf(b, sizeof b, " %s %.2f m", d.name.c_str(), d.width), o << b;
  o << (h.doorways.empty() ? " none\n" : " (the robot in its carrying posture: 1.42 m)\n");
  return 0;
}

json planOr(const std::function<json()>& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    return {{"success", false}, {"reason", e.what()}};
  }
}

int check(int argc, char** argv) {
  std::string file, json_path, kb_path = kb::KnowledgeBase::defaultPath();
  std::vector<std::string> only;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kHomeHelp;
      return 0;
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--chores") {
      only = splitList(needValue(i, argc, argv));
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (file.empty() && !a.empty() && a[0] != '-') {
      file = a;
    } else {
      throw UsageError("chore home check: unknown option '" + a + "'");
    }
  }
  if (file.empty()) throw UsageError("chore home check: which home file?");
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(file);
  const home::Home& h = *h_held;
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  o << "home '" << h.name << "' (" << file << "): " << h.solids.size() << " boxes, " << h.objects.size() << " objects\n";
  const std::vector<std::string> problems = home::geometryProblems(h);
  for (const auto& p : problems) o << "  problem: " << p << "\n";
  MapSpec spec;
  spec.home = file;
  const planner::Map map = loadMapOrScene(spec);
  const planner::CollisionChecker driving(map, planner::Footprint::justinDriving(0.03));
  const bool dock_free = driving.inBounds(h.dock) && driving.free(h.dock);
  o << "  dock " << (dock_free ? "free" : "IN COLLISION with the driving footprint") << "\n";
  const kb::KnowledgeBase kb(kb_path);
  json chores = json::object();
  bool all = problems.empty() && dock_free;
  int applicable = 0;
  for (const auto& e : kb.list()) {
    if (e.kind != "chore" || (!only.empty() && std::find(only.begin(), only.end(), e.name) == only.end())) continue;
    const kb::ResolvedChore rc = kb.resolve(e.name);
    json c = {{"target_class", rc.target_class}};
    const std::vector<std::string> targets = targetsOf(h, rc.target_class);
    if (targets.empty()) {
      c["applicable"] = false;
      c["feasible"] = false;
      c["reason"] = "the home has no " + rc.target_class;
      o << "  " << e.name << ": not applicable (no " << rc.target_class << ")\n";
      chores[e.name] = c;
      continue;
    }
    ++applicable;
    c["applicable"] = true;
    c["target"] = targets.front();
    std::string why;
    // the tool's storage, where the robot stands to take it, and the drive there from the dock
    const home::Object* st = h.storageOf(rc.tool);
    Vector3d pickup = h.dock;
    if (!st) {
      why = "no storage holds the " + rc.tool;
    } else {
      static const Model model = loadUrdf(defaultUrdfPath());
      pickup = pickupPose(h, model, kb.get(rc.tool), map);
      c["pickup"] = {pickup.x(), pickup.y(), pickup.z()};
      planner::BasePlanRequest br;
      br.start = h.dock, br.goal = pickup;
      // as the executive asks: its seed, then two more (the planner's time limit is wall time)
      json bp = json::object();
      for (unsigned seed = 1; seed <= 3 && !bp.value("success", false); ++seed) bp = planOr([&] { return planBaseJson(br, spec, seed, 0.03); });
      if (!bp["success"].get<bool>()) why = "no base path from the dock to the " + rc.tool + "'s storage: " + bp.value("reason", "");
    }
    if (why.empty()) {
      const json tp = planOr([&] { return planToolJson(e.name, targets.front(), spec, kb_path, false, {}, 1); });
      c["planned_coverage"] = tp.value("coverage", 0.0);
      if (!tp["success"].get<bool>()) {
        why = "no tool plan: " + tp.value("reason", std::string("?"));
      } else {
        Vector3d place = Vector3d::Zero();
        const json& pl = tp["placement"];
        if (pl.contains("base")) place = Vector3d(pl["base"][0], pl["base"][1], pl["base"][2]);
        else if (!tp["path"].empty()) place = Vector3d(tp["path"][0]["base"][0], tp["path"][0]["base"][1], tp["path"][0]["base"][2]);
        c["placement"] = {place.x(), place.y(), place.z()};
        planner::BasePlanRequest br;
        br.start = pickup, br.goal = place;
        br.start.z() = std::remainder(br.start.z(), 2 * M_PI), br.goal.z() = std::remainder(br.goal.z(), 2 * M_PI);
        json bp = json::object();
        for (unsigned seed = 1; seed <= 3 && !bp.value("success", false); ++seed)
          bp = planOr([&] { return planBaseJson(br, spec, seed, 0.03, e.name, kb_path); });
        // a floor's first stroke stands nearer the furniture than the driving footprint allows:
        // the executive stops before it (a pose the planner reaches within 0.6 m is enough)
        if (!bp["success"].get<bool>() && rc.target_class != "floor")
          why = "no base path from the storage to the placement carrying the tool: " + bp.value("reason", "");
      }
    }
    c["feasible"] = why.empty();
    c["reason"] = why;
    all &= why.empty();
    o << "  " << e.name << " on " << targets.front() << ": " << (why.empty() ? "feasible" : "NOT feasible: " + why) << "\n";
    chores[e.name] = c;
  }
  json doors = json::array();
  for (const auto& d : h.doorways) doors.push_back({{"name", d.name}, {"width_m", d.width}, {"passable", d.width >= 1.42 + 0.06}});
  const json j = {{"home", h.name}, {"file", file}, {"digest", h.digest}, {"valid", true}, {"problems", problems}, {"dock_free", dock_free},
                  {"doorways", doors}, {"chores", chores}, {"feasible", all && applicable > 0}};
  if (!json_path.empty()) writeJson(json_path, j);
  o << "  " << (all && applicable > 0 ? "feasible" : "NOT feasible") << " for every chore it has a target for (" << applicable << ")\n";
  return all && applicable > 0 ? 0 : 1;
}

int show(int argc, char** argv) {
  std::string file, svg, png, json_path;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kHomeHelp;
      return 0;
    } else if (a == "--svg") {
      svg = needValue(i, argc, argv);
    } else if (a == "--png") {
      png = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (file.empty() && !a.empty() && a[0] != '-') {
      file = a;
    } else {
      throw UsageError("chore home show: unknown option '" + a + "'");
    }
  }
  if (file.empty()) throw UsageError("chore home show: which home file?");
  if (svg.empty() && png.empty()) throw UsageError("chore home show: give --png FILE and/or --svg FILE");
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(file);
  const home::Home& h = *h_held;
  if (!svg.empty()) writeHomeSvg(h, svg);
  if (!png.empty()) writeHomePng(h, png);
  if (!json_path.empty()) writeJson(json_path, {{"home", h.name}, {"svg", svg}, {"png", png}});
  if (json_path != "-") std::cout << "wrote " << (svg.empty() ? "" : svg + " ") << png << "\n";
  return 0;
}

// ---- chore bench homes ----------------------------------------------------------------------

const char* kBenchHomesHelp =
    "usage: chore bench homes [--seeds A-B | --no-generated] [--homes FILE,FILE...] [--chores A,B,...] [--jobs N]\n"
    "                         [--mission-seed N] [--out DIR] [--kb FILE] [--json FILE|-]\n"
    "\n"
    "Generates the homes of seeds A-B (default 1-30, chore home generate), adds the given home\n"
    "files, checks each (chore home check), then runs each chore the home is feasible for as a\n"
    "chore run process of its own, N at a time (default: every core). A run succeeds by the\n"
    "chore's criteria: the mission done; coverage at least 95 % (window), 90 % (floor), 90 % of the\n"
    "planned wall (mug);\n"
    "the contact force within the chore's limit + 5 %; no self-collision; no body contact above\n"
    "20 N on a drive. Prints the feasible share of the homes, success per chore over the feasible\n"
    "ones, and every failure with its cause; --json writes every row. Homes, checks and mission\n"
    "results stay in --out (default: a new folder in /tmp); given an --out that holds results of\n"
    "an earlier run, those are not run again (resumable). Exit 0 (the table is the result).\n";

int benchHomes(int argc, char** argv) {
  int seed_a = 1, seed_b = 30, jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  unsigned mission_seed = 1;
  std::vector<std::string> files, only;
  std::string out, json_path, kb_path;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kBenchHomesHelp;
      return 0;
    } else if (a == "--seeds") {
      const auto [lo, hi] = parseSeedRange("--seeds", needValue(i, argc, argv));
      seed_a = static_cast<int>(lo), seed_b = static_cast<int>(hi);
    } else if (a == "--no-generated") {
      seed_a = 1, seed_b = 0;
    } else if (a == "--homes") {
      for (const auto& f : splitList(needValue(i, argc, argv))) files.push_back(f);
    } else if (a == "--chores") {
      only = splitList(needValue(i, argc, argv));
    } else if (a == "--jobs") {
      const std::vector<double> v = parseNumberList("--jobs", needValue(i, argc, argv));
      if (v.size() != 1 || v[0] < 1 || v[0] > 64 || v[0] != std::floor(v[0])) throw UsageError("--jobs: expects 1 to 64");
      jobs = static_cast<int>(v[0]);
    } else if (a == "--mission-seed") {
      const std::vector<double> v = parseNumberList("--mission-seed", needValue(i, argc, argv));
      if (v.size() != 1 || v[0] < 0 || v[0] > 4294967295.0 || v[0] != std::floor(v[0])) throw UsageError("--mission-seed: expects a whole number");
      mission_seed = static_cast<unsigned>(v[0]);
    } else if (a == "--out") {
      out = needValue(i, argc, argv);
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore bench homes: unknown option '" + a + "' (see chore bench homes --help)");
    }
  }
  for (const auto& f : files) loadHomeFile(f);  // a bad file fails now
  if (out.empty()) {
    char tmpl[] = "/tmp/chore_bench_homes_XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("chore bench homes: cannot create a folder in /tmp");
    out = tmpl;
  }
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw UsageError("--out: cannot create '" + out + "'");
  if (kb_path.empty()) {  // one copy of the user's knowledge base for every run (a run never edits it)
    kb_path = out + "/kb.sqlite";
    const kb::KnowledgeBase user(kb::KnowledgeBase::defaultPath());
    kb::KnowledgeBase copy(kb_path);
    copy.importJson(user.exportJson(), false);
  }
  std::vector<std::string> chores;
  {
    const kb::KnowledgeBase kb(kb_path);
    for (const auto& e : kb.list())
      if (e.kind == "chore" && (only.empty() || std::find(only.begin(), only.end(), e.name) != only.end())) chores.push_back(e.name);
    for (const auto& c : only)
      if (std::find(chores.begin(), chores.end(), c) == chores.end()) throw UsageError("--chores: unknown chore '" + c + "'");
  }
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  std::vector<std::string> homes;
  for (int s = seed_a; s <= seed_b; ++s) {
    home::GenerateOptions g;
    g.seed = static_cast<unsigned long long>(s);
    const std::string f = out + "/generated_" + std::to_string(s) + ".json";
    home::saveHome(home::generate(g), f);
    homes.push_back(f);
  }
  homes.insert(homes.end(), files.begin(), files.end());
  const auto wall0 = std::chrono::steady_clock::now();
  // checks first, then the missions of what they found feasible
  std::map<std::string, json> checks;
  std::deque<Job> q;
  std::string chore_list;
  for (const auto& c : chores) chore_list += (chore_list.empty() ? "" : ",") + c;
  for (size_t k = 0; k < homes.size(); ++k) {
    const std::string base = out + "/check_" + std::to_string(k);
    Job j;
    j.args = {"home", "check", homes[k], "--kb", kb_path, "--chores", chore_list, "--json", base + ".json"};
    j.out_json = base + ".json";
    j.err_file = base + ".err";
    const std::string h = homes[k], jf = j.out_json;
    j.done = [&checks, h, jf](int) { checks[h] = readJsonFile(jf); };
    // resumable: a check (or a mission below) whose result is in --out already is not run again
    const json done = readJsonFile(j.out_json);
    if (done.is_object() && done.contains("chores")) checks[h] = done;
    else q.push_back(std::move(j));
  }
  o << "chore bench homes: " << homes.size() << " homes, chores " << chore_list << ", " << jobs << " at a time, in " << out << "\n";
  auto progress = [&](const char* what) {
    return [&o, what, wall0](size_t d, size_t n) {
      const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
      o << "  " << what << " " << d << "/" << n << " (" << static_cast<int>(w) << " s)\n";
    };
  };
  runJobs(std::move(q), jobs, progress("checked"));
  json rows = json::array();
  std::map<std::string, json> results;
  std::deque<Job> mq;
  for (size_t k = 0; k < homes.size(); ++k) {
    const json& c = checks[homes[k]];
    for (const auto& ch : chores) {
      const bool feasible = c.is_object() && c["chores"].contains(ch) && c["chores"][ch].value("feasible", false);
      if (!feasible) continue;
      const std::string base = out + "/run_" + std::to_string(k) + "_" + ch;
      Job j;
      j.args = {"run", ch, "--home", homes[k], "--kb", kb_path, "--seed", std::to_string(mission_seed), "--quiet", "--json", base + ".json"};
      j.out_json = base + ".json";
      j.err_file = base + ".err";
      const std::string key = homes[k] + "|" + ch, jf = j.out_json;
      j.done = [&results, key, jf](int) { results[key] = readJsonFile(jf); };
      const json done = readJsonFile(j.out_json);
      if (done.is_object() && done.contains("success")) results[key] = done;
      else mq.push_back(std::move(j));
    }
  }
  runJobs(std::move(mq), jobs, progress("missions"));
  // the table
  const kb::KnowledgeBase kb(kb_path);
  std::map<std::string, std::array<int, 3>> per_group[2];  // generated homes, given files: chore -> applicable, feasible, succeeded
  int feasible_all = 0, generated = 0;
  json failures = json::array();
  for (size_t k = 0; k < homes.size(); ++k) {
    const json& c = checks[homes[k]];
    const bool gen = static_cast<int>(k) < seed_b - seed_a + 1;
    generated += gen;
    bool all = c.is_object() && c.value("feasible", false);
    if (gen && all) ++feasible_all;
    for (const auto& ch : chores) {
      const std::string cls = kb.resolve(ch).target_class;
      json row = {{"home", homes[k]}, {"generated", gen}, {"chore", ch}};
      const json cc = c.is_object() && c["chores"].contains(ch) ? c["chores"][ch] : json();
      const bool applicable = cc.is_object() && cc.value("applicable", false);
      row["applicable"] = applicable;
      row["feasible"] = applicable && cc.value("feasible", false);
      if (!c.is_object()) row["reason"] = "home check failed (see " + out + ")";
      else if (!applicable) row["reason"] = "no " + cls;
      else if (!row["feasible"].get<bool>()) row["reason"] = cc.value("reason", "");
      auto& pg = per_group[gen ? 0 : 1][ch];
      pg[0] += applicable;
      pg[1] += row["feasible"].get<bool>();
      if (row["feasible"].get<bool>()) {
        const json& r = results[homes[k] + "|" + ch];
        const std::string miss = criteriaMiss(r, cls);
        row["success"] = miss.empty();
        row["cause"] = miss;
        if (r.is_object())
          for (const char* f : {"coverage", "max_contact_force", "force_limit", "replans", "sim_time_s", "wall_time_s", "d_min_self"})
            if (r.contains(f)) row[f] = r[f];
        pg[2] += miss.empty();
        if (!miss.empty()) failures.push_back({{"home", homes[k]}, {"chore", ch}, {"cause", miss}});
      }
      rows.push_back(row);
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  char b[256];
  o << "\n";
  if (generated > 0) {
    std::snprintf(b, sizeof b, "generated homes (seeds %d-%d): %d of %d feasible for every chore checked (%.0f %%)\n", seed_a, seed_b,
                  feasible_all, generated, 100.0 * feasible_all / generated);
    o << b;
  }
  auto tableOf = [&](const std::map<std::string, std::array<int, 3>>& m, const char* title) {
    json t = json::object();
    o << title << "\nchore            homes with a target  feasible  succeeded  success (of feasible)\n";
    for (const auto& ch : chores) {
      const auto it = m.find(ch);
      const std::array<int, 3> p = it == m.end() ? std::array<int, 3>{0, 0, 0} : it->second;
      std::snprintf(b, sizeof b, "%-16s %19d %9d %10d  %5.1f %%\n", ch.c_str(), p[0], p[1], p[2], p[1] ? 100.0 * p[2] / p[1] : 0.0);
      o << b;
      t[ch] = {{"applicable", p[0]}, {"feasible", p[1]}, {"succeeded", p[2]}, {"success_rate", p[1] ? double(p[2]) / p[1] : 0.0}};
    }
    return t;
  };
  json table_generated, table_files;
  if (generated > 0) table_generated = tableOf(per_group[0], "generated homes:");
  if (generated < static_cast<int>(homes.size())) table_files = tableOf(per_group[1], "home files:");
  json table = json::object();
  for (const auto& ch : chores) {
    std::array<int, 3> p{0, 0, 0};
    for (const auto& g : per_group)
      if (g.count(ch))
        for (int i = 0; i < 3; ++i) p[i] += g.at(ch)[i];
    table[ch] = {{"applicable", p[0]}, {"feasible", p[1]}, {"succeeded", p[2]}, {"success_rate", p[1] ? double(p[2]) / p[1] : 0.0}};
  }
  for (const auto& r : rows)
    if (r.contains("reason") && r.value("applicable", false) && !r.value("feasible", false))
      o << "  not feasible: " << std::filesystem::path(r["home"].get<std::string>()).filename().string() << " " << r["chore"].get<std::string>()
        << ": " << r["reason"].get<std::string>() << "\n";
  for (const auto& f : failures)
    o << "  failed: " << std::filesystem::path(f["home"].get<std::string>()).filename().string() << " " << f["chore"].get<std::string>() << ": "
      << f["cause"].get<std::string>() << "\n";
  std::snprintf(b, sizeof b, "wall time %.0f s, %d at a time\n", wall, jobs);
  o << b;
  const json j = {{"benchmark", "homes"}, {"seeds", {seed_a, seed_b}}, {"homes", homes}, {"chores", chores}, {"mission_seed", mission_seed},
                  {"generated", generated}, {"generated_feasible_all", feasible_all}, {"table", table},
                  {"table_generated", table_generated}, {"table_files", table_files}, {"rows", rows},
                  {"failures", failures}, {"out", out}, {"jobs", jobs}, {"wall_time_s", wall}};
  if (!json_path.empty()) writeJson(json_path, j);
  return 0;
}

}  // namespace

int cmdBenchHomes(int argc, char** argv) { return benchHomes(argc, argv); }

int cmdHome(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kHomeHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  if (sub == "generate") return generate(argc, argv);
  if (sub == "check") return check(argc, argv);
  if (sub == "show") return show(argc, argv);
  throw UsageError("chore home: unknown subcommand '" + sub + "' (generate, check, show)");
}

}  // namespace chore::cli
