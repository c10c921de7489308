// What `chore plan base|place|tool --json` computes, for the CLI and the planner service.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/planner.hpp"

namespace chore::cli {

// chore: the robot carries its tool (the footprint holds it); empty: no tool
nlohmann::json planBaseJson(const planner::BasePlanRequest& req, const std::string& map_path, unsigned seed, double margin,
                            const std::string& chore = "", const std::string& kb_path = "");
nlohmann::json planToolJson(const std::string& chore, std::string target, const std::string& map_path,
                            const std::string& kb_path, bool place_only,
                            const std::vector<Eigen::Vector3d>& avoid_bases = {}, unsigned seed = 1);
Eigen::Vector3d homeDockPose();                                                       // the robot's waiting pose
Eigen::Vector3d standoffPose(const std::string& target, const std::string& kb_path, const std::string& map_path);  // in front of a target
planner::Map loadMapOrScene(const std::string& map_path, double occupancy_threshold = 0.5);  // empty: the built-in home

}  // namespace chore::cli
