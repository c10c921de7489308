// What `chore plan base|place|tool --json` computes, for the CLI and the planner service.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/home.hpp"
#include "chore/planner.hpp"

namespace chore {

// The map a plan is made on: a map file, else the home's belief, else the home's solids; the
// home (empty: the built-in one) gives the targets too; and the boxes a client learned (from
// contact), occupied on top of it. Sent over LCM as such (plan_request_t home, map, obstacles).
struct MapSpec {
  std::string path;
  std::string home;  // a home file, "" the built-in home
  std::vector<planner::SceneBox> learned;
  // how a map file is read (its frame, floor, unknown space, noise): over the home's belief
  // options when the map is the home's belief, over the defaults for a map file given as path
  // (plan_request_t map_options, as JSON)
  home::BeliefOptions read;
  MapSpec(std::string p = "") : path(std::move(p)) {}  // NOLINT: a path is a map with nothing learned
  MapSpec(const char* p) : path(p) {}                  // NOLINT
};

// chore: the robot carries its tool (the footprint holds it); empty: no tool
nlohmann::json planBaseJson(const planner::BasePlanRequest& req, const MapSpec& map, unsigned seed, double margin,
                            const std::string& chore = "", const std::string& kb_path = "");
nlohmann::json planToolJson(const std::string& chore, std::string target, const MapSpec& map,
                            const std::string& kb_path, bool place_only,
                            const std::vector<Eigen::Vector3d>& avoid_bases = {}, unsigned seed = 1);
// A base pose facing a target of the home: along a vertical surface's normal, a horizontal one's
// from the side that leaves the robot the most room; 0.9 m, or the nearest farther one it fits.
Eigen::Vector3d standoffPose(const std::string& target, const MapSpec& map);
planner::Map loadMapOrScene(const MapSpec& map, double occupancy_threshold = 0.5);
// The options a map file of the spec is read with (see MapSpec::read).
planner::MapOptions mapOptions(const MapSpec& map, double occupancy_threshold = 0.5);
// The OctoMap/FCL occupancy threshold planBaseJson and planToolJson take the map with (0.5;
// chore plan --occupancy sets it for its one request)
double& occupancyThreshold();
// What reading the map did (planner::MapReport), as the commands' JSON gives it under "map_read"
// (with in_words, and stage_ms: wall time, which the planner service leaves out of its answers).
nlohmann::json mapReportJson(const planner::MapReport& r);
// ... and in words, one line (empty for a map built from boxes).
std::string mapReportWords(const planner::MapReport& r);
// [x, y, z] (a pose x, y, heading)
nlohmann::json poseJson(const Eigen::Vector3d& p);

}  // namespace chore
