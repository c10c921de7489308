// What `chore plan base|place|tool --json` computes, for the chore command and the planner
// service: the map of a request (file, belief or solids, plus learned boxes), base paths with
// the carrying footprint, tool plans.
#include "chore/plan_api.hpp"

#include <sys/stat.h>

#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include "chore/error.hpp"
#include "chore/home_world.hpp"
#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "chore/self_collision.hpp"
#include "chore/tool_paths.hpp"

namespace chore {

using nlohmann::json;
using namespace chore::planner;

double& occupancyThreshold() {
  static double t = 0.5;
  return t;
}

json poseJson(const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); }

json mapReportJson(const planner::MapReport& r) {
  return {{"floor", r.floor},
          {"floor_z", r.floor_z},
          {"floor_share", r.floor_share},
          {"floor_clearance", r.floor_clearance},
          {"origin", {r.x, r.y, r.z, r.yaw}},
          {"floor_voxels_cleared", r.floor_voxels},
          {"speckle_clusters", r.speckle_clusters},
          {"speckle_voxels_cleared", r.speckle_voxels},
          {"unknown", r.unknown},
          {"unknown_voxels_occupied", r.unknown_voxels},
          {"in_words", mapReportWords(r)},
          {"stage_ms", [&] {
             json j = json::object();
             for (const auto& [k, v] : r.stage_ms) j[k] = v;
             return j;
           }()}};
}

std::string mapReportWords(const planner::MapReport& r) {
  if (!r.file) return "";
  char b[400];
  std::string floor;
  if (r.floor == "none") {
    floor = "no floor in the map";
  } else {
    std::snprintf(b, sizeof b, "floor at %.2f m in the map (%s%s), moved to %.2f m, %zu voxels up to %.0f cm above it cleared", std::abs(r.floor_z) < 0.005 ? 0.0 : r.floor_z,
                  r.floor.c_str(), r.floor == "estimated" ? (", " + std::to_string(static_cast<int>(std::lround(100 * r.floor_share))) + " % of the extent").c_str() : "",
                  std::abs(r.floor_z + r.z) < 0.005 ? 0.0 : r.floor_z + r.z, r.floor_voxels, 100 * r.floor_clearance);
    floor = b;
  }
  std::snprintf(b, sizeof b, "; %zu speckle clusters (%zu voxels) removed; unknown space %s", r.speckle_clusters, r.speckle_voxels,
                r.unknown == "occupied" ? ("occupied (" + std::to_string(r.unknown_voxels) + " voxels)").c_str() : "free");
  std::string out = "map: " + floor + b;
  if (r.x != 0 || r.y != 0 || r.yaw != 0) {
    std::snprintf(b, sizeof b, "; placed at x %.2f m, y %.2f m, yaw %.3f rad", r.x, r.y, r.yaw);
    out += b;
  }
  return out;
}

std::string mapFileOf(const MapSpec& map) {
  if (!map.path.empty()) return map.path;
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(map.home);
  const home::Home& h = *h_held;
  return h.belief.empty() ? h.path : h.beliefPath();
}

planner::MapOptions mapOptions(const MapSpec& map, double occupancy_threshold) {
  home::BeliefOptions b;
  if (map.path.empty()) b = loadHomeFile(map.home)->belief_options;
  const home::BeliefOptions& o = map.read;
  if (o.origin) b.origin = o.origin;
  if (o.floor_z) b.floor_z = o.floor_z;
  if (o.floor_clearance) b.floor_clearance = o.floor_clearance;
  if (o.unknown_occupied) b.unknown_occupied = o.unknown_occupied;
  if (o.speckle_voxels) b.speckle_voxels = o.speckle_voxels;
  planner::MapOptions m;
  m.occupancy_threshold = occupancy_threshold;
  if (b.origin) {
    m.x = (*b.origin)[0], m.y = (*b.origin)[1], m.yaw = (*b.origin)[3];
    if (!std::isnan((*b.origin)[2])) m.z = (*b.origin)[2];
  }
  m.floor_z = b.floor_z;
  m.floor_clearance = b.floor_clearance;
  if (b.unknown_occupied) m.unknown_occupied = *b.unknown_occupied;
  if (b.speckle_voxels) m.speckle_voxels = *b.speckle_voxels;
  return m;
}

Map loadMapOrScene(const MapSpec& map, double occupancy_threshold) {
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(map.home);
  const home::Home& h = *h_held;
  const std::string file = map.path.empty() ? h.beliefPath() : map.path;
  Map m = file.empty() ? Map::fromScene(sceneOf(h), occupancy_threshold) : Map::load(file, mapOptions(map, occupancy_threshold));
  m.addBoxes(map.learned);
  return m;
}

namespace {
// The last map a plan request loaded, kept while its file (the map, the belief or the home) is
// unchanged: a mission asks for a dozen plans on the same map, and building the octree is most
// of a small request's time.
std::shared_ptr<const Map> sharedMapOrScene(const MapSpec& map, double occupancy_threshold) {
  static std::string last_key;
  static std::shared_ptr<const Map> last;
  const std::string file = mapFileOf(map);
  struct stat st {};
  if (stat(file.c_str(), &st) != 0) return std::make_shared<const Map>(loadMapOrScene(map, occupancy_threshold));  // its error
  char key[64];
  std::snprintf(key, sizeof key, "|%lld.%09ld|%lld|%.17g", static_cast<long long>(st.st_mtim.tv_sec), st.st_mtim.tv_nsec,
                static_cast<long long>(st.st_size), occupancy_threshold);
  std::string k = map.path + "|" + map.home + "|" + file + key + "|" + home::beliefOptionsJson(map.read).dump();
  for (const auto& b : map.learned) {
    char bk[256];
    std::snprintf(bk, sizeof bk, "|%.17g %.17g %.17g %.17g %.17g %.17g %.17g", b.center.x(), b.center.y(), b.center.z(), b.size.x(),
                  b.size.y(), b.size.z(), b.yaw);
    k += bk;
  }
  if (!last || k != last_key) {
    last = std::make_shared<const Map>(loadMapOrScene(map, occupancy_threshold));
    last_key = k;
  }
  return last;
}
}  // namespace

Eigen::Vector3d standoffPose(const std::string& target, const MapSpec& map) {
  const std::shared_ptr<const home::Home> h_held = loadHomeFile(map.home);
  const home::Home& h = *h_held;
  const home::Object* o = h.object(target);
  if (!o) throw UsageError("home '" + h.name + "' has no object '" + target + "'");
  const Eigen::Vector2d n = o->normal.head<2>();
  const std::shared_ptr<const Map> mp = sharedMapOrScene(map, occupancyThreshold());
  // a vertical surface is faced along its normal; a horizontal one from the roomiest side
  const bool vertical = n.norm() >= 0.5;
  return standPose(CollisionChecker(*mp, Footprint::justinDriving(0.03)), o->position, vertical ? &n : nullptr, 0.9);
}

namespace {
// The voxels on a target's outer side, one voxel deep (and one beyond its edges): a surface's
// layer, or an object with a body (a mug) that body grown by one voxel.
std::vector<planner::SceneBox> targetLayer(const home::Home& h, const home::Object& o, double res) {
  if (!o.solid.empty())
    if (const home::Solid* b = h.solid(o.solid)) return {{o.name, b->center, b->size + Eigen::Vector3d::Constant(2 * res), b->yaw}};
  const Eigen::Vector3d n = o.normal.norm() > 1e-9 ? Eigen::Vector3d(o.normal.normalized()) : Eigen::Vector3d::UnitZ();
  if (std::abs(n.z()) < 0.5) {  // vertical: width along the wall, height up
    const double yaw = std::atan2(n.y(), n.x());
    return {{o.name, o.position + 0.5 * res * n, Eigen::Vector3d(res, o.size.x() + 2 * res, o.size.y() + 2 * res), yaw}};
  }
  if (!(o.size.x() > 0 && o.size.y() > 0)) return {};
  return {{o.name, o.position + 0.5 * res * n, Eigen::Vector3d(o.size.x() + 2 * res, o.size.y() + 2 * res, res), o.yaw}};
}
}  // namespace

// The driving footprint, with the chore's tool in the hand as it is carried (a broom stands head
// down, outside the platform's box) when a chore is named.
namespace {
Footprint carryingFootprint(const kb::ResolvedChore& rc, double margin) {
  Footprint f = Footprint::justinDriving(margin);
  if (!rc.params.count("tool.tcp_offset")) return f;
  const auto& off = rc.params.at("tool.tcp_offset").vec;
  const double length = Eigen::Vector3d(off[0], off[1], off[2]).norm();
  Eigen::Vector3d dir = Eigen::Vector3d::UnitX();
  if (rc.params.count("tool.carry_direction")) {
    const auto& d = rc.params.at("tool.carry_direction").vec;
    if (Eigen::Vector3d(d[0], d[1], d[2]).norm() > 1e-9) dir = Eigen::Vector3d(d[0], d[1], d[2]);
  }
  double head = 0;
  if (rc.params.count("tool.footprint")) head = std::max(rc.params.at("tool.footprint").vec[0], rc.params.at("tool.footprint").vec[1]);
  f.carrying(dir, length, head, margin);
  // A tool carried along another direction than the hand's at home (a broom, head down): the
  // executive turns the hand where the home posture has it into the carrying posture
  // (planner::carryPosture), and that swings the right elbow forward and out, 0.6 m ahead and
  // 0.6 m to the right. The arm's volumes in that posture join the footprint, a box around each:
  // without them the planner drove the elbow through the south wall (101 N) with the base
  // turned at the tool corner.
  static const Model model = loadUrdf(defaultUrdfPath());
  VectorX q;
  if (carryPosture(model, homePosture(model), Eigen::Vector3d(off[0], off[1], off[2]), dir, &q)) addVolumeBoxes(f, model, q, "right", margin);
  return f;
}
}  // namespace

json planBaseJson(const BasePlanRequest& req, const MapSpec& map, unsigned seed, double margin,
                  const std::string& chore, const std::string& kb_path) {
  const std::shared_ptr<const Map> mp = sharedMapOrScene(map, occupancyThreshold());
  const Map& m = *mp;
  const CollisionChecker checker(m, chore.empty() ? Footprint::justinDriving(margin)
                                                  : carryingFootprint(kb::KnowledgeBase(kb_path).resolve(chore), margin));
  const BasePlan plan = planBase(checker, req, seed);
  json traj = json::array();
  for (const auto& tp : plan.trajectory) traj.push_back({{"t", tp.t}, {"pose", poseJson(tp.pose)}, {"vel", poseJson(tp.vel)}});
  json path = json::array();
  for (const auto& p : plan.path) path.push_back(poseJson(p));
  json out = {{"success", plan.success}, {"reason", plan.reason}, {"planner", req.planner}, {"seed", seed},
              {"start", poseJson(req.start)}, {"goal", poseJson(req.goal)}, {"path", path},
              {"length", plan.length}, {"rotation", plan.rotation}, {"duration", plan.duration},
              {"time_ms", plan.time_ms}, {"trajectory", traj}};
  if (m.report().file) out["map_read"] = mapReportJson(m.report());
  return out;
}

json planToolJson(const std::string& chore, std::string target, const MapSpec& map,
                  const std::string& kb_path, bool place_only, const std::vector<Eigen::Vector3d>& avoid, unsigned rng_seed) {
  kb::KnowledgeBase kb(kb_path);
  const kb::ResolvedChore rc = kb.resolve(chore);
  const std::shared_ptr<const home::Home> home_held = loadHomeFile(map.home);
  const home::Home& home = *home_held;
  if (target.empty()) {
    const std::vector<std::string> targets = targetsOf(home, rc.target_class);
    if (targets.empty())
      throw UsageError("home '" + home.name + "' has no " + rc.target_class + " for chore '" + chore + "'");
    target = targets.front();
  }
  const home::Object& target_obj = targetIn(home, target, rc.target_class);
  const kb::Entity te = targetEntity(target_obj);
  auto v3 = [](const kb::Value& v) { return Eigen::Vector3d(v.vec[0], v.vec[1], v.vec[2]); };
  planner::Surface surf{v3(te.at("position")), v3(te.at("surface_normal")), v3(te.at("size")), te.at("yaw").num};
  PatternParams pp;
  pp.overlap = rc.params.at("path.overlap").num;
  pp.footprint = Eigen::Vector2d(rc.params.at("tool.footprint").vec[0], rc.params.at("tool.footprint").vec[1]);
  // lanes from the tool width and the overlap; the knowledge base's lane spacing is the upper bound
  pp.lane_spacing = std::min(rc.params.at("path.lane_spacing").num, pp.footprint.x() * (1.0 - pp.overlap));
  pp.speed = rc.params.at("path.speed").num;
  if (rc.params.count("path.acceleration")) pp.acceleration = rc.params.at("path.acceleration").num;
  pp.reference_offset = rc.params.at("reference_offset").num;
  const Eigen::Vector3d tip = v3(rc.params.at("tool.tcp_offset"));
  const Eigen::Quaterniond tool_rot =
      rc.params.count("tool.tcp_rpy") ? kb::tcpRotation(rc.params.at("tool.tcp_rpy").vec) : Eigen::Quaterniond::Identity();
  pp.tool_reach = (tool_rot.conjugate() * tip).x();  // the working point ahead of the hand, in the tool's axes
  // a lifted head: its shaft's radius and the chore's clearance for the tool hand
  const double shaft_radius = rc.params.count("tool.shaft_radius") ? rc.params.at("tool.shaft_radius").num : 0.02;
  pp.head_clearance = shaft_radius + (rc.params.count("path.hand_clearance") ? rc.params.at("path.hand_clearance").num : 0.0);

  const auto t0 = std::chrono::steady_clock::now();
  const std::shared_ptr<const Map> mp = sharedMapOrScene(map, occupancyThreshold());
  const Map& m = *mp;
  // the tool's approach and retreat meet the target where they are meant to: a map read from a
  // file (a scan) holds a surface as the voxels its returns fell in, up to one voxel out from it,
  // where the pre-contact point lies (5 cm off a window); that layer is the target, not an
  // obstacle. (A map drawn from boxes ends at the surface: nothing to clear.)
  std::optional<Map> motion_map;
  if (m.report().file) motion_map = m.withCleared(targetLayer(home, target_obj, m.resolution()));
  const Map& mm = motion_map ? *motion_map : m;
  Footprint platform_only;
  platform_only.boxes.push_back(Footprint::justinDriving(0.03).boxes.front());
  const CollisionChecker platform(m, platform_only);
  ArmIk ik(loadUrdf(defaultUrdfPath()), tip, tool_rot);
  // the checks see the left arm where the executive holds it, at home (on the floor the base runs
  // along walls and furniture; at the windows the arm at zero, pointing up, failed every
  // kitchen placement once the checks saw a capsule's side, and left unchecked it let a placement
  // put the left elbow on a wall: 51 N)
  ik.setLeftArmHome(true);
  VectorX rest_q;
  {
    // the IK keeps to the chore's working posture in the task's null space, as the controller's
    // joint impedance does: the checks below see the arm where the controller will hold it
    const std::vector<double>& wp = rc.params.at("work_posture").vec;
    VectorX q = ik.home();
    for (size_t k = 0; k < wp.size(); ++k) q[ik.model().coordId(kb::workPostureJoints()[k])] = wp[k];
    ik.setRest(q);
    rest_q = q;
  }
  std::vector<int> torso_coords;
  for (const char* n : {"torso_1", "torso_2", "torso_3"}) torso_coords.push_back(ik.model().coordId(n));
  // arm and torso against the map, the left arm at home (where the executive holds it)
  VolumeChecker::Options vo;
  if (rc.target_class == "floor" && rc.params.count("path.body_clearance")) vo.body_pad = rc.params.at("path.body_clearance").num;
  const VolumeChecker volumes(ik.model(), m, vo);
  // at the contact poses, the tool hand with the chore's extra clearance
  vo.hand_pad = rc.params.at("path.hand_clearance").num;
  const VolumeChecker volumes_hand(ik.model(), m, vo);
  // the body without the tool arm (torso, head, the left arm)
  VolumeChecker::Options vb;
  vb.body_pad = vo.body_pad;
  vb.right_arm = false;
  const VolumeChecker volumes_body(ik.model(), m, vb);
  ToolPath tp;
  // the posture the floor pattern's check accepted for each stroke pose (by base and head): the
  // reachability count below takes it (solved again from another seed, where the pattern left a
  // stroke out, one pose's posture came out in the map)
  std::map<std::array<long long, 4>, VectorX> accepted_q;
  auto poseKey = [](const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    return std::array<long long, 4>{std::llround(b.x() * 1e4), std::llround(b.y() * 1e4), std::llround(c.x() * 1e4), std::llround(c.y() * 1e4)};
  };
  if (rc.target_class == "window") tp = windowMeander(surf, pp);
  else if (rc.target_class == "floor") {
    // a stroke pose counts only where the arm reaches it from its base pose with the arm and
    // torso clear of the furniture
    // and with a margin to the joint limits and between the robot's own volumes: a pose the arm
    // holds at its end stops or with its elbow at the torso is one the controller's lower levels
    // fight over (whipping the broom into the furniture)
    VectorX seed = ik.home();
    const CollisionChecker driving(m, carryingFootprint(rc, 0.03));
    // the head's part of the shaft is the pattern's to check (its ends and centre on the floor)
    const double shaft_end_free = std::max(0.05, pp.footprint.y());
    SelfCollision self(ik.model());
    Data dd(ik.model());
    ToolPose prev;  // the last accepted pose
    bool have_prev = false;
    // the pattern's base plans from the seed's own sequence, not from wherever the mission's
    // drives left OMPL's (the same home planned 92 % from the command line and 69 % in a mission
    // that had planned its fetch drive first)
    restartRandomSequence(rng_seed);
    tp = floorStrokes(surf, pp, m, platform, [&](const Eigen::Vector3d& base, const ToolPose& pz) {
      IkResult r = ik.solve(base, pz.contact, pz.q, seed);
      if (!r.ok) r = ik.solve(base, pz.contact, pz.q, ik.home());
      if (!r.ok || r.limit_margin < 0.1 || !volumes.free(r.q)) return false;
      if (pz.in_contact && !volumes_hand.free(r.q)) return false;
      // the broom's shaft from the hand to the head clear of the map, not only the arm (a base
      // behind a wall with its head past the wall's end put the handle through the wall and the
      // wrist into it: 700 N)
      if (!shaftFree(m, ik.gripPoint(base, r.q), pz.contact, shaft_radius, shaft_end_free)) return false;
      forwardKinematics(ik.model(), dd, r.q);
      if (self.minDistance(dd) < 0.05) return false;
      // The IK's torso is one the controller may not take: its joint impedance holds the torso
      // near the work posture while the Cartesian task moves the arm (seeds 1-3, 5, 6: the left
      // upper arm on the east end of the kitchen wall at a stroke's end, 61 N, with the IK's
      // torso clear of it). The body (torso, head, left arm) with the work posture's torso is
      // checked too.
      {
        VectorX w = r.q;
        for (int c : torso_coords) w[c] = rest_q[c];
        if (!volumes_body.free(w)) return false;
      }
      // The base stepping sideways within a stroke (0.25 m from one 2 cm pose to the next, from
      // behind the lane to beside it) while the head stays on the lane: every 5 cm of the base
      // on the way, the arm and torso as the IK takes them and the body with the torso held as
      // it was (the controller's, seed 4: its torso stayed twisted 0.85 rad, the IK's untwisted
      // to 0.61, and the left elbow went round the end of a kitchen wall in the plan and into
      // it in the mission, 77 N). Checked at the two poses alone before.
      if (pz.in_contact && have_prev && prev.in_contact && prev.lane == pz.lane) {
        const Eigen::Vector3d b0 = prev.base;
        const double d = (base - b0).head<2>().norm();
        if (d > 0.05 && d < 0.6) {
          const int n = static_cast<int>(std::ceil(d / 0.05));
          VectorX qs = seed;
          for (int i = 1; i < n; ++i) {
            const double u = double(i) / n;
            Eigen::Vector3d b = b0 + u * (base - b0);
            b.z() = b0.z() + u * std::remainder(base.z() - b0.z(), 2 * M_PI);
            VectorX held = seed;
            held.head<3>() = b;
            if (!volumes_body.free(held)) return false;
            const IkResult ri = ik.solve(b, prev.contact + u * (pz.contact - prev.contact), pz.q, qs);
            if (!ri.ok || !volumes.free(ri.q)) return false;
            qs = ri.q;
          }
        }
      }
      seed = r.q;
      prev = pz;
      prev.base = base;
      have_prev = true;
      if (pz.in_contact) accepted_q[poseKey(base, pz.contact)] = r.q;
      return true;
    }, [&](const Eigen::Vector3d& base) {
      // The first stroke's base pose is one the drive reaches: free for the driving footprint
      // (carrying the broom), or straight ahead of such a pose 0.15-0.6 m from it, as the
      // executive drives there (the first stroke of a home's floor began 0.45 m from two walls,
      // where neither was: "goal is in collision", and the mission failed before it began).
      if (driving.free(base)) return true;
      for (const Eigen::Vector3d& at : posesAround(base)) {
        if (!driving.free(at)) continue;
        bool straight = true;
        for (double u = 0.05; u < 1.0 && straight; u += 0.05) straight = platform.free(at + u * (base - at));
        if (straight) return true;
      }
      return false;
    });
    // the pattern's own base plans (round furniture between strokes) drew seeds from OMPL's
    // sequence: start it over, so that the drives planned after this do not depend on how many
    // the pattern needed (a change to the pattern changed the mission's first drive)
    restartRandomSequence(rng_seed);
  }
  else if (rc.target_class == "mug") tp = mugCircles(surf, pp);
  else throw UsageError("no tool-path pattern for targets of class '" + rc.target_class + "' (window, floor, mug)");
  json placement, approach_json = nullptr, retreat_json = nullptr;
  bool success = false;
  int reachable = 0, contact = 0;
  if (rc.target_class == "floor") {
    // the base moves with the strokes: every pose from its own base pose
    VectorX seed = ik.home();
    for (const auto& pz : tp.poses) {
      if (!pz.in_contact) continue;
      ++contact;
      const auto it = accepted_q.find(poseKey(pz.base, pz.contact));
      if (it != accepted_q.end()) {
        seed = it->second;
        reachable += volumes.free(it->second);
        continue;
      }
      const IkResult r = ik.solve(pz.base, pz.contact, pz.q, seed);
      if (r.ok) seed = r.q;
      if (r.ok && volumes.free(r.q)) ++reachable;
    }
    success = contact > 0 && reachable == contact;
    placement = {{"mode", "moving base along the strokes"}, {"reachable", reachable}, {"poses", contact}};
  } else {
    // a placement the base can drive to: the driving footprint the base planner checks its goal
    // with (the platform alone let a replan pick a pose whose drive then had "goal is in collision")
    const CollisionChecker driving(m, carryingFootprint(rc, 0.03));
    Placement pl = placeBase(tp, surf, ik, driving, 0.05, &volumes, avoid);
    // none with the left arm clear: the best one with the rest clear, and the plan says so (the
    // executive reports the contact when it comes; the living window had none while the
    // placement verified only its best 5 candidates)
    const VolumeChecker* vc = &volumes;
    bool left_arm_clear = true;
    VolumeChecker::Options no_left;
    no_left.left_arm = false;
    const VolumeChecker volumes_no_left(ik.model(), m, no_left);
    if (!pl.success) {
      Placement alt = placeBase(tp, surf, ik, driving, 0.05, &volumes_no_left, avoid);
      if (alt.success) {
        pl = alt;
        pl.reason = "the left arm not clear (no placement has it clear of the map); " + pl.reason;
        vc = &volumes_no_left;
        left_arm_clear = false;
      }
    }
    for (auto& pz : tp.poses) {
      pz.base = pl.base;
      // a path that turns with the side the robot stands on (a mug), turned to the placement's
      if (std::isfinite(tp.facing)) pz.q = Eigen::Quaterniond(Eigen::AngleAxisd(pl.turn, Eigen::Vector3d::UnitZ()) * pz.q);
    }
    // A window no one placement reaches (wider than the arm's reach across it): in 2 or 3 panels,
    // each with a placement of its own; the executive moves the base between them.
    json panels = json::array();
    if (!pl.success && rc.target_class == "window") {
      const Eigen::Vector3d U = Eigen::Vector3d::UnitZ().cross(surf.normal.normalized()).normalized();
      for (int n = 2; n <= 3 && !pl.success; ++n) {
        ToolPath tpn = windowPanels(surf, pp, n);
        std::vector<Placement> pls;
        for (int i = 0; i < n; ++i) {
          ToolPath sub;
          for (const auto& pz : tpn.poses)
            if (pz.panel == i) sub.poses.push_back(pz);
          planner::Surface si = surf;
          Eigen::Vector3d c = Eigen::Vector3d::Zero();
          for (const auto& pz : sub.poses) c += pz.contact;
          si.center = surf.center + U.dot(c / std::max<size_t>(1, sub.poses.size()) - surf.center) * U;  // the panel's middle
          const Placement pi = placeBase(sub, si, ik, driving, 0.05, &volumes, avoid);
          if (!pi.success) break;
          pls.push_back(pi);
        }
        if (static_cast<int>(pls.size()) != n) continue;
        for (auto& pz : tpn.poses) pz.base = pls[static_cast<size_t>(pz.panel)].base;
        tp = tpn;
        pl = pls.front();
        pl.poses = static_cast<int>(std::count_if(tp.poses.begin(), tp.poses.end(), [](const ToolPose& x) { return x.in_contact; }));
        pl.reachable = pl.poses;
        for (const auto& pi : pls) {
          panels.push_back({{"base", poseJson(pi.base)}, {"reason", pi.reason}});
          pl.min_limit_margin = std::min(pl.min_limit_margin, pi.min_limit_margin);
          pl.max_pos_err = std::max(pl.max_pos_err, pi.max_pos_err);
          pl.max_gravity_share = std::max(pl.max_gravity_share, pi.max_gravity_share);
        }
        pl.reason = "in " + std::to_string(n) + " panels, a placement each (no one placement reaches the whole window)";
      }
    }
    success = pl.success;
    if (pl.success) {
      // approach from a ready point to just in front of the first contact, retreat from the
      // last one back: OMPL in the map, every point reachable with the first pose's orientation
      // IK solutions at the first and last contact poses, following the path as the arm will
      VectorX first_q, last_q, follow = ik.home();
      for (const auto& pz : tp.poses) {
        if (!pz.in_contact) continue;
        const IkResult r = ik.solve(pz.base, pz.contact, pz.q, follow);
        if (!r.ok) continue;
        follow = r.q;
        if (first_q.size() == 0) first_q = r.q;
        last_q = r.q;
      }
      const Eigen::Vector3d n = surf.normal.norm() > 0 ? Eigen::Vector3d(surf.normal.normalized()) : Eigen::Vector3d::UnitZ();
      auto motion = [&](const ToolPose& at, bool approach) {
        // pre-contact 5 cm off a wall (the arm works near its limits at the window's edges) or
        // 15 cm above a mug
        const Eigen::Vector3d out = rc.target_class == "mug" ? Eigen::Vector3d::UnitZ() : n;
        const Eigen::Vector3d pre = at.contact + (rc.target_class == "mug" ? 0.15 : 0.05) * out;
        Eigen::Vector3d ready = pre;
        // seeded with the arm's configuration at that contact
        const VectorX seed = approach ? first_q : last_q;
        // reachable, and the arm and torso clear of the map there
        auto reach = [&](const Eigen::Vector3d& x) {
          for (const VectorX& s0 : {seed, ik.home()}) {
            const IkResult r = ik.solve(at.base, x, at.q, s0);
            if (r.ok && vc->free(r.q)) return true;
          }
          return false;
        };
        // the ready point: as far out (up to 10 cm beyond pre) as the arm reaches there
        for (double d : {0.10, 0.07, 0.04, 0.02})
          if (reach(pre + d * out)) {
            ready = pre + d * out;
            break;
          }
        const ToolMotion tm = approach ? planToolMotion(mm, ready, pre, 0.04, reach, rng_seed) : planToolMotion(mm, pre, ready, 0.04, reach, rng_seed);
        json pts = json::array();
        for (const auto& x : tm.points) pts.push_back(poseJson(x));
        // the last (first) straight piece to the surface is in contact by design
        if (approach) pts.push_back(poseJson(at.contact)); else pts.insert(pts.begin(), poseJson(at.contact));
        return json{{"success", tm.success}, {"reason", tm.reason}, {"points", pts}, {"length", tm.length}};
      };
      approach_json = motion(tp.poses[static_cast<size_t>(std::find_if(tp.poses.begin(), tp.poses.end(), [](const ToolPose& x) { return x.in_contact; }) - tp.poses.begin())], true);
      retreat_json = motion(tp.poses.back(), false);
      success = approach_json["success"].get<bool>() && retreat_json["success"].get<bool>();
    }
    reachable = pl.reachable;
    contact = pl.poses;
    placement = {{"mode", "fixed base"}, {"success", pl.success}, {"base", poseJson(pl.base)}, {"reason", pl.reason},
                 {"candidates", pl.candidates}, {"reachable", pl.reachable}, {"poses", pl.poses},
                 {"min_limit_margin", pl.min_limit_margin}, {"max_ik_error", pl.max_pos_err}, {"max_gravity_share", pl.max_gravity_share}, {"left_arm_clear", left_arm_clear}};
    if (!panels.empty()) placement["panels"] = panels;
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  json j = {{"success", success}, {"chore", chore}, {"target", target}, {"pattern", tp.pattern},
            {"coverage", tp.coverage}, {"overlap", tp.overlap}, {"area", tp.area}, {"length", tp.length},
            {"duration", tp.duration}, {"placement", placement}, {"reachable_fraction", contact ? double(reachable) / contact : 0.0},
            {"time_ms", ms}};
  if (!approach_json.is_null()) {
    j["approach"] = approach_json;
    j["retreat"] = retreat_json;
  }
  if (!success) {  // why, for the planner service's answer and the mission's failure
    std::string why;
    if (placement.value("success", true) == false)
      why = "no base placement: " + placement.value("reason", std::string());
    else if (rc.target_class == "floor")
      why = "the arm reaches " + std::to_string(reachable) + " of the " + std::to_string(contact) + " stroke poses";
    else if (!approach_json.is_null() && !approach_json["success"].get<bool>())
      why = "no approach: " + approach_json["reason"].get<std::string>();
    else if (!retreat_json.is_null() && !retreat_json["success"].get<bool>())
      why = "no retreat: " + retreat_json["reason"].get<std::string>();
    j["reason"] = why;
  }
  if (!place_only) {
    json path = json::array();
    for (const auto& pz : tp.poses)
      path.push_back({{"t", pz.t}, {"contact", poseJson(pz.contact)}, {"reference", poseJson(pz.reference)},
                      {"quat", {pz.q.w(), pz.q.x(), pz.q.y(), pz.q.z()}}, {"in_contact", pz.in_contact},
                      {"base", poseJson(pz.base)}, {"lane", pz.lane}, {"panel", pz.panel}});
    j["path"] = path;
  }
  return j;
}

}  // namespace chore
