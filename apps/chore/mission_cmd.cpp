// `chore run`, `chore bench mission` and the mission's summary for people.
#include "mission_cmd.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <deque>
#include <functional>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_set>

#include "chore/home_world.hpp"
#include "chore/knowledge.hpp"
#include "chore/model.hpp"
#include "chore/plan_api.hpp"
#include "chore/plant.hpp"
#include "cli_util.hpp"
#include "replay.hpp"
#include "sim_host.hpp"
#include "sim_world.hpp"

namespace chore::cli {

using nlohmann::json;
using Eigen::Vector3d;


namespace {
// A fault injection's sim time: a number of seconds in (0, 1e6] (1e308 was taken and never came)
double faultTime(const std::string& flag, const std::string& v) {
  const double t = parseSeconds(flag, v, -INFINITY, INFINITY);
  if (!(t > 0 && t <= 1e6)) throw UsageError(flag + ": expects a sim time in (0, 1000000] s");
  return t;
}
const std::string kRunHelp =
    "usage: chore run \"COMMAND\" [--seed N] [--log FILE] [--json FILE|-] [--kb FILE] [--home FILE] [--map FILE]\n"
    "                 [--variant NAME] [--quiet] [--kill-controller-at S] [--pull-tool-at S]\n"
    "                 [--snag-tool-at S] [--integrator heun|rk4] [--cpu N] [--set NAME.PARAM=VALUE]...\n"
    "                 [--log-rate HZ] [--faults PRESET|FILE|JSON]\n"
    "\n"
    "Runs a whole mission in one process on the embedded defaults: in-process LCM (memq://), the\n"
    "SQLite knowledge base, the built-in home (--home FILE: another home description; its objects\n"
    "are the targets, its solids the simulated world and, unless it names a belief or --map is\n"
    "given, the planner's map), the simulated robot. COMMAND is a household phrase:\n"
    "\"wipe the window\", \"wipe the kitchen window\", \"sweep the floor\", \"clean the mug\".\n"
    "The chore's plan template (fetch tool, drive, place base, approach, execute, retreat, stow\n"
    "tool) runs on simulated time; progress goes to stderr, a summary to stdout, --json writes\n"
    "success, phases, detections, replans, coverage, max_contact_force, sim_time_s, wall_time_s.\n"
    "--log records every LCM message, stamped with sim time (about 72 MB a simulated minute;\n"
    "--log-rate HZ keeps the 1 kHz robot state and joint command at HZ, everything else whole:\n"
    "at 50 Hz about 11 MB a minute, for chore inspect and the report; chore replay needs it\n"
    "whole). --variant NAME adds a variant of the home (--scene-variant is the same): the built-in home's blocked puts a chair by the kitchen\n"
    "window that the map does not know. --kill-controller-at S stops the controller node\n"
    "at sim time S (fault injection: the executive must report \"controller silent\").\n"
    "--pull-tool-at S pulls the tool off its surface at sim time S, 15 N for 3 s (fault injection:\n"
    "contact lost, the stiffness raised to its bound, then the base re-placed).\n"
    "--snag-tool-at S: from sim time S, the tool's next stroke catches, 60 N against its way for\n"
    "6 s (fault injection: the path waits for the lagging tool, a local minimum, the base re-placed).\n"
    "--integrator: the simulated robot's integration method, Heun's (default, two dynamics\n"
    "evaluations a step) or classic RK4 (four; the reference the default was checked against).\n"
    "--cpu N pins the 1 kHz loop (executive, controller and plant nodes) to CPU N, as a real-time\n"
    "deployment gives its control loop a core; planning keeps every CPU (chore bench mission\n"
    "pins each run to the CPU that measured fastest just before it).\n"
    "--set NAME.PARAM=VALUE (repeatable) runs on a copy of the knowledge base with that edit, as\n"
    "chore kb set would make it (its units and checks); the knowledge base itself is not changed,\n"
    "and the result (kb_edits) and the log record the edits, so chore replay makes the same copy.\n"
    "--faults injects faults into the simulated world: a preset, a JSON file or a JSON object with\n"
    "any of transport (per channel: drop, duplicate, corrupt, reorder probabilities, delay_ms [min,\n"
    "max], after_s, until_s), sensors (q_noise, qd_noise, q_bias, ft_force_noise_N, ft_force_bias_N,\n"
    "ft_torque_noise_Nm, ft_torque_bias_Nm), world ([{object (or target), offset_m [x,y,z] or\n"
    "distance_m, yaw_rad}]: the world differs from the home description), masses ({error}: the\n"
    "plant's link masses off by up to that fraction), planner ({no_answer, delay_s [min, max],\n"
    "crash_at_s}) and seed (default 0: the mission's). The result and the log record them (faults,\n"
    "and transport: what each channel lost). Presets:\n" + std::string(kFaultPresetHelp) +
    "The plant counts its safety limits (plant_safety): torque-rate violations (1 Nm/ms), torque\n"
    "limits, command timeouts (50 ms: the base stops).\n"
    "Exit: 0 done, 1 mission failed (with the reason), 2 bad command or input.\n";
}  // namespace

void printMissionSummary(FILE* out, const json& r) {
  std::fprintf(out, "mission \"%s\": %s%s\n", r["command"].get<std::string>().c_str(), r["success"].get<bool>() ? "done" : "FAILED: ",
              r["success"].get<bool>() ? "" : r["reason"].get<std::string>().c_str());
  std::fprintf(out, "  chore %s on %s, %zu phases, %zu detections, %d replans\n", r["chore"].get<std::string>().c_str(),
              r["target"].get<std::string>().c_str(), r["phases"].size(), r["detections"].size(), r["replans"].get<int>());
  for (const auto& p : r["phases"]) {
    // a phase's body contacts, the strongest three
    std::string contacts;
    if (p.contains("contact_peaks_N") && p["contact_peaks_N"].is_object()) {
      std::vector<std::pair<double, std::string>> pk;
      for (const auto& [v, f] : p["contact_peaks_N"].items()) pk.emplace_back(f.get<double>(), v);
      std::sort(pk.rbegin(), pk.rend());
      for (size_t i = 0; i < pk.size() && i < 3; ++i) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "%s%s %.0f N", i ? ", " : "  body contact peaks: ", pk[i].second.c_str(), pk[i].first);
        contacts += buf;
      }
    }
    std::fprintf(out, "    %-10s %-6s %7.2f .. %7.2f s%s\n", p["name"].get<std::string>().c_str(), p["status"].get<std::string>().c_str(),
                p["start_s"].get<double>(), p["end_s"].get<double>(), contacts.c_str());
  }
  for (const auto& d : r["detections"])
    std::fprintf(out, "    detection at %7.2f s: %s\n", d["t"].get<double>(), eventInWords(d["type"].get<std::string>(), d["detail"]).c_str());
  std::string limit;
  if (r.contains("force_limit") && r["force_limit"].is_number() && r.contains("force_limit_kept") && r["force_limit_kept"].is_boolean()) {
    char buf[80];
    std::snprintf(buf, sizeof buf, " (limit %g N + 5 %%: %s)", r["force_limit"].get<double>(), r["force_limit_kept"].get<bool>() ? "kept" : "EXCEEDED");
    limit = buf;
  }
  std::fprintf(out, "  coverage %.1f %%, max contact force %.2f N%s, sim time %.1f s, wall time %.1f s (%.0fx real time)%s\n",
              100 * r["coverage"].get<double>(), r["max_contact_force"].get<double>(), limit.c_str(), r["sim_time_s"].get<double>(),
              r["wall_time_s"].get<double>(), r["real_time_factor"].get<double>(),
              r.contains("plant_integrator") ? (", plant " + r["plant_integrator"].get<std::string>()).c_str() : "");
}

namespace {
// The CPU a process's main thread last ran on (/proc/PID/stat, field 39), -1 if unknown.
int lastCpu(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return -1;
  const size_t close = line.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return -1;
  std::istringstream rest(line.substr(close + 1));
  std::string field;
  for (int k = 3; k <= 39 && rest >> field; ++k)
    if (k == 39) return std::atoi(field.c_str());
  return -1;
}

// How fast each CPU this process may use runs the simulation's dynamics now: the median of 7
// batches of 300 plant steps (the mission's robot and plant, holding its home posture under
// gravity compensation), the calling thread pinned to each CPU in turn.
std::map<int, double> plantStepUsPerCpu() {
  std::map<int, double> out;
  cpu_set_t all;
  CPU_ZERO(&all);
  if (sched_getaffinity(0, sizeof(all), &all) != 0) return out;
  const Model model = loadUrdf(defaultUrdfPath());
  Data data(model);
  const VectorX q0 = homePosture(model);
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &all)) continue;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(c, &one);
    if (sched_setaffinity(0, sizeof(one), &one) != 0) continue;
    Plant plant(model, missionPlantParams());
    plant.setState(q0, VectorX::Zero(model.nq));
    const VectorX tau = computeGravity(model, data, q0);
    plant.setCommand(tau, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    for (int k = 0; k < 300; ++k) plant.step();  // warm up
    std::vector<double> us;
    for (int b = 0; b < 7; ++b) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < 300; ++k) plant.step();
      us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / 300);
    }
    std::nth_element(us.begin(), us.begin() + 3, us.end());
    out[c] = us[3];
  }
  sched_setaffinity(0, sizeof(all), &all);
  return out;
}

std::string fmt1(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

json cpuJson(const std::map<int, double>& m) {
  json j = json::object();
  for (const auto& [c, v] : m) j[std::to_string(c)] = v;
  return j;
}

std::string cpuLine(const std::map<int, double>& m) {
  std::string s;
  char b[64];
  double lo = INFINITY, hi = 0;
  for (const auto& [c, v] : m) {
    std::snprintf(b, sizeof b, "%scpu%d %.1f us", s.empty() ? "" : ", ", c, v);
    s += b;
    lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (m.size() > 1) {
    std::snprintf(b, sizeof b, " (slowest/fastest %.2f)", hi / lo);
    s += b;
  }
  return s;
}
}  // namespace

int benchMission(const std::string& json_path, const std::string& cpu_mode, const std::string& home_path) {
  // each mission five times, the sweep (870 s simulated, ~45 s a run) three (this machine's speed
  // varies from run to run: now and then a run takes 30 % longer, seen with every build): the
  // median run counts; the real-time factor is simulated over wall time, planning included
  struct Bench {
    const char* cmd;
    int reps;
  };
  // in another home (--home) the chores by name, each on the first object of its class there, and
  // only those the home has an object for
  std::vector<Bench> missions = {{"wipe the kitchen window", 5}, {"clean the mug", 5}, {"sweep the floor", 3}};
  if (!home_path.empty()) {
    const std::shared_ptr<const home::Home> h_held = loadHomeFile(home_path);
    const home::Home& h = *h_held;
    missions.clear();
    for (const auto& [chore, cls, reps] : std::vector<std::tuple<const char*, const char*, int>>{
             {"wipe_window", "window", 5}, {"clean_mug", "mug", 5}, {"sweep_floor", "floor", 3}})
      if (!h.ofClass(cls).empty()) missions.push_back({chore, reps});
    if (missions.empty()) throw UsageError("home '" + h.name + "' has no object any of the benchmark's chores works on");
  }
  json runs = json::array(), medians = json::array();
  double worst_rtf = INFINITY, rss = 0;
  // on a knowledge base of its own, seeded with the embedded defaults: the user's edits (or a
  // database from an older version) neither change the figures nor break the benchmark
  char kb_dir[] = "/tmp/chore_bench_kb_XXXXXX";
  if (!mkdtemp(kb_dir)) throw std::runtime_error("chore bench mission: cannot create a temporary directory");
  const std::string kb_path = std::string(kb_dir) + "/kb.sqlite";
  struct Cleanup {
    std::string dir;
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  } cleanup{kb_dir};
  { kb::KnowledgeBase seeded(kb_path); }
  // this machine's vCPUs run the same code at different speeds, and the kernel places each run:
  // each CPU's speed now, and the CPU each run's simulation ran on, tell runs apart
  const std::map<int, double> speed_before = plantStepUsPerCpu();
  std::printf("chore bench mission: a plant step takes %s\n", cpuLine(speed_before).c_str());
  // where each run's loop runs (chore run --cpu): "fastest", the CPU whose plant step measured
  // fastest just before the run (a real-time deployment gives its loop a core; this machine's
  // vCPUs differ by up to 1.5x for minutes at a time); "any", where the kernel places it; or one
  int fixed_cpu = -1;
  if (cpu_mode != "fastest" && cpu_mode != "any") {
    char* end = nullptr;
    const long c = std::strtol(cpu_mode.c_str(), &end, 10);
    if (cpu_mode.empty() || *end != '\0' || !speed_before.count(static_cast<int>(c)))
      throw UsageError("--cpu: expects fastest, any or one of the CPUs this process may use (" + cpuLine(speed_before) + ")");
    fixed_cpu = static_cast<int>(c);
  }
  if (cpu_mode == "fastest") std::printf("  each run's 1 kHz loop pinned to the CPU fastest just before it (--cpu any: the kernel places it)\n");
  std::fflush(stdout);  // before the runs' lines on stderr
  for (const Bench& bm : missions) {
    const char* cmd = bm.cmd;
    const int kReps = bm.reps;
    std::vector<json> reps;
    for (int k = 0; k < kReps; ++k) {
      // in a process of its own, as `chore run`: its peak resident memory is the mission's
      std::map<int, double> probe;
      int pin = fixed_cpu;
      if (cpu_mode == "fastest") {
        probe = plantStepUsPerCpu();
        for (const auto& [c, us] : probe)
          if (pin < 0 || us < probe[pin]) pin = c;
      }
      const std::string pin_arg = std::to_string(pin);
      char tmpl[] = "/tmp/chore_bench_XXXXXX";
      const int fd = mkstemp(tmpl);
      if (fd < 0) throw std::runtime_error("chore bench mission: cannot create a temporary file");
      close(fd);
      const pid_t pid = fork();
      if (pid == 0) {
        const int devnull = open("/dev/null", O_WRONLY);
        if (devnull >= 0) dup2(devnull, 1), dup2(devnull, 2);
        std::vector<std::string> args = {"chore", "run", cmd, "--quiet", "--kb", kb_path, "--json", tmpl};
        if (pin >= 0) args.insert(args.end(), {"--cpu", pin_arg});
        if (!home_path.empty()) args.insert(args.end(), {"--home", home_path});
        std::vector<char*> av;
        for (auto& a : args) av.push_back(a.data());
        av.push_back(nullptr);
        execv("/proc/self/exe", av.data());
        _exit(127);
      }
      int status = 0;
      bool waited = false;
      std::map<int, int> on_cpu;  // every 20 ms: the CPU its main thread (the simulation) last ran on
      while (pid > 0) {
        const pid_t w = waitpid(pid, &status, WNOHANG);
        if (w == pid) {
          waited = true;
          break;
        }
        if (w < 0 && errno != EINTR) break;
        const int c = lastCpu(pid);
        if (c >= 0) ++on_cpu[c];
        usleep(20000);
      }
      if (pid < 0 || !waited || !WIFEXITED(status) || WEXITSTATUS(status) > 1) {
        std::string why = pid < 0 ? "cannot start it" : WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
                                                                             : "exit code " + std::to_string(WEXITSTATUS(status));
        try {
          std::ifstream in(tmpl);
          json r;
          in >> r;
          if (r.contains("reason")) why += ": " + r["reason"].get<std::string>();
        } catch (const std::exception&) {
        }
        unlink(tmpl);
        throw std::runtime_error(std::string("chore bench mission: chore run \"") + cmd + "\" did not complete (" + why + ")");
      }
      std::ifstream in(tmpl);
      json r;
      try {
        in >> r;
      } catch (const std::exception&) {
        unlink(tmpl);
        throw std::runtime_error(std::string("chore bench mission: no result from chore run \"") + cmd + "\"");
      }
      unlink(tmpl);
      int samples = 0, main_cpu = -1, main_n = 0;
      for (const auto& [c, n] : on_cpu) {
        samples += n;
        if (n > main_n) main_cpu = c, main_n = n;
      }
      json share = json::object();
      for (const auto& [c, n] : on_cpu) share[std::to_string(c)] = static_cast<double>(n) / samples;
      const json run = {{"command", cmd}, {"success", r["success"]}, {"sim_time_s", r["sim_time_s"]}, {"wall_time_s", r["wall_time_s"]},
                        {"real_time_factor", r["real_time_factor"]}, {"planning_wall_time_s", r["planning_wall_time_s"]},
                        {"simulation_real_time_factor", r["simulation_real_time_factor"]}, {"peak_rss_mb", r["peak_rss_mb"]},
                        {"reason", r.value("reason", "")}, {"coverage", r["coverage"]}, {"cpu_share", share},
                        {"cpu_pinned", pin >= 0 ? json(pin) : json(nullptr)}, {"plant_step_us_per_cpu", cpuJson(probe)}};
      runs.push_back(run);
      reps.push_back(run);
      rss = std::max(rss, r["peak_rss_mb"].get<double>());
      if (pin >= 0) {
        std::string speeds;  // the probe's figures, if any
        for (const auto& [c, us] : probe) speeds += (speeds.empty() ? "; a plant step just before: cpu" : ", cpu") + std::to_string(c) + " " + fmt1(us) + " us";
        std::fprintf(stderr, "  %s, run %d: %.1f s wall, %.1fx, pinned to cpu%d%s\n", cmd, k + 1, r["wall_time_s"].get<double>(),
                     r["real_time_factor"].get<double>(), pin, speeds.c_str());
      } else if (main_cpu >= 0)
        std::fprintf(stderr, "  %s, run %d: %.1f s wall, %.1fx, on cpu%d %.0f %% of the time\n", cmd, k + 1, r["wall_time_s"].get<double>(),
                     r["real_time_factor"].get<double>(), main_cpu, 100.0 * main_n / samples);
      else
        std::fprintf(stderr, "  %s, run %d: %.1f s wall, %.1fx\n", cmd, k + 1, r["wall_time_s"].get<double>(), r["real_time_factor"].get<double>());
    }
    std::sort(reps.begin(), reps.end(), [](const json& x, const json& y) { return x["wall_time_s"].get<double>() < y["wall_time_s"].get<double>(); });
    const json& m = reps[kReps / 2];
    medians.push_back(m);
    worst_rtf = std::min(worst_rtf, m["real_time_factor"].get<double>());
    std::printf("chore bench mission: \"%s\" %s, %.1f s simulated in %.2f s wall (median of %d; %.2f-%.2f): %.1fx real time\n"
                "  (%.2f s of it planning; the simulation alone %.1fx), peak %.0f MB\n", cmd,
                m["success"].get<bool>() ? "done" : "FAILED", m["sim_time_s"].get<double>(), m["wall_time_s"].get<double>(), kReps,
                reps.front()["wall_time_s"].get<double>(), reps.back()["wall_time_s"].get<double>(), m["real_time_factor"].get<double>(),
                m["planning_wall_time_s"].get<double>(), m["simulation_real_time_factor"].get<double>(), m["peak_rss_mb"].get<double>());
  }
  std::printf("  slowest: %.1fx real time (target 20x), peak %.0f MB (target 500 MB)\n", worst_rtf, rss);
  const std::map<int, double> speed_after = plantStepUsPerCpu();
  std::printf("  a plant step now takes %s\n", cpuLine(speed_after).c_str());
  json repetitions = json::object();
  for (const Bench& bm : missions) repetitions[bm.cmd] = bm.reps;
  const json out = {{"benchmark", "mission"}, {"cpu", cpu_mode}, {"repetitions", repetitions}, {"runs", runs}, {"medians", medians}, {"real_time_factor_min", worst_rtf},
                    {"peak_rss_mb", rss}, {"plant_step_us_per_cpu", {{"before", cpuJson(speed_before)}, {"after", cpuJson(speed_after)}}},
                    {"targets", {{"real_time_factor_min", 20}, {"peak_rss_mb", 500}}}};
  if (!json_path.empty()) writeJson(json_path, out);
  return 0;
}

int cmdRun(int argc, char** argv) {
  MissionRequest req;
  std::string json_path;
  int cpu = -1;  // --cpu: the loop's CPU, -1: where the kernel places it
  FaultSpec faults;  // --faults (none: the world as the home describes it)
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kRunHelp << "\n" << kMapReadHelp;
      return 0;
    } else if (a == "--seed") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      const unsigned long x = std::strtoul(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || v[0] == '-') throw UsageError("--seed: expects a non-negative integer");
      req.seed = static_cast<unsigned>(x);
    } else if (a == "--log") {
      req.log_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--kb") {
      req.kb_path = needValue(i, argc, argv);
    } else if (a == "--map") {
      req.map_path = needValue(i, argc, argv);
    } else if (a == "--set") {
      req.kb_edits.push_back(needValue(i, argc, argv));
    } else if (a == "--log-rate") {
      const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
      if (v.size() != 1 || !(v[0] >= 1 && v[0] <= 1000)) throw UsageError("--log-rate: expects a rate in [1, 1000] Hz");
      req.log_rate = v[0] >= 1000 ? 0 : v[0];
    } else if (mapReadOption(i, argc, argv, req.map_options)) {
    } else if (a == "--home") {
      req.home_path = needValue(i, argc, argv);
    } else if (a == "--scene-variant" || a == "--variant") {
      req.variant = needValue(i, argc, argv);
    } else if (a == "--quiet") {
      req.progress = false;
    } else if (a == "--pull-tool-at") {
      req.pull_tool_at = faultTime("--pull-tool-at", needValue(i, argc, argv));
    } else if (a == "--snag-tool-at") {
      req.snag_tool_at = faultTime("--snag-tool-at", needValue(i, argc, argv));
    } else if (a == "--integrator") {
      req.integrator = needValue(i, argc, argv);
      parseIntegrator(req.integrator);
    } else if (a == "--kill-controller-at") {
      req.kill_controller_at = faultTime("--kill-controller-at", needValue(i, argc, argv));
    } else if (a == "--faults") {
      faults = parseFaults(needValue(i, argc, argv));
    } else if (a == "--cpu") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      const long c = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || c < 0 || c > 4095) throw UsageError("--cpu: expects a CPU number");
      cpu = static_cast<int>(c);
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore run: unknown option '" + a + "' (see chore run --help)");
    } else if (req.command.empty()) {
      req.command = a;
    } else {
      throw UsageError("chore run: one command at a time (quote it: chore run \"wipe the window\")");
    }
  }
  if (req.command.empty()) {
    std::cerr << kRunHelp;
    return 2;
  }
  if (!req.map_path.empty() && access(req.map_path.c_str(), R_OK) != 0) throw UsageError("--map: cannot read '" + req.map_path + "'");
  {  // a bad home, map or belief is bad input before the robot moves (exit 2, as chore plan says),
     // not a mission whose every base plan fails; so is a map whose frame puts the dock in a wall
    const std::shared_ptr<const home::Home> h_held = loadHomeFile(req.home_path);
    const home::Home& h = *h_held;
    checkVariant(h, req.variant);
    const std::string what = req.map_path.empty() ? "home '" + h.name + "' belief: " : std::string("--map: ");
    if (!req.map_path.empty() || !h.belief.empty()) {
      MapSpec spec(req.map_path);
      spec.home = req.home_path;
      spec.read = req.map_options;
      try {
        const planner::Map m = loadMapOrScene(spec);
        const planner::CollisionChecker c(m, planner::Footprint::justinDriving(0.03));
        if (!c.free(h.dock)) {
          char b[200];
          std::snprintf(b, sizeof b, "the dock (%.2f, %.2f, %.2f) is in collision in the map as it lies in the home", h.dock.x(), h.dock.y(), h.dock.z());
          throw UsageError(what + b + " (" + mapReportWords(m.report()) + "; its frame: --map-origin or the belief's origin)");
        }
      } catch (const planner::PlannerError& e) {
        throw UsageError(what + e.what());
      }
    }
  }
  // --set: the mission runs on a copy of the knowledge base with the edits (the result records
  // the base and the edits; the copy goes when the run ends)
  struct TempKb {
    std::string path;
    ~TempKb() { removeTempKb(path); }
  } temp_kb;
  if (!req.kb_edits.empty()) {
    req.kb_base = req.kb_path.empty() ? kb::KnowledgeBase::defaultPath() : req.kb_path;
    req.kb_path = temp_kb.path = tempKbWithEdits(req.kb_base, req.kb_edits);
  }
  if (cpu >= 0) pinLoopToCpu(cpu);
  json r = runInProcess(req, &faults);
  r["cpu"] = cpu >= 0 ? json(cpu) : json(nullptr);  // the CPU the loop was pinned to
  FILE* out = json_path == "-" ? stderr : stdout;  // stdout carries the JSON then
  printMissionSummary(out, r);
  if (!req.log_path.empty()) std::fprintf(out, "  LCM log: %s\n", req.log_path.c_str());
  if (!json_path.empty()) writeJson(json_path, r);
  return r["exit_code"].get<int>();
}

}  // namespace chore::cli
