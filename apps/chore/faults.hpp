// Fault injection for a simulated mission (chore run --faults, chore campaign): what the
// transport does to messages, what the plant's sensors add, how the world differs from the home
// description, how the plant's masses differ from the controller's model, and how the planner
// fails. A fault setting is a named preset or a JSON object (text or file); it is recorded in the
// mission's result and log.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/bus.hpp"
#include "chore/home.hpp"
#include "chore/nodes.hpp"

namespace chore::cli {

struct WorldOffset {
  std::string object;  // an object of the home, or "target": the command's target
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // [m]; with `distance`: drawn from the seed
  double distance = 0;  // > 0: moved this far [m] in a horizontal direction drawn from the seed
  double yaw = 0;       // turned about its centre [rad]
};

struct FaultSpec {
  std::string name = "none";
  uint64_t seed = 0;  // the faults' random sequences; 0: the mission's seed
  std::vector<ChannelFaults> transport;
  SensorFaults sensors;
  std::vector<WorldOffset> world;
  double mass_error = 0;  // the plant's link masses scaled by factors drawn from [1 - e, 1 + e]
  bool any() const { return !transport.empty() || sensors.any() || !world.empty() || mass_error > 0; }
};

// A preset's name (faultPresetHelp), a JSON object, or a file holding one. UsageError naming
// what is wrong (unknown keys, values out of range, nesting, size).
FaultSpec parseFaults(const std::string& text_or_file);
FaultSpec faultsFromJson(const nlohmann::json& j, const std::string& where);
nlohmann::json faultsJson(const FaultSpec& f);
// The world as it is under f.world: a copy of the home with its objects moved (an object with a
// body: the body; a window: a pane of its size standing that far off its wall, along its normal
// when the offset is a distance; the target of a floor: the piece of furniture nearest the
// floor area's middle). `target` names the command's target. What was moved, in the result's
// terms; UsageError for an object the home does not have.
nlohmann::json applyWorldFaults(home::Home& truth, const FaultSpec& f, const std::string& target);
// The presets, one line each, for --help.
extern const char* kFaultPresetHelp;
std::vector<std::string> faultPresetNames();

}  // namespace chore::cli
