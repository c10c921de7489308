// `chore up` and `chore down`: the four components of a deployment on one machine as processes
// (controller, planner, executive, plant, in that order), their health, and their end together.
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <thread>
#include <vector>

#include "chore/channels.hpp"
#include "chore/knowledge.hpp"
#include "cli_util.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

const char* kUpHelp =
    "usage: chore up [--lcm URL] [--home FILE] [--kb FILE] [--speed X] [--logs DIR] [--json FILE|-]\n"
    "       chore down\n"
    "\n"
    "chore up starts the four components of a deployment on this machine as processes, in this\n"
    "order: chore node controller, chore node planner, chore serve (the executive) and chore node\n"
    "plant (--speed X, default 0: as fast as lockstep goes). --home FILE goes to the planner, the\n"
    "executive and the plant alike, --kb FILE to the planner and the executive. Each process's\n"
    "stderr goes to DIR/NAME.log (--logs, default the knowledge base's folder, up/). Every 5 s a\n"
    "health line: which processes run, the plant's state rate and the controller's status rate\n"
    "heard on the LCM. Then: chore send \"wipe the window\" (with the same --lcm). A process that\n"
    "dies stops the others (exit 1); Ctrl-C, SIGTERM or chore down stops them all (exit 0).\n"
    "Default URL udpm://239.255.76.67:7667?ttl=0 (this machine only).\n"
    "chore down stops what chore up started (its record: the knowledge base's folder, up.json).\n"
    "--json FILE writes {success, url, processes: [{name, pid, log, exit}], exit_code} at the end.\n";

volatile std::sig_atomic_t g_up_stop = 0;
void onUpSignal(int) { g_up_stop = 1; }

std::string stateDir() { return std::filesystem::path(kb::KnowledgeBase::defaultPath()).parent_path().string(); }
std::string recordPath() { return stateDir() + "/up.json"; }

struct Child {
  std::string name;
  std::vector<std::string> args;
  std::string log;
  pid_t pid = -1;
  int status = -1;  // waitpid's, once it ended
};

pid_t spawn(const std::string& self, Child& c) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("chore up: cannot fork");
  if (pid == 0) {
    // the child: its own process group member of ours, stderr and stdout to its log
    FILE* f = std::fopen(c.log.c_str(), "w");
    if (f) {
      dup2(fileno(f), STDERR_FILENO);
      dup2(fileno(f), STDOUT_FILENO);
    }
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(self.c_str()));
    for (auto& a : c.args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(self.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// the rates of the plant's state and the controller's status heard on the LCM
struct Health {
  long states = 0, statuses = 0;
  void onState(const lcm::ReceiveBuffer*, const std::string&) { ++states; }
  void onStatus(const lcm::ReceiveBuffer*, const std::string&) { ++statuses; }
};

void stopAll(std::vector<Child>& cs) {
  // the plant first (the executive's mission then sees no state and holds), the rest after
  for (auto it = cs.rbegin(); it != cs.rend(); ++it)
    if (it->pid > 0 && it->status < 0) kill(it->pid, SIGTERM);
  const auto t0 = std::chrono::steady_clock::now();
  for (bool left = true; left && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5);) {
    left = false;
    for (auto& c : cs) {
      if (c.pid <= 0 || c.status >= 0) continue;
      int st = 0;
      if (waitpid(c.pid, &st, WNOHANG) == c.pid) c.status = st;
      else left = true;
    }
    if (left) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (auto& c : cs)
    if (c.pid > 0 && c.status < 0) {
      kill(c.pid, SIGKILL);
      int st = 0;
      waitpid(c.pid, &st, 0);
      c.status = st;
    }
}

std::string exitText(int st) {
  if (st < 0) return "running";
  if (WIFEXITED(st)) return "exit " + std::to_string(WEXITSTATUS(st));
  if (WIFSIGNALED(st)) return std::string("signal ") + strsignal(WTERMSIG(st));
  return "ended";
}

}  // namespace

int cmdUp(int argc, char** argv) {
  std::string url = "udpm://239.255.76.67:7667?ttl=0", home, kb_path, speed = "0", logs, json_path;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUpHelp;
      return 0;
    } else if (a == "--lcm") {
      url = needValue(i, argc, argv);
    } else if (a == "--home") {
      home = needValue(i, argc, argv);
    } else if (a == "--kb") {
      kb_path = needValue(i, argc, argv);
    } else if (a == "--speed") {
      speed = needValue(i, argc, argv);
      char* end = nullptr;
      const double x = std::strtod(speed.c_str(), &end);
      if (speed.empty() || *end != '\0' || !(x >= 0 && x <= 1000)) throw UsageError("--speed: a number in [0, 1000] (0: as fast as lockstep goes)");
    } else if (a == "--logs") {
      logs = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else {
      throw UsageError("chore up: unknown option '" + a + "' (see chore up --help)");
    }
  }
  if (!home.empty() && !std::filesystem::exists(home)) throw UsageError("--home: no file '" + home + "'");
  if (std::ifstream(recordPath())) {
    const json rec = json::parse(std::ifstream(recordPath()), nullptr, false);
    const pid_t up = rec.is_object() ? rec.value("pid", 0) : 0;
    if (up > 0 && kill(up, 0) == 0)
      throw UsageError("chore up runs already (pid " + std::to_string(up) + ", " + recordPath() + "): chore down stops it");
  }
  if (logs.empty()) logs = stateDir() + "/up";
  std::filesystem::create_directories(logs);
  std::vector<Child> cs = {{"controller", {"node", "controller", "--lcm", url}, logs + "/controller.log"},
                           {"planner", {"node", "planner", "--lcm", url}, logs + "/planner.log"},
                           {"executive", {"serve", "--lcm", url}, logs + "/executive.log"},
                           {"plant", {"node", "plant", "--lcm", url, "--speed", speed}, logs + "/plant.log"}};
  for (auto& c : cs) {
    if (!home.empty() && c.name != "controller") c.args.insert(c.args.end(), {"--home", home});
    if (!kb_path.empty() && (c.name == "planner" || c.name == "executive")) c.args.insert(c.args.end(), {"--kb", kb_path});
  }
  auto lcm = std::make_unique<lcm::LCM>(url);
  if (!lcm->good()) throw UsageError("chore up: cannot open the LCM at '" + url + "'");
  Health h;
  lcm->subscribe(channels::kState, &Health::onState, &h);
  lcm->subscribe(channels::kStatus, &Health::onStatus, &h);
  std::signal(SIGINT, onUpSignal);
  std::signal(SIGTERM, onUpSignal);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  for (auto& c : cs) {
    c.pid = spawn(self, c);
    std::fprintf(stderr, "chore up: %-10s pid %d, log %s\n", c.name.c_str(), static_cast<int>(c.pid), c.log.c_str());
    std::this_thread::sleep_for(std::chrono::milliseconds(c.name == "executive" ? 500 : 200));  // in the README's order
  }
  {
    json rec = {{"pid", static_cast<int>(getpid())}, {"url", url}, {"processes", json::array()}};
    for (const auto& c : cs) rec["processes"].push_back({{"name", c.name}, {"pid", static_cast<int>(c.pid)}, {"log", c.log}});
    writeJson(recordPath(), rec);
  }
  std::fprintf(stderr, "chore up: running on %s; chore send \"wipe the window\"%s; Ctrl-C or chore down stops them\n", url.c_str(),
               url == "udpm://239.255.76.67:7667?ttl=0" ? "" : (" --lcm '" + url + "'").c_str());
  int code = 0;
  auto last = std::chrono::steady_clock::now();
  long s0 = 0, c0 = 0;
  while (!g_up_stop) {
    lcm->handleTimeout(100);
    for (auto& c : cs) {
      int st = 0;
      if (c.status < 0 && waitpid(c.pid, &st, WNOHANG) == c.pid) {
        c.status = st;
        std::fprintf(stderr, "chore up: %s ended (%s; see %s): stopping the others\n", c.name.c_str(), exitText(st).c_str(), c.log.c_str());
        code = 1;
      }
    }
    if (code) break;
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    if (dt >= 5.0) {
      std::fprintf(stderr, "chore up: 4 of 4 running; plant state %.0f Hz, controller status %.0f Hz\n", (h.states - s0) / dt,
                   (h.statuses - c0) / dt);
      s0 = h.states, c0 = h.statuses, last = now;
    }
  }
  stopAll(cs);
  std::remove(recordPath().c_str());
  json out = {{"success", code == 0}, {"url", url}, {"processes", json::array()}, {"exit_code", code}};
  for (const auto& c : cs) out["processes"].push_back({{"name", c.name}, {"pid", static_cast<int>(c.pid)}, {"log", c.log}, {"exit", exitText(c.status)}});
  std::fprintf(stderr, "chore up: stopped (%s)\n", [&] {
    std::string s;
    for (const auto& c : cs) s += (s.empty() ? "" : ", ") + c.name + " " + exitText(c.status);
    return s;
  }().c_str());
  if (!json_path.empty()) writeJson(json_path, out);
  return code;
}

int cmdDown(int argc, char** argv) {
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUpHelp;
      return 0;
    }
    throw UsageError("chore down: unknown option '" + a + "' (see chore down --help)");
  }
  std::ifstream f(recordPath());
  if (!f) {
    std::fprintf(stderr, "chore down: nothing to stop (no %s)\n", recordPath().c_str());
    return 0;
  }
  const json rec = json::parse(f, nullptr, false);
  if (!rec.is_object() || !rec.contains("pid")) throw UsageError("chore down: '" + recordPath() + "' is not chore up's record");
  const pid_t up = rec.value("pid", 0);
  if (up > 0 && kill(up, SIGTERM) == 0) {
    // chore up stops its processes and removes its record
    for (int k = 0; k < 100 && kill(up, 0) == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // whatever is left (chore up killed): its processes directly
  int left = 0;
  for (const auto& p : rec.value("processes", json::array())) {
    const pid_t pid = p.value("pid", 0);
    if (pid > 0 && kill(pid, 0) == 0) kill(pid, SIGKILL), ++left;
  }
  std::remove(recordPath().c_str());
  std::fprintf(stderr, "chore down: stopped%s\n", left ? (" (" + std::to_string(left) + " killed)").c_str() : "");
  return 0;
}

}  // namespace chore::cli
