// The home the commands work in (--home FILE, default the built-in home) as the planner and
// the executive see it: its file read once, the planner's scene taken from it, its objects as
// the targets of the knowledge base's chores, and the stand poses found by a search over its
// geometry. (The simulated world built from it is the chore command's: apps/chore/sim_world.)
#pragma once

#include <memory>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/home.hpp"
#include "chore/knowledge.hpp"
#include "chore/model.hpp"
#include "chore/planner.hpp"

namespace chore {

// The home of a path ("" the built-in home), read once per path and modification time and
// shared with its holders (a home stays valid while held, also after the file changed and was
// read anew); the last 8 paths are cached. UsageError with the loader's reason for a bad file.
std::shared_ptr<const home::Home> loadHomeFile(const std::string& path);
// how many homes the cache holds (at most 8)
size_t cachedHomes();
// The home file a logged mission ran in: `given`, else the path its summary's "home" records ("":
// the built-in home). UsageError when that file cannot be read or is another home than the
// mission's (the digests differ); `hint` ends that message (how to give the right one).
std::string recordedHomePath(const nlohmann::json& summary, const std::string& given, const std::string& hint = "");
// A variant of the home ("" none); UsageError naming the known ones for anything else.
void checkVariant(const home::Home& h, const std::string& variant);
// The planner's scene: the home's solids (not the unmapped ones, not a variant's).
planner::SceneDescription sceneOf(const home::Home& h);
// The home as it is: its solids, the unmapped ones and the variant's (what a scan sees and what
// paths are re-checked against); HomeError for an unknown variant.
planner::SceneDescription worldSceneOf(const home::Home& h, const std::string& variant = "");
// A home object as a knowledge-base target entity (position, yaw, size, surface_normal), the
// form the tool-path planner and the executive read.
kb::Entity targetEntity(const home::Object& o);
// The names of the home's objects of a class, in the file's order.
std::vector<std::string> targetsOf(const home::Home& h, const std::string& cls);
// The home's object `name` as a target of `cls`; UsageError naming the home and the candidates.
const home::Object& targetIn(const home::Home& h, const std::string& name, const std::string& cls);
// The storage that holds `tool`; UsageError naming the home when none does.
const home::Object& storageFor(const home::Home& h, const std::string& tool);

// A base pose facing the point p from `dist` (or the nearest farther one, 5 cm steps up to
// dist + 1 m) where the checker (the driving footprint in the map) finds it free: along the horizontal direction
// dir when given, else the one of 16 around p that leaves the footprint the largest clearance.
// Falls back to dist along the best direction (the planner then says why it cannot go there).
Eigen::Vector3d standPose(const planner::CollisionChecker& checker, const Eigen::Vector3d& p, const Eigen::Vector2d* dir, double dist);
// The poses around c with its heading, nearest first, behind it first: 0.15, 0.3, 0.45 and 0.6 m
// away in eight directions (behind, then alternately to either side). Where a drive backs out
// of a pose it cannot leave, and where the floor plan asks whether such a way out exists.
std::vector<Eigen::Vector3d> posesAround(const Eigen::Vector3d& c);

// Where the robot stands to take `tool` from its storage: the grasping hand, where the home
// posture holds it, over the point where the tool hangs (or off it, the base shifted by as much as
// the tool's grasp_tolerance leaves over the height between them, nearest first); the base facing the
// storage from its access side (or the roomiest side), turned by the tool's pickup_turn, else the
// nearest heading in 1/16 turns at which the driving footprint is free there and on a way out of it
// (0.6 m straight back or to a side). None such: the tool's pickup_distance
// from the storage, facing it (the grasp check then fails with the hand's distance).
Eigen::Vector3d pickupPose(const home::Home& h, const Model& model, const kb::Entity& tool, const planner::Map& map);

}  // namespace chore
