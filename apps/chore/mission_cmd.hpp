// `chore run`, `chore serve`, `chore send`, `chore bench mission` and the mission's summary.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "chore/executive.hpp"

namespace chore::cli {

// The readable end of a mission: phases, detections, key figures.
void printMissionSummary(FILE* out, const nlohmann::json& result);

// `chore run`, `chore serve`, `chore send` and `chore bench mission`
int cmdRun(int argc, char** argv);
int cmdServe(int argc, char** argv);
int cmdSend(int argc, char** argv);
int benchMission(const std::string& json_path, const std::string& cpu_mode = "fastest", const std::string& home_path = "");

}  // namespace chore::cli
