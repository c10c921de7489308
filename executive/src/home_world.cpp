#include "home_world.hpp"

#include <cmath>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "mission.hpp"
#include "params.hpp"
#include "plan_api.hpp"
#include "sim.hpp"

namespace chore::cli {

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

void checkSceneVariant(const std::string& variant) {
  if (!variant.empty() && variant != "blocked") throw UsageError("unknown scene variant '" + variant + "' (known: blocked)");
}

Eigen::Vector3d chairCenter(const std::string& kb_path) {
  const kb::KnowledgeBase kb(kb_path);
  const ParsedCommand pc = parseCommand("wipe the window", kb);
  const kb::Entity w = kb.get(pc.target);
  const auto& pv = w.at("position").vec;
  const auto& nv = w.at("surface_normal").vec;
  const Vector3d p(pv[0], pv[1], pv[2]), n = Vector3d(nv[0], nv[1], nv[2]).normalized();
  const Vector3d u = Vector3d::UnitZ().cross(n).normalized();
  return p + 0.7 * n + 0.2 * u + Vector3d(0, 0, 0.65 - p.z());
}

void buildHome(Plant& plant, const Model& model, const std::string& kb_path, const std::string& variant) {
  checkSceneVariant(variant);
  const auto scene = planner::loadSceneDescription(planner::defaultScenePath());
  Surface floor;
  floor.name = "floor";
  plant.addSurface(floor);
  const Vector3d mid = 0.5 * (scene.min + scene.max);
  for (const auto& b : scene.boxes) {
    Surface s;
    if (b.name == "mug") {  // the brush works inside it: its inner wall and bottom
      s.type = Surface::Cup;
      s.name = b.name;
      s.point = b.center;
      s.half = 0.5 * b.size;
      plant.addSurface(s);
      continue;
    }
    s.type = Surface::Box;
    s.name = b.name;
    s.point = b.center;
    s.R = Eigen::AngleAxisd(b.yaw, Vector3d::UnitZ()).toRotationMatrix();
    s.half = 0.5 * b.size;
    // outer walls thickened outward (the inner faces stay): the penalty contact of a thin box
    // pushes a volume that got past its middle out through the far side
    for (int ax = 0; ax < 2; ++ax)
      if (s.half[ax] < 0.1 && std::abs(b.center[ax] - mid[ax]) > 0.45 * (scene.max[ax] - scene.min[ax])) {
        const double sgn = b.center[ax] > mid[ax] ? 1 : -1;
        s.point[ax] += sgn * 0.25;
        s.half[ax] += 0.25;
      }
    plant.addSurface(s);
  }
  if (variant == "blocked") {
    // a high-backed chair (1.3 m), not in the map, 0.55-0.85 m before the window's right half:
    // the drive to the first placement ends with the right wrist against it, and the approach
    // from there stalls (a 1.1 m one the arm, sensing it, slid over)
    Surface chair;
    chair.type = Surface::Box;
    chair.name = "chair";
    chair.point = chairCenter(kb_path);
    chair.half = Vector3d(0.2, 0.15, 0.65);
    plant.addSurface(chair);
  }
  VectorX q = homePosture(model);
  q.head<3>() = homeDockPose();
  plant.setState(q, VectorX::Zero(model.nq));
}

}  // namespace chore::cli
