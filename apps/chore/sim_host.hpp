// The in-process host of a mission: the simulated robot (plant), the controller and the
// planner as LCM nodes on the executive's memq:// LCM, stepped in lockstep with it at 1 kHz.
// chore run, chore bench and the tests run missions through it; chore serve and chore node
// run the same nodes as processes of their own.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <array>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "chore/home.hpp"
#include "chore/model.hpp"
#include "chore/executive.hpp"
#include "faults.hpp"

namespace chore {
class Plant;
class ControllerNode;
class PlantNode;
class PlannerService;
class Bus;
}  // namespace chore

namespace chore::cli {

class SimHost : public Lockstep {
 public:
  // the home's world (its solids, the variant's) with the robot docked; the plant integrated
  // with `integrator` ("heun" or "rk4"); the planner reads the knowledge base at kb_path
  // faults (null: none) change the world, the plant's masses, its sensors and the transport;
  // `target` is the command's (a fault may move it)
  SimHost(lcm::LCM& lcm, const home::Home& home, const std::string& variant, const std::string& integrator, const std::string& kb_path,
          const FaultSpec* faults = nullptr, const std::string& target = "", unsigned mission_seed = 1);
  ~SimHost() override;

  void step(lcm::LCM& lcm) override;
  double dt() const override;
  void untilPlanResponse(lcm::LCM& lcm, const std::function<bool()>& answered) override;
  void stopController() override;
  Bus& bus() { return *bus_; }  // what every node here publishes through (the faults live there)
  const nlohmann::json& worldMoved() const { return moved_; }  // what the faults moved

 private:
  Model model_;
  std::unique_ptr<Bus> bus_;
  std::array<int, 4> world_channels_{};  // the bus's numbers of state, contacts, command, status
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<ControllerNode> ctrl_;
  std::unique_ptr<PlantNode> pnode_;
  std::unique_ptr<PlannerService> planner_;
  nlohmann::json moved_ = nlohmann::json::array();
  long drained_ = -1;  // messages the bus delivered beside the world's four channels, at the last drain
};

// A whole mission in this process on memq:// with the simulated robot (req.lcm and
// req.lockstep are this function's own).
// With faults (null: none), recorded in the result (faults).
nlohmann::json runInProcess(MissionRequest req, const FaultSpec* faults = nullptr);

}  // namespace chore::cli
