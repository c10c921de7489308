// libFuzzer harness: any bytes, as every message type chore receives, through the checked
// decoder (wire::decode) the nodes, the executive and the log readers use. Built by
// scripts/fuzz with clang's -fsanitize=fuzzer,address,undefined; a crash, a leak, undefined
// behaviour or a decode that check() passed but LCM's decoder refused is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "chore/wire.hpp"
#include "chore_msgs/box_obstacle_t.hpp"
#include "chore_msgs/cartesian_task_t.hpp"
#include "chore_msgs/contact_sensor_t.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/mission_command_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/plan_request_t.hpp"
#include "chore_msgs/plan_response_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "chore_msgs/task_spec_t.hpp"

namespace {
template <class T>
void one(const uint8_t* data, size_t size) {
  T m;
  if (chore::wire::check(T::getTypeName(), T::getHash(), data, static_cast<int64_t>(size)) &&
      m.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size))
    std::abort();  // check() passed what the decoder refuses
}
template <class T>
void withHash(const uint8_t* data, size_t size) {
  // the same bytes after T's own fingerprint, so the walk gets past it
  static uint8_t buf[1 << 16];
  if (size + 8 > sizeof buf) return;
  const uint64_t h = static_cast<uint64_t>(T::getHash());
  for (int k = 0; k < 8; ++k) buf[k] = static_cast<uint8_t>(h >> (56 - 8 * k));
  for (size_t i = 0; i < size; ++i) buf[8 + i] = data[i];
  one<T>(buf, size + 8);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint8_t which = data[0];
  ++data, --size;
  switch (which % 12) {
    case 0: withHash<chore_msgs::robot_state_t>(data, size); break;
    case 1: withHash<chore_msgs::controller_config_t>(data, size); break;
    case 2: withHash<chore_msgs::controller_status_t>(data, size); break;
    case 3: withHash<chore_msgs::joint_command_t>(data, size); break;
    case 4: withHash<chore_msgs::contact_sensor_t>(data, size); break;
    case 5: withHash<chore_msgs::mission_command_t>(data, size); break;
    case 6: withHash<chore_msgs::mission_event_t>(data, size); break;
    case 7: withHash<chore_msgs::plan_request_t>(data, size); break;
    case 8: withHash<chore_msgs::plan_response_t>(data, size); break;
    case 9: withHash<chore_msgs::plant_disturbance_t>(data, size); break;
    case 10: withHash<chore_msgs::plant_tool_t>(data, size); break;
    default: one<chore_msgs::robot_state_t>(data, size); break;
  }
  return 0;
}
