// The mission executive: a household command -> the chore's plan template from the knowledge
// base -> planner requests and controller configurations over LCM, monitoring by the
// controller's storage functions and errors, typed detections and reactions (replanning).
#pragma once

#include <nlohmann/json.hpp>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>

#include "chore/channels.hpp"

namespace lcm {
class LCM;
}

namespace chore::kb {
class KnowledgeBase;
}
namespace chore::home {
struct Home;
}

namespace chore::cli {

inline constexpr const char* kEventChannel = channels::kEvent;
inline constexpr const char* kMissionCommandChannel = channels::kMissionCommand;

struct ParsedCommand {
  std::string kind;  // "chore", "stop", "status"
  std::string chore, target;
};
// "wipe the window", "wipe the kitchen window", "sweep the floor", "clean the mug", "stop",
// "status". UsageError for an unknown word (listing the known chores and objects) or an
// ambiguous phrase (naming the candidates).
// The chores come from the knowledge base, the objects from the home.
ParsedCommand parseCommand(const std::string& text, const kb::KnowledgeBase& kb, const home::Home& home);

// Replay: recorded controller, plant and planner messages fed to the executive in their logged
// order (chore replay). The mission calls step() once per 1 kHz cycle and untilPlanResponse()
// after a plan request; aborted() ends the mission (the replay diverged).
class ReplaySource {
 public:
  virtual ~ReplaySource() = default;
  // the executive's input port: (channel, encoded message) as its LCM subscriptions take them
  virtual void attach(std::function<void(const std::string&, const uint8_t*, int)> deliver) = 0;
  virtual void notePublished() = 0;  // the executive published an output on the LCM
  virtual void step(lcm::LCM& lcm) = 0;
  virtual void untilPlanResponse(lcm::LCM& lcm) = 0;
  virtual bool aborted() const = 0;
};

struct MissionRequest {
  std::string command;
  unsigned seed = 1;
  std::string log_path, kb_path, map_path, variant;  // variant: "" or one of the home's
  std::string home_path;                             // "" the built-in home
  bool progress = true;
  double time_limit = 900;  // sim seconds
  double kill_controller_at = 0;  // > 0: fault injection, the controller node stops then [s]
  double pull_tool_at = 0;        // > 0: fault injection, the tool pulled off its surface then (15 N, 3 s) [s]
  double snag_tool_at = 0;        // > 0: fault injection, the tool snagged on a stroke from then on (60 N against its way, 6 s) [s]
  std::string integrator = "heun";  // the in-process plant's: "heun" or "rk4" (missionPlantParams)
  // null: everything in this process on memq://. Else the executive alone on this LCM; the
  // plant, controller and planner are other processes (chore node ...), the plant sets the clock.
  lcm::LCM* lcm = nullptr;
  long mission_id = 0;  // stamped on every mission_event_t
  // with lcm (memq://): the executive alone, its inputs from a recorded log, on the in-process
  // mission's clock
  ReplaySource* replay = nullptr;
};

// Runs a whole mission in one process on memq:// with the simulated robot. The result has the
// contract fields success, phases, detections, replans, coverage, max_contact_force,
// sim_time_s, wall_time_s, and exit_code (0 done, 1 failed). UsageError for bad input.
nlohmann::json runMission(const MissionRequest& req);
// The readable end of a mission: phases, detections, key figures.
void printMissionSummary(FILE* out, const nlohmann::json& result);

// `chore run`, `chore serve`, `chore send` and `chore bench mission`
int cmdRun(int argc, char** argv);
int cmdServe(int argc, char** argv);
int cmdSend(int argc, char** argv);
int benchMission(const std::string& json_path, const std::string& cpu_mode = "fastest", const std::string& home_path = "");

}  // namespace chore::cli
