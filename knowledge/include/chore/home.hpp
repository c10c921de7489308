// A home description: one JSON file per home that holds everything chore knows of a home's
// instances (schema: data/homes/home.schema.json, format "chore-home", version 1):
//   - geometry: the solids (walls, furniture, objects with a body) as boxes, oriented about z;
//     the floor's extent (bounds; the floor at bounds.min z = 0, where the robot stands);
//   - object instances with their class (window, floor, table, mug, storage, ...): pose, size,
//     working surface's normal; a storage lists the tools it holds and where each hangs;
//   - the robot's dock pose;
//   - optionally a belief: an OctoMap of the same home as the robot knows it (default: built
//     from the solids), unmapped solids (in the world, not in the belief) and named variants
//     that add unmapped solids ("blocked": a chair by the window).
// The knowledge base keeps what holds in every home: chores, tools and class-level parameters.
// The planner reads the same file's solids as a scene description (bounds, resolution, boxes).
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace chore::home {

class HomeError : public std::runtime_error {
 public:
  explicit HomeError(const std::string& w) : std::runtime_error(w) {}
};

inline constexpr int kFormatVersion = 1;

struct Solid {
  std::string name;
  std::string kind = "furniture";  // wall, furniture, object (an instance's body)
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), size = Eigen::Vector3d::Zero();
  double yaw = 0;  // about z [rad]
};

struct Object {
  std::string name, cls, description;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // windows: on the wall's room-side face
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      // surfaces: width, height (length), thickness
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // outward unit normal of the working surface
  double yaw = 0;
  std::string solid;  // the solid that is its body (a mug, a table), empty: none
  // storage: the tools it holds, each with the point where it hangs (world)
  std::map<std::string, Eigen::Vector3d> tools;
  // storage: the horizontal direction from it toward where the robot stands to take a tool
  // (its open side; not necessarily of unit length); absent: searched in the map
  std::optional<Eigen::Vector2d> access;
};

// An opening in a wall the robot passes (informational: the solids are the geometry).
struct Doorway {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double width = 0;  // [m]
};

struct Variant {
  std::string name, description;
  std::vector<Solid> unmapped;  // added to the world, not to the belief
};

// How the belief's map lies in the home and is read (chore::planner::MapOptions; absent: the
// defaults there): its frame, the floor's level in it, the band above the floor that is the
// floor, unknown space, the speckle filter.
struct BeliefOptions {
  std::optional<Eigen::Vector4d> origin;  // x, y, z, yaw: a map point p lands at R(yaw) p + (x, y, z); z NaN: from the floor
  std::optional<double> floor_z, floor_clearance;
  std::optional<bool> unknown_occupied;
  std::optional<int> speckle_voxels;
};

struct Home {
  std::string name, description;
  std::string path;    // the file it was read from ("" for a generated one not yet written)
  std::string digest;  // of the file's canonical JSON (16 hex digits, FNV-1a 64)
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();
  double resolution = 0.05;
  Eigen::Vector3d dock = Eigen::Vector3d::Zero();  // x, y, theta
  std::string belief;                              // an OctoMap file (relative to the home file), "": from the solids
  BeliefOptions belief_options;                    // "belief": {"map": FILE, "origin": ..., ...}
  std::vector<Solid> solids;
  std::vector<Solid> unmapped;
  std::vector<Object> objects;
  std::vector<Doorway> doorways;
  std::vector<Variant> variants;

  const Object* object(const std::string& name) const;  // nullptr if none
  std::vector<const Object*> ofClass(const std::string& cls) const;
  const Solid* solid(const std::string& name) const;
  const Variant* variant(const std::string& name) const;
  // the storage that holds `tool` (nullptr if none does)
  const Object* storageOf(const std::string& tool) const;
  // the belief file's path, resolved against the home file's folder ("" if none)
  std::string beliefPath() const;
  // the solids of the world: the home's, its unmapped ones and the variant's (HomeError for an
  // unknown variant, naming the known ones)
  std::vector<Solid> worldSolids(const std::string& variant) const;
};

// The belief options as JSON (the keys of "belief" but "map"; empty: none given) and back (what
// names the document in errors; HomeError for an invalid one).
nlohmann::json beliefOptionsJson(const BeliefOptions& o);
BeliefOptions parseBeliefOptions(const nlohmann::json& j, const std::string& what);

// data/homes/home.json: the built-in home, the default everywhere
std::string defaultHomePath();
// Reads and validates a home file. HomeError with a short reason for a missing, unreadable,
// oversized (> 16 MiB), deeply nested (> 32 levels) or otherwise invalid file.
Home loadHome(const std::string& path);
// Validates a document (what loadHome reads); `where` names it in errors.
Home parseHome(const nlohmann::json& doc, const std::string& where);
nlohmann::json toJson(const Home& h);
// Writes the home atomically (a temporary file renamed over the target).
void saveHome(const Home& h, const std::string& path);
// The problems a home's geometry shows that loading does not reject, in words: solids that
// overlap (other than walls meeting walls or an object's body standing on furniture), objects
// outside the bounds, a window not on a wall face.
std::vector<std::string> geometryProblems(const Home& h);

// A plausible flat (chore home generate), the same for the same options: 2-5 rooms split by walls
// with doorways 1.6-2.0 m wide (the robot is 1.42 m wide with its arms in the carrying posture),
// 1-3 windows of several sizes and heights on outer walls, a kitchen table with a mug, a tool
// storage with the window wiper, the broom and the mug brush, furniture along the walls, the
// living room's floor to sweep and the dock in its free middle.
struct GenerateOptions {
  unsigned long long seed = 1;
  int rooms = 0;                   // 0: drawn from the seed (2-5)
  double width = 0, depth = 0;     // [m] 0: drawn from the seed (7-12 x 5.5-9)
};
Home generate(const GenerateOptions& opt);

}  // namespace chore::home
