// The controller's configuration as an LCM message and back (what the executive sends).
#pragma once

#include <string>

#include "chore/controller.hpp"
#include "chore_msgs/controller_config_t.hpp"

namespace chore {

chore_msgs::controller_config_t configToMsg(const ControllerConfig& cfg);
// Converts without judging values (validateConfig does that); fails on structural errors.
bool configFromMsg(const chore_msgs::controller_config_t& msg, ControllerConfig* cfg, std::string* why);

}  // namespace chore
