#include "chore/home_world.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "chore/error.hpp"

namespace chore {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {
// path -> (file stamp, home, last use): the few homes in use, not every file a long-lived planner
// node or executive was ever asked for (it kept them all, and every older version of a file that
// changed); a home in use stays alive with its holders
struct HomeCache {
  struct Slot {
    std::string stamp;
    std::shared_ptr<const home::Home> home;
    unsigned long used = 0;
  };
  std::mutex mu;  // the planner's prepared plan reads it on its own thread
  std::map<std::string, Slot> slots;
  unsigned long clock = 0;
  static constexpr size_t kCached = 8;
};
HomeCache& homeCache() {
  static HomeCache c;
  return c;
}
}  // namespace

std::shared_ptr<const home::Home> loadHomeFile(const std::string& path0) {
  const std::string path = path0.empty() ? home::defaultHomePath() : path0;
  HomeCache& c = homeCache();
  struct stat st {};
  std::string stamp;
  if (stat(path.c_str(), &st) == 0)
    stamp = std::to_string(st.st_mtim.tv_sec) + "." + std::to_string(st.st_mtim.tv_nsec) + "|" + std::to_string(st.st_size);
  const std::lock_guard<std::mutex> lock(c.mu);
  const auto it = c.slots.find(path);
  if (it != c.slots.end() && it->second.stamp == stamp && !stamp.empty()) {
    it->second.used = ++c.clock;
    return it->second.home;
  }
  std::shared_ptr<const home::Home> fresh;
  try {
    fresh = std::make_shared<const home::Home>(home::loadHome(path));
  } catch (const home::HomeError& e) {
    throw UsageError(e.what());
  }
  if (it == c.slots.end() && c.slots.size() >= HomeCache::kCached) {
    auto oldest = c.slots.begin();
    for (auto k = c.slots.begin(); k != c.slots.end(); ++k)
      if (k->second.used < oldest->second.used) oldest = k;
    c.slots.erase(oldest);
  }
  c.slots[path] = HomeCache::Slot{stamp, fresh, ++c.clock};
  return fresh;
}

size_t cachedHomes() {
  HomeCache& c = homeCache();
  const std::lock_guard<std::mutex> lock(c.mu);
  return c.slots.size();
}

std::string recordedHomePath(const nlohmann::json& summary, const std::string& given, const std::string& hint) {
  const nlohmann::json rec = summary.is_object() ? summary.value("home", nlohmann::json::object()) : nlohmann::json::object();
  const std::string path = given.empty() ? rec.value("path", std::string()) : given;
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(path);
  const home::Home& h = *h_held;
  const std::string digest = rec.value("digest", std::string());
  if (!digest.empty() && digest != h.digest)
    throw UsageError("the mission ran in home '" + rec.value("name", std::string("?")) + "' (digest " + digest + "); '" +
                     (path.empty() ? std::string("the built-in home") : path) + "' is another (digest " + h.digest + ")" + hint);
  return path;
}

void checkVariant(const home::Home& h, const std::string& variant) {
  try {
    h.worldSolids(variant);
  } catch (const home::HomeError& e) {
    throw UsageError(e.what());
  }
}

planner::SceneDescription sceneOf(const home::Home& h) {
  planner::SceneDescription s;
  s.name = h.name;
  s.min = h.min;
  s.max = h.max;
  s.resolution = h.resolution;
  for (const auto& b : h.solids) s.boxes.push_back({b.name, b.center, b.size, b.yaw});
  return s;
}

planner::SceneDescription worldSceneOf(const home::Home& h, const std::string& variant) {
  planner::SceneDescription s = sceneOf(h);
  s.boxes.clear();
  for (const auto& b : h.worldSolids(variant)) s.boxes.push_back({b.name, b.center, b.size, b.yaw});
  return s;
}

kb::Entity targetEntity(const home::Object& o) {
  kb::Entity e;
  e.name = o.name;
  e.kind = "target";
  e.cls = o.cls;
  e.description = o.description;
  auto vec = [](const Vector3d& v) {
    kb::Value x;
    x.type = kb::Value::Vector;
    x.vec = {v.x(), v.y(), v.z()};
    return x;
  };
  kb::Value yaw;
  yaw.num = o.yaw;
  e.params["position"] = vec(o.position);
  e.params["size"] = vec(o.size);
  e.params["surface_normal"] = vec(o.normal);
  e.params["yaw"] = yaw;
  return e;
}

std::vector<std::string> targetsOf(const home::Home& h, const std::string& cls) {
  std::vector<std::string> v;
  for (const auto* o : h.ofClass(cls)) v.push_back(o->name);
  return v;
}

const home::Object& targetIn(const home::Home& h, const std::string& name, const std::string& cls) {
  const home::Object* o = h.object(name);
  if (!o || o->cls != cls)
    throw UsageError("home '" + h.name + "' has no " + cls + " named '" + name + "' (its " + cls + "s: " + joinList(targetsOf(h, cls), "none") + ")");
  return *o;
}

const home::Object& storageFor(const home::Home& h, const std::string& tool) {
  const home::Object* s = h.storageOf(tool);
  if (!s) throw UsageError("home '" + h.name + "' has no storage that holds the " + tool + " (a storage object lists its tools)");
  return *s;
}

Vector3d standPose(const planner::CollisionChecker& checker, const Vector3d& p, const Vector2d* dir0, double dist) {
  auto at = [&](const Vector2d& d, double r) { return Vector3d(p.x() + r * d.x(), p.y() + r * d.y(), std::atan2(-d.y(), -d.x())); };
  std::vector<Vector2d> dirs;
  if (dir0) {
    dirs.push_back(dir0->normalized());
  } else {
    for (int k = 0; k < 16; ++k) dirs.emplace_back(std::cos(k * M_PI / 8), std::sin(k * M_PI / 8));
  }
  Vector3d best = at(dirs.front(), dist);
  double best_r = INFINITY, best_clear = -1;
  for (const Vector2d& d : dirs) {
    for (double r = dist; r <= dist + 1.0 + 1e-9; r += 0.05) {
      const Vector3d x = at(d, r);
      if (!checker.inBounds(x) || !checker.free(x)) continue;
      // the nearest free distance first, then the most clearance
      const double c = dirs.size() > 1 ? checker.clearance(x, 0.5) : 0.0;
      if (r < best_r - 1e-9 || (std::abs(r - best_r) < 1e-9 && c > best_clear + 1e-9)) best = x, best_r = r, best_clear = c;
      break;
    }
  }
  return best;
}

std::vector<Vector3d> posesAround(const Vector3d& c) {
  std::vector<Vector3d> v;
  for (double dist : {0.15, 0.3, 0.45, 0.6})
    for (int k = 0; k < 8; ++k) {
      const double ang = c.z() + M_PI + (k % 2 ? 1 : -1) * ((k + 1) / 2) * M_PI / 4;
      v.emplace_back(c.x() + dist * std::cos(ang), c.y() + dist * std::sin(ang), c.z());
    }
  return v;
}

Vector3d pickupPose(const home::Home& h, const Model& model, const kb::Entity& tool, const planner::Map& map) {
  const home::Object& s = storageFor(h, tool.name);
  const Vector3d hang = s.tools.at(tool.name);
  const double dist = tool.params.count("pickup_distance") ? tool.at("pickup_distance").num : 1.0;
  const double turn = tool.params.count("pickup_turn") ? tool.at("pickup_turn").num : 0.0;
  const Vector2d* access = s.access ? &*s.access : nullptr;
  const planner::CollisionChecker checker(map, planner::Footprint::justinDriving(0.03));
  // the facing heading: from the access side, else from the roomiest side
  const Vector3d stand = standPose(checker, s.position, access, dist);
  const double facing = stand.z() + turn;
  // the grasping hand in the base frame, where the home posture holds it
  Data d(model);
  VectorX q = homePosture(model);
  q.head<3>().setZero();
  forwardKinematics(model, d, q);
  Eigen::Matrix3d R;
  Vector3d hand;
  framePose(model, d, model.frameId(tool.params.count("grasp") && tool.at("grasp").str == "left" ? "left_tcp" : "right_tcp"), R, hand);
  // the hand over the hang point, else off it (the base shifted, nearest first) by up to what the
  // grasp tolerance leaves over the height between them, at the nearest heading
  const double tol = tool.params.count("grasp_tolerance") ? tool.at("grasp_tolerance").num : 0.3;
  const double dz = std::abs(hand.z() - hang.z());
  std::vector<Vector2d> shifts;
  for (double x = -0.3; x <= 0.3 + 1e-9; x += 0.05)
    for (double y = -0.3; y <= 0.3 + 1e-9; y += 0.05)
      if (x * x + y * y + dz * dz <= tol * tol + 1e-12) shifts.emplace_back(x, y);
  std::stable_sort(shifts.begin(), shifts.end(), [](const Vector2d& a, const Vector2d& b) { return a.norm() < b.norm() - 1e-9; });
  // First with a roomier footprint (8 cm round the driving footprint's 3): the base ends a drive
  // a few cm off its goal and the arms swing as it brakes, and a pickup pose 3 cm from a shelf
  // beside the stand had the left elbow on the shelf, 38-71 N. Where none is that free, 3 cm.
  const planner::CollisionChecker roomy(map, planner::Footprint::justinDriving(0.08));
  for (const planner::CollisionChecker* ck : {&roomy, &checker})
    for (const Vector2d& sh : shifts)
      for (int k = 0; k <= 16; ++k) {
        const double th = facing + (k % 2 ? 1 : -1) * ((k + 1) / 2) * M_PI / 16;
        const Vector2d off = Eigen::Rotation2Dd(th) * hand.head<2>() - sh;
        const Vector3d base(hang.x() - off.x(), hang.y() - off.y(), th);
        if (!ck->inBounds(base) || !ck->free(base)) continue;
        // and reachable: a way out of it 0.6 m long is free, straight back or to a side (the base
        // drives in any direction; a free pose in a pocket between the stand and the furniture is
        // none to drive to)
        bool way_out = false;
        for (double a : {M_PI, M_PI / 2, -M_PI / 2, 3 * M_PI / 4, -3 * M_PI / 4}) {
          bool clear = true;
          for (double d = 0.1; d <= 0.6 + 1e-9 && clear; d += 0.1)
            clear = checker.free(base + Vector3d(d * std::cos(th + a), d * std::sin(th + a), 0));
          if ((way_out = clear)) break;
        }
        if (way_out) return base;
      }
  return Vector3d(stand.x(), stand.y(), facing);
}

}  // namespace chore
