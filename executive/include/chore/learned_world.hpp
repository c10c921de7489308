// What a mission learned of the world that its map did not hold (a unit of the executive: no
// LCM, plant or planner inside; the map is asked through the function it is given):
//  - sensed: contacts the map does not explain, touched while working, kept as 0.2 m boxes the
//    controller's environment-collision avoidance keeps the body off at once;
//  - learned: after a stall, the sensed boxes and the unexplained contacts of the last second;
//    they go into the planner's map with every request (the next placement avoids them);
//  - met: objects a drive met, for later drives (the base planner's map only).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <functional>
#include <utility>
#include <vector>

#include "chore/planner.hpp"

namespace chore::exec {

class LearnedWorld {
 public:
  // whether the map holds something in the column at p, within 5 cm of p's height
  using Occupied = std::function<bool(const Eigen::Vector3d& p)>;

  // A contact at p the map does not explain, touched while working: kept unless a sensed or
  // learned box lies within 0.1 m (one box an object's patch) or 30 are kept. Whether it was.
  bool sense(const Eigen::Vector3d& p);
  // After a stall: the sensed boxes and the recent contacts the map does not explain join the
  // learned ones (each once). How many did.
  int learn(const std::deque<std::pair<double, Eigen::Vector3d>>& recent, const Occupied& mapped);
  // After a drive: the objects it met (none when they are not remembered) for later drives.
  int rememberDrive(const std::vector<Eigen::Vector3d>& met);

  const std::vector<planner::SceneBox>& sensed() const { return sensed_; }
  const std::vector<planner::SceneBox>& learned() const { return learned_; }
  const std::vector<planner::SceneBox>& met() const { return met_; }

 private:
  std::vector<planner::SceneBox> learned_, sensed_, met_;
};

}  // namespace chore::exec
