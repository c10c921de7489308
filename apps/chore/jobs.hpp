// Running chore's own commands as processes, N at a time, and reading what they wrote: what
// chore bench homes and chore campaign run their missions with.
#pragma once

#include <deque>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace chore::cli {

struct Job {
  std::vector<std::string> args;  // after the executable: "run", "wipe the window", ...
  std::string out_json, err_file;  // the JSON it writes; where its stderr goes
  std::function<void(int code)> done;  // its exit code (128 + signal when killed)
};

// Runs the jobs as processes of this executable, at most `jobs` at once.
void runJobs(std::deque<Job> queue, int jobs, const std::function<void(size_t done, size_t all)>& progress);
// A JSON file's document; null when it is missing or not JSON.
nlohmann::json readJsonFile(const std::string& path);
// Why a mission's result misses its chore's criteria (empty: it meets them): done; coverage at
// least 95 % (window), 90 % (floor), 90 % of the planned wall (mug); the contact force within
// the limit + 5 %; no self-collision; no body contact above 20 N on a drive.
std::string criteriaMiss(const nlohmann::json& result, const std::string& target_class);

}  // namespace chore::cli
