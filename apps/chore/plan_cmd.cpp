// `chore scene build|show` and `chore plan base`.
#include <sys/stat.h>
#include <array>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "chore/scan.hpp"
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
home::BeliefOptions g_read;  // how the map is read (--map-origin, --floor-z, ...)

// Options every map-using command takes; returns true when argv[i] was one of them.
bool commonOption(int& i, int argc, char** argv) {
  if (mapReadOption(i, argc, argv, g_read)) return true;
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
    "       chore scene scan [--home FILE] [--variant V] --out FILE.bt [--poses x,y;x,y;... | --spacing M] [--range R] [--noise SIGMA]\n"
    "                        [--fov H,V] [--step RAD] [--height H] [--resolution M] [--seed N] [--json FILE|-]\n"
    "\n"
    "build turns a home's solids (default: the built-in home, data/homes/home.json) into an\n"
    "OctoMap at its resolution (5 cm); show draws the map (--map, else the home's belief, else its\n"
    "solids) from above.\n"
    "\n"
    "scan makes the map a depth sensor would: rays from each pose (default: a walk through the\n"
    "home, every --spacing 1.5 m where the robot fits) through the home as it is (its solids, the\n"
    "unmapped ones and the variant's), a floor at z = 0 and a ceiling at the bounds' top, inserted\n"
    "with OctoMap's insertPointCloud: free space along each ray, the voxel it ends in occupied,\n"
    "space no ray reaches unknown (behind and under furniture, inside walls). --range 8 m,\n"
    "--noise 0.01 m (range, Gaussian, seeded by --seed), --fov 360,180 degrees around each pose's\n"
    "heading, --step 0.01 rad between rays, the sensor --height 1.5 m above the floor,\n"
    "--resolution the home's.\n"
    "The map is the home's frame; give it as a belief or --map to any command.\n";

const char* kPlanHelp =
    "usage: chore plan base (--goal x,y,theta | --to TARGET) [--from x,y,theta] [--home FILE] [--map FILE]\n"
    "                       [--planner rrtconnect|prmstar|bitstar|informedrrtstar] [--seed N]\n"
    "                       [--time-limit S] [--margin M] [--occupancy P] [--svg FILE] [--png FILE] [--kb FILE]\n"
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
    "bad input. Headings are radians (within 2 pi), or degrees written so: --goal 2,6.8,90deg.\n"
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




}  // namespace


// the map file a spec reads: the user's map, else the home's belief, else the home file (its solids)
int cmdScene(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kSceneHelp << "\n" << kMapReadHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  std::string home_path, out, map, svg, png, json_path, variant, poses;
  planner::ScanOptions scan;
  bool have_res = false;
  double spacing = 1.5;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto number = [&](double lo, double hi) {
      const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
      if (v.size() != 1 || !(v[0] >= lo && v[0] <= hi))
        throw UsageError(a + ": expects a number in [" + shortNumber(lo) + ", " + shortNumber(hi) + "]");
      return v[0];
    };
    if (sub == "scan" && (a == "--range" || a == "--noise" || a == "--step" || a == "--height" || a == "--resolution" ||
                          a == "--seed" || a == "--fov" || a == "--poses" || a == "--variant" || a == "--spacing")) {
      if (a == "--range") scan.range = number(0.1, 100);
      if (a == "--noise") scan.noise = number(0, 0.5);
      if (a == "--step") scan.step = number(0.001, 0.2);
      if (a == "--height") scan.height = number(0.05, 100);
      if (a == "--resolution") scan.resolution = number(0.01, 0.5), have_res = true;
      if (a == "--seed") scan.seed = static_cast<unsigned>(number(0, 4294967295.0));
      if (a == "--variant") variant = needValue(i, argc, argv);
      if (a == "--spacing") spacing = number(0.3, 20);
      if (a == "--poses") poses = needValue(i, argc, argv);
      if (a == "--fov") {
        const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
        if (v.size() != 2 || !(v[0] > 0 && v[0] <= 360) || !(v[1] > 0 && v[1] <= 180))
          throw UsageError("--fov: expects H,V in degrees, H in (0, 360], V in (0, 180]");
        scan.fov_h = v[0] * M_PI / 180, scan.fov_v = v[1] * M_PI / 180;
      }
    } else if (commonOption(i, argc, argv)) {
    } else if (a == "--help" || a == "-h") {
      std::cout << kSceneHelp << "\n" << kMapReadHelp;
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
  if (sub == "scan") {
    const std::shared_ptr<const home::Home> h_held = loadHomeFile(home_path);
    const home::Home& h = *h_held;
    checkVariant(h, variant);
    if (out.empty()) throw UsageError("chore scene scan: --out FILE.bt is required");
    if (std::filesystem::path(out).extension() != ".bt") throw UsageError("chore scene scan: --out names a .bt file");
    const planner::SceneDescription world = worldSceneOf(h, variant);
    if (!have_res) scan.resolution = h.resolution;
    if (poses.empty()) {
      scan.poses = planner::scanPoses(world, spacing);
      if (scan.poses.empty()) throw UsageError("chore scene scan: the robot fits nowhere in home '" + h.name + "' (give --poses)");
    } else {
      std::stringstream ps(poses);
      std::string one;
      while (std::getline(ps, one, ';')) {
        const size_t commas = static_cast<size_t>(std::count(one.begin(), one.end(), ','));
        if (commas != 1 && commas != 2) throw UsageError("--poses: expects x,y or x,y,heading per pose, separated by ';'");
        scan.poses.push_back(commas == 2 ? parsePose("--poses", one) : [&] {
          const std::vector<double> v = parseNumberList("--poses", one);
          return Eigen::Vector3d(v[0], v[1], 0.0);
        }());
      }
      if (scan.poses.empty()) throw UsageError("--poses: no pose given");
    }
    if (!(scan.height < h.max.z())) throw UsageError("--height: the sensor must be below the ceiling (" + shortNumber(h.max.z()) + " m)");
    std::ostream& o = json_path == "-" ? std::cerr : std::cout;
    o << "scanning home '" << h.name << "' from " << scan.poses.size() << " poses ...\n" << std::flush;
    const auto t_scan = std::chrono::steady_clock::now();
    double last_said = 0;
    scan.progress = [&](size_t done, size_t total) {  // a line every 10 s of wall time
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_scan).count();
      if (el - last_said < 10 || done == total) return;
      last_said = el;
      char b[160];
      std::snprintf(b, sizeof b, "  %zu of %zu poses in %.0f s, about %.0f s left\n", done, total, el, el / done * (total - done));
      o << b << std::flush;
    };
    planner::ScanReport rep;
    planner::scanScene(world, scan, out, &rep);
    json pj = json::array();
    for (const auto& p : scan.poses) pj.push_back(poseJson(p));
    const json j = {{"home", h.name}, {"out", out}, {"poses", pj}, {"rays", rep.rays}, {"returns", rep.returns},
                    {"occupied_leaves", rep.occupied}, {"free_leaves", rep.free}, {"resolution", scan.resolution},
                    {"range", scan.range}, {"noise", scan.noise}, {"seed", scan.seed}, {"time_ms", rep.time_ms}};
    if (!json_path.empty()) writeJson(json_path, j);
    char b[300];
    std::snprintf(b, sizeof b, "scanned %s: %zu poses, %ld rays (%ld returns), %zu occupied and %zu free leaves at %.2f m, in %.1f s\n",
                  out.c_str(), scan.poses.size(), rep.rays, rep.returns, rep.occupied, rep.free, scan.resolution, rep.time_ms / 1000);
    o << b;
    return 0;
  }
  if (sub == "show") {
    MapSpec spec(map);
    spec.home = home_path;
    spec.read = g_read;
    const Map m = loadMapOrScene(spec, occupancyThreshold());
    if (svg.empty() && png.empty()) throw UsageError("chore scene show: give --svg FILE and/or --png FILE");
    const std::shared_ptr<const home::Home> h = loadHomeFile(home_path);
    if (!svg.empty()) writeMapView(m, h.get(), {}, svg);
    if (!png.empty()) writeMapView(m, h.get(), {}, png);
    json j = {{"svg", svg}, {"png", png}, {"occupied_leaves", m.occupiedLeaves()}};
    if (m.report().file) j["map_read"] = mapReportJson(m.report());
    if (!json_path.empty()) writeJson(json_path, j);
    std::ostream& o = json_path == "-" ? std::cerr : std::cout;
    if (m.report().file) o << mapReportWords(m.report()) << "\n";
    o << "wrote " << (svg.empty() ? "" : svg + " ") << png << "\n";
    return 0;
  }
  throw UsageError("chore scene: unknown subcommand '" + sub + "' (build, scan, show)");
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
      std::cout << kPlanHelp << "\n" << kMapReadHelp;
      return 0;
    } else throw UsageError(std::string("chore plan ") + argv[2] + ": unknown option '" + a + "'");
  }
  if (chore.empty()) throw UsageError(std::string("chore plan ") + argv[2] + ": --chore CHORE is required");
  MapSpec spec(map_path);
  spec.home = home_path;
  spec.read = g_read;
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
    std::cout << kPlanHelp << "\n" << kMapReadHelp;
    return argc < 3 ? 2 : 0;
  }
  const std::string sub = argv[2];
  if (sub == "tool" || sub == "place") return planTool(argc, argv, sub == "place");
  if (sub != "base") throw UsageError("chore plan: unknown subcommand '" + sub + "' (base, place, tool)");
  BasePlanRequest req;
  bool have_goal = false, have_start = false;
  std::string home_path, map, json_path, target, svg, png, carrying, kb_path = kb::KnowledgeBase::defaultPath();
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
      std::cout << kPlanHelp << "\n" << kMapReadHelp;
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
      req.time_limit = parseSeconds(a, needValue(i, argc, argv), 0.001, 600);
    } else if (a == "--margin") {
      margin = number(0, 0.5);
    } else if (a == "--svg") {
      svg = needValue(i, argc, argv);
    } else if (a == "--png") {
      png = needValue(i, argc, argv);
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
  spec.read = g_read;
  if (!have_start) req.start = loadHomeFile(home_path)->dock;
  if (!target.empty()) req.goal = standoffPose(target, spec);
  const json j = planBaseJson(req, spec, seed, margin, carrying, kb_path);
  if (!json_path.empty()) writeJson(json_path, j);
  if (!svg.empty() || !png.empty()) {
    MapDrawing d;
    for (const auto& p : j["path"]) d.path.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    if (d.path.empty()) d.path = {req.start, req.goal};  // no path: where it was to go
    d.highlight = target;
    const Map m = loadMapOrScene(spec, occupancyThreshold());
    const std::shared_ptr<const home::Home> h = loadHomeFile(home_path);
    if (!svg.empty()) writeMapView(m, h.get(), d, svg);
    if (!png.empty()) writeMapView(m, h.get(), d, png);
  }
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  if (j.contains("map_read")) o << j["map_read"]["in_words"].get<std::string>() << "\n";
  if (j["success"].get<bool>())
    o << "base path " << req.planner << ": " << j["path"].size() << " waypoints, " << j["length"].get<double>() << " m, "
      << j["rotation"].get<double>() << " rad, " << j["duration"].get<double>() << " s to drive, planned in "
      << j["time_ms"].get<double>() << " ms\n";
  else
    o << "no base path: " << j["reason"].get<std::string>() << "\n";
  return j["success"].get<bool>() ? 0 : 1;
}

}  // namespace chore::cli
