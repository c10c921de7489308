// The mission executive: a household command -> the chore's plan template from the knowledge
// base -> planner requests and controller configurations over LCM, monitoring by the
// controller's storage functions and errors (chore/monitor.hpp: typed detections), reactions
// (chore/policy.hpp: replanning). It talks to the plant, controller and planner only through
// LCM messages; a Lockstep host (chore run's, or a log's replay) steps them with it in one
// process, else they are other processes.
#pragma once

#include <nlohmann/json.hpp>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "chore/home.hpp"

#include "chore/bus.hpp"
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

namespace chore {

struct ParsedCommand {
  std::string kind;  // "chore", "stop", "status"
  std::string chore, target;
};
// "wipe the window", "wipe the kitchen window", "sweep the floor", "clean the mug", "stop",
// "status". UsageError for an unknown word (listing the known chores and objects) or an
// ambiguous phrase (naming the candidates).
// The chores come from the knowledge base, the objects from the home.
ParsedCommand parseCommand(const std::string& text, const kb::KnowledgeBase& kb, const home::Home& home);

// What a faulty transport did, channel by channel: the channels a fault touched, each with its
// counters (sent, delivered, dropped, duplicated, corrupted, delayed, reordered, overflow); a
// result's "transport".
nlohmann::json transportReport(const Bus& bus);

// The executive's world in lockstep: one process, simulated time, one 1 kHz cycle at a time.
// The in-process host of chore run (plant, controller and planner nodes on memq://, the
// command layer's SimHost) and a log's replay (chore replay) implement it; without one, the
// plant, controller and planner are other processes and the plant's state sets the clock.
class Lockstep {
 public:
  virtual ~Lockstep() = default;
  // One cycle: the world's messages of this cycle handed to the executive (on the LCM, or
  // through the input port), the world advanced by dt().
  virtual void step(lcm::LCM& lcm) = 0;
  virtual double dt() const = 0;
  // after a plan request, until it is answered (answered() turns true) or the world says none comes
  virtual void untilPlanResponse(lcm::LCM& lcm, const std::function<bool()>& answered) = 0;
  // fault injection: the controller node stops (a replay has none to stop)
  virtual void stopController() {}
  // A host that hands the executive its inputs itself (a replay: (channel, encoded message) as
  // the executive's LCM subscriptions would take them) says so and gets the input port; the
  // executive then subscribes to nothing.
  virtual bool delivers() const { return false; }
  virtual void attach(std::function<void(const std::string&, const uint8_t*, int)> deliver) {}
  virtual void notePublished() {}  // the executive published a message on the LCM (each one)
  virtual bool aborted() const { return false; }  // the mission ends (a replay diverged)
};

struct MissionRequest {
  std::string command;
  unsigned seed = 1;
  std::string log_path, kb_path, map_path, variant;  // variant: "" or one of the home's
  std::string home_path;                             // "" the built-in home
  home::BeliefOptions map_options;  // how the map (map_path, else the home's belief) is read
  // kb_path is a copy of kb_base with these edits (chore run --set KEY=VALUE): the result records
  // both, so that a replay can make the same copy
  std::string kb_base;
  std::vector<std::string> kb_edits;
  // > 0: the log keeps the 1 kHz channels (robot state, joint command) at this rate [Hz], every
  // other message whole: a log to look at (inspect, the report), not to replay
  double log_rate = 0;
  bool progress = true;
  double time_limit = 900;  // sim seconds
  double kill_controller_at = 0;  // > 0: fault injection, the controller node stops then [s]
  double pull_tool_at = 0;        // > 0: fault injection, the tool pulled off its surface then (15 N, 3 s) [s]
  double snag_tool_at = 0;        // > 0: fault injection, the tool snagged on a stroke from then on (60 N against its way, 6 s) [s]
  std::string integrator = "heun";  // the in-process plant's: "heun" or "rk4" (missionPlantParams)
  // the LCM the executive talks on (memq:// in one process)
  lcm::LCM* lcm = nullptr;
  Bus* bus = nullptr;  // publishes through it (on lcm); null: a fault-free bus of the executive's own
  nlohmann::json faults;  // the faults the world was given (recorded in the result and the log); null: none
  double plan_timeout = 30;  // in lockstep: sim seconds a plan may take (the robot holds meanwhile)
  long mission_id = 0;  // stamped on every mission_event_t
  // the world in lockstep (in process, or a replay); null: the plant, controller and planner
  // are other processes (chore node ...), the plant sets the clock
  Lockstep* lockstep = nullptr;
};

// Runs a whole mission on req.lcm. The result has the contract fields success, phases,
// detections, replans, coverage, max_contact_force, sim_time_s, wall_time_s, and exit_code
// (0 done, 1 failed). UsageError for bad input.
nlohmann::json runMission(const MissionRequest& req);
// What runMission checks before it starts: the home, the variant, the knowledge base and the
// command (UsageError naming what is wrong); the command as parsed.
ParsedCommand checkMission(const MissionRequest& req);
}  // namespace chore
