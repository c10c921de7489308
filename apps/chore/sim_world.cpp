#include "sim_world.hpp"

#include <cmath>
#include <set>

#include "params.hpp"

namespace chore::cli {

using Eigen::Vector3d;

PlantParams missionPlantParams(PlantParams::Integrator integrator) {
  PlantParams pp;
  pp.tool_contact_stiffness = 3000;
  pp.tool_contact_damping = 60;
  pp.integrator = integrator;
  // the drives' limits: libfranka's torque rate limit (1 Nm/ms), and a base that stops after
  // 50 ms (50 cycles) without a command
  pp.torque_rate_limit = 1000;
  pp.command_timeout = 0.05;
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
    if (cups.count(b.name)) {  // a cup with a 5 mm wall, as the planner's mugCircles takes it
      s.type = Surface::Cup;
      s.wall = 0.005;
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

}  // namespace chore::cli
