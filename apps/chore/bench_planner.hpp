// `chore bench planner` and `chore bench scanned` (bench_planner.cpp).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/home.hpp"

namespace chore::cli {

struct PlannerBench {
  std::string map_path;   // "" the home's map (belief or solids)
  std::string home_path;  // "" the built-in home; given with a map: the home it is a map of (the truth)
  home::BeliefOptions read;
  long pairs = 20;
  unsigned seed = 1;
  long short_way = 0;  // BasePlanRequest::short_way_iterations (0: SE(2) alone, the default)
  std::string ompl_log;  // non-empty: OMPL's Benchmark of four planners on the first pair, saved there
};
// Base paths between pairs of seeded random free poses; the JSON of chore bench planner, its
// lines printed when print.
nlohmann::json benchPlannerRun(const PlannerBench& a, bool print);
// Each home (files, then one generated per seed) scanned, and benchPlannerRun on its scan with
// the home as the truth. Exit 0 when >= 99 % of the paths succeed and none collides.
int benchScanned(const std::vector<std::string>& homes, const std::vector<unsigned long long>& seeds, long pairs, double step,
                 const std::string& dir, const std::string& json_path);

}  // namespace chore::cli
