// The executive's reaction policy: a detection in a step -> what the executive does.
//
// The policy is a table (rules(), first match wins), not code spread over the steps: each
// rule names the detection, the steps it holds in, a condition, the reaction, and the reaction
// once the chore's retries (monitor.max_retries, knowledge base) are used up. The bounds are
// the knowledge base's; the table is the same for every chore. `chore kb --help` does not list
// it; docs/design.md and tests/test_monitor.cpp do.
#pragma once

#include <string>
#include <vector>

#include "chore/monitor.hpp"

namespace chore::exec {

enum class Step { Fetch, Drive, Approach, Execute, Rewipe, Retreat, Stow, Replace };
const char* name(Step s);

enum class Reaction {
  Report,           // published and kept in the summary; the step goes on
  LearnObstacle,    // the contact's object into the learned world (the controller keeps the body off it)
  RaiseStiffness,   // double the stiffness along the force-limited axis (within its bound)
  KeepStiffness,    // at the bound, the tool at the surface: go on (the coverage check wipes it again)
  StopPath,         // the path stops as for a stall (the tool is held off its surface)
  ReplaceBase,      // back off, learn the contacts, re-place the base avoiding this placement, resume
  SkipStroke,       // a base that moves with the strokes (the floor): on to the next stroke
  LeaveUnfinished,  // the step's motion is left unfinished, the mission goes on
  ProtectiveStop,   // hold, back 0.5 s along the path, learn the object, plan the rest around it
  RetryPlan,        // ask the planner again with a seed of its own
  NextPlacement,    // the placement cannot be driven to: the planner's next one
  WipeAgain,        // wipe the missed poses again
  HoldAndStop,      // hold safely where it stands; the mission fails
};
const char* name(Reaction r);

enum class Condition {
  Any,
  Floor,            // the chore's base moves with its strokes (target class floor)
  NotFloor,
  BelowBound,       // contact lost: the stiffness below monitor.stiffness_scale_max
  AtBoundOffSurface,  // at the bound with the tool further than the tolerance from its surface
  AtBoundOnSurface,
};

// the Cartesian step's path: still running on the detection (what stops it?), or stopped by it
// (what then?)
enum class Path { Either, Running, Stopped };

struct Situation {
  Detection detection;
  Step step;
  Path path = Path::Running;
  bool floor = false;        // the base moves with the strokes
  int attempts = 0;          // reactions of this kind so far (replans, retries, passes)
  int max_retries = 0;       // monitor.max_retries
  bool at_bound = false;     // contact lost: the stiffness at its bound
  bool off_surface = false;  // contact lost: the tool off its surface
};

struct Rule {
  Detection detection;
  std::vector<Step> steps;  // empty: every step
  Condition condition;
  Path path;
  Reaction reaction;
  Reaction exhausted;       // once attempts >= max_retries (the same where nothing is retried)
};

// the table, in the order it is matched
const std::vector<Rule>& rules();
// the first rule that matches; Report where none does
Reaction react(const Situation& s);

}  // namespace chore::exec
