#include "chore/policy.hpp"

#include <algorithm>

namespace chore::exec {

const char* name(Step s) {
  switch (s) {
    case Step::Fetch: return "fetch_tool";
    case Step::Drive: return "drive";
    case Step::Approach: return "approach";
    case Step::Execute: return "execute";
    case Step::Rewipe: return "rewipe";
    case Step::Retreat: return "retreat";
    case Step::Stow: return "stow_tool";
    case Step::Replace: return "replace";
  }
  return "?";
}

const char* name(Reaction r) {
  switch (r) {
    case Reaction::Report: return "report";
    case Reaction::LearnObstacle: return "learn the obstacle";
    case Reaction::RaiseStiffness: return "raise the stiffness";
    case Reaction::KeepStiffness: return "keep the stiffness";
    case Reaction::StopPath: return "stop the path";
    case Reaction::ReplaceBase: return "re-place the base and replan";
    case Reaction::SkipStroke: return "skip to the next stroke";
    case Reaction::LeaveUnfinished: return "leave the motion unfinished";
    case Reaction::ProtectiveStop: return "protective stop";
    case Reaction::RetryPlan: return "retry the plan";
    case Reaction::NextPlacement: return "try the next placement";
    case Reaction::WipeAgain: return "wipe the missed areas again";
    case Reaction::HoldAndStop: return "hold and stop";
  }
  return "?";
}

namespace {
using D = Detection;
using S = Step;
using R = Reaction;
using C = Condition;
using P = Path;
const std::vector<Step> kDrives = {S::Fetch, S::Drive, S::Stow};
const std::vector<Step> kWork = {S::Execute, S::Rewipe};
const std::vector<Step> kCartesian = {S::Approach, S::Execute, S::Rewipe, S::Retreat};
}  // namespace

const std::vector<Rule>& rules() {
  static const std::vector<Rule> table = {
      // nothing the executive can replan makes these safe to go on with
      {D::SelfCollision, {}, C::Any, P::Either, R::HoldAndStop, R::HoldAndStop},
      {D::ControllerSilent, {}, C::Any, P::Either, R::HoldAndStop, R::HoldAndStop},
      {D::PlantSilent, {}, C::Any, P::Either, R::HoldAndStop, R::HoldAndStop},
      // a drive pressed by an object the map does not hold
      {D::DriveForceLimit, kDrives, C::Any, P::Either, R::ProtectiveStop, R::HoldAndStop},
      {D::DrivePostureForced, kDrives, C::Any, P::Either, R::ProtectiveStop, R::HoldAndStop},
      // the tool stuck: the path stops there
      {D::LocalMinimum, kCartesian, C::Any, P::Running, R::StopPath, R::StopPath},
      {D::Conflict, kCartesian, C::Any, P::Running, R::StopPath, R::StopPath},
      // the contact lost on a stroke: press harder, up to the bound
      {D::ContactLost, kWork, C::BelowBound, P::Running, R::RaiseStiffness, R::RaiseStiffness},
      {D::ContactLost, kWork, C::AtBoundOffSurface, P::Running, R::StopPath, R::StopPath},
      {D::ContactLost, kWork, C::AtBoundOnSurface, P::Running, R::KeepStiffness, R::KeepStiffness},
      // a path stopped on its surface: the floor's base moves with the strokes, there is no
      // placement to change; elsewhere the base is re-placed
      {D::LocalMinimum, kWork, C::Floor, P::Stopped, R::SkipStroke, R::SkipStroke},
      {D::Conflict, kWork, C::Floor, P::Stopped, R::SkipStroke, R::SkipStroke},
      {D::ContactLost, kWork, C::Floor, P::Stopped, R::SkipStroke, R::SkipStroke},
      {D::LocalMinimum, kWork, C::NotFloor, P::Stopped, R::ReplaceBase, R::HoldAndStop},
      {D::Conflict, kWork, C::NotFloor, P::Stopped, R::ReplaceBase, R::HoldAndStop},
      {D::ContactLost, kWork, C::NotFloor, P::Stopped, R::ReplaceBase, R::HoldAndStop},
      // stopped on the way to it (the execute step re-places the base first) and back from it
      {D::LocalMinimum, {S::Approach}, C::Any, P::Stopped, R::ReplaceBase, R::HoldAndStop},
      {D::Conflict, {S::Approach}, C::Any, P::Stopped, R::ReplaceBase, R::HoldAndStop},
      {D::LocalMinimum, {S::Retreat}, C::Any, P::Stopped, R::LeaveUnfinished, R::LeaveUnfinished},
      {D::Conflict, {S::Retreat}, C::Any, P::Stopped, R::LeaveUnfinished, R::LeaveUnfinished},
      // the planner
      {D::PlannerFailed, kDrives, C::Any, P::Either, R::RetryPlan, R::HoldAndStop},
      {D::PlannerFailed, {S::Replace}, C::Any, P::Either, R::NextPlacement, R::HoldAndStop},
      {D::PlannerFailed, {}, C::Any, P::Either, R::HoldAndStop, R::HoldAndStop},
      // the surface's coverage after the path
      {D::CoverageGap, kWork, C::Any, P::Either, R::WipeAgain, R::HoldAndStop},
      // what the map did not hold, touched while working
      {D::ObstacleSensed, {}, C::Any, P::Either, R::LearnObstacle, R::LearnObstacle},
      // reported: body contacts, the force beyond its limit (the mission fails at its end if
      // the peak broke the limit + 5 %), a joint at its end stop while driving
      {D::DriveContact, {}, C::Any, P::Either, R::Report, R::Report},
      {D::WorkContact, {}, C::Any, P::Either, R::Report, R::Report},
      {D::ForceLimitExceeded, {}, C::Any, P::Either, R::Report, R::Report},
      {D::PostureLost, {}, C::Any, P::Either, R::Report, R::Report},
  };
  return table;
}

namespace {
bool holds(Condition c, const Situation& s) {
  switch (c) {
    case C::Any: return true;
    case C::Floor: return s.floor;
    case C::NotFloor: return !s.floor;
    case C::BelowBound: return !s.at_bound;
    case C::AtBoundOffSurface: return s.at_bound && s.off_surface;
    case C::AtBoundOnSurface: return s.at_bound && !s.off_surface;
  }
  return false;
}
}  // namespace

Reaction react(const Situation& s) {
  for (const Rule& r : rules()) {
    if (r.detection != s.detection || !holds(r.condition, s)) continue;
    if (r.path != P::Either && r.path != s.path) continue;
    if (!r.steps.empty() && std::find(r.steps.begin(), r.steps.end(), s.step) == r.steps.end()) continue;
    return s.attempts >= s.max_retries ? r.exhausted : r.reaction;
  }
  return R::Report;
}

}  // namespace chore::exec
