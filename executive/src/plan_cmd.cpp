// `chore scene build|show` and `chore plan base`.
#include <cmath>
#include <iostream>
#include <sstream>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "cli_util.hpp"

namespace chore::cli {

using nlohmann::json;
using namespace chore::planner;

namespace {

const char* kSceneHelp =
    "usage: chore scene build [--scene FILE.json] [--out FILE.bt] [--json FILE|-]\n"
    "       chore scene show [--map FILE.bt|.ot] [--svg FILE] [--png FILE] [--json FILE|-]\n"
    "\n"
    "build turns a scene description (default: the built-in home, data/scenes/home.json) into an\n"
    "OctoMap at its resolution (5 cm); show draws the map from above.\n";

const char* kPlanHelp =
    "usage: chore plan base (--goal x,y,theta | --to TARGET) [--from x,y,theta] [--map FILE]\n"
    "                       [--planner rrtconnect|prmstar|bitstar|informedrrtstar] [--seed N]\n"
    "                       [--time-limit S] [--margin M] [--svg FILE] [--kb FILE] [--json FILE|-]\n"
    "\n"
    "Plans a collision-free platform path in SE(2) with OMPL in the map (default: the built-in\n"
    "home), simplifies it, and time-parameterizes it within the base limits (0.5 m/s, 1 rad/s,\n"
    "0.5 m/s^2, 1 rad/s^2). --to TARGET drives to a stand-off pose 0.9 m in front of a target of\n"
    "the knowledge base. JSON: success, reason, path, length, rotation, time_ms, duration,\n"
    "trajectory. Exit 0 with a path, 1 when none was found, 2 for bad input.\n";

Eigen::Vector3d parsePose(const std::string& flag, const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x)) throw UsageError(flag + ": '" + item + "' is not a finite number");
    v.push_back(x);
  }
  if (v.size() != 3) throw UsageError(flag + ": expects x,y,theta");
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

json poseJson(const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); }

}  // namespace

// Where the robot waits in the built-in home.
Eigen::Vector3d homeDockPose() { return Eigen::Vector3d(3.5, 3.0, 0.0); }

Map loadMapOrScene(const std::string& map_path) {
  if (!map_path.empty()) return Map::load(map_path);
  return Map::fromScene(loadSceneDescription(defaultScenePath()));
}

int cmdScene(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kSceneHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  std::string scene = defaultScenePath(), out, map, svg, png, json_path;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kSceneHelp;
      return 0;
    } else if (a == "--scene") {
      scene = needValue(i, argc, argv);
    } else if (a == "--out") {
      out = needValue(i, argc, argv);
    } else if (a == "--map") {
      map = needValue(i, argc, argv);
    } else if (a == "--svg") {
      svg = needValue(i, argc, argv);
    } else if (a == "--png") {
      png = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = needValue(i, argc, argv);
    } else {
      throw UsageError("chore scene " + sub + ": unknown option '" + a + "'");
    }
  }
  if (sub == "build") {
    const SceneDescription d = loadSceneDescription(scene);
    const Map m = Map::fromScene(d);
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
    const Map m = loadMapOrScene(map);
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

int cmdPlan(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kPlanHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  if (sub != "base") throw UsageError("chore plan: unknown subcommand '" + sub + "' (base)");
  BasePlanRequest req;
  req.start = homeDockPose();
  bool have_goal = false;
  std::string map, json_path, target, svg, kb_path = kb::KnowledgeBase::defaultPath();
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
    if (a == "--help" || a == "-h") {
      std::cout << kPlanHelp;
      return 0;
    } else if (a == "--goal") {
      req.goal = parsePose(a, needValue(i, argc, argv));
      have_goal = true;
    } else if (a == "--from") {
      req.start = parsePose(a, needValue(i, argc, argv));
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
      json_path = needValue(i, argc, argv);
    } else {
      throw UsageError("chore plan base: unknown option '" + a + "'");
    }
  }
  if (have_goal == !target.empty()) throw UsageError("chore plan base: give exactly one of --goal x,y,theta and --to TARGET");
  if (!target.empty()) {
    kb::KnowledgeBase kb(kb_path);
    const kb::Entity e = kb.get(target);
    if (e.kind != "target") throw UsageError("chore plan base: '" + target + "' is a " + e.kind + ", not a target");
    const auto& p = e.at("position").vec;
    const auto& n = e.at("surface_normal").vec;
    Eigen::Vector2d dir(n[0], n[1]);
    if (dir.norm() < 0.5) dir = Eigen::Vector2d(1, 0);  // horizontal surfaces: approach from -x
    dir.normalize();
    const double standoff = 0.9;
    req.goal = Eigen::Vector3d(p[0] + standoff * dir.x(), p[1] + standoff * dir.y(), std::atan2(-dir.y(), -dir.x()));
  }
  const Map m = loadMapOrScene(map);
  const CollisionChecker checker(m, Footprint::justinDriving(margin));
  const BasePlan plan = planBase(checker, req, seed);
  json traj = json::array();
  for (const auto& tp : plan.trajectory) traj.push_back({{"t", tp.t}, {"pose", poseJson(tp.pose)}, {"vel", poseJson(tp.vel)}});
  json path = json::array();
  for (const auto& p : plan.path) path.push_back(poseJson(p));
  const json j = {{"success", plan.success}, {"reason", plan.reason}, {"planner", req.planner}, {"seed", seed},
                  {"start", poseJson(req.start)}, {"goal", poseJson(req.goal)}, {"path", path},
                  {"length", plan.length}, {"rotation", plan.rotation}, {"duration", plan.duration},
                  {"time_ms", plan.time_ms}, {"trajectory", traj}};
  if (!json_path.empty()) writeJson(json_path, j);
  if (!svg.empty()) m.writeSvg(svg, plan.path);
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  if (plan.success)
    o << "base path " << req.planner << ": " << plan.path.size() << " waypoints, " << plan.length << " m, "
      << plan.rotation << " rad, " << plan.duration << " s to drive, planned in " << plan.time_ms << " ms\n";
  else
    o << "no base path: " << plan.reason << "\n";
  return plan.success ? 0 : 1;
}

}  // namespace chore::cli
