// The simulated home the missions run in: the plant's contact surfaces from the built-in scene
// (plus a scene variant's extra objects that the map does not know), the robot docked. Shared by
// `chore run` (in process) and `chore node plant` (its own process).
#pragma once

#include <Eigen/Dense>
#include <string>

#include "chore/model.hpp"
#include "chore/plant.hpp"

namespace chore::cli {

// The mission's plant parameters: the tool tip is compliant like a wiper's rubber lip or
// bristles (3 kN/m); the robot's own volumes meet the scene stiffly. Integrated with Heun's
// method by default: every mission's outcome the same as with RK4 to the digits reported, at
// half the dynamics evaluations (README, "Mission speed").
PlantParams missionPlantParams(PlantParams::Integrator integrator = PlantParams::Integrator::Heun);
// "heun" or "rk4" (UsageError naming both for anything else), and back.
PlantParams::Integrator parseIntegrator(const std::string& name);
const char* integratorName(PlantParams::Integrator integrator);

// Scene variants: "" (the home as mapped) or "blocked" (a chair by the window the map does not
// know). UsageError for anything else.
void checkSceneVariant(const std::string& variant);

// Where the blocked variant's chair stands: 0.5 m in front of the window that "wipe the window"
// names, 0.45 m right of its centre (the KB gives the window).
Eigen::Vector3d chairCenter(const std::string& kb_path);

// Adds the home's surfaces to the plant and docks the robot in its home posture.
void buildHome(Plant& plant, const Model& model, const std::string& kb_path, const std::string& variant);

}  // namespace chore::cli
