#pragma once

#include <nlohmann/json.hpp>
#include <vector>

namespace chore::cli {
// `chore bench NAME`: Google Benchmark runs plus per-cycle medians, percentiles and heap
// allocations per cycle. Returns the exit code.
int cmdBench(int argc, char** argv);

// Order statistics of a sample (the element at that fraction of the sorted sample; NaN when empty)
// and their JSON ({median, p99, p99_9, max, mean}).
struct Stats {
  double median, p99, p999, max, mean;
};
Stats stats(std::vector<double> v);
nlohmann::json statsJson(const Stats& s);
}  // namespace chore::cli
