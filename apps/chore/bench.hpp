#pragma once
namespace chore::cli {
// `chore bench NAME`: Google Benchmark runs plus per-cycle medians, percentiles and heap
// allocations per cycle. Returns the exit code.
int cmdBench(int argc, char** argv);
}  // namespace chore::cli
