// The CPUs of the 1 kHz loop and of planning (chore run --cpu; the planner service widens them).
#pragma once

namespace chore {

// chore run --cpu N: the 1 kHz loop (the calling thread: executive, controller and plant nodes)
// pinned to CPU N, as a real-time deployment gives its control loop a core of its own; planning
// keeps every CPU the process was given (ScopedAllCpus). UsageError when N is not one of them.
void pinLoopToCpu(int cpu);
// While alive, the calling thread may run on every CPU the process had before pinLoopToCpu (a
// planning thread, or the loop's thread while it waits for a plan); a no-op when nothing is pinned.
class ScopedAllCpus {
 public:
  ScopedAllCpus();
  ~ScopedAllCpus();
  ScopedAllCpus(const ScopedAllCpus&) = delete;
  ScopedAllCpus& operator=(const ScopedAllCpus&) = delete;

 private:
  int restore_ = -1;  // the CPU to pin this thread to again, -1: none
};

}  // namespace chore
