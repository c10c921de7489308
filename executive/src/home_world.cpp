#include "home_world.hpp"

#include <sys/stat.h>
#include <sys/wait.h>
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

#include "cli_util.hpp"
#include "params.hpp"
#include "sim.hpp"

namespace chore::cli {

using Eigen::Vector2d;
using Eigen::Vector3d;

PlantParams missionPlantParams(PlantParams::Integrator integrator) {
  PlantParams pp;
  pp.tool_contact_stiffness = 3000;
  pp.tool_contact_damping = 60;
  pp.integrator = integrator;
  return pp;
}

PlantParams::Integrator parseIntegrator(const std::string& name) {
  if (name == "heun") return PlantParams::Integrator::Heun;
  if (name == "rk4") return PlantParams::Integrator::RK4;
  throw UsageError("--integrator: unknown integrator '" + name + "' (known: heun, rk4)");
}

const char* integratorName(PlantParams::Integrator integrator) {
  return integrator == PlantParams::Integrator::Heun ? "heun" : "rk4";
}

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

void buildHome(Plant& plant, const Model& model, const home::Home& h, const std::string& variant) {
  checkVariant(h, variant);
  Surface floor;
  floor.name = "floor";
  plant.addSurface(floor);
  std::set<std::string> cups;  // the bodies of mugs: the brush works inside them
  for (const auto& o : h.objects)
    if (o.cls == "mug" && !o.solid.empty()) cups.insert(o.solid);
  const Vector3d mid = 0.5 * (h.min + h.max);
  for (const auto& b : h.worldSolids(variant)) {
    Surface s;
    s.name = b.name;
    s.point = b.center;
    s.half = 0.5 * b.size;
    if (cups.count(b.name)) {  // its inner wall and bottom
      s.type = Surface::Cup;
      plant.addSurface(s);
      continue;
    }
    s.type = Surface::Box;
    s.R = Eigen::AngleAxisd(b.yaw, Vector3d::UnitZ()).toRotationMatrix();
    // outer walls thickened outward (the inner faces stay): the penalty contact of a thin box
    // pushes a volume that got past its middle out through the far side
    if (b.kind == "wall" && b.yaw == 0)
      for (int ax = 0; ax < 2; ++ax)
        if (s.half[ax] < 0.1 && std::abs(b.center[ax] - mid[ax]) > 0.45 * (h.max[ax] - h.min[ax])) {
          const double sgn = b.center[ax] > mid[ax] ? 1 : -1;
          s.point[ax] += sgn * 0.25;
          s.half[ax] += 0.25;
        }
    plant.addSurface(s);
  }
  VectorX q = homePosture(model);
  q.head<3>() = h.dock;
  plant.setState(q, VectorX::Zero(model.nq));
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

namespace {
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : c == '"' ? "&quot;" : std::string(1, c);
  return o;
}
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}
}  // namespace

TopView::TopView(const home::Home* h, Eigen::Vector2d lo_, Eigen::Vector2d hi_, double width_px) : home(h), lo(lo_), hi(hi_), width(width_px) {
  scale = (width - 2 * pad) / std::max(hi.x() - lo.x(), hi.y() - lo.y());
  height = (hi.y() - lo.y()) * scale + 2 * pad + 18;
}

std::string TopView::open(const std::string& highlight) const {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
    << height << "\" font-family=\"sans-serif\">\n";
  o << "<rect width=\"" << width << "\" height=\"" << height << "\" fill=\"#ffffff\"/>\n";
  if (!home) return o.str();
  for (const auto& b : home->solids)
    o << "<rect x=\"" << num(X(b.center.x() - b.size.x() / 2)) << "\" y=\"" << num(Y(b.center.y() + b.size.y() / 2)) << "\" width=\""
      << num(b.size.x() * scale) << "\" height=\"" << num(b.size.y() * scale) << "\" fill=\"" << (b.kind == "wall" ? "#707070" : "#b0b0b0")
      << "\" transform=\"rotate(" << num(-b.yaw * 180 / M_PI) << " " << num(X(b.center.x())) << " " << num(Y(b.center.y())) << ")\"><title>"
      << esc(b.name) << "</title></rect>\n";
  for (const auto& ob : home->objects) {
    const bool hl = ob.name == highlight;
    if (ob.cls == "floor")  // the area to sweep
      o << "<rect x=\"" << num(X(ob.position.x() - ob.size.x() / 2)) << "\" y=\"" << num(Y(ob.position.y() + ob.size.y() / 2)) << "\" width=\""
        << num(ob.size.x() * scale) << "\" height=\"" << num(ob.size.y() * scale) << "\" fill=\"none\" stroke=\"" << (hl ? "#ff8000" : "#60a060")
        << "\" stroke-dasharray=\"6 4\"/>\n";
    if (ob.cls == "window") {  // the pane along its wall
      const Vector2d t(-ob.normal.y(), ob.normal.x()), a = ob.position.head<2>() - 0.5 * ob.size.x() * t, b = ob.position.head<2>() + 0.5 * ob.size.x() * t;
      o << "<line x1=\"" << num(X(a.x())) << "\" y1=\"" << num(Y(a.y())) << "\" x2=\"" << num(X(b.x())) << "\" y2=\"" << num(Y(b.y()))
        << "\" stroke=\"" << (hl ? "#ff8000" : "#3090ff") << "\" stroke-width=\"5\"/>\n";
    }
    o << "<circle class=\"object\" cx=\"" << num(X(ob.position.x())) << "\" cy=\"" << num(Y(ob.position.y())) << "\" r=\"" << (hl ? 6 : 3)
      << "\" fill=\"" << (hl ? "#ff8000" : "#202020") << "\"/><text class=\"label\" x=\"" << num(X(ob.position.x()) + 6) << "\" y=\""
      << num(Y(ob.position.y()) - 5) << "\" font-size=\"11\" fill=\"" << (hl ? "#b05000" : "#202020") << "\">" << esc(ob.name) << "</text>\n";
  }
  const Vector3d& d = home->dock;
  o << "<circle cx=\"" << num(X(d.x())) << "\" cy=\"" << num(Y(d.y())) << "\" r=\"5\" fill=\"none\" stroke=\"#00a050\" stroke-width=\"2\"/>"
    << "<text class=\"label\" x=\"" << num(X(d.x()) + 7) << "\" y=\"" << num(Y(d.y()) + 4) << "\" font-size=\"11\" fill=\"#00a050\">dock</text>\n";
  return o.str();
}

std::string TopView::close() const {
  std::ostringstream o;
  const double y0 = height - 14;
  o << "<line class=\"scalebar\" x1=\"" << num(pad) << "\" y1=\"" << num(y0) << "\" x2=\"" << num(pad + scale) << "\" y2=\"" << num(y0)
    << "\" stroke=\"#000\" stroke-width=\"2\"/><text x=\"" << num(pad + scale + 4) << "\" y=\"" << num(y0 + 4)
    << "\" font-size=\"11\">1 m</text>\n";
  o << "<text x=\"" << num(width - pad) << "\" y=\"" << num(y0 + 4) << "\" font-size=\"11\" text-anchor=\"end\">x " << num(lo.x()) << " to "
    << num(hi.x()) << " m (east), y " << num(lo.y()) << " to " << num(hi.y()) << " m (north)</text>\n";
  o << "</svg>\n";
  return o.str();
}

void writeHomeSvg(const home::Home& h, const std::string& path) {
  const TopView v(&h, h.min.head<2>(), h.max.head<2>());
  std::ofstream f(path, std::ios::trunc);
  if (!f) throw UsageError("cannot write '" + path + "'");
  f << v.open() << v.close();
  if (!f.good()) throw UsageError("cannot write '" + path + "'");
}

void writeHomePng(const home::Home& h, const std::string& path) {
  const std::string svg = path + ".tmp.svg";
  writeHomeSvg(h, svg);
  const pid_t pid = fork();
  if (pid == 0) {
    execlp("rsvg-convert", "rsvg-convert", "-o", path.c_str(), svg.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  if (pid > 0) waitpid(pid, &status, 0);
  std::remove(svg.c_str());
  if (pid < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw UsageError(WIFEXITED(status) && WEXITSTATUS(status) == 127 ? "--png needs rsvg-convert (scripts/bootstrap installs librsvg2-bin)"
                                                                      : "rsvg-convert could not write '" + path + "'");
}

}  // namespace chore::cli
