// The mission executive: a household command -> the chore's plan template from the knowledge
// base -> planner requests and controller configurations over LCM, monitoring by the
// controller's storage functions and errors, typed detections and reactions (replanning).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chore::kb {
class KnowledgeBase;
}

namespace chore::cli {

struct ParsedCommand {
  std::string kind;  // "chore", "stop", "status"
  std::string chore, target;
};
// "wipe the window", "wipe the kitchen window", "sweep the floor", "clean the mug", "stop",
// "status". UsageError for an unknown word (listing the known chores and objects) or an
// ambiguous phrase (naming the candidates).
ParsedCommand parseCommand(const std::string& text, const kb::KnowledgeBase& kb);

struct MissionRequest {
  std::string command;
  unsigned seed = 1;
  std::string log_path, kb_path, map_path, variant;  // variant: "" or "blocked"
  bool progress = true;
  double time_limit = 900;  // sim seconds
  double kill_controller_at = 0;  // > 0: fault injection, the controller node stops then [s]
};

// Runs a whole mission in one process on memq:// with the simulated robot. The result has the
// contract fields success, phases, detections, replans, coverage, max_contact_force,
// sim_time_s, wall_time_s, and exit_code (0 done, 1 failed). UsageError for bad input.
nlohmann::json runMission(const MissionRequest& req);

// `chore run` and `chore bench mission`
int cmdRun(int argc, char** argv);
int benchMission(const std::string& json_path);

}  // namespace chore::cli
