// `chore sim`: controller and plant nodes in one process on memq://, driven on simulated time
// through scenario scripts; a recorder node turns the LCM traffic into series and a summary.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/model.hpp"
#include "params.hpp"

namespace chore::cli {

struct SimRequest {
  std::string scenario;
  double duration = -1;  // < 0: the scenario's default
  std::vector<std::string> sets;
  std::string urdf;      // empty: the built-in robot
  std::string log_path;  // empty: no log
  std::string faults;    // a fault setting (chore run --faults): transport, sensors, masses
  bool progress = true;
};

struct ScenarioInfo {
  std::string name, description;
  double duration;
};
const std::vector<ScenarioInfo>& scenarios();

// Runs the scenario; throws UsageError for bad input, ModelError for a bad URDF.
// Returns the JSON document {scenario, params, series, summary, ...}.
nlohmann::json runSim(const SimRequest& req);

// Human-readable summary table of a runSim() result.
std::string summaryTable(const nlohmann::json& result);

}  // namespace chore::cli
