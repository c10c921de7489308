// The simulated world of a home: the plant's parameters for missions and the plant's surfaces
// built from the home's solids (the truth, which the planner's belief may differ from).
#pragma once

#include <string>

#include "chore/home.hpp"
#include "chore/home_world.hpp"
#include "chore/model.hpp"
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

// Adds the world's surfaces (the solids, the unmapped ones, the variant's; an object of class
// mug is a cup the brush works in) and docks the robot in its home posture at the home's dock.
void buildHome(Plant& plant, const Model& model, const home::Home& h, const std::string& variant);

}  // namespace chore::cli
