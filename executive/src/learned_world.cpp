#include "chore/learned_world.hpp"

#include <initializer_list>
#include <string>

namespace chore::exec {

using Eigen::Vector3d;

namespace {
// a 0.2 m box round an object's point p, named prefix + its index, into `into`, unless a box of
// those in `near` lies within 0.1 m of it (one box an object's patch)
bool addBox(std::vector<planner::SceneBox>& into, std::initializer_list<const std::vector<planner::SceneBox>*> near, const Vector3d& p,
            const char* prefix) {
  for (const auto* list : near)
    for (const auto& b : *list)
      if ((b.center - p).cwiseAbs().maxCoeff() < 0.1) return false;
  planner::SceneBox b;
  b.name = prefix + std::to_string(into.size());
  b.center = p;
  b.size = Vector3d::Constant(0.2);
  into.push_back(b);
  return true;
}
}  // namespace

bool LearnedWorld::sense(const Vector3d& p) { return sensed_.size() < 30 && addBox(sensed_, {&learned_, &sensed_}, p, "sensed_"); }

int LearnedWorld::learn(const std::deque<std::pair<double, Vector3d>>& recent, const Occupied& mapped) {
  int added = 0;
  for (const auto& b : sensed_) {
    bool dup = false;
    for (const auto& l : learned_) dup |= (l.center - b.center).cwiseAbs().maxCoeff() < 0.1;
    if (!dup) learned_.push_back(b), learned_.back().name = "learned_" + std::to_string(learned_.size() - 1), ++added;
  }
  sensed_.clear();
  for (const auto& [t, p] : recent) {
    if (mapped(p)) continue;  // a known object
    added += addBox(learned_, {&learned_}, p, "learned_");
  }
  return added;
}

int LearnedWorld::rememberDrive(const std::vector<Vector3d>& met) {
  int added = 0;
  for (const Vector3d& p : met) added += addBox(met_, {&learned_, &met_}, p, "met_");
  return added;
}

}  // namespace chore::exec
