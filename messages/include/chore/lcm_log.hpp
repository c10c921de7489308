// Recording every LCM message of a process into an LCM log, stamped with simulation time.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <string>

namespace chore {

inline void logMessage(lcm::LogFile* log, int64_t sim_time_us, const lcm::ReceiveBuffer* rb, const std::string& channel) {
  if (!log) return;
  lcm::LogEvent ev;
  ev.eventnum = 0;
  ev.timestamp = sim_time_us;
  ev.channel = channel;
  ev.datalen = rb->data_size;
  ev.data = rb->data;
  log->writeEvent(&ev);
}

}  // namespace chore
