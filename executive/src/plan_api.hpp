// What `chore plan base|place|tool --json` computes, for the CLI and the planner service.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/planner.hpp"

namespace chore::cli {

// The map a plan is made on: a file (empty: the built-in home) and the boxes a client learned
// (from contact), occupied on top of it. Sent over LCM as such (plan_request_t map, obstacles):
// a planner on another machine plans on what the executive knows, without a shared file.
struct MapSpec {
  std::string path;
  std::vector<planner::SceneBox> learned;
  MapSpec(std::string p = "") : path(std::move(p)) {}  // NOLINT: a path is a map with nothing learned
  MapSpec(const char* p) : path(p) {}                  // NOLINT
};

// chore: the robot carries its tool (the footprint holds it); empty: no tool
nlohmann::json planBaseJson(const planner::BasePlanRequest& req, const MapSpec& map, unsigned seed, double margin,
                            const std::string& chore = "", const std::string& kb_path = "");
nlohmann::json planToolJson(const std::string& chore, std::string target, const MapSpec& map,
                            const std::string& kb_path, bool place_only,
                            const std::vector<Eigen::Vector3d>& avoid_bases = {}, unsigned seed = 1);
Eigen::Vector3d homeDockPose();                                                       // the robot's waiting pose
Eigen::Vector3d standoffPose(const std::string& target, const std::string& kb_path, const MapSpec& map);  // in front of a target
planner::Map loadMapOrScene(const MapSpec& map, double occupancy_threshold = 0.5);  // empty path: the built-in home

}  // namespace chore::cli
