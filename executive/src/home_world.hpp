// The home the commands work in (--home FILE, default the built-in home): its file read once,
// the plant's world built from it, the planner's scene taken from it, its objects as the targets
// of the knowledge base's chores, and the stand poses found by a search over its geometry.
// Shared by `chore run` (in process), `chore node plant`, the planner service and `chore plan`.
#pragma once

#include <memory>

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "chore/home.hpp"
#include "chore/knowledge.hpp"
#include "chore/model.hpp"
#include "chore/planner.hpp"
#include "chore/plant.hpp"

namespace chore::cli {

// The mission's plant parameters: the tool tip is compliant like a wiper's rubber lip or
// bristles (3 kN/m); the robot's own volumes meet the scene stiffly. Integrated with Heun's
// method by default: every mission's outcome the same as with RK4 to the digits reported, at
// half the dynamics evaluations (docs/design.md, "Robot model and dynamics").
PlantParams missionPlantParams(PlantParams::Integrator integrator = PlantParams::Integrator::Heun);
// "heun" or "rk4" (UsageError naming both for anything else), and back.
PlantParams::Integrator parseIntegrator(const std::string& name);
const char* integratorName(PlantParams::Integrator integrator);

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
// A home object as a knowledge-base target entity (position, yaw, size, surface_normal), the
// form the tool-path planner and the executive read.
kb::Entity targetEntity(const home::Object& o);
// The names of the home's objects of a class, in the file's order.
std::vector<std::string> targetsOf(const home::Home& h, const std::string& cls);
// The home's object `name` as a target of `cls`; UsageError naming the home and the candidates.
const home::Object& targetIn(const home::Home& h, const std::string& name, const std::string& cls);
// The storage that holds `tool`; UsageError naming the home when none does.
const home::Object& storageFor(const home::Home& h, const std::string& tool);

// Adds the world's surfaces (the solids, the unmapped ones, the variant's; an object of class
// mug is a cup the brush works in) and docks the robot in its home posture at the home's dock.
void buildHome(Plant& plant, const Model& model, const home::Home& h, const std::string& variant);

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

// A top view of a home in SVG: the solids in grey, each object marked and labelled (the
// highlighted one in orange), a 1 m scale bar and the axes' extent in metres. X and Y map metres
// to the picture; open() writes the header and the home, close() the scale bar and the end, and
// whatever a caller draws goes between them.
struct TopView {
  TopView(const home::Home* h, Eigen::Vector2d lo, Eigen::Vector2d hi, double width_px = 640);
  double X(double x) const { return pad + (x - lo.x()) * scale; }
  double Y(double y) const { return height - pad - 18 - (y - lo.y()) * scale; }
  std::string open(const std::string& highlight = "") const;
  std::string close() const;
  const home::Home* home;
  Eigen::Vector2d lo, hi;
  double width, height, scale, pad = 28;
};
// The home's top view as a standalone SVG file, and as PNG (rendered by rsvg-convert).
void writeHomeSvg(const home::Home& h, const std::string& path);
void writeHomePng(const home::Home& h, const std::string& path);

}  // namespace chore::cli
