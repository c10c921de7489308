// libFuzzer harness: any bytes as a map file (chore run --map, chore plan --map, a plan request's
// map), binary (.bt) or full (.ot) as the first byte picks, read by planner::Map::load as the
// planner reads it, with the options the first byte's bits pick (unknown space occupied, the floor given or
// estimated, a frame).
// A crash, a hang, undefined behaviour, unbounded memory or an exception other than
// PlannerError (exit 2) is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "chore/planner.hpp"
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool full = data[0] & 1;
  const std::string path = inputFile(full ? "map.ot" : "map.bt", data + 1, size - 1);
  if (path.empty()) return 0;
  chore::planner::MapOptions o;
  o.unknown_occupied = data[0] & 2;
  if (data[0] & 4) o.floor_z = 0.0;  // else estimated
  if (data[0] & 8) o.yaw = 0.5, o.x = 1.0;
  try {
    const chore::planner::Map m = chore::planner::Map::load(path, o);
    (void)m.columnOccupied(0.5, 0.5, 0.0, 2.0);
    (void)m.floorKnown(0.5, 0.5);
    (void)m.report();
  } catch (const chore::planner::PlannerError&) {
  }
  return 0;
}
