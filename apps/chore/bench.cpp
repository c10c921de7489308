#include "bench.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "alloc_counter.hpp"
#include "bench_planner.hpp"
#include "cli_util.hpp"
#include "chore/controller.hpp"
#include "chore/self_collision.hpp"
#include "chore/plant.hpp"
#include "params.hpp"
#include "mission_cmd.hpp"
#include "home_cmd.hpp"
#include "replay.hpp"
#include "sim.hpp"
#include "chore/home_world.hpp"
#include "chore/planner.hpp"
#include <random>
#include <sys/resource.h>
#include <unistd.h>

namespace chore::cli {

using nlohmann::json;

Stats stats(std::vector<double> v) {
  if (v.empty()) return {NAN, NAN, NAN, NAN, NAN};
  std::sort(v.begin(), v.end());
  auto at = [&](double f) { return v[std::min(v.size() - 1, static_cast<size_t>(f * (v.size() - 1)))]; };
  double s = 0;
  for (double x : v) s += x;
  return {at(0.5), at(0.99), at(0.999), v.back(), s / v.size()};
}

json statsJson(const Stats& s) {
  return {{"median", s.median}, {"p99", s.p99}, {"p99_9", s.p999}, {"max", s.max}, {"mean", s.mean}};
}

namespace {

const char* kBenchHelp =
    "usage: chore bench controller [--json FILE|-] [--cycles N]\n"
    "       chore bench controller-core [--json FILE|-] [--cycles N] [--gbench]\n"
    "       chore bench planner [--map FILE] [--home FILE] [--pairs N] [--short-way N] [map options] [--seed N] [--log FILE]\n"
    "                           [--json FILE|-]\n"
    "       chore bench scanned [--homes FILE,...] [--seeds A-B] [--pairs N] [--step RAD] [--out DIR] [--json FILE|-]\n"
    "       chore bench mission [--cpu fastest|any|N] [--home FILE] [--json FILE|-]\n"
    "       chore bench logs [--json FILE|-]\n"
    "       chore bench homes [--seeds A-B] [--homes FILE,...] [--chores A,B] [--jobs N] (chore bench homes --help)\n"
    "\n"
    "planner: base paths between --pairs (20) pairs of seeded random free poses in a map: --map FILE,\n"
    "read as the map options say (chore plan --help), else the home's belief or solids (--home FILE,\n"
    "default the built-in home); the map's load time, memory and leaves, success, planning time\n"
    "and state-check time. With the home known (no --map, or --home with it: the map is then that\n"
    "home's) every path is re-checked against the home's solids every 1 cm with the robot's\n"
    "footprint without margin (truth.paths_colliding). How far paths turn beyond the short way, and\n"
    "how many turn the long way round (turn.long_way); --short-way N searches the short way first,\n"
    "N iterations a solve (0, the default: SE(2) alone). Exit 0 with >= 99 % success and none colliding.\n"
    "\n"
    "scanned: each home (--homes FILE,..., and one generated per --seeds; default: the built-in home\n"
    "and generated homes 1-10) scanned as chore scene scan does (--step 0.01 rad, 1 cm noise, into\n"
    "--out DIR), then planner on its scan with --pairs (100) pairs and the home as the truth.\n"
    "\n"
    "mission: \"wipe the kitchen window\" and \"clean the mug\", five runs each, and \"sweep the\n"
    "floor\" (about 45 s a run), three, in the built-in home (--home FILE: wipe_window, clean_mug and\n"
    "sweep_floor on the first object of each class that home has); each a chore run process of its\n"
    "own; per mission the\n"
    "median run's wall time, real-time factor (simulated over wall time, planning included),\n"
    "planning time and peak resident memory. Also each CPU's\n"
    "speed (a plant step pinned to it, before and after the runs: plant_step_us_per_cpu) and the\n"
    "CPU each run's simulation ran on (runs[].cpu_share): vCPUs of one machine can differ.\n"
    "--cpu: where each run's 1 kHz loop runs (chore run --cpu): fastest (default), the CPU whose\n"
    "plant step measured fastest just before the run (runs[].plant_step_us_per_cpu,\n"
    "runs[].cpu_pinned; planning keeps every CPU); any, where the kernel places it; or CPU N.\n"
    "\n"
    "logs: a ~10 minute window mission recorded, then inspected and replayed three times each:\n"
    "median wall time of chore inspect, median speed of chore replay (and whether identical).\n"
    "\n"
    "controller: the full whole-body cycle with the default hierarchy of Fig. 6.3 (7 levels:\n"
    "strong and weak self- and environment-collision fields, torso workspace, singularity\n"
    "avoidance, end stops, torso impedance, joint damping) around a right-TCP Cartesian\n"
    "impedance with a tool, a table and a wall next to the robot, closed loop through a 0.2 m\n"
    "reference step. Per-cycle median, p99, p99.9, max; the median of every stage; heap\n"
    "allocations per cycle; bytes allocated to build and configure the controller.\n"
    "\n"
    "controller-core: the 1 kHz loop of the full robot (22 coordinates, right-TCP Cartesian\n"
    "impedance with Double Diagonalization, platform admittance with coupling compensation,\n"
    "gravity compensation) and the plant step (RK4 with contacts and a tool), closed loop on\n"
    "the `step` scenario. Prints per-cycle median, p99, p99.9 and max in microseconds, and heap\n"
    "allocations per cycle (malloc calls counted). --gbench also runs the Google Benchmark\n"
    "micro-benchmarks of the dynamics algorithms.\n"
    "\n"
    "planner: base paths between 20 seeded random free poses of the map (built-in home by\n"
    "default), each to the next; success rate, median and p90 planning time including\n"
    "simplification, robot-vs-octree state-check time; then OMPL's Benchmark of RRTConnect,\n"
    "PRM*, BIT* and Informed RRT* on one query, saved in OMPL's log format (--log, default\n"
    "planner_benchmark.log).\n";

// A closed-loop rig without LCM: what the nodes do in their handlers.
struct Rig {
  Model model;
  Plant plant;
  WholeBodyController ctrl;
  VectorX q0;
  Eigen::Vector3d p0;
  Eigen::Quaterniond r0;
  ControllerConfig cfg;

  static PlantParams plantParams() { return PlantParams{}; }
  Rig() : model(loadUrdf(defaultUrdfPath())), plant(model, plantParams()), ctrl(model) {
    Tool tool;
    tool.mass = 0.3;
    tool.com = Eigen::Vector3d(0.06, 0, 0);
    tool.tip = Eigen::Vector3d(0.12, 0, 0);
    tool.tip_radius = 0.03;
    plant.attachTool(kRight, tool);
    Surface floor;
    floor.name = "floor";
    plant.addSurface(floor);
    q0 = homePosture(model);
    plant.setState(q0, VectorX::Zero(model.nq));
    Data d(model);
    forwardKinematics(model, d, q0);
    Eigen::Matrix3d R;
    framePose(model, d, model.frameId("right_tcp"), R, p0);
    r0 = Eigen::Quaterniond(R);
    CartesianTaskConfig t;
    t.ref_pos = p0;
    t.ref_quat = r0;
    cfg.cartesian.push_back(t);
    cfg.tool_mass[kRight] = 0.3;
    cfg.tool_com[kRight] = tool.com;
    cfg.tool_tip[kRight] = Eigen::Vector3d(0.15, 0, 0);
    p0 += R * cfg.tool_tip[kRight];
    cfg.cartesian[0].ref_pos = p0;
    std::string why;
    if (!ctrl.configure(cfg, 0.0, q0, &why)) throw std::runtime_error(why);
  }
  void stepReference(double t) {
    ControllerConfig c = cfg;
    c.cartesian[0].ref_pos = p0 + Eigen::Vector3d(0.2, 0, 0);
    std::string why;
    ctrl.configure(c, t, plant.q(), &why);
  }
  void cycle() {
    const ControllerOutput& o = ctrl.update(plant.time(), plant.q(), plant.qd());
    plant.setCommand(o.tau, o.base_vel, o.base_acc);
    plant.step();
  }
};

void BM_ControllerUpdate(benchmark::State& st) {
  Rig rig;
  for (int k = 0; k < 200; ++k) rig.cycle();
  rig.stepReference(rig.plant.time());
  for (auto _ : st) {
    const ControllerOutput& o = rig.ctrl.update(rig.plant.time(), rig.plant.q(), rig.plant.qd());
    benchmark::DoNotOptimize(o.tau.data());
  }
}
void BM_PlantStep(benchmark::State& st) {
  Rig rig;
  const ControllerOutput& o = rig.ctrl.update(0, rig.plant.q(), rig.plant.qd());
  rig.plant.setCommand(o.tau, o.base_vel, o.base_acc);
  for (auto _ : st) {
    rig.plant.step();
    if (rig.plant.time() > 1.0) rig.plant.setState(rig.q0, VectorX::Zero(rig.model.nq));
  }
}
void BM_Crba(benchmark::State& st) {
  Rig rig;
  Data d(rig.model);
  for (auto _ : st) benchmark::DoNotOptimize(crba(rig.model, d, rig.q0).data());
}
void BM_ForwardKinematics(benchmark::State& st) {
  Rig rig;
  Data d(rig.model);
  for (auto _ : st) {
    forwardKinematics(rig.model, d, rig.q0);
    benchmark::DoNotOptimize(d.op.back().data());
  }
}
void BM_Rnea(benchmark::State& st) {
  Rig rig;
  Data d(rig.model);
  const VectorX v = VectorX::Constant(rig.model.nq, 0.3), a = VectorX::Constant(rig.model.nq, 0.1);
  for (auto _ : st) benchmark::DoNotOptimize(rnea(rig.model, d, rig.q0, v, a).data());
}
void BM_ForwardDynamicsPrescribedBase(benchmark::State& st) {
  Rig rig;
  Data d(rig.model);
  const VectorX v = VectorX::Constant(rig.model.nq, 0.3), tau = VectorX::Zero(rig.model.nq);
  const Eigen::Vector3d ab(0.1, 0, 0);
  for (auto _ : st) benchmark::DoNotOptimize(forwardDynamicsPrescribed(rig.model, d, rig.q0, v, tau, 3, ab).data());
}

}  // namespace

int benchController(long cycles, const std::string& json_path) {
  const uint64_t b0 = heapBytesAllocated();
  Rig rig;
  std::vector<CartesianTaskConfig> cart = rig.cfg.cartesian;
  ControllerConfig c = defaultHierarchy(rig.model, cart);
  c.tool_mass = rig.cfg.tool_mass;
  c.tool_com = rig.cfg.tool_com;
  c.tool_tip = rig.cfg.tool_tip;
  // a table in front of the right hand and a wall behind the robot's left
  c.obstacles.push_back({"table", rig.p0 + Eigen::Vector3d(0.15, 0, -0.25), {0.4, 0.6, 0.02}, 0.0});
  c.obstacles.push_back({"wall", Eigen::Vector3d(-0.6, 0.9, 1.0), {1.5, 0.05, 1.0}, 0.0});
  c.tau_mu = true;  // timed with it; the pass after without
  rig.cfg = c;
  std::string why;
  if (!rig.ctrl.configure(c, 0.0, rig.plant.q(), &why)) throw std::runtime_error(why);
  const uint64_t workspace_bytes = heapBytesAllocated() - b0;
  rig.ctrl.setProfiling(true);
  const size_t pairs = SelfCollision(rig.ctrl.model()).pairCount();
  std::vector<double> tc;
  std::array<std::vector<double>, 7> ts;
  tc.reserve(cycles);
  for (auto& v : ts) v.reserve(cycles);
  for (int k = 0; k < 500; ++k) rig.cycle();
  rig.stepReference(rig.plant.time());
  // the plant steps on the cycle's output; the transient restarts every 2 s so that the timed
  // cycles keep moving
  auto stepAndRestart = [&](const ControllerConfig& cc, long k, const ControllerOutput& o) {
    rig.plant.setCommand(o.tau, o.base_vel, o.base_acc);
    rig.plant.step();
    if ((k + 1) % 2000 == 0) {
      rig.plant.setState(rig.q0, VectorX::Zero(rig.model.nq));
      rig.ctrl.configure(cc, rig.plant.time(), rig.q0, &why);
      rig.stepReference(rig.plant.time());
    }
  };
  uint64_t allocs = 0;
  using clk = std::chrono::steady_clock;
  double dmin_self = INFINITY, dmin_env = INFINITY;
  for (long k = 0; k < cycles; ++k) {
    const uint64_t a0 = heapAllocations();
    const auto t0 = clk::now();
    const ControllerOutput& o = rig.ctrl.update(rig.plant.time(), rig.plant.q(), rig.plant.qd());
    const auto t1 = clk::now();
    allocs += heapAllocations() - a0;
    tc.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    for (int s = 0; s < 7; ++s) ts[s].push_back(o.stage_us[s]);
    dmin_self = std::min(dmin_self, o.d_min_self);
    dmin_env = std::min(dmin_env, o.d_min_env);
    stepAndRestart(c, k, o);
  }
  const Stats st = stats(tc);
  const auto& out_levels = rig.ctrl.output();
  json out;
  out["benchmark"] = "controller";
  out["cycles"] = cycles;
  out["levels"] = out_levels.n_levels;
  out["tasks"] = out_levels.tasks.size();
  out["self_collision_pairs"] = pairs;
  out["obstacles"] = c.obstacles.size();
  out["cycle_us"] = statsJson(st);
  json stages = json::object();
  std::printf("chore bench controller: %ld closed-loop cycles, default hierarchy (%d levels, %zu tasks),\n", cycles,
              out_levels.n_levels, out_levels.tasks.size());
  std::printf("  %zu self-collision pairs, %zu box obstacles, %d coordinates\n", pairs, c.obstacles.size(), rig.model.nq);
  std::printf("  %-36s %9s %9s %9s %9s\n", "[us]", "median", "p99", "p99.9", "max");
  std::printf("  %-36s %9.2f %9.2f %9.2f %9.2f\n", "full cycle", st.median, st.p99, st.p999, st.max);
  for (int s = 0; s < 7; ++s) {
    const Stats x = stats(ts[s]);
    stages[controllerStageNames()[s]] = statsJson(x);
    std::printf("  %-36s %9.2f %9.2f %9.2f %9.2f\n", controllerStageNames()[s], x.median, x.p99, x.p999, x.max);
  }
  out["stage_us"] = stages;
  out["allocations_per_cycle"] = double(allocs) / cycles;
  out["workspace_mb"] = workspace_bytes / 1e6;
  out["d_min_self"] = dmin_self;
  out["d_min_env"] = dmin_env;
  out["targets"] = {{"cycle_median_us", 100}, {"cycle_median_goal_us", 50}, {"cycle_p99_9_us", 300},
                    {"self_collision_median_us", 30}, {"allocations_per_cycle", 0}, {"workspace_mb", 20}};
  std::printf("  heap allocations per cycle %.3f; bytes allocated to build and configure %.2f MB (gross)\n",
              double(allocs) / cycles, workspace_bytes / 1e6);
  // the same cycles without tau_mu (5.60), right after: what the levels' Coriolis coupling costs
  {
    ControllerConfig c0 = c;
    c0.tau_mu = false;
    rig.cfg = c0;  // stepReference configures from it
    rig.plant.setState(rig.q0, VectorX::Zero(rig.model.nq));
    rig.ctrl.configure(c0, rig.plant.time(), rig.q0, &why);
    for (int k = 0; k < 500; ++k) rig.cycle();
    rig.stepReference(rig.plant.time());
    std::vector<double> t0c, h0;
    t0c.reserve(cycles), h0.reserve(cycles);
    for (long k = 0; k < cycles; ++k) {
      const auto t0 = clk::now();
      const ControllerOutput& o = rig.ctrl.update(rig.plant.time(), rig.plant.q(), rig.plant.qd());
      t0c.push_back(std::chrono::duration<double, std::micro>(clk::now() - t0).count());
      h0.push_back(o.stage_us[5]);
      stepAndRestart(c0, k, o);
    }
    const Stats a = stats(t0c), b = stats(h0), h1 = stats(ts[5]);
    out["without_tau_mu"] = {{"cycle_us", statsJson(a)}, {"hierarchy_us", statsJson(b)}};
    std::printf("  without tau_mu (5.60), the same cycles after: full cycle %.2f us median (%.2fx with it), hierarchy %.2f us "
                "(%.2fx)\n",
                a.median, st.median / a.median, b.median, h1.median / b.median);
  }
  std::printf("  closest self-collision pair %.3f m, closest obstacle %.3f m\n", dmin_self, dmin_env);
  if (!json_path.empty()) writeJson(json_path, out);
  return 0;
}

int benchPlanner(const PlannerBench& a, const std::string& json_path) {
  const json out = benchPlannerRun(a, true);
  if (!json_path.empty()) writeJson(json_path, out);
  const bool truth_ok = !out.contains("truth") || out["truth"]["paths_colliding"].get<long>() == 0;
  return out["success_rate"].get<double>() >= 0.99 && truth_ok ? 0 : 1;
}

namespace {
int benchControllerCore(long cycles, bool gbench, char* argv0, const std::string& json_path);
}  // namespace

int cmdBench(int argc, char** argv) {
  if (argc > 2 && std::string(argv[2]) == "homes") return cmdBenchHomes(argc, argv);
  std::string name, json_path, map_path, log_path, home_path, homes, out_dir = "bench_scanned";
  unsigned seed = 1;
  long pairs = 0;  // 0: 20 (planner), 100 (scanned)
  long short_way = 0;  // bench planner --short-way
  double step = 0.01;
  home::BeliefOptions read;
  std::vector<unsigned long long> seeds;
  bool seeds_given = false;
  long cycles = 20000;
  bool gbench = false;
  std::string cpu_mode = "fastest";
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kBenchHelp;
      return 0;
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--cycles") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      cycles = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || cycles < 100 || cycles > 10000000) throw UsageError("--cycles: expects 100 .. 1e7");
    } else if (a == "--gbench") {
      gbench = true;
    } else if (a == "--cpu") {
      cpu_mode = needValue(i, argc, argv);
    } else if (a == "--home") {
      home_path = needValue(i, argc, argv);
    } else if (mapReadOption(i, argc, argv, read)) {
    } else if (a == "--short-way") {
      const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
      if (v.size() != 1 || !(v[0] >= 0 && v[0] <= 1e6) || v[0] != std::floor(v[0])) throw UsageError("--short-way: expects iterations in [0, 1000000]");
      short_way = static_cast<long>(v[0]);
    } else if (a == "--pairs" || a == "--step") {
      const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
      if (a == "--pairs") {
        if (v.size() != 1 || !(v[0] >= 1 && v[0] <= 10000) || v[0] != std::floor(v[0])) throw UsageError("--pairs: expects a count in [1, 10000]");
        pairs = static_cast<long>(v[0]);
      } else {
        if (v.size() != 1 || !(v[0] >= 0.001 && v[0] <= 0.2)) throw UsageError("--step: expects radians in [0.001, 0.2]");
        step = v[0];
      }
    } else if (a == "--homes") {
      homes = needValue(i, argc, argv);
    } else if (a == "--out") {
      out_dir = needValue(i, argc, argv);
    } else if (a == "--seeds") {
      const auto [lo, hi] = parseSeedRange("--seeds", needValue(i, argc, argv));
      if (hi - lo >= 1000) throw UsageError("--seeds: at most 1000 seeds");
      for (long long k = lo; k <= hi; ++k) seeds.push_back(static_cast<unsigned long long>(k));
      seeds_given = true;
    } else if (a == "--map" || a == "--log" || a == "--seed") {
      const std::string v = needValue(i, argc, argv);
      if (a == "--map") map_path = v;
      if (a == "--log") log_path = v;
      if (a == "--seed") {
        char* end = nullptr;
        seed = static_cast<unsigned>(std::strtoul(v.c_str(), &end, 10));
        if (v.empty() || *end != '\0') throw UsageError("--seed: expects a non-negative integer");
      }
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore bench: unknown option '" + a + "'");
    } else if (name.empty()) {
      name = a;
    } else {
      throw UsageError("chore bench: one benchmark at a time");
    }
  }
  if (name.empty()) {
    std::cerr << kBenchHelp;
    return 2;
  }
  if (cpu_mode != "fastest" && name != "mission") throw UsageError("chore bench: --cpu is for chore bench mission");
  if (!home_path.empty() && name != "mission" && name != "planner")
    throw UsageError("chore bench: --home is for chore bench mission and planner (and bench homes)");
  if (name != "planner" && name != "controller" && name != "mission" && name != "logs" && name != "controller-core" && name != "scanned")
    throw UsageError("chore bench: unknown benchmark '" + name + "' (known: controller, controller-core, mission, logs, planner, scanned)");
  if (name != "planner" && (read.origin || read.floor_z || read.floor_clearance || read.unknown_occupied || read.speckle_voxels))
    throw UsageError("chore bench: the map options are for chore bench planner");
  if (name != "scanned" && (seeds_given || !homes.empty())) throw UsageError("chore bench: --seeds and --homes are for chore bench scanned (and bench homes)");
  PlannerBench pb;
  pb.map_path = map_path, pb.home_path = home_path, pb.read = read, pb.pairs = pairs ? pairs : 20, pb.seed = seed;
  pb.short_way = short_way;
  pb.ompl_log = log_path.empty() ? "planner_benchmark.log" : log_path;
  std::vector<std::string> home_files;
  if (name == "scanned") {
    home_files = splitList(homes);
    if (!seeds_given) {
      home_files.insert(home_files.begin(), "");  // the built-in home, and ten generated ones
      for (unsigned long long k = 1; k <= 10; ++k) seeds.push_back(k);
    }
    if (!seeds_given || !homes.empty())
      for (const auto& f : home_files) loadHomeFile(f);  // a bad one now, not after the others' scans
  }
  const auto run = [&](const std::string& json) {
    if (name == "planner") return benchPlanner(pb, json);
    if (name == "scanned") return benchScanned(home_files, seeds, pairs ? pairs : 100, step, out_dir, json);
    if (name == "controller") return benchController(cycles, json);
    if (name == "mission") return benchMission(json, cpu_mode, home_path);
    if (name == "logs") return benchLogs(json);
    return benchControllerCore(cycles, gbench, argv[0], json);
  };
  if (json_path != "-") return run(json_path);
  // --json -: stdout carries the JSON alone; the benchmark's text (its lines, Google
  // Benchmark's table) goes to stderr meanwhile, the JSON to a file shown once it is done
  char tmpl[] = "/tmp/chore_bench_json_XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) throw std::runtime_error("chore bench: cannot create a temporary file");
  close(fd);
  std::cout.flush();
  std::fflush(stdout);
  const int saved = dup(1);
  if (saved < 0) {
    unlink(tmpl);
    throw std::runtime_error("chore bench: cannot keep stdout aside");
  }
  dup2(2, 1);
  const auto restore = [&] {
    std::cout.flush();
    std::fflush(stdout);
    dup2(saved, 1);
    close(saved);
  };
  int rc;
  try {
    rc = run(tmpl);
  } catch (...) {
    restore();
    unlink(tmpl);
    throw;
  }
  restore();
  {
    std::ifstream in(tmpl);
    std::cout << in.rdbuf();
    std::cout.flush();
  }
  unlink(tmpl);
  return rc;
}

namespace {
int benchControllerCore(long cycles, bool gbench, char* argv0, const std::string& json_path) {
  Rig rig;
  std::vector<double> tc, tp;
  tc.reserve(cycles);
  tp.reserve(cycles);
  // warm up, then step the reference so the timed cycles include a transient
  for (int k = 0; k < 500; ++k) rig.cycle();
  rig.stepReference(rig.plant.time());
  uint64_t alloc_ctrl = 0, alloc_plant = 0;
  using clk = std::chrono::steady_clock;
  for (long k = 0; k < cycles; ++k) {
    const uint64_t a0 = heapAllocations();
    const auto t0 = clk::now();
    const ControllerOutput& o = rig.ctrl.update(rig.plant.time(), rig.plant.q(), rig.plant.qd());
    const auto t1 = clk::now();
    const uint64_t a1 = heapAllocations();
    rig.plant.setCommand(o.tau, o.base_vel, o.base_acc);
    rig.plant.step();
    const auto t2 = clk::now();
    const uint64_t a2 = heapAllocations();
    alloc_ctrl += a1 - a0;
    alloc_plant += a2 - a1;
    tc.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    tp.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
  }
  const Stats sc = stats(tc), sp = stats(tp);
  json out;
  out["benchmark"] = "controller-core";
  out["cycles"] = cycles;
  out["nq"] = rig.model.nq;
  out["controller_cycle_us"] = statsJson(sc);
  out["plant_step_us"] = statsJson(sp);
  out["allocations_per_cycle"] = {{"controller", double(alloc_ctrl) / cycles}, {"plant", double(alloc_plant) / cycles}};
  out["targets"] = {{"controller_cycle_median_us", 20}, {"plant_step_median_us", 20}, {"allocations_per_cycle", 0}};
  std::printf("chore bench controller-core: %ld closed-loop cycles, %d coordinates\n", cycles, rig.model.nq);
  std::printf("  %-34s %9s %9s %9s %9s\n", "stage [us]", "median", "p99", "p99.9", "max");
  std::printf("  %-34s %9.2f %9.2f %9.2f %9.2f\n", "controller (dyn+impedance+adm)", sc.median, sc.p99, sc.p999, sc.max);
  std::printf("  %-34s %9.2f %9.2f %9.2f %9.2f\n", "plant step (RK4, contacts)", sp.median, sp.p99, sp.p999, sp.max);
  std::printf("  heap allocations per cycle: controller %.3f, plant %.3f\n", double(alloc_ctrl) / cycles,
              double(alloc_plant) / cycles);
  if (gbench) {
    benchmark::RegisterBenchmark("controller_update", BM_ControllerUpdate);
    benchmark::RegisterBenchmark("plant_step", BM_PlantStep);
    benchmark::RegisterBenchmark("forward_kinematics", BM_ForwardKinematics);
    benchmark::RegisterBenchmark("crba", BM_Crba);
    benchmark::RegisterBenchmark("rnea", BM_Rnea);
    benchmark::RegisterBenchmark("forward_dynamics_prescribed_base", BM_ForwardDynamicsPrescribedBase);
    int bargc = 1;
    char* bargv[] = {argv0, nullptr};
    benchmark::Initialize(&bargc, bargv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
  }
  if (!json_path.empty()) writeJson(json_path, out);
  return 0;
}
}  // namespace

}  // namespace chore::cli
