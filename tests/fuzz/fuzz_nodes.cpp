// libFuzzer harness: any bytes as a message to a node, through LCM (memq://) into the handlers the
// nodes run: the controller's robot state and configuration, the plant's joint command, tool and
// disturbance, the planner's plan request. The first byte picks the channel (and whether the
// bytes follow the type's own fingerprint, so that the decoder gets past it). After each message
// the plant publishes a valid state and the controller must answer it: a crash, a hang, undefined
// behaviour, an exception through lcm_handle or a node that stopped answering is a finding.
// A plan request that decodes to one of a known kind is not sent: it would be planned (seconds
// under the sanitizers; the planner's tests and the campaigns run those), every other one is.
// (The executive's and chore serve's handlers take their messages through the same checked
// decoder, fuzz_wire, and their commands through parseCommand, fuzz_command.)
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "chore/channels.hpp"
#include "chore/model.hpp"
#include "chore/nodes.hpp"
#include "chore/plant.hpp"
#include "chore/planner_service.hpp"
#include "chore/wire.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/joint_command_t.hpp"
#include "chore_msgs/plan_request_t.hpp"
#include "chore_msgs/plant_disturbance_t.hpp"
#include "chore_msgs/plant_tool_t.hpp"
#include "chore_msgs/robot_state_t.hpp"

namespace {
struct World {
  lcm::LCM lcm{"memq://"};
  chore::Model model = chore::loadUrdf(chore::defaultUrdfPath());
  chore::Plant plant{model, chore::PlantParams{}};
  chore::ControllerNode ctrl{lcm, model};
  chore::PlantNode pnode{lcm, plant};
  chore::PlannerService planner{lcm, "/tmp/chore_fuzz_nodes_" + std::to_string(getpid()) + ".sqlite"};
  World() { ctrl.setTorqueRateLimit(1000, 0.001); }
  void drain() {
    for (int k = 0; k < 1000 && lcm.handleTimeout(0) > 0; ++k) {
    }
  }
};
struct Target {
  const char* channel;
  int64_t hash;
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static World w;
  static const Target targets[] = {
      {chore::channels::kState, chore_msgs::robot_state_t::getHash()},
      {chore::channels::kConfig, chore_msgs::controller_config_t::getHash()},
      {chore::channels::kCommand, chore_msgs::joint_command_t::getHash()},
      {chore::channels::kTool, chore_msgs::plant_tool_t::getHash()},
      {chore::channels::kDisturbance, chore_msgs::plant_disturbance_t::getHash()},
      {chore::channels::kPlanRequest, chore_msgs::plan_request_t::getHash()},
  };
  if (size == 0 || size > (1 << 16)) return 0;
  const Target& t = targets[(data[0] & 0x7f) % 6];
  std::vector<uint8_t> msg;
  if (data[0] & 0x80)
    for (int k = 0; k < 8; ++k) msg.push_back(static_cast<uint8_t>(static_cast<uint64_t>(t.hash) >> (56 - 8 * k)));
  msg.insert(msg.end(), data + 1, data + size);
  if (t.hash == chore_msgs::plan_request_t::getHash()) {
    chore_msgs::plan_request_t r;
    if (chore::wire::decode(r, msg.data(), static_cast<int64_t>(msg.size())) &&
        (r.kind == "base" || r.kind == "place" || r.kind == "tool"))
      return 0;
  }
  w.lcm.publish(t.channel, msg.data(), static_cast<unsigned>(msg.size()));
  w.drain();
  const long before = w.ctrl.cycles();
  w.pnode.publishState();
  w.drain();
  if (w.ctrl.cycles() != before + 1) std::abort();  // the controller stopped answering states
  return 0;
}
