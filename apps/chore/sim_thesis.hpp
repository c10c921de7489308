// `chore sim` scenarios that reproduce the thesis's hierarchy results (Ch. 3, 4, 5, 6).
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "sim.hpp"

namespace chore::cli {

const std::vector<ScenarioInfo>& thesisScenarios();
bool isThesisScenario(const std::string& name);
// Same contract as runSim(): {scenario, description, params, series, summary}.
nlohmann::json runThesisScenario(const SimRequest& req);

}  // namespace chore::cli
