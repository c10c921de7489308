// Figures for people: what progress lines, events on the terminal and chore kb print.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chore {

// A value for people: numbers to 4 significant digits (23.008000000000003 -> 23.01), a pose's
// heading (keys base, to, goal, back_to, from: [x, y, theta]) wrapped to (-pi, pi]. What
// progress lines and summaries print; the JSON and the logs keep the values.
nlohmann::json readable(const nlohmann::json& j, const std::string& key = "");

}  // namespace chore
