// `chore scene build|show` and `chore plan base`.
#include <cmath>
#include <iostream>
#include <sstream>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "chore/tool_paths.hpp"
#include <chrono>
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
    "trajectory. Exit 0 with a path, 1 when none was found, 2 for bad input.\n"
    "\n"
    "usage: chore plan tool --chore CHORE [--target T] [--map FILE] [--kb FILE] [--json FILE|-]\n"
    "       chore plan place --chore CHORE [--target T] [--map FILE] [--kb FILE] [--json FILE|-]\n"
    "\n"
    "tool: the chore's tool path over its target (window: meander; floor: pull strokes toward a\n"
    "collection point around the furniture; mug: circles), with the knowledge base's lane\n"
    "spacing, overlap, speed, tool footprint and reference offset; coverage and overlap of the\n"
    "surface, and the base pose from which every tool pose is reachable (window, mug) or the\n"
    "base poses along the strokes (floor). place: the base placement alone, and why.\n";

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

namespace {

int planTool(int argc, char** argv, bool place_only) {
  std::string chore, target, map_path, json_path, kb_path = kb::KnowledgeBase::defaultPath();
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--chore") chore = needValue(i, argc, argv);
    else if (a == "--target") target = needValue(i, argc, argv);
    else if (a == "--map") map_path = needValue(i, argc, argv);
    else if (a == "--kb") kb_path = needValue(i, argc, argv);
    else if (a == "--json") json_path = needValue(i, argc, argv);
    else if (a == "--help" || a == "-h") {
      std::cout << kPlanHelp;
      return 0;
    } else throw UsageError(std::string("chore plan ") + argv[2] + ": unknown option '" + a + "'");
  }
  if (chore.empty()) throw UsageError(std::string("chore plan ") + argv[2] + ": --chore CHORE is required");
  kb::KnowledgeBase kb(kb_path);
  const kb::ResolvedChore rc = kb.resolve(chore);
  if (target.empty()) {
    if (rc.targets.empty()) throw UsageError("chore '" + chore + "' has no target of class '" + rc.target_class + "'");
    target = rc.targets.front();
  } else if (std::find(rc.targets.begin(), rc.targets.end(), target) == rc.targets.end()) {
    throw UsageError("target '" + target + "' is not a " + rc.target_class + " (candidates for " + chore + ": " +
                     [&] { std::string s; for (const auto& t : rc.targets) s += (s.empty() ? "" : ", ") + t; return s; }() + ")");
  }
  const kb::Entity te = kb.get(target);
  auto v3 = [](const kb::Value& v) { return Eigen::Vector3d(v.vec[0], v.vec[1], v.vec[2]); };
  Surface surf{v3(te.at("position")), v3(te.at("surface_normal")), v3(te.at("size")), te.at("yaw").num};
  PatternParams pp;
  pp.lane_spacing = rc.params.at("path.lane_spacing").num;
  pp.overlap = rc.params.at("path.overlap").num;
  pp.speed = rc.params.at("path.speed").num;
  pp.reference_offset = rc.params.at("reference_offset").num;
  pp.footprint = Eigen::Vector2d(rc.params.at("tool.footprint").vec[0], rc.params.at("tool.footprint").vec[1]);
  pp.tool_reach = rc.params.at("tool.tcp_offset").vec[0];
  const Eigen::Vector3d tip = v3(rc.params.at("tool.tcp_offset"));

  const auto t0 = std::chrono::steady_clock::now();
  const Map m = loadMapOrScene(map_path);
  Footprint platform_only;
  platform_only.boxes.push_back(Footprint::justinDriving(0.03).boxes.front());
  const CollisionChecker platform(m, platform_only);
  ToolPath tp;
  if (rc.target_class == "window") tp = windowMeander(surf, pp);
  else if (rc.target_class == "floor") tp = floorStrokes(surf, pp, m, platform);
  else if (rc.target_class == "mug") tp = mugCircles(surf, pp);
  else throw UsageError("no tool-path pattern for targets of class '" + rc.target_class + "' (window, floor, mug)");
  const ArmIk ik(loadUrdf(defaultUrdfPath()), tip);
  json placement;
  bool success = false;
  int reachable = 0, contact = 0;
  if (rc.target_class == "floor") {
    // the base moves with the strokes: every pose from its own base pose
    VectorX seed = ik.home();
    for (const auto& pz : tp.poses) {
      if (!pz.in_contact) continue;
      ++contact;
      const IkResult r = ik.solve(pz.base, pz.contact, pz.q, seed);
      if (r.ok) {
        ++reachable;
        seed = r.q;
      }
    }
    success = contact > 0 && reachable == contact;
    placement = {{"mode", "moving base along the strokes"}, {"reachable", reachable}, {"poses", contact}};
  } else {
    const Placement pl = placeBase(tp, surf, ik, platform);
    for (auto& pz : tp.poses) pz.base = pl.base;
    success = pl.success;
    reachable = pl.reachable;
    contact = pl.poses;
    placement = {{"mode", "fixed base"}, {"success", pl.success}, {"base", poseJson(pl.base)}, {"reason", pl.reason},
                 {"candidates", pl.candidates}, {"reachable", pl.reachable}, {"poses", pl.poses},
                 {"min_limit_margin", pl.min_limit_margin}, {"max_ik_error", pl.max_pos_err}};
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  json j = {{"success", success}, {"chore", chore}, {"target", target}, {"pattern", tp.pattern},
            {"coverage", tp.coverage}, {"overlap", tp.overlap}, {"area", tp.area}, {"length", tp.length},
            {"duration", tp.duration}, {"placement", placement}, {"reachable_fraction", contact ? double(reachable) / contact : 0.0},
            {"time_ms", ms}};
  if (!place_only) {
    json path = json::array();
    for (const auto& pz : tp.poses)
      path.push_back({{"t", pz.t}, {"contact", poseJson(pz.contact)}, {"reference", poseJson(pz.reference)},
                      {"quat", {pz.q.w(), pz.q.x(), pz.q.y(), pz.q.z()}}, {"in_contact", pz.in_contact},
                      {"base", poseJson(pz.base)}, {"lane", pz.lane}});
    j["path"] = path;
  }
  if (!json_path.empty()) writeJson(json_path, j);
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  char buf[400];
  std::snprintf(buf, sizeof buf, "%s on %s: %s, %zu poses, %.2f m in contact, coverage %.1f %%, overlap %.1f %%, reachable %d/%d; %s (%.0f ms)\n",
                chore.c_str(), target.c_str(), tp.pattern.c_str(), tp.poses.size(), tp.length, 100 * tp.coverage,
                100 * tp.overlap, reachable, contact, placement.value("reason", placement.value("mode", "")).c_str(), ms);
  o << buf;
  return success ? 0 : 1;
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
