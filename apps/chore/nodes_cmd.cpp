// `chore node controller|plant|planner`, `chore serve` and `chore send`: the components as their
// own processes on one LCM network (a LAN in a deployment; a test's network namespace here).
#include "chore/wire.hpp"
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <deque>
#include <map>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <thread>

#include "chore/knowledge.hpp"
#include "chore/model.hpp"
#include "chore/nodes.hpp"
#include "chore/plant.hpp"
#include "chore_msgs/mission_command_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "cli_util.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"
#include "mission_cmd.hpp"
#include "chore/planner_service.hpp"

namespace chore::cli {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// LCM's own default: UDP multicast with ttl=0, so nothing leaves this machine
constexpr const char* kDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }
void installSignals() {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
}

std::unique_ptr<lcm::LCM> openLcm(const std::string& url, const char* who) {
  auto lcm = std::make_unique<lcm::LCM>(url);
  if (!lcm->good()) throw UsageError(std::string(who) + ": cannot open LCM '" + url + "'");
  return lcm;
}

double number(int& i, int argc, char** argv, double lo, double hi) {
  const std::string flag = argv[i];
  const std::string v = needValue(i, argc, argv);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
    throw UsageError(flag + ": expects a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
  return x;
}

const char* kNodeHelp =
    "usage: chore node controller [--lcm URL] [--json FILE|-]\n"
    "       chore node plant [--lcm URL] [--home FILE] [--variant NAME] [--speed X]\n"
    "                        [--step-timeout T] [--duration T] [--integrator heun|rk4] [--json FILE|-]\n"
    "       chore node planner [--lcm URL] [--kb FILE] [--home FILE] [--json FILE|-]\n"
    "\n"
    "Runs one component as its own process until SIGINT/SIGTERM (a deployment spreads them over\n"
    "machines on one LAN; chore serve is the executive). Default URL: " "udpm://239.255.76.67:7667?ttl=0\n"
    "(ttl=0: multicast stays on this machine).\n"
    "  controller  the whole-body controller: CHORE_ROBOT_STATE -> CHORE_JOINT_COMMAND, status at\n"
    "              the configured rate on CHORE_CONTROLLER_STATUS, configurations on\n"
    "              CHORE_CONTROLLER_CONFIG.\n"
    "  plant       the simulated robot in the home (--home FILE, default the built-in home; --variant\n"
    "              NAME adds one of its variants' unmapped objects); it sets the clock: each 1 ms step\n"
    "              publishes the state and waits for the controller's command to it (lockstep) for\n"
    "              at most --step-timeout (20ms) of wall time, then steps anyway; 10 steps without a\n"
    "              command and it brakes (gravity compensation and joint damping, base stopped).\n"
    "              --speed X paces simulated time at X times wall time (0: as fast as lockstep goes;\n"
    "              default 1). --duration S stops after S simulated seconds. --integrator: Heun's\n"
    "              method (default) or classic RK4, as for chore run.\n"
    "  planner     answers plan requests (CHORE_PLAN_REQUEST -> CHORE_PLAN_RESPONSE) in the home each\n"
    "              request names (--home FILE: the one for requests that name none).\n"
    "--json writes what the node did (cycles, steps, requests) when it stops.\n";

// what a node did, written at its end (--json)
json g_summary = json::object();

int runControllerNode(const std::string& url) {
  auto lcm = openLcm(url, "chore node controller");
  const Model model = loadUrdf(defaultUrdfPath());
  ControllerNode node(*lcm, model);
  const PlantParams robot = missionPlantParams();  // the robot's torque rate limit and cycle, as chore node plant's
  node.setTorqueRateLimit(robot.torque_rate_limit, robot.dt);
  std::fprintf(stderr, "chore node controller: running on %s\n", url.c_str());
  while (!g_stop) lcm->handleTimeout(100);
  std::fprintf(stderr, "chore node controller: stopped after %ld cycles\n", node.cycles());
  g_summary = {{"component", "controller"}, {"lcm", url}, {"cycles", node.cycles()}, {"dropped_messages", node.droppedMessages()},
               {"rate_limited_commands", node.rateLimited()}};
  return 0;
}

int runPlantNode(const std::string& url, const std::string& home_path, const std::string& variant, double speed,
                 double step_timeout_ms, double duration, PlantParams::Integrator integrator) {
  const std::shared_ptr<const home::Home> home_held = loadHomeFile(home_path);
  const home::Home& home = *home_held;
  checkVariant(home, variant);
  auto lcm = openLcm(url, "chore node plant");
  const Model model = loadUrdf(defaultUrdfPath());
  Plant plant(model, missionPlantParams(integrator));
  buildHome(plant, model, home, variant);
  PlantNode node(*lcm, plant);
  Data data(model);
  VectorX brake = VectorX::Zero(model.nq);
  std::fprintf(stderr, "chore node plant: home '%s'%s on %s, %s integrator, lockstep timeout %.0f ms, speed %s\n",
               home.name.c_str(), variant.empty() ? "" : (" (" + variant + ")").c_str(), url.c_str(), integratorName(integrator), step_timeout_ms,
               speed > 0 ? (std::to_string(speed) + "x").c_str() : "unpaced");
  const auto wall0 = Clock::now();
  const double t0 = plant.time();
  int missed = 0;
  bool braking = false;
  long steps = 0, late = 0;
  while (!g_stop && (duration <= 0 || plant.time() - t0 < duration)) {
    node.publishState();
    const int64_t seq = node.lastStateSeq();
    const auto w = Clock::now();
    while (node.lastCommandSeq() != seq && !g_stop) {
      const double left = step_timeout_ms - std::chrono::duration<double, std::milli>(Clock::now() - w).count();
      if (left <= 0) break;
      lcm->handleTimeout(std::max(1, static_cast<int>(left)));
    }
    while (lcm->handleTimeout(0) > 0) {
    }
    if (node.lastCommandSeq() != seq) {
      ++late;
      if (++missed >= 10) {
        // no controller: hold with gravity compensation and joint damping, the base stopped
        const VectorX& g = computeGravity(model, data, plant.q());
        brake = g - 20.0 * plant.qd();
        brake.head<3>().setZero();
        plant.setCommand(brake, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
        if (!braking) std::fprintf(stderr, "chore node plant: no controller command for 10 steps at t = %.3f s: braking\n", plant.time());
        braking = true;
      }
    } else {
      if (braking) std::fprintf(stderr, "chore node plant: controller back at t = %.3f s\n", plant.time());
      missed = 0;
      braking = false;
    }
    plant.step();
    ++steps;
    if (speed > 0) {
      const auto due = wall0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>((plant.time() - t0) / speed));
      std::this_thread::sleep_until(due);
    }
  }
  std::fprintf(stderr, "chore node plant: stopped at t = %.3f s after %ld steps (%ld without a fresh command)\n", plant.time(), steps,
               late);
  g_summary = {{"component", "plant"}, {"integrator", integratorName(integrator)}, {"lcm", url}, {"sim_time_s", plant.time()}, {"steps", steps}, {"steps_without_command", late},
               {"dropped_messages", node.droppedMessages()}};
  return 0;
}

int runPlannerNode(const std::string& url, const std::string& kb_path, const std::string& home_path) {
  if (!home_path.empty()) loadHomeFile(home_path);  // a bad file fails now, not per request
  auto lcm = openLcm(url, "chore node planner");
  PlannerService svc(*lcm, kb_path, home_path);
  std::fprintf(stderr, "chore node planner: serving on %s\n", url.c_str());
  while (!g_stop) lcm->handleTimeout(100);
  std::fprintf(stderr, "chore node planner: stopped after %ld requests\n", svc.served());
  g_summary = {{"component", "planner"}, {"lcm", url}, {"requests", svc.served()}};
  return 0;
}

void publishEvent(lcm::LCM& lcm, long mission_id, const std::string& type, const json& detail) {
  chore_msgs::mission_event_t m{};
  m.version = chore_msgs::mission_event_t::VERSION;
  m.utime = 0;
  m.seq = 0;
  m.mission_id = mission_id;
  m.type = type;
  m.phase = "";
  m.detail_json = detail.dump();
  lcm.publish(channels::kEvent, &m);
}

std::string normalized(std::string t) {
  for (auto& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const auto a = t.find_first_not_of(" \t\n"), b = t.find_last_not_of(" \t\n");
  return a == std::string::npos ? "" : t.substr(a, b - a + 1);
}

}  // namespace

int cmdNode(int argc, char** argv) {
  std::string url = kDefaultUrl, kb_path = kb::KnowledgeBase::defaultPath(), which, variant, json_path, home_path;
  double speed = 1, step_timeout_ms = 20, duration = 0;
  PlantParams::Integrator integrator = PlantParams::Integrator::Heun;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kNodeHelp;
      return 0;
    } else if (a == "--lcm") {
      url = needValue(i, argc, argv);
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--home") {
      home_path = needValue(i, argc, argv);
    } else if (a == "--scene-variant" || a == "--variant") {
      variant = needValue(i, argc, argv);
    } else if (a == "--speed") {
      speed = number(i, argc, argv, 0, 1e6);
    } else if (a == "--step-timeout") {
      step_timeout_ms = 1000 * parseSeconds(a, needValue(i, argc, argv), 0.001, 60);
    } else if (a == "--step-timeout-ms") {  // the older spelling, in milliseconds
      step_timeout_ms = number(i, argc, argv, 1, 60000);
    } else if (a == "--duration") {
      duration = parseSeconds(a, needValue(i, argc, argv), 0, 1e9);
    } else if (a == "--integrator") {
      integrator = parseIntegrator(needValue(i, argc, argv));
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (which.empty() && !a.empty() && a[0] != '-') {
      which = a;
    } else {
      throw UsageError("chore node: unknown option '" + a + "' (see chore node --help)");
    }
  }
  if (which != "controller" && which != "plant" && which != "planner")
    throw UsageError("chore node: which component? controller, plant or planner (see chore node --help)");
  installSignals();
  int rc = 0;
  if (which == "controller") rc = runControllerNode(url);
  if (which == "plant") rc = runPlantNode(url, home_path, variant, speed, step_timeout_ms, duration, integrator);
  if (which == "planner") rc = runPlannerNode(url, kb_path, home_path);
  if (!json_path.empty()) writeJson(json_path, g_summary);
  return rc;
}

// ---- chore serve ----------------------------------------------------------------------------
namespace {

const char* kServeHelp =
    "usage: chore serve [--lcm URL] [--kb FILE] [--home FILE] [--quiet] [--json FILE|-]\n"
    "\n"
    "The mission executive as a long-lived LCM service: takes household commands from chore send\n"
    "(CHORE_MISSION_COMMAND), runs each mission against the plant, controller and planner nodes\n"
    "(chore node ...) on the same LCM network, publishes every phase, detection, decision and a\n"
    "progress line on CHORE_MISSION_EVENT, and at the end a \"summary\" event with the mission's\n"
    "result (the fields of chore run --json). \"stop\" ends the running mission (the robot holds);\n"
    "\"status\" says what runs. A bad command gets a \"rejected\" event with the reason. Runs until\n"
    "SIGINT/SIGTERM; --json then writes the missions it ran. Default URL: udpm://239.255.76.67:7667?ttl=0.\n";

struct Server {
  explicit Server(lcm::LCM& l) : lcm(l) {}
  lcm::LCM& lcm;
  std::deque<chore_msgs::mission_command_t> queue;
  bool busy = false;
  long running_id = 0;
  // the last missions' final events (summary or rejection), by mission id: chore send repeats its
  // command when the end did not reach it, and gets that event again
  std::map<long, std::pair<std::string, json>> ended;
  std::deque<long> ended_order;
  void end(long id, const std::string& type, const json& detail) {
    if (!ended.count(id)) ended_order.push_back(id);
    ended[id] = {type, detail};
    while (ended_order.size() > 50) ended.erase(ended_order.front()), ended_order.pop_front();
  }
  void onCommand(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::mission_command_t c;
    if (!wire::decode(c, rb->data, rb->data_size)) {
      std::fprintf(stderr, "chore serve: dropped a malformed mission command (%u bytes)\n", rb->data_size);
      return;
    }
    const std::string t = normalized(c.text);
    if (auto it = ended.find(c.mission_id); it != ended.end()) {  // a repeat after the end
      publishEvent(lcm, c.mission_id, it->second.first, it->second.second);
      return;
    }
    if (busy) {  // the running mission answers stop and status itself
      if (c.mission_id == running_id) return;  // chore send repeating its command until answered
      if (t != "stop" && t != "status")
        publishEvent(lcm, c.mission_id, "rejected",
                     {{"error", "busy with mission " + std::to_string(running_id) + " (send \"stop\" first)"}, {"exit_code", 1}});
      return;
    }
    queue.push_back(c);
  }
};

}  // namespace

int cmdServe(int argc, char** argv) {
  std::string url = kDefaultUrl, kb_path, json_path, home_path;
  bool quiet = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kServeHelp;
      return 0;
    } else if (a == "--lcm") {
      url = needValue(i, argc, argv);
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--home") {
      home_path = needValue(i, argc, argv);
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore serve: unknown option '" + a + "' (see chore serve --help)");
    }
  }
  installSignals();
  auto lcm = openLcm(url, "chore serve");
  { kb::KnowledgeBase check(kb_path.empty() ? kb::KnowledgeBase::defaultPath() : kb_path); }  // fail now, not per mission
  loadHomeFile(home_path);
  Server srv(*lcm);
  lcm->subscribe(channels::kMissionCommand, &Server::onCommand, &srv);
  std::fprintf(stderr, "chore serve: the executive on %s, waiting for commands (chore send \"wipe the window\")\n", url.c_str());
  long done = 0;
  json results = json::array();
  while (!g_stop) {
    lcm->handleTimeout(100);
    while (!srv.queue.empty() && !g_stop) {
      const chore_msgs::mission_command_t c = srv.queue.front();
      srv.queue.pop_front();
      const std::string t = normalized(c.text);
      if (t == "status" || t == "stop") {
        publishEvent(*lcm, c.mission_id, "status",
                     {{"state", "idle"}, {"missions_run", done}, {"for", c.mission_id}, {"note", t == "stop" ? "nothing to stop" : ""}});
        continue;
      }
      MissionRequest req;
      req.command = c.text;
      req.seed = static_cast<unsigned>(c.seed);
      req.log_path = c.log_path;
      req.kb_path = kb_path;
      req.home_path = home_path;
      req.lcm = lcm.get();
      req.mission_id = c.mission_id;
      req.progress = !quiet;
      srv.busy = true;
      srv.running_id = c.mission_id;
      try {
        std::fprintf(stderr, "chore serve: mission %ld \"%s\"\n", c.mission_id, c.text.c_str());
        // the answer chore send waits for: the mission runs (its first event may come only once
        // the plant's first state has, up to 5 s later)
        checkMission(req);  // a bad command is rejected before it is taken
        publishEvent(*lcm, c.mission_id, "accepted", {{"command", c.text}, {"for", c.mission_id}});
        const json r = runMission(req);  // it publishes its "summary" event itself
        json logged = r;  // as the mission published it: without this machine's wall-clock figures
        for (const char* k : {"wall_time_s", "real_time_factor", "planning_wall_time_s", "simulation_real_time_factor", "peak_rss_mb"})
          logged.erase(k);
        srv.end(c.mission_id, "summary", logged);
        results.push_back({{"mission_id", c.mission_id}, {"command", c.text}, {"success", r["success"]}, {"reason", r["reason"]}});
        if (!quiet) printMissionSummary(stderr, r);
        ++done;
      } catch (const UsageError& e) {
        std::fprintf(stderr, "chore serve: rejected \"%s\": %s\n", c.text.c_str(), e.what());
        publishEvent(*lcm, c.mission_id, "rejected", {{"error", e.what()}, {"exit_code", 2}});
        srv.end(c.mission_id, "rejected", {{"error", e.what()}, {"exit_code", 2}});
      } catch (const std::exception& e) {
        std::fprintf(stderr, "chore serve: mission \"%s\" failed: %s\n", c.text.c_str(), e.what());
        publishEvent(*lcm, c.mission_id, "rejected", {{"error", e.what()}, {"exit_code", 1}});
        srv.end(c.mission_id, "rejected", {{"error", e.what()}, {"exit_code", 1}});
      }
      srv.busy = false;
    }
  }
  std::fprintf(stderr, "chore serve: stopped after %ld missions\n", done);
  if (!json_path.empty()) writeJson(json_path, {{"component", "executive"}, {"lcm", url}, {"missions_run", done}, {"results", results}});
  return 0;
}

// ---- chore send -----------------------------------------------------------------------------
namespace {

const char* kSendHelp =
    "usage: chore send \"COMMAND\" [--lcm URL] [--seed N] [--log FILE] [--json FILE|-] [--quiet]\n"
    "                  [--connect-timeout S] [--timeout S] [--id N]\n"
    "\n"
    "Submits a household command to a running executive (chore serve) and follows it: phases,\n"
    "detections and decisions as they happen, a progress line, the summary at the end; --json\n"
    "writes the mission's result (the fields of chore run --json). \"stop\" ends the running\n"
    "mission, \"status\" asks what runs. --log FILE: where the executive records the mission.\n"
    "The command is sent again every 0.5 s until the executive answers (UDP may drop it or the\n"
    "answer; the executive ignores the repeats), and no answer within --connect-timeout (5 s of\n"
    "wall time) exits 1. When nothing comes for 3 s while it follows, it sends the command again:\n"
    "a running mission ignores it, a finished one's end comes again. --id N: the mission's id\n"
    "(default: one of its own; the summary's mission_id): the same id again follows that mission\n"
    "if it runs, or prints its end if it ended (the executive keeps its last 50). Exit codes are\n"
    "the mission's:\n"
    "0 done, 1 failed, 2 bad command. Default URL: udpm://239.255.76.67:7667?ttl=0.\n";

struct Follower {
  Follower(long i, bool q, bool t) : id(i), quiet(q), tty(t) {}
  long id;
  bool quiet, tty;
  bool answered = false, finished = false;
  Clock::time_point last_heard{};
  int exit_code = 1;
  json result;
  void onEvent(const lcm::ReceiveBuffer* rb, const std::string&) {
    chore_msgs::mission_event_t e;
    if (!wire::decode(e, rb->data, rb->data_size)) return;
    json d = json::parse(e.detail_json, nullptr, false);
    if (d.is_discarded()) d = json::object();
    const bool mine = e.mission_id == id || (d.is_object() && d.value("for", 0L) == id);
    if (!mine) return;
    answered = true;
    last_heard = Clock::now();
    if (e.type == "progress") {
      if (!quiet)
        std::fprintf(stderr, "%s[%7.2f s] %-10s %s%s", tty ? "\r" : "", d.value("t", 0.0), d.value("phase", "").c_str(),
                     d.value("line", "").c_str(), tty ? "      " : "\n");
      return;
    }
    if (e.type == "summary") {
      result = d;
      exit_code = d.value("exit_code", 1);
      finished = true;
      return;
    }
    if (e.type == "rejected") {
      result = d;
      exit_code = d.value("exit_code", 1);
      std::fprintf(stderr, "%schore send: %s\n", tty ? "\n" : "", d.value("error", "rejected").c_str());
      finished = true;
      return;
    }
    if (e.type == "accepted") {
      if (!quiet) std::fprintf(stderr, "chore send: the executive runs \"%s\" (mission %ld)\n", d.value("command", "").c_str(), id);
      return;
    }
    if (e.type == "status" || e.type == "stop_requested") {
      result = d;
      exit_code = 0;
      if (d.value("for", 0L) == id) {
        std::printf("%s %s\n", e.type.c_str(), d.dump().c_str());
        finished = true;
      }
      return;
    }
    if (!quiet) {
      std::fprintf(stderr, "%s%-10s %s\n", tty ? "\r" : "", e.phase.c_str(), eventInWords(e.type, d).c_str());
    }
  }
};

}  // namespace

int cmdSend(int argc, char** argv) {
  std::string url = kDefaultUrl, text, log_path, json_path;
  double connect_timeout = 5, timeout = 3600;
  long given_id = 0;
  unsigned seed = 1;
  bool quiet = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kSendHelp;
      return 0;
    } else if (a == "--lcm") {
      url = needValue(i, argc, argv);
    } else if (a == "--seed") {
      seed = static_cast<unsigned>(number(i, argc, argv, 0, 2147483647));
    } else if (a == "--log") {
      log_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--connect-timeout") {
      connect_timeout = parseSeconds(a, needValue(i, argc, argv), 0.1, 3600);
    } else if (a == "--id") {
      given_id = static_cast<long>(number(i, argc, argv, 1, 140737488355327.0));
    } else if (a == "--timeout") {
      timeout = parseSeconds(a, needValue(i, argc, argv), 1, 1e6);
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore send: unknown option '" + a + "' (see chore send --help)");
    } else if (text.empty()) {
      text = a;
    } else {
      throw UsageError("chore send: one command at a time (quote it: chore send \"wipe the window\")");
    }
  }
  if (text.empty()) {
    std::cerr << kSendHelp;
    return 2;
  }
  auto lcm = openLcm(url, "chore send");
  const long id = (static_cast<long>(getpid()) << 24) ^
                  std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  Follower f(given_id > 0 ? given_id : id & 0x7fffffffffffL, quiet, isatty(STDERR_FILENO) != 0);
  lcm->subscribe(channels::kEvent, &Follower::onEvent, &f);
  chore_msgs::mission_command_t c{};
  c.version = chore_msgs::mission_command_t::VERSION;
  c.utime = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  c.mission_id = f.id;
  c.text = text;
  c.seed = static_cast<int32_t>(seed);
  c.log_path = log_path;
  installSignals();
  lcm->publish(channels::kMissionCommand, &c);
  const auto w0 = Clock::now();
  double next_resend = 0.5;
  while (!f.finished && !g_stop) {
    lcm->handleTimeout(100);
    const double el = std::chrono::duration<double>(Clock::now() - w0).count();
    // UDP multicast drops what a busy receiver's socket cannot hold (a mission's 1 kHz traffic
    // reaches every node): the command, or the executive's answer to it, may be lost; it is sent
    // again every 0.5 s until an answer comes (the executive ignores the repeats: same mission id)
    if (!f.answered && el >= next_resend && el <= connect_timeout) {
      lcm->publish(channels::kMissionCommand, &c);
      next_resend += 0.5;
    }
    // nothing for 3 s while following (a running mission reports its progress every 0.5 s of sim
    // time): the end may have been lost; the command again gets it from the executive, which
    // ignores it while the mission runs
    if (f.answered && std::chrono::duration<double>(Clock::now() - f.last_heard).count() > 3.0) {
      lcm->publish(channels::kMissionCommand, &c);
      f.last_heard = Clock::now();
    }
    if (!f.answered && el > connect_timeout) {
      std::fprintf(stderr, "chore send: no executive answered on %s within %.1f s (is chore serve running?)\n", url.c_str(), connect_timeout);
      return 1;
    }
    if (el > timeout) {
      std::fprintf(stderr, "chore send: no end of the mission within %.0f s\n", timeout);
      return 1;
    }
  }
  if (!f.finished) return 1;
  if (f.result.is_object() && f.result.contains("sim_time_s") && !f.result.contains("wall_time_s")) {
    // the summary on the bus carries no wall-clock figures: the time this command took here
    const double wall = std::chrono::duration<double>(Clock::now() - w0).count();
    f.result["wall_time_s"] = wall;
    f.result["real_time_factor"] = f.result["sim_time_s"].get<double>() / std::max(wall, 1e-9);
  }
  if (f.result.is_object() && f.result.contains("phases")) printMissionSummary(json_path == "-" ? stderr : stdout, f.result);
  if (!json_path.empty()) writeJson(json_path, f.result);
  return f.exit_code;
}

}  // namespace chore::cli
