// The mission plan: a chore's template from the knowledge base (its `steps`) as the steps the
// executive runs, checked before the robot moves (a unit of the executive: no LCM, plant,
// controller or planner).
#pragma once

#include <string>
#include <vector>

namespace chore::exec {

enum class StepKind { FetchTool, Drive, PlaceBase, Approach, Execute, Retreat, StowTool };
const char* name(StepKind k);  // the knowledge base's word ("fetch_tool", ...)

struct MissionPlan {
  std::vector<StepKind> steps;
  bool uses_tool = false;  // a fetch_tool step: the tool is carried, and stowed if the plan says so
};

// The template as a plan. UsageError naming the step and what it needs, for an unknown step or
// one whose need no earlier step meets: place_base, approach, execute and retreat need the tool
// plan and the placement that drive makes; execute and retreat need the tool on the surface
// (approach); stow_tool needs a fetched tool; a tool chore fetches before it drives; no step
// twice; no empty template.
MissionPlan planMission(const std::vector<std::string>& steps, const std::string& chore);

}  // namespace chore::exec
