#include "chore/mission_plan.hpp"

#include <algorithm>

#include "chore/error.hpp"

namespace chore::exec {

namespace {
const std::vector<std::pair<StepKind, const char*>>& words() {
  static const std::vector<std::pair<StepKind, const char*>> w = {
      {StepKind::FetchTool, "fetch_tool"}, {StepKind::Drive, "drive"},     {StepKind::PlaceBase, "place_base"},
      {StepKind::Approach, "approach"},    {StepKind::Execute, "execute"}, {StepKind::Retreat, "retreat"},
      {StepKind::StowTool, "stow_tool"}};
  return w;
}
}  // namespace

const char* name(StepKind k) {
  for (const auto& [kind, word] : words())
    if (kind == k) return word;
  return "?";
}

MissionPlan planMission(const std::vector<std::string>& steps, const std::string& chore) {
  const std::string where = "chore " + chore + ": steps ";
  if (steps.empty()) throw UsageError(where + "is empty (e.g. fetch_tool, drive, place_base, approach, execute, retreat, stow_tool)");
  MissionPlan plan;
  auto has = [&](StepKind k) { return std::find(plan.steps.begin(), plan.steps.end(), k) != plan.steps.end(); };
  for (const std::string& s : steps) {
    auto it = std::find_if(words().begin(), words().end(), [&](const auto& w) { return s == w.second; });
    if (it == words().end()) {
      std::vector<std::string> known;
      for (const auto& w : words()) known.push_back(w.second);
      throw UsageError(where + "names an unknown step '" + s + "' (known: " + joinList(known) + ")");
    }
    const StepKind k = it->first;
    if (has(k)) throw UsageError(where + "has " + s + " twice");
    auto need = [&](StepKind before, const char* what) {
      if (!has(before)) throw UsageError(where + "has " + s + " before " + name(before) + " (" + s + " needs " + what + ")");
    };
    switch (k) {
      case StepKind::FetchTool:
        if (has(StepKind::Drive)) throw UsageError(where + "has fetch_tool after drive (the tool is fetched before the drive to the work)");
        break;
      case StepKind::Drive:
        break;
      case StepKind::PlaceBase:
      case StepKind::Approach:
        need(StepKind::Drive, "the tool plan and the placement drive makes");
        break;
      case StepKind::Execute:
      case StepKind::Retreat:
        need(StepKind::Drive, "the tool plan and the placement drive makes");
        need(StepKind::Approach, "the tool on its surface");
        break;
      case StepKind::StowTool:
        need(StepKind::FetchTool, "a tool in the hand");
        break;
    }
    plan.steps.push_back(k);
  }
  plan.uses_tool = has(StepKind::FetchTool);
  return plan;
}

}  // namespace chore::exec
