// `chore scene build|show` and `chore plan base`.
#include <sys/stat.h>
#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <sstream>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "chore/self_collision.hpp"
#include "chore/tool_paths.hpp"
#include <chrono>
#include "cli_util.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"
#include "chore/plan_api.hpp"
#include "sim.hpp"

namespace chore::cli {

using nlohmann::json;
using namespace chore::planner;

namespace {

unsigned g_seed = 1;       // --seed of place/tool (approach and retreat planning)

// Options every map-using command takes; returns true when argv[i] was one of them.
bool commonOption(int& i, int argc, char** argv) {
  const std::string a = argv[i];
  if (a == "--occupancy") {
    const std::string v = needValue(i, argc, argv);
    char* end = nullptr;
    occupancyThreshold() = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !(occupancyThreshold() > 0 && occupancyThreshold() < 1))
      throw UsageError("--occupancy: expects a probability in (0, 1), got '" + v + "'");
    return true;
  }
  return false;
}

const char* kSceneHelp =
    "usage: chore scene build [--home FILE] [--out FILE.bt] [--json FILE|-]\n"
    "       chore scene show [--home FILE] [--map FILE.bt|.ot] [--svg FILE] [--png FILE] [--occupancy P] [--json FILE|-]\n"
    "\n"
    "build turns a home's solids (default: the built-in home, data/homes/home.json) into an\n"
    "OctoMap at its resolution (5 cm); show draws the map (--map, else the home's belief, else its\n"
    "solids) from above.\n";

const char* kPlanHelp =
    "usage: chore plan base (--goal x,y,theta | --to TARGET) [--from x,y,theta] [--home FILE] [--map FILE]\n"
    "                       [--planner rrtconnect|prmstar|bitstar|informedrrtstar] [--seed N]\n"
    "                       [--time-limit S] [--margin M] [--occupancy P] [--svg FILE] [--kb FILE]\n"
    "                       [--carrying CHORE] [--json FILE|-]\n"
    "\n"
    "Plans a collision-free platform path in SE(2) with OMPL in the map (--map, else the home's\n"
    "belief, else its solids; --home FILE, default the built-in home), from the home's dock unless\n"
    "--from is given, simplifies it, and time-parameterizes it within the base limits (0.5 m/s,\n"
    "1 rad/s, 0.5 m/s^2, 1 rad/s^2). --to TARGET drives to a stand-off pose in front of an object\n"
    "of the home: 0.9 m, or the nearest farther one the robot fits. The robot is the driving\n"
    "footprint: platform, torso and the arms in the carrying posture; --carrying CHORE adds the\n"
    "chore's tool as it is carried (a broom head down), and the right arm as the hand's turn to\n"
    "carry it leaves it (the elbow swung out ahead). JSON: success, reason, path, length,\n"
    "rotation, time_ms, duration, trajectory. Exit 0 with a path, 1 when none was found, 2 for\n"
    "bad input.\n"
    "\n"
    "usage: chore plan tool --chore CHORE [--target T] [--home FILE] [--map FILE] [--seed N] [--occupancy P] [--kb FILE]\n"
    "                       [--json FILE|-]\n"
    "       chore plan place (the same options)\n"
    "\n"
    "tool: the chore's tool path over its target (window: meander; floor: passes of parallel\n"
    "strokes along x and y, the base moving with them; mug: circles), with the knowledge base's\n"
    "lane spacing, overlap, speed, tool footprint and reference offset; coverage and overlap of\n"
    "the surface, and the base pose from which every tool pose is reachable (window, mug) or the\n"
    "base poses along the strokes (floor). place: the base placement alone, and why.\n";

Eigen::Vector3d parsePose(const std::string& flag, const std::string& s) {
  const std::vector<double> v = parseNumberList(flag, s);
  if (v.size() != 3) throw UsageError(flag + ": expects x,y,theta");
  return Eigen::Vector3d(v[0], v[1], v[2]);
}


}  // namespace


// the map file a spec reads: the user's map, else the home's belief, else the home file (its solids)
int cmdScene(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kSceneHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  std::string home_path, out, map, svg, png, json_path;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (commonOption(i, argc, argv)) {
    } else if (a == "--help" || a == "-h") {
      std::cout << kSceneHelp;
      return 0;
    } else if (a == "--home" || a == "--scene") {
      home_path = needValue(i, argc, argv);
    } else if (a == "--out") {
      out = needValue(i, argc, argv);
    } else if (a == "--map") {
      map = needValue(i, argc, argv);
    } else if (a == "--svg") {
      svg = needValue(i, argc, argv);
    } else if (a == "--png") {
      png = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore scene " + sub + ": unknown option '" + a + "'");
    }
  }
  if (sub == "build") {
    const SceneDescription d = sceneOf(*loadHomeFile(home_path));
    const Map m = Map::fromScene(d, occupancyThreshold());
    if (out.empty()) out = d.name + ".bt";
    m.save(out);
    const json j = {{"scene", d.name}, {"out", out}, {"resolution", m.resolution()}, {"boxes", d.boxes.size()},
                    {"occupied_leaves", m.occupiedLeaves()}, {"min", poseJson(m.min())}, {"max", poseJson(m.max())}};
    if (!json_path.empty()) writeJson(json_path, j);
    if (json_path != "-")
      std::cout << "built " << out << ": " << d.boxes.size() << " boxes, " << m.occupiedLeaves() << " occupied leaves at "
                << m.resolution() << " m\n";
    return 0;
  }
  if (sub == "show") {
    MapSpec spec(map);
    spec.home = home_path;
    const Map m = loadMapOrScene(spec, occupancyThreshold());
    if (svg.empty() && png.empty()) throw UsageError("chore scene show: give --svg FILE and/or --png FILE");
    if (!svg.empty()) m.writeSvg(svg);
    if (!png.empty()) m.writePng(png);
    const json j = {{"svg", svg}, {"png", png}, {"occupied_leaves", m.occupiedLeaves()}};
    if (!json_path.empty()) writeJson(json_path, j);
    if (json_path != "-") std::cout << "wrote " << (svg.empty() ? "" : svg + " ") << png << "\n";
    return 0;
  }
  throw UsageError("chore scene: unknown subcommand '" + sub + "' (build, show)");
}

namespace {

int planTool(int argc, char** argv, bool place_only) {
  std::string chore, target, map_path, home_path, json_path, kb_path = kb::KnowledgeBase::defaultPath();
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (commonOption(i, argc, argv)) continue;
    if (a == "--seed") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      const unsigned long sd = std::strtoul(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0') throw UsageError("--seed: expects a non-negative integer");
      g_seed = static_cast<unsigned>(sd);
    } else if (a == "--chore") chore = needValue(i, argc, argv);
    else if (a == "--target") target = needValue(i, argc, argv);
    else if (a == "--map") map_path = needValue(i, argc, argv);
    else if (a == "--home") home_path = needValue(i, argc, argv);
    else if (a == "--kb") kb_path = needValue(i, argc, argv);
    else if (a == "--json") json_path = jsonOutPath(i, argc, argv);
    else if (a == "--help" || a == "-h") {
      std::cout << kPlanHelp;
      return 0;
    } else throw UsageError(std::string("chore plan ") + argv[2] + ": unknown option '" + a + "'");
  }
  if (chore.empty()) throw UsageError(std::string("chore plan ") + argv[2] + ": --chore CHORE is required");
  MapSpec spec(map_path);
  spec.home = home_path;
  const json j = planToolJson(chore, target, spec, kb_path, place_only, {}, g_seed);
  if (!json_path.empty()) writeJson(json_path, j);
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  char buf[400];
  const json& pl = j["placement"];
  std::snprintf(buf, sizeof buf, "%s on %s: %s, %.2f m in contact, coverage %.1f %%, overlap %.1f %%, reachable %d/%d; %s (%.0f ms)\n",
                chore.c_str(), j["target"].get<std::string>().c_str(), j["pattern"].get<std::string>().c_str(),
                j["length"].get<double>(), 100 * j["coverage"].get<double>(), 100 * j["overlap"].get<double>(),
                pl["reachable"].get<int>(), pl["poses"].get<int>(), pl.value("reason", pl.value("mode", "")).c_str(),
                j["time_ms"].get<double>());
  o << buf;
  return j["success"].get<bool>() ? 0 : 1;
}

}  // namespace

int cmdPlan(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kPlanHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  if (sub == "tool" || sub == "place") return planTool(argc, argv, sub == "place");
  if (sub != "base") throw UsageError("chore plan: unknown subcommand '" + sub + "' (base, place, tool)");
  BasePlanRequest req;
  bool have_goal = false, have_start = false;
  std::string home_path, map, json_path, target, svg, carrying, kb_path = kb::KnowledgeBase::defaultPath();
  unsigned seed = 1;
  double margin = 0.03;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto number = [&](double lo, double hi) {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
        throw UsageError(a + ": expects a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
      return x;
    };
    if (commonOption(i, argc, argv)) {
    } else if (a == "--help" || a == "-h") {
      std::cout << kPlanHelp;
      return 0;
    } else if (a == "--goal") {
      req.goal = parsePose(a, needValue(i, argc, argv));
      have_goal = true;
    } else if (a == "--from") {
      req.start = parsePose(a, needValue(i, argc, argv));
      have_start = true;
    } else if (a == "--home") {
      home_path = needValue(i, argc, argv);
    } else if (a == "--carrying") {
      carrying = needValue(i, argc, argv);
    } else if (a == "--to") {
      target = needValue(i, argc, argv);
    } else if (a == "--map") {
      map = needValue(i, argc, argv);
    } else if (a == "--planner") {
      req.planner = needValue(i, argc, argv);
    } else if (a == "--seed") {
      seed = static_cast<unsigned>(number(0, 4294967295.0));
    } else if (a == "--time-limit") {
      req.time_limit = number(0.001, 600);
    } else if (a == "--margin") {
      margin = number(0, 0.5);
    } else if (a == "--svg") {
      svg = needValue(i, argc, argv);
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore plan base: unknown option '" + a + "'");
    }
  }
  if (have_goal == !target.empty()) throw UsageError("chore plan base: give exactly one of --goal x,y,theta and --to TARGET");
  MapSpec spec(map);
  spec.home = home_path;
  if (!have_start) req.start = loadHomeFile(home_path)->dock;
  if (!target.empty()) req.goal = standoffPose(target, spec);
  const json j = planBaseJson(req, spec, seed, margin, carrying, kb_path);
  if (!json_path.empty()) writeJson(json_path, j);
  if (!svg.empty()) {
    std::vector<Eigen::Vector3d> path;
    for (const auto& p : j["path"]) path.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    loadMapOrScene(spec, occupancyThreshold()).writeSvg(svg, path);
  }
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  if (j["success"].get<bool>())
    o << "base path " << req.planner << ": " << j["path"].size() << " waypoints, " << j["length"].get<double>() << " m, "
      << j["rotation"].get<double>() << " rad, " << j["duration"].get<double>() << " s to drive, planned in "
      << j["time_ms"].get<double>() << " ms\n";
  else
    o << "no base path: " << j["reason"].get<std::string>() << "\n";
  return j["success"].get<bool>() ? 0 : 1;
}

}  // namespace chore::cli
