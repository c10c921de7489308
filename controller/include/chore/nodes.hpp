// The controller and the plant as LCM nodes. They talk only through the typed messages in
// messages/, so they run in one process on memq:// (chore sim) or as separate processes.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>

#include "chore/bus.hpp"
#include "chore/channels.hpp"
#include "chore/config_msg.hpp"
#include "chore/controller.hpp"
#include "chore/plant.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/controller_status_t.hpp"

namespace chore {



// Each node subscribes on the bus's LCM and publishes through the bus (a node given an LCM
// publishes through a fault-free bus of its own).
class ControllerNode {
 public:
  ControllerNode(lcm::LCM& lcm, const Model& model);
  ControllerNode(Bus& bus, const Model& model);
  ~ControllerNode();
  // The output limiter (configuration time; none by default): each command's joint torques
  // differ from the last command's by at most rate * period [Nm/s * s], whatever the time
  // between states, so a plant that missed commands still sees no faster change. libfranka's
  // limitRate does this for its 1 Nm/ms; the missions set their plant's limit and cycle.
  void setTorqueRateLimit(double rate, double period);
  long rateLimited() const;  // commands the limiter changed
  long droppedMessages() const;
  long cycles() const;
  long commandsPublished() const;  // joint commands sent (one per accepted state)
  long statusPublished() const;    // status messages sent
  const WholeBodyController& controller() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What the plant's sensors add to the truth it publishes (fault injection; all zero: the truth):
// Gaussian noise per reading, and biases fixed for the run (each coordinate's and each wrist's
// of the given size, in a direction drawn from the seed).
struct SensorFaults {
  double q_noise = 0, qd_noise = 0;             // [rad or m, rad/s or m/s] standard deviation, every coordinate
  double q_bias = 0;                            // [rad or m] each coordinate's bias is +-q_bias
  double ft_force_noise = 0, ft_force_bias = 0; // [N] per axis; the bias's length
  double ft_torque_noise = 0, ft_torque_bias = 0;  // [Nm]
  uint64_t seed = 1;
  bool any() const {
    return q_noise > 0 || qd_noise > 0 || q_bias > 0 || ft_force_noise > 0 || ft_force_bias > 0 || ft_torque_noise > 0 ||
           ft_torque_bias > 0;
  }
};

class PlantNode {
 public:
  PlantNode(lcm::LCM& lcm, Plant& plant);
  PlantNode(Bus& bus, Plant& plant);
  ~PlantNode();
  bool publishState();  // false: the state could not be sent
  void setSensorFaults(const SensorFaults& f);  // configuration time
  long contactsPublished() const;  // contact sensor messages sent (with the states)
  long droppedMessages() const;
  bool haveCommand() const;
  // lockstep: the seq of the last published state and the state seq the last accepted command
  // answered (-1: none yet)
  int64_t lastStateSeq() const;
  int64_t lastCommandSeq() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chore
