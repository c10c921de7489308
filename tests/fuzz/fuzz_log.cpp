// libFuzzer harness: any bytes as an LCM log file, read record by record by the log reader that
// chore inspect, replay and diff use, and each record decoded through wire::decode as the type
// its channel carries. A crash, a hang, undefined behaviour or a read past the mapping is a
// finding; damage must be reported, not fallen over.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "chore/wire.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "fuzz_file.hpp"
#include "log_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = inputFile("log.lcm", data, size);
  if (path.empty()) return 0;
  try {
    chore::cli::LogReader r(path);
    chore::cli::LogRecord rec;
    long n = 0;
    while (r.next(&rec) && n++ < 100000) {
      if (rec.is("CHORE_MISSION_EVENT")) {
        chore_msgs::mission_event_t m;
        chore::wire::decode(m, rec.data, rec.data_len);
      } else if (rec.is("CHORE_ROBOT_STATE")) {
        chore_msgs::robot_state_t m;
        chore::wire::decode(m, rec.data, rec.data_len);
      } else if (rec.is("CHORE_CONTROLLER_STATUS")) {
        chore_msgs::controller_status_t m;
        chore::wire::decode(m, rec.data, rec.data_len);
      }
      (void)rec.channelName();
    }
    (void)r.damage();
  } catch (const std::exception&) {
    // a file the reader refuses as a whole (empty, unreadable): a clear error, not a crash
  }
  return 0;
}
