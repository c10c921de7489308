// `chore bench planner` and `chore bench scanned`: base paths between seeded random free poses in
// a map (a file read as the map options say, or a home's), the map's load time and memory, and,
// where the home's true geometry is known, every path re-checked against it at 1 cm.
#include "bench_planner.hpp"

#include "bench.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>

#include "chore/home.hpp"
#include "chore/home_world.hpp"
#include "chore/plan_api.hpp"
#include "chore/planner.hpp"
#include "chore/scan.hpp"
#include "cli_util.hpp"

namespace chore::cli {

using Eigen::Vector3d;
using nlohmann::json;
using namespace chore::planner;

namespace {

double rssMb() {
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1048576.0);
}

// Does a box of the footprint at a base pose overlap a solid? Both are oriented about z only: the
// heights must overlap and the two rectangles (separating axes: the four edge normals).
bool overlaps(const Footprint::Box& fb, const Vector3d& pose, const home::Solid& s) {
  const double fz0 = fb.center.z() - fb.size.z() / 2, fz1 = fb.center.z() + fb.size.z() / 2;
  const double sz0 = s.center.z() - s.size.z() / 2, sz1 = s.center.z() + s.size.z() / 2;
  if (fz1 <= sz0 || sz1 <= fz0) return false;
  const double c = std::cos(pose.z()), sn = std::sin(pose.z());
  const Eigen::Vector2d a(pose.x() + c * fb.center.x() - sn * fb.center.y(), pose.y() + sn * fb.center.x() + c * fb.center.y());
  const Eigen::Vector2d b = s.center.head<2>();
  const Eigen::Vector2d au(c, sn), av(-sn, c), bu(std::cos(s.yaw), std::sin(s.yaw)), bv(-std::sin(s.yaw), std::cos(s.yaw));
  const double ah[2] = {fb.size.x() / 2, fb.size.y() / 2}, bh[2] = {s.size.x() / 2, s.size.y() / 2};
  const Eigen::Vector2d d = b - a;
  for (const Eigen::Vector2d& ax : {au, av, bu, bv}) {
    const double ra = ah[0] * std::abs(ax.dot(au)) + ah[1] * std::abs(ax.dot(av));
    const double rb = bh[0] * std::abs(ax.dot(bu)) + bh[1] * std::abs(ax.dot(bv));
    if (std::abs(ax.dot(d)) >= ra + rb) return false;
  }
  return true;
}

// the first solid a box of the footprint at the pose overlaps (nullptr: none), and which box
const home::Solid* poseCollides(const Footprint& f, const Vector3d& pose, const std::vector<home::Solid>& solids, int* box = nullptr) {
  for (size_t k = 0; k < f.boxes.size(); ++k)
    for (const auto& s : solids)
      if (overlaps(f.boxes[k], pose, s)) {
        if (box) *box = static_cast<int>(k);
        return &s;
      }
  return nullptr;
}

}  // namespace

json benchPlannerRun(const PlannerBench& a, bool print) {
  restartRandomSequence(a.seed);  // as a fresh process would: the figures do not depend on what ran before
  std::shared_ptr<const home::Home> h;
  if (!a.home_path.empty() || a.map_path.empty()) h = loadHomeFile(a.home_path);
  const double rss0 = rssMb();
  const auto t0 = std::chrono::steady_clock::now();
  MapSpec spec(a.map_path);
  spec.home = a.home_path;
  spec.read = a.read;
  const Map map = a.map_path.empty() ? loadMapOrScene(spec) : Map::load(a.map_path, mapOptions(spec));
  const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const double map_mb = std::max(0.0, rssMb() - rss0);
  const CollisionChecker checker(map, Footprint::justinDriving(0.03));
  const Footprint bare = Footprint::justinDriving(0.0);
  // the truth: the home's solids as the simulated world has them (with a map file given, only
  // when the home is given too: the map is then that home's)
  const bool truth = h && (!a.home_path.empty() || a.map_path.empty());
  std::vector<home::Solid> solids;
  if (truth) solids = h->worldSolids("");
  std::mt19937 rng(a.seed);
  const Vector3d lo = h ? h->min : map.min(), hi = h ? h->max : map.max();
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), ut(-M_PI, M_PI);
  // The poses: free in the map; with the truth known, also free in the home and reachable from
  // its dock there (a path in the home's solids drawn as a map, 5 s): a pose in a pocket the robot
  // cannot enter (behind furniture, past a gap narrower than it) has no path in any map
  std::optional<Map> truth_map;
  std::optional<CollisionChecker> truth_checker;
  if (truth) {
    truth_map.emplace(Map::fromScene(worldSceneOf(*h)));
    truth_checker.emplace(*truth_map, Footprint::justinDriving(0.03));
  }
  std::vector<Vector3d> poses;
  const size_t want = static_cast<size_t>(a.pairs) + 1;
  long unreachable = 0;
  for (long tries = 0; poses.size() < want && tries < 200000; ++tries) {
    const Vector3d p(ux(rng), uy(rng), ut(rng));
    if (!checker.free(p) || (truth && poseCollides(bare, p, solids))) continue;
    if (truth) {
      BasePlanRequest q;
      q.start = h->dock;
      q.goal = p;
      q.time_limit = 5.0;
      if (!truth_checker->free(p) || !planBase(*truth_checker, q, a.seed).success) {
        ++unreachable;
        continue;
      }
    }
    poses.push_back(p);
  }
  if (poses.size() < want) throw UsageError("bench planner: fewer than " + std::to_string(want) + " free poses in the map");
  std::vector<double> tcheck;
  using clk = std::chrono::steady_clock;
  for (int k = 0; k < 20000; ++k) {
    const Vector3d p(ux(rng), uy(rng), ut(rng));
    const auto c0 = clk::now();
    volatile bool f = checker.free(p);
    (void)f;
    tcheck.push_back(std::chrono::duration<double, std::micro>(clk::now() - c0).count());
  }
  std::vector<double> tplan;
  int ok = 0;
  long collide_paths = 0, samples = 0, long_way = 0;
  std::vector<double> excess;  // [rad] how much farther each path turns than the short way
  json failures = json::array(), collisions = json::array();
  const double radius = footprintRadius(bare);
  for (long i = 0; i < a.pairs; ++i) {
    BasePlanRequest req;
    req.start = poses[i];
    req.goal = poses[i + 1];
    req.short_way_iterations = a.short_way;
    const BasePlan plan = planBase(checker, req, a.seed);
    tplan.push_back(plan.time_ms);
    if (!plan.success) {
      if (failures.size() < 10) failures.push_back({{"start", poseJson(req.start)}, {"goal", poseJson(req.goal)}, {"reason", plan.reason}});
      continue;
    }
    ++ok;
    const double turn = std::remainder(req.goal.z() - req.start.z(), 2 * M_PI);
    double net = 0;
    for (size_t k = 1; k < plan.path.size(); ++k) net += std::remainder(plan.path[k].z() - plan.path[k - 1].z(), 2 * M_PI);
    long_way += std::abs(net - turn) > M_PI;
    excess.push_back(plan.rotation - std::abs(turn));
    if (!truth) continue;
    bool hit = false;
    for (const Vector3d& p : densify(plan.path, 0.01, radius)) {
      ++samples;
      int box = -1;
      if (hit) continue;
      if (const home::Solid* s = poseCollides(bare, p, solids, &box)) {
        hit = true;
        if (collisions.size() < 10)
          collisions.push_back({{"start", poseJson(plan.path.front())}, {"goal", poseJson(plan.path.back())}, {"pose", poseJson(p)},
                                {"solid", s->name}, {"footprint_box", box}});
      }
    }
    collide_paths += hit;
  }
  if (!a.ompl_log.empty()) {
    BasePlanRequest q;
    q.start = poses[0];
    q.goal = poses[1];
    writeOmplBenchmark(checker, q, {"rrtconnect", "prmstar", "bitstar", "informedrrtstar"}, 3, 0.5, a.seed, a.ompl_log);
  }
  const double rate = double(ok) / a.pairs;
  const Stats sp = stats(tplan), sc = stats(tcheck), se = stats(excess.empty() ? std::vector<double>{0.0} : excess);
  const std::string what = a.map_path.empty() ? "home '" + h->name + "'" : a.map_path;
  json out = {{"benchmark", "planner"},
              {"map", a.map_path.empty() ? "" : a.map_path},
              {"home", h ? h->name : ""},
              {"seed", a.seed},
              {"pairs", a.pairs},
              {"short_way_iterations", a.short_way},
              {"success_rate", rate},
              {"plan_ms", {{"median", sp.median}, {"p99", sp.p99}, {"max", sp.max}}},
              {"state_check_us", {{"median", sc.median}, {"p99", sc.p99}}},
              {"turn", {{"long_way", long_way}, {"excess_rad", {{"median", se.median}, {"p99", se.p99}, {"max", se.max}}}}},
              {"map_load_ms", load_ms},
              {"map_memory_mb", map_mb},
              {"occupied_leaves", map.occupiedLeaves()},
              {"failures", failures}};
  if (map.report().file) out["map_read"] = mapReportJson(map.report());
  if (truth)
    out["truth"] = {{"paths_colliding", collide_paths}, {"samples", samples}, {"resolution_m", 0.01}, {"poses_unreachable_skipped", unreachable},
                    {"collisions", collisions}};
  if (!a.ompl_log.empty()) out["ompl_log"] = a.ompl_log;
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  out["peak_rss_mb"] = ru.ru_maxrss / 1024.0;
  if (print) {
    std::printf("chore bench planner: %ld base paths between seeded random free poses (%s)%s\n", a.pairs, what.c_str(),
                truth ? ", each reachable from the dock in the true home" : "");
    std::printf("  map: %zu occupied leaves, loaded in %.0f ms, %.0f MB%s\n", map.occupiedLeaves(), load_ms,
                map_mb, map.report().file ? ("\n  " + mapReportWords(map.report())).c_str() : "");
    std::printf("  success %d / %ld (%.1f %%)\n", ok, a.pairs, 100 * rate);
    std::printf("  %-30s %9s %9s\n", "", "median", "p99");
    std::printf("  %-30s %9.1f %9.1f\n", "plan incl. simplification [ms]", sp.median, sp.p99);
    std::printf("  %-30s %9.2f %9.2f\n", "state check [us]", sc.median, sc.p99);
    std::printf("  %-30s %9.2f %9.2f\n", "turn beyond the short way [rad]", se.median, se.p99);
    std::printf("  turned the long way round: %ld of %d paths\n", long_way, ok);
    std::printf("  peak memory %.0f MB%s\n", out["peak_rss_mb"].get<double>(), a.ompl_log.empty() ? "" : ("; OMPL benchmark log: " + a.ompl_log).c_str());
    if (truth)
      std::printf("  re-checked against the home's solids every 1 cm without margin: %ld of %d paths collide (%ld poses)\n", collide_paths, ok,
                  samples);
  }
  return out;
}

int benchScanned(const std::vector<std::string>& homes, const std::vector<unsigned long long>& seeds, long pairs, double step,
                 const std::string& dir, const std::string& json_path) {
  std::filesystem::create_directories(dir);
  json rows = json::array();
  std::vector<double> medians;
  long ok = 0, total = 0, colliding = 0;
  std::vector<std::string> files = homes;
  for (unsigned long long s : seeds) {
    home::GenerateOptions g;
    g.seed = s;
    const std::string f = dir + "/generated_" + std::to_string(s) + ".json";
    home::Home gh = home::generate(g);
    home::saveHome(gh, f);
    files.push_back(f);
  }
  std::FILE* o = json_path == "-" ? stderr : stdout;
  std::fprintf(o, "chore bench scanned: %zu homes, each scanned (chore scene scan, step %.3f rad, 1 cm noise), %ld base paths in its scan\n",
               files.size(), step, pairs);
  std::fprintf(o, "  %-28s %7s %8s %8s %9s %10s %9s\n", "home", "poses", "leaves", "load ms", "success", "median ms", "collide");
  for (const std::string& f : files) {
    const std::shared_ptr<const home::Home> h = loadHomeFile(f);
    const planner::SceneDescription world = worldSceneOf(*h);
    ScanOptions so;
    so.poses = scanPoses(world);
    so.step = step;
    so.resolution = h->resolution;
    const std::string scan = dir + "/" + std::filesystem::path(f).stem().string() + "_scan.bt";
    ScanReport sr;
    scanScene(world, so, scan, &sr);
    PlannerBench a;
    a.map_path = scan;
    a.home_path = h->path;  // the built-in home's too: the truth
    a.pairs = pairs;
    a.seed = 1;
    json r = benchPlannerRun(a, false);
    r["scan"] = {{"file", scan}, {"poses", so.poses.size()}, {"rays", sr.rays}, {"time_ms", sr.time_ms}};
    const long good = std::lround(r["success_rate"].get<double>() * pairs);
    ok += good, total += pairs;
    colliding += r["truth"]["paths_colliding"].get<long>();
    medians.push_back(r["plan_ms"]["median"].get<double>());
    std::fprintf(o, "  %-28s %7zu %8zu %8.0f %5ld/%-3ld %10.1f %9ld\n", h->name.c_str(), so.poses.size(), r["occupied_leaves"].get<size_t>(),
                 r["map_load_ms"].get<double>(), good, pairs, r["plan_ms"]["median"].get<double>(), r["truth"]["paths_colliding"].get<long>());
    std::fflush(o);
    rows.push_back(r);
  }
  const double rate = total ? double(ok) / total : 0;
  std::fprintf(o, "  all: %ld / %ld paths (%.1f %%), median of the medians %.1f ms, %ld colliding with the true geometry\n", ok, total,
               100 * rate, stats(medians).median, colliding);
  const json out = {{"benchmark", "scanned"}, {"homes", rows}, {"success_rate", rate}, {"plan_median_ms", stats(medians).median},
                    {"paths_colliding", colliding}, {"targets", {{"success_rate", 0.99}, {"plan_median_ms", 50}, {"paths_colliding", 0}}}};
  if (!json_path.empty()) writeJson(json_path, out);
  return rate >= 0.99 && colliding == 0 ? 0 : 1;
}

}  // namespace chore::cli
