#include "jobs.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

namespace chore::cli {

using nlohmann::json;

// Runs the jobs as processes of this executable, at most `jobs` at once.
void runJobs(std::deque<Job> queue, int jobs, const std::function<void(size_t done, size_t all)>& progress) {
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::map<pid_t, Job> running;
  const size_t all = queue.size();
  size_t finished = 0;
  while (!queue.empty() || !running.empty()) {
    while (!queue.empty() && static_cast<int>(running.size()) < jobs) {
      Job j = std::move(queue.front());
      queue.pop_front();
      std::vector<std::string> argv_s = {self};
      argv_s.insert(argv_s.end(), j.args.begin(), j.args.end());
      std::cout.flush();
      std::fflush(nullptr);  // the child would write this process's buffered lines again
      const pid_t pid = fork();
      if (pid == 0) {
        std::FILE* e = std::freopen(j.err_file.c_str(), "w", stderr);
        std::FILE* o = std::freopen("/dev/null", "w", stdout);
        (void)e, (void)o;
        std::vector<char*> av;
        for (auto& a : argv_s) av.push_back(a.data());
        av.push_back(nullptr);
        execv(self.c_str(), av.data());
        _exit(127);
      }
      if (pid < 0) throw std::runtime_error("chore bench homes: cannot start a process");
      running.emplace(pid, std::move(j));
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) break;
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    it->second.done(code);
    running.erase(it);
    progress(++finished, all);
  }
}

json readJsonFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) return nullptr;
  try {
    return json::parse(f);
  } catch (const std::exception&) {
    return nullptr;
  }
}

// The criteria for one mission result; "" when all hold, else the first that does not.
std::string criteriaMiss(const json& r, const std::string& cls) {
  if (!r.is_object()) return "no result (the process failed)";
  if (!r.value("success", false)) return "failed: " + r.value("reason", r.value("error", std::string("?")));
  // the window's and the floor's coverage of the surface (the floor: of its free area), the mug's
  // of the planned wall
  const double need = cls == "window" ? 0.95 : 0.90;
  const double cov = cls == "mug" ? r.value("coverage_of_planned", 0.0) : r.value("coverage", 0.0);
  char b[160];
  if (cov < need) {
    std::snprintf(b, sizeof b, "coverage %.1f %% below %.0f %%%s", 100 * cov, 100 * need, cls == "mug" ? " of the planned wall" : "");
    return b;
  }
  if (r.contains("force_limit_kept") && r["force_limit_kept"].is_boolean() && !r["force_limit_kept"].get<bool>()) {
    std::snprintf(b, sizeof b, "contact force %.1f N beyond the limit %.0f N + 5 %%", r.value("max_contact_force", 0.0), r.value("force_limit", 0.0));
    return b;
  }
  if (r.contains("d_min_self") && r["d_min_self"].is_number() && r["d_min_self"].get<double>() < 0) return "self-collision";
  for (const auto& p : r.value("phases", json::array())) {
    const std::string n = p.value("name", "");
    if (n != "fetch_tool" && n != "drive" && n != "stow_tool") continue;
    const json peaks = p.value("contact_peaks_N", json::object());
    for (auto it = peaks.begin(); it != peaks.end(); ++it)
      if (it.value().is_number() && it.value().get<double>() > 20) {
        std::snprintf(b, sizeof b, "%s pressed %.0f N on the %s drive", it.key().c_str(), it.value().get<double>(), n.c_str());
        return b;
      }
  }
  return "";
}

}  // namespace chore::cli
