#include "chore/cpus.hpp"

#include <sched.h>

#include <atomic>
#include <stdexcept>
#include <string>

#include "chore/error.hpp"

namespace chore {

namespace {
std::atomic<bool> g_pinned{false};
cpu_set_t g_all_cpus;  // written once, before g_pinned
int g_loop_cpu = -1;

bool pinThisThread(int cpu) {
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  return sched_setaffinity(0, sizeof(one), &one) == 0;
}
}  // namespace

void pinLoopToCpu(int cpu) {
  cpu_set_t all;
  CPU_ZERO(&all);
  if (sched_getaffinity(0, sizeof(all), &all) != 0) throw std::runtime_error("--cpu: cannot read the CPUs this process may use");
  if (cpu < 0 || cpu >= CPU_SETSIZE || !CPU_ISSET(cpu, &all)) {
    std::string known;
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &all)) known += (known.empty() ? "" : ", ") + std::to_string(c);
    throw UsageError("--cpu: CPU " + std::to_string(cpu) + " is not one this process may use (" + known + ")");
  }
  if (!pinThisThread(cpu)) throw std::runtime_error("--cpu: cannot pin to CPU " + std::to_string(cpu));
  g_all_cpus = all;
  g_loop_cpu = cpu;
  g_pinned.store(true, std::memory_order_release);
}

ScopedAllCpus::ScopedAllCpus() {
  if (!g_pinned.load(std::memory_order_acquire)) return;
  cpu_set_t cur;
  CPU_ZERO(&cur);
  if (sched_getaffinity(0, sizeof(cur), &cur) == 0 && CPU_COUNT(&cur) == 1 && CPU_ISSET(g_loop_cpu, &cur)) restore_ = g_loop_cpu;
  sched_setaffinity(0, sizeof(g_all_cpus), &g_all_cpus);
}

ScopedAllCpus::~ScopedAllCpus() {
  if (restore_ >= 0) pinThisThread(restore_);
}

}  // namespace chore
