// `chore replay LOG` and `chore diff LOG_A LOG_B`: re-drive the executive from a mission's
// recorded controller, plant and planner messages and check each of its detections, decisions
// and commands against the log; compare two missions phase by phase.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace chore::cli {

struct ReplayRequest {
  std::string log_path;
  std::string kb_path;            // empty: the one the mission used
  std::string home_path;          // empty: the one the mission used (its digest must match)
  std::vector<std::string> sets;  // NAME.PARAM=VALUE edits on a copy of that knowledge base
  bool resimulate = false;        // also re-run the mission from its command and seed, compare outcomes
  bool progress = true;
};

// {identical, compared{...}, first_divergence (null or {t, channel, field, recorded, replayed}),
//  sim_time_s, replay_wall_time_s, speed_x, resimulation?}. UsageError for bad input.
nlohmann::json replayLog(const ReplayRequest& req);

// {first_difference, differences: [...] most important first, a, b}
nlohmann::json diffLogs(const std::string& a, const std::string& b);

// A copy of the knowledge base `base` in the temporary directory with the edits NAME.PARAM=VALUE
// applied (UsageError for a refused one, and then no copy is left); removeTempKb deletes it.
std::string tempKbWithEdits(const std::string& base, const std::vector<std::string>& sets);
void removeTempKb(const std::string& path);

int cmdReplay(int argc, char** argv);
int benchLogs(const std::string& json_path);  // chore bench logs
int cmdDiff(int argc, char** argv);

}  // namespace chore::cli
