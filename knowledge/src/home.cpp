// The home description: reading, validation, canonical form, atomic writing.
#include "chore/home.hpp"
#include "chore/text.hpp"

#include <unistd.h>

#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#ifndef CHORE_SOURCE_DIR
#define CHORE_SOURCE_DIR "."
#endif

namespace chore::home {

using Eigen::Vector2d;
using Eigen::Vector3d;
using nlohmann::json;

namespace {

constexpr size_t kMaxBytes = size_t(16) << 20;
constexpr int kMaxDepth = 32;
constexpr size_t kMaxItems = 100000;

// a short, printable rendering of a name for an error (never the whole input)
std::string shown(const std::string& s) { return printable(s, 60); }

struct Reader {
  std::string where;
  [[noreturn]] void fail(const std::string& what) const { throw HomeError(where + ": " + what); }
  double num(const json& j, const std::string& what, double lo, double hi) const {
    if (!j.is_number()) fail(what + " must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream o;
      o << what << " must be in [" << lo << ", " << hi << "]";
      fail(o.str());
    }
    return v;
  }
  Vector3d v3(const json& j, const std::string& what, double lo = -1e3, double hi = 1e3) const {
    if (!j.is_array() || j.size() != 3) fail(what + " must be [x, y, z]");
    return Vector3d(num(j[0], what, lo, hi), num(j[1], what, lo, hi), num(j[2], what, lo, hi));
  }
  std::string str(const json& j, const std::string& what, bool name = false) const {
    if (!j.is_string()) fail(what + " must be a string");
    const std::string s = j.get<std::string>();
    if (s.size() > 1000) fail(what + " is longer than 1000 characters");
    if (name) {
      if (s.empty()) fail(what + " must not be empty");
      for (unsigned char c : s)
        if (!(std::isalnum(c) || c == '_' || c == '-')) fail(what + " '" + shown(s) + "': letters, digits, _ and - only");
    }
    return s;
  }
  const json& array(const json& o, const char* key, const std::string& what) const {
    static const json empty = json::array();
    if (!o.contains(key)) return empty;
    const json& a = o.at(key);
    if (!a.is_array()) fail(what + " must be an array");
    if (a.size() > kMaxItems) fail(what + " has more than 100000 entries");
    return a;
  }
  void keys(const json& o, const std::string& what, std::initializer_list<const char*> known) const {
    if (!o.is_object()) fail(what + " must be an object");
    for (auto it = o.begin(); it != o.end(); ++it) {
      bool ok = false;
      for (const char* k : known) ok |= it.key() == k;
      if (!ok) {
        std::string list;
        for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
        fail(what + ": unknown field '" + shown(it.key()) + "' (known: " + list + ")");
      }
    }
  }
  Solid solid(const json& b, const std::string& what) const {
    keys(b, what, {"name", "kind", "center", "size", "yaw"});
    Solid s;
    if (!b.contains("name") || !b.contains("center") || !b.contains("size")) fail(what + " needs name, center and size");
    s.name = str(b["name"], what + ".name", true);
    const std::string w = what + " '" + s.name + "'";
    if (b.contains("kind")) {
      s.kind = str(b["kind"], w + ".kind");
      if (s.kind != "wall" && s.kind != "furniture" && s.kind != "object") fail(w + ".kind must be wall, furniture or object");
    }
    s.center = v3(b["center"], w + ".center");
    s.size = v3(b["size"], w + ".size", 1e-3, 1e3);
    if (b.contains("yaw")) s.yaw = num(b["yaw"], w + ".yaw", -7, 7);
    return s;
  }
};

// FNV-1a 64 over the canonical dump: the same home gives the same digest whatever its layout
std::string digestOf(const json& canonical) {
  const std::string s = canonical.dump();
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

json v3j(const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json solidJson(const Solid& s) {
  json j = {{"name", s.name}, {"kind", s.kind}, {"center", v3j(s.center)}, {"size", v3j(s.size)}};
  if (s.yaw != 0) j["yaw"] = s.yaw;
  return j;
}

}  // namespace

const Object* Home::object(const std::string& n) const {
  for (const auto& o : objects)
    if (o.name == n) return &o;
  return nullptr;
}
std::vector<const Object*> Home::ofClass(const std::string& cls) const {
  std::vector<const Object*> v;
  for (const auto& o : objects)
    if (o.cls == cls) v.push_back(&o);
  return v;
}
const Solid* Home::solid(const std::string& n) const {
  for (const auto& s : solids)
    if (s.name == n) return &s;
  return nullptr;
}
const Variant* Home::variant(const std::string& n) const {
  for (const auto& v : variants)
    if (v.name == n) return &v;
  return nullptr;
}
const Object* Home::storageOf(const std::string& tool) const {
  for (const auto& o : objects)
    if (o.cls == "storage" && o.tools.count(tool)) return &o;
  return nullptr;
}
std::string Home::beliefPath() const {
  if (belief.empty()) return "";
  const std::filesystem::path b(belief);
  if (b.is_absolute() || path.empty()) return belief;
  return (std::filesystem::path(path).parent_path() / b).string();
}
std::vector<Solid> Home::worldSolids(const std::string& v) const {
  std::vector<Solid> s = solids;
  s.insert(s.end(), unmapped.begin(), unmapped.end());
  if (!v.empty()) {
    const Variant* var = variant(v);
    if (!var) {
      std::string known;
      for (const auto& x : variants) known += (known.empty() ? "" : ", ") + x.name;
      throw HomeError("home '" + name + "' has no variant '" + shown(v) + "' (known: " + (known.empty() ? "none" : known) + ")");
    }
    s.insert(s.end(), var->unmapped.begin(), var->unmapped.end());
  }
  return s;
}

std::string defaultHomePath() { return std::string(CHORE_SOURCE_DIR) + "/data/homes/home.json"; }

BeliefOptions beliefOptions(const Reader& r, const json& b, const std::string& what) {
  r.keys(b, what, {"map", "origin", "floor_z", "floor_clearance", "unknown", "speckle_voxels"});
  BeliefOptions o;
  if (b.contains("origin")) {
    const json& a = b["origin"];
    if (!a.is_array() || (a.size() != 4 && a.size() != 3))
      r.fail(what + ".origin must be [x, y, z, yaw] (m, m, m, rad) or [x, y, yaw] (z: the floor's level moved to 0)");
    const bool has_z = a.size() == 4;
    Eigen::Vector4d v(r.num(a[0], what + ".origin x", -1e4, 1e4), r.num(a[1], what + ".origin y", -1e4, 1e4),
                      has_z ? r.num(a[2], what + ".origin z", -1e4, 1e4) : NAN,
                      r.num(a[has_z ? 3 : 2], what + ".origin yaw", -2 * M_PI, 2 * M_PI));
    o.origin = v;
  }
  if (b.contains("floor_z")) o.floor_z = r.num(b["floor_z"], what + ".floor_z", -1e4, 1e4);
  if (b.contains("floor_clearance")) o.floor_clearance = r.num(b["floor_clearance"], what + ".floor_clearance", 0, 0.5);
  if (b.contains("unknown")) {
    const std::string u = r.str(b["unknown"], what + ".unknown");
    if (u != "free" && u != "occupied") r.fail(what + ".unknown must be \"free\" or \"occupied\"");
    o.unknown_occupied = u == "occupied";
  }
  if (b.contains("speckle_voxels")) {
    if (!b["speckle_voxels"].is_number_integer()) r.fail(what + ".speckle_voxels must be an integer");
    o.speckle_voxels = static_cast<int>(r.num(b["speckle_voxels"], what + ".speckle_voxels", 0, 1000));
  }
  return o;
}

json beliefOptionsJson(const BeliefOptions& o) {
  json b = json::object();
  if (o.origin)
    b["origin"] = std::isnan((*o.origin)[2]) ? json{(*o.origin)[0], (*o.origin)[1], (*o.origin)[3]}
                                             : json{(*o.origin)[0], (*o.origin)[1], (*o.origin)[2], (*o.origin)[3]};
  if (o.floor_z) b["floor_z"] = *o.floor_z;
  if (o.floor_clearance) b["floor_clearance"] = *o.floor_clearance;
  if (o.unknown_occupied) b["unknown"] = *o.unknown_occupied ? "occupied" : "free";
  if (o.speckle_voxels) b["speckle_voxels"] = *o.speckle_voxels;
  return b;
}

BeliefOptions parseBeliefOptions(const json& j, const std::string& where) {
  Reader r{where};
  if (!j.is_object()) r.fail("map options must be an object");
  return beliefOptions(r, j, "map options");
}

Home parseHome(const json& j, const std::string& where) {
  Reader r{where};
  r.keys(j, "the home", {"format", "version", "name", "description", "bounds", "resolution", "dock", "belief",
                         "boxes", "objects", "unmapped", "doorways", "variants", "$schema"});
  if (!j.contains("format") || j["format"] != "chore-home") r.fail("not a chore home file (\"format\": \"chore-home\" missing)");
  if (!j.contains("version") || !j["version"].is_number_integer()) r.fail("\"version\" must be an integer");
  if (j["version"].get<long long>() != kFormatVersion)
    r.fail("format version " + std::to_string(j["version"].get<long long>()) + " is not supported (this chore reads version " +
           std::to_string(kFormatVersion) + ")");
  Home h;
  h.name = j.contains("name") ? r.str(j["name"], "name", true) : "home";
  if (j.contains("description")) h.description = r.str(j["description"], "description");
  if (!j.contains("bounds") || !j["bounds"].is_object()) r.fail("\"bounds\": {min, max} is required");
  r.keys(j["bounds"], "bounds", {"min", "max"});
  if (!j["bounds"].contains("min") || !j["bounds"].contains("max")) r.fail("\"bounds\" needs min and max");
  h.min = r.v3(j["bounds"]["min"], "bounds.min");
  h.max = r.v3(j["bounds"]["max"], "bounds.max");
  if (!((h.max - h.min).array() > 0.5).all()) r.fail("bounds.max must exceed bounds.min by more than 0.5 m on each axis");
  if (((h.max - h.min).head<2>().array() > 200).any()) r.fail("bounds span more than 200 m");
  if (j.contains("resolution")) h.resolution = r.num(j["resolution"], "resolution", 0.01, 0.5);
  if (h.min.z() != 0) r.fail("bounds.min z must be 0: the floor, where the robot stands");
  if (!j.contains("dock")) r.fail("\"dock\": [x, y, theta] is required");
  h.dock = r.v3(j["dock"], "dock");
  if (std::abs(h.dock.z()) > M_PI + 1e-9) r.fail("dock: theta must be in [-pi, pi] rad");
  if (j.contains("belief")) {
    const json& b = j["belief"];
    if (b.is_object()) {
      if (!b.contains("map")) r.fail("belief: \"map\": FILE (an OctoMap) is required");
      h.belief = r.str(b["map"], "belief.map");
      h.belief_options = beliefOptions(r, b, "belief");
    } else {
      h.belief = r.str(b, "belief");
    }
  }
  std::set<std::string> solid_names, object_names;  // an object may share its name with its solid
  auto unique = [&](const std::string& n, const std::string& what) {
    if (!(what == "object" ? object_names : solid_names).insert(n).second) r.fail(what + " '" + n + "': the name is used twice");
  };
  const json& boxes = r.array(j, "boxes", "boxes");
  for (size_t k = 0; k < boxes.size(); ++k) {
    h.solids.push_back(r.solid(boxes[k], "boxes[" + std::to_string(k) + "]"));
    unique(h.solids.back().name, "box");
  }
  const json& unm = r.array(j, "unmapped", "unmapped");
  for (size_t k = 0; k < unm.size(); ++k) {
    h.unmapped.push_back(r.solid(unm[k], "unmapped[" + std::to_string(k) + "]"));
    unique(h.unmapped.back().name, "unmapped box");
  }
  const json& objs = r.array(j, "objects", "objects");
  for (size_t k = 0; k < objs.size(); ++k) {
    const json& o = objs[k];
    const std::string w0 = "objects[" + std::to_string(k) + "]";
    r.keys(o, w0, {"name", "class", "description", "position", "size", "normal", "yaw", "solid", "tools", "access"});
    if (!o.contains("name") || !o.contains("class") || !o.contains("position")) r.fail(w0 + " needs name, class and position");
    Object x;
    x.name = r.str(o["name"], w0 + ".name", true);
    const std::string w = "object '" + x.name + "'";
    unique(x.name, "object");
    x.cls = r.str(o["class"], w + ".class", true);
    if (o.contains("description")) x.description = r.str(o["description"], w + ".description");
    x.position = r.v3(o["position"], w + ".position");
    if (o.contains("size")) x.size = r.v3(o["size"], w + ".size", 0, 1e3);
    if (o.contains("normal")) {
      x.normal = r.v3(o["normal"], w + ".normal", -1, 1);
      if (std::abs(x.normal.norm() - 1) > 1e-3) r.fail(w + ".normal must be a unit vector");
      x.normal.normalize();
    }
    if (o.contains("yaw")) x.yaw = r.num(o["yaw"], w + ".yaw", -7, 7);
    if (o.contains("solid")) {
      x.solid = r.str(o["solid"], w + ".solid", true);
      if (!h.solid(x.solid)) r.fail(w + ".solid '" + x.solid + "' names no box of the home");
    }
    if (o.contains("tools")) {
      if (!o["tools"].is_object()) r.fail(w + ".tools must be an object {tool: [x, y, z] where it hangs}");
      if (o["tools"].size() > 1000) r.fail(w + ".tools has more than 1000 entries");
      for (auto it = o["tools"].begin(); it != o["tools"].end(); ++it) {
        r.str(json(it.key()), w + ".tools key", true);
        x.tools[it.key()] = r.v3(it.value(), w + ".tools." + it.key());
      }
    }
    if (o.contains("access")) {
      const json& a = o["access"];
      if (!a.is_array() || a.size() != 2) r.fail(w + ".access must be [dx, dy]");
      const Vector2d d(r.num(a[0], w + ".access", -1, 1), r.num(a[1], w + ".access", -1, 1));
      if (d.norm() < 1e-3) r.fail(w + ".access must not be zero");
      x.access = d;  // as written (normalized where used: the canonical form and digest stay put)
    }
    if (!((x.position.array() >= h.min.array() - 0.5).all() && (x.position.array() <= h.max.array() + 0.5).all()))
      r.fail(w + ".position lies outside the bounds");
    h.objects.push_back(x);
  }
  const json& doors = r.array(j, "doorways", "doorways");
  for (size_t k = 0; k < doors.size(); ++k) {
    const std::string w = "doorways[" + std::to_string(k) + "]";
    r.keys(doors[k], w, {"name", "center", "width"});
    if (!doors[k].contains("name") || !doors[k].contains("center") || !doors[k].contains("width")) r.fail(w + " needs name, center and width");
    Doorway d;
    d.name = r.str(doors[k]["name"], w + ".name", true);
    d.center = r.v3(doors[k]["center"], w + ".center");
    d.width = r.num(doors[k]["width"], w + ".width", 0.1, 20);
    h.doorways.push_back(d);
  }
  const json& vars = r.array(j, "variants", "variants");
  for (size_t k = 0; k < vars.size(); ++k) {
    const json& v = vars[k];
    const std::string w0 = "variants[" + std::to_string(k) + "]";
    r.keys(v, w0, {"name", "description", "unmapped"});
    if (!v.contains("name")) r.fail(w0 + " needs a name");
    Variant x;
    x.name = r.str(v["name"], w0 + ".name", true);
    for (const auto& y : h.variants)
      if (y.name == x.name) r.fail("variant '" + x.name + "': the name is used twice");
    if (v.contains("description")) x.description = r.str(v["description"], w0 + ".description");
    const json& vu = r.array(v, "unmapped", w0 + ".unmapped");
    for (size_t i = 0; i < vu.size(); ++i) x.unmapped.push_back(r.solid(vu[i], "variant '" + x.name + "' unmapped[" + std::to_string(i) + "]"));
    h.variants.push_back(x);
  }
  if (h.solids.empty()) r.fail("\"boxes\" is empty: a home has walls");
  h.digest = digestOf(toJson(h));
  return h;
}

Home loadHome(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw HomeError("home file '" + shown(path) + "' does not exist or is not a file");
  const auto bytes = std::filesystem::file_size(path, ec);
  if (ec) throw HomeError("home file '" + shown(path) + "' cannot be read");
  if (bytes > kMaxBytes) throw HomeError("home file '" + shown(path) + "' is larger than 16 MiB");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw HomeError("home file '" + shown(path) + "' cannot be read");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string where = "home file '" + shown(path) + "'";
  json j;
  std::string why;  // (a home is 4 levels deep)
  if (!parseJsonBounded(ss.str(), kMaxDepth, &j, &why)) throw HomeError(where + why);
  Home h;
  try {
    h = parseHome(j, where);
  } catch (const json::exception&) {
    throw HomeError(where + ": a field has the wrong type");
  }
  h.path = path;
  return h;
}

json toJson(const Home& h) {
  json j = {{"format", "chore-home"},
            {"version", kFormatVersion},
            {"name", h.name},
            {"description", h.description},
            {"bounds", {{"min", v3j(h.min)}, {"max", v3j(h.max)}}},
            {"resolution", h.resolution},
            {"dock", v3j(h.dock)}};
  if (!h.belief.empty()) {
    const json b = beliefOptionsJson(h.belief_options);
    if (b.empty()) {
      j["belief"] = h.belief;
    } else {
      j["belief"] = b;
      j["belief"]["map"] = h.belief;
    }
  }
  j["boxes"] = json::array();
  for (const auto& s : h.solids) j["boxes"].push_back(solidJson(s));
  if (!h.unmapped.empty()) {
    j["unmapped"] = json::array();
    for (const auto& s : h.unmapped) j["unmapped"].push_back(solidJson(s));
  }
  j["objects"] = json::array();
  for (const auto& o : h.objects) {
    json x = {{"name", o.name}, {"class", o.cls}, {"position", v3j(o.position)}, {"size", v3j(o.size)}, {"normal", v3j(o.normal)}};
    if (!o.description.empty()) x["description"] = o.description;
    if (o.yaw != 0) x["yaw"] = o.yaw;
    if (!o.solid.empty()) x["solid"] = o.solid;
    if (!o.tools.empty()) {
      x["tools"] = json::object();
      for (const auto& [t, p] : o.tools) x["tools"][t] = v3j(p);
    }
    if (o.access) x["access"] = {o.access->x(), o.access->y()};
    j["objects"].push_back(x);
  }
  if (!h.doorways.empty()) {
    j["doorways"] = json::array();
    for (const auto& d : h.doorways) j["doorways"].push_back({{"name", d.name}, {"center", v3j(d.center)}, {"width", d.width}});
  }
  if (!h.variants.empty()) {
    j["variants"] = json::array();
    for (const auto& v : h.variants) {
      json x = {{"name", v.name}, {"description", v.description}, {"unmapped", json::array()}};
      for (const auto& s : v.unmapped) x["unmapped"].push_back(solidJson(s));
      j["variants"].push_back(x);
    }
  }
  return j;
}

void saveHome(const Home& h, const std::string& path) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw HomeError("cannot write home file '" + shown(path) + "'");
    f << toJson(h).dump(2) << "\n";
    if (!f.good()) {
      std::remove(tmp.c_str());
      throw HomeError("cannot write home file '" + shown(path) + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw HomeError("cannot write home file '" + shown(path) + "'");
  }
}

namespace {
// the x-y corners of a solid's footprint
std::array<Vector2d, 4> corners(const Solid& s) {
  const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
  const Vector2d ax(c, sn), ay(-sn, c);
  const Vector2d m = s.center.head<2>(), hx = 0.5 * s.size.x() * ax, hy = 0.5 * s.size.y() * ay;
  return {m + hx + hy, m - hx + hy, m - hx - hy, m + hx - hy};
}
// separating axis test of two oriented rectangles, overlapping by more than tol [m]
bool overlap2d(const Solid& a, const Solid& b, double tol) {
  const auto ca = corners(a), cb = corners(b);
  for (const Solid* s : {&a, &b}) {
    const double c = std::cos(s->yaw), sn = std::sin(s->yaw);
    for (const Vector2d& ax : {Vector2d(c, sn), Vector2d(-sn, c)}) {
      double a0 = INFINITY, a1 = -INFINITY, b0 = INFINITY, b1 = -INFINITY;
      for (const auto& p : ca) a0 = std::min(a0, p.dot(ax)), a1 = std::max(a1, p.dot(ax));
      for (const auto& p : cb) b0 = std::min(b0, p.dot(ax)), b1 = std::max(b1, p.dot(ax));
      if (a1 <= b0 + tol || b1 <= a0 + tol) return false;
    }
  }
  return true;
}
}  // namespace

std::vector<std::string> geometryProblems(const Home& h) {
  std::vector<std::string> out;
  const std::vector<Solid> all = h.worldSolids("");
  for (size_t i = 0; i < all.size(); ++i)
    for (size_t k = i + 1; k < all.size(); ++k) {
      const Solid &a = all[i], &b = all[k];
      if (a.kind == "wall" && b.kind == "wall") continue;  // walls meet walls
      const double za0 = a.center.z() - 0.5 * a.size.z(), za1 = a.center.z() + 0.5 * a.size.z();
      const double zb0 = b.center.z() - 0.5 * b.size.z(), zb1 = b.center.z() + 0.5 * b.size.z();
      if (za1 <= zb0 + 1e-3 || zb1 <= za0 + 1e-3) continue;  // one stands on the other
      if (overlap2d(a, b, 0.01)) out.push_back("boxes '" + a.name + "' and '" + b.name + "' overlap");
    }
  for (const auto& o : h.objects) {
    if (((o.position.array() < h.min.array() - 1e-6) || (o.position.array() > h.max.array() + 1e-6)).any())
      out.push_back("object '" + o.name + "' lies outside the bounds");
    if (o.cls == "window") {
      // on the face of a wall: a wall box whose face the window's position lies on, facing along the normal
      bool on = false;
      for (const auto& s : h.solids) {
        if (s.kind != "wall") continue;
        const double c = std::cos(s.yaw), sn = std::sin(s.yaw);
        const Vector3d ax(c, sn, 0), ay(-sn, c, 0);
        const Vector3d d = o.position - s.center;
        const double u = d.dot(ax), v = d.dot(ay), z = d.z();
        const bool inside_u = std::abs(u) <= 0.5 * s.size.x() + 0.02, inside_v = std::abs(v) <= 0.5 * s.size.y() + 0.02;
        const bool face_u = std::abs(std::abs(u) - 0.5 * s.size.x()) < 0.03 && inside_v, face_v = std::abs(std::abs(v) - 0.5 * s.size.y()) < 0.03 && inside_u;
        on |= std::abs(z) <= 0.5 * s.size.z() && (face_u || face_v);
      }
      if (!on) out.push_back("window '" + o.name + "' does not lie on the face of a wall");
    }
  }
  return out;
}

}  // namespace chore::home
