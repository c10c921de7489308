// The `chore` command. Exit codes: 0 ok, 1 mission/run failed, 2 usage or input error.
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bench.hpp"
#include "chore/home.hpp"
#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "cli_util.hpp"
#include "chore/model.hpp"
#include "params.hpp"
#include "home_cmd.hpp"
#include "inspect.hpp"
#include "mission_cmd.hpp"
#include "replay.hpp"
#include "sim.hpp"

using namespace chore;
using namespace chore::cli;
using nlohmann::json;

namespace {

const char* kTopHelp =
    "chore - household chores with whole-body impedance control of a wheeled humanoid\n"
    "\n"
    "usage: chore COMMAND [options]\n"
    "\n"
    "commands:\n"
    "  run \"COMMAND\"    a whole mission: \"wipe the window\", \"sweep the floor\", ... (chore run --help)\n"
    "  sim SCENARIO     simulate plant + controller on simulated time (chore sim --help)\n"
    "  model dump       dynamics of the robot model at a configuration, as JSON\n"
    "  bench NAME       benchmarks (chore bench --help)\n"
    "  campaign         missions over homes x chores x seeds x faults, on all cores or Slurm (--help)\n"
    "  kb COMMAND       the object knowledge base (chore kb --help)\n"
    "  home generate|check|show  home descriptions: make one, check chore can work there, draw it\n"
    "  scene build|show the home as an OctoMap (chore scene --help)\n"
    "  plan base|place|tool  platform paths, base placement, tool paths (chore plan --help)\n"
    "  inspect LOG      a mission's timeline, key figures, HTML report (chore inspect --help)\n"
    "  replay LOG       re-drive the executive from a mission log and check it (chore replay --help)\n"
    "  diff LOG_A LOG_B compare two missions, most important difference first (chore diff --help)\n"
    "  serve            the executive as a long-lived LCM service (chore serve --help)\n"
    "  send \"COMMAND\"   submit a command to chore serve and follow it (chore send --help)\n"
    "  up, down         start plant, controller, planner and executive as processes; stop them\n"
    "  node controller|plant|planner  one component as its own process (chore node --help)\n"
    "\n"
    "Every command takes --help and --json FILE (- for stdout).\n"
    "Exit codes: 0 ok, 1 run failed, 2 usage or input error.\n";

const char* kSimHelp =
    "usage: chore sim SCENARIO [--duration S] [--set key=value]... [--json FILE|-] [--log FILE]\n"
    "                          [--faults SETTING] [--urdf FILE] [--quiet]\n"
    "       chore sim --list          scenarios\n"
    "       chore sim --list-params   parameters for --set, with units and defaults\n"
    "\n"
    "Runs the controller and plant nodes in one process on memq:// at 1 kHz simulated time,\n"
    "prints progress and a summary; --json writes {scenario, params, series, summary},\n"
    "--log records every LCM message stamped with simulation time (an LCM log file).\n"
    "--faults SETTING injects faults as chore run --faults does (a preset, a JSON file or object):\n"
    "lost, late, duplicated, reordered or corrupted messages between the nodes, sensor noise and\n"
    "bias, plant masses off (world offsets need a home: chore run); the JSON records the setting\n"
    "and what the transport did.\n"
    "Exit: 0 the run ran, 1 it diverged (non-finite control output) or its controller ran fewer\n"
    "than 90 % of the cycles (the JSON's success and failure say so), 2 bad input.\n";

const char* kModelHelp =
    "usage: chore model dump [--q v1,v2,...|--random SEED] [--qd v1,v2,...] [--urdf FILE] [--json FILE|-]\n"
    "\n"
    "Prints the model's dynamics at q, qd as JSON: dofs, q, qd, M, g, c (= C(q,qd) qd),\n"
    "J.right, J.left (6 x n, world frame at the TCP, linear rows first), urdf, urdf_joints,\n"
    "coupling (A with q_urdf = A q). Without --json the JSON goes to stdout.\n";

json matrixJson(const MatrixX& M) {
  json a = json::array();
  for (int i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (int j = 0; j < M.cols(); ++j) r.push_back(M(i, j));
    a.push_back(r);
  }
  return a;
}

json vectorJson(const VectorX& v) { return json(std::vector<double>(v.data(), v.data() + v.size())); }

int cmdSim(int argc, char** argv) {
  SimRequest req;
  std::string json_path;
  bool list = false, list_params = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kSimHelp;
      return 0;
    } else if (a == "--list") {
      list = true;
    } else if (a == "--list-params") {
      list_params = true;
    } else if (a == "--duration") {
      req.duration = parseSeconds(a, needValue(i, argc, argv), 1e-3, 1e6);
    } else if (a == "--set") {
      req.sets.push_back(needValue(i, argc, argv));
    } else if (a.rfind("--set=", 0) == 0) {
      req.sets.push_back(a.substr(6));
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--log") {
      req.log_path = needValue(i, argc, argv);
    } else if (a == "--urdf") {
      req.urdf = needValue(i, argc, argv);
    } else if (a == "--faults") {
      req.faults = needValue(i, argc, argv);
    } else if (a == "--quiet") {
      req.progress = false;
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore sim: unknown option '" + a + "' (see chore sim --help)");
    } else if (req.scenario.empty()) {
      req.scenario = a;
    } else {
      throw UsageError("chore sim: one scenario at a time, got '" + req.scenario + "' and '" + a + "'");
    }
  }
  if (list || list_params) {
    FILE* out = json_path == "-" ? stderr : stdout;  // stdout carries the JSON then
    json j = json::array();
    if (list) {
      for (const auto& s : scenarios()) {
        std::fprintf(out, "%-22s %5.1f s  %s\n", s.name.c_str(), s.duration, s.description.c_str());
        j.push_back({{"name", s.name}, {"duration_s", s.duration}, {"description", s.description}});
      }
    } else {
      SimParams p;
      std::fprintf(out, "%-36s %-10s %-22s %s\n", "key", "unit", "default", "meaning");
      for (const auto& pi : paramRegistry()) {
        std::fprintf(out, "%-36s %-10s %-22s %s\n", pi.key.c_str(), pi.unit.c_str(), formatValue(p, pi).c_str(), pi.help.c_str());
        j.push_back({{"key", pi.key}, {"unit", pi.unit}, {"default", formatValue(p, pi)}, {"meaning", pi.help}});
      }
      std::fprintf(out, "(scenarios change some defaults; `chore sim NAME --json -` shows the values used)\n");
    }
    if (!json_path.empty()) writeJson(json_path, {{list ? "scenarios" : "params", j}});
    return 0;
  }
  if (req.scenario.empty()) throw UsageError("chore sim: which scenario? (chore sim --list)");
  const json r = runSim(req);
  if (!json_path.empty()) writeJson(json_path, r);
  (json_path == "-" ? std::cerr : std::cout) << summaryTable(r);
  if (r.contains("failure")) {
    std::cerr << "chore sim: " << r["failure"].get<std::string>() << "\n";
    return 1;
  }
  return 0;
}

int cmdModel(int argc, char** argv) {
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    std::cout << kModelHelp;
    return argc < 3 ? 2 : 0;
  }
  if (std::string(argv[2]) != "dump") throw UsageError("chore model: unknown subcommand '" + std::string(argv[2]) + "' (dump)");
  std::string urdf, json_path = "-";
  std::vector<double> qv, qdv;
  long seed = -1;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kModelHelp;
      return 0;
    } else if (a == "--q") {
      qv = parseNumberList("--q", needValue(i, argc, argv));
    } else if (a == "--qd") {
      qdv = parseNumberList("--qd", needValue(i, argc, argv));
    } else if (a == "--random") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      seed = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || seed < 0) throw UsageError("--random: expects a seed >= 0, got '" + v + "'");
    } else if (a == "--urdf") {
      urdf = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore model dump: unknown option '" + a + "'");
    }
  }
  const Model m = loadUrdf(urdf.empty() ? defaultUrdfPath() : urdf);
  VectorX q = VectorX::Zero(m.nq), qd = VectorX::Zero(m.nq);
  if (seed >= 0) {
    std::mt19937 rng(static_cast<unsigned>(seed));
    for (int i = 0; i < m.nq; ++i) {
      const double lo = std::max(m.lower[i], i < m.n_base ? -2.0 : -M_PI), hi = std::min(m.upper[i], i < m.n_base ? 2.0 : M_PI);
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
      qd[i] = std::uniform_real_distribution<double>(-1, 1)(rng);
    }
  }
  if (!qv.empty()) {
    if (static_cast<int>(qv.size()) != m.nq) throw UsageError("--q: expects " + std::to_string(m.nq) + " values, got " + std::to_string(qv.size()));
    q = Eigen::Map<VectorX>(qv.data(), m.nq);
  }
  if (!qdv.empty()) {
    if (static_cast<int>(qdv.size()) != m.nq) throw UsageError("--qd: expects " + std::to_string(m.nq) + " values, got " + std::to_string(qdv.size()));
    qd = Eigen::Map<VectorX>(qdv.data(), m.nq);
  }
  Data d(m);
  json j;
  j["dofs"] = m.coord_name;
  j["q"] = vectorJson(q);
  j["qd"] = vectorJson(qd);
  j["M"] = matrixJson(crba(m, d, q));
  j["g"] = vectorJson(computeGravity(m, d, q));
  j["c"] = vectorJson(computeCoriolis(m, d, q, qd));
  forwardKinematics(m, d, q);
  for (const char* side : {"right", "left"}) {
    const int f = m.frameId(std::string(side) + "_tcp");
    if (f < 0) continue;
    MatrixX J(6, m.nq);
    frameJacobian(m, d, f, J);
    j[std::string("J.") + side] = matrixJson(J);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, f, R, p);
    j[std::string("tcp_pos.") + side] = {p.x(), p.y(), p.z()};
  }
  j["urdf"] = m.urdf_path;
  j["urdf_joints"] = m.joint_name;
  j["coupling"] = matrixJson(m.A);
  j["armature"] = vectorJson(m.armature);
  writeJson(json_path, j);
  return 0;
}

}  // namespace

namespace {
// An error ends the command: the message on stderr, and where --json names a file (or - for
// stdout) the same there, so that a machine reading the JSON learns why there is no result.
int fail(int argc, char** argv, const std::string& message, int code) {
  std::cerr << "chore: " << message << "\n";
  std::string json_path;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--json") json_path = argv[i + 1];
  if (!json_path.empty()) {
    try {
      writeJson(json_path, {{"success", false}, {"error", message}, {"exit_code", code}});
    } catch (const std::exception&) {  // the message above stands
    }
  }
  return code;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) {
      std::cerr << kTopHelp;
      return 2;
    }
    const std::string cmd = argv[1];
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
      std::cout << kTopHelp;
      return 0;
    }
    if (cmd == "--version") {
      std::cout << "chore 0.1.0\n";
      return 0;
    }
    if (cmd == "run") return cmdRun(argc, argv);
    if (cmd == "sim") return cmdSim(argc, argv);
    if (cmd == "model") return cmdModel(argc, argv);
    if (cmd == "bench") return cmdBench(argc, argv);
    if (cmd == "campaign") return cmdCampaign(argc, argv);
    if (cmd == "kb") return cmdKb(argc, argv);
    if (cmd == "scene") return cmdScene(argc, argv);
    if (cmd == "home") return cmdHome(argc, argv);
    if (cmd == "plan") return cmdPlan(argc, argv);
    if (cmd == "node") return cmdNode(argc, argv);
    if (cmd == "serve") return cmdServe(argc, argv);
    if (cmd == "inspect") return cmdInspect(argc, argv);
    if (cmd == "replay") return cmdReplay(argc, argv);
    if (cmd == "diff") return cmdDiff(argc, argv);
    if (cmd == "send") return cmdSend(argc, argv);
    if (cmd == "up") return cmdUp(argc, argv);
    if (cmd == "down") return cmdDown(argc, argv);
    throw UsageError("unknown command '" + cmd + "' (see chore --help)");
  } catch (const UsageError& e) {
    return fail(argc, argv, e.what(), 2);
  } catch (const planner::PlannerError& e) {
    return fail(argc, argv, e.what(), e.kind == planner::PlannerError::Input ? 2 : 1);
  } catch (const kb::KbError& e) {
    return fail(argc, argv, e.what(), 2);
  } catch (const ModelError& e) {
    return fail(argc, argv, e.what(), 2);
  } catch (const home::HomeError& e) {
    return fail(argc, argv, e.what(), 2);
  } catch (const std::exception& e) {
    return fail(argc, argv, std::string("failed: ") + e.what(), 1);
  }
}
