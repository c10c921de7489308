// The planner as an LCM service: requests on CHORE_PLAN_REQUEST, answers on CHORE_PLAN_RESPONSE.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "chore/bus.hpp"
#include "chore/channels.hpp"
#include <memory>
#include "chore_msgs/plan_response_t.hpp"

#include "chore_msgs/plan_request_t.hpp"

namespace chore {



class PlannerService {
 public:
  // default_home: the home of requests that name none ("" the built-in home)
  PlannerService(lcm::LCM& lcm, std::string kb_path, std::string default_home = "");
  // answers published through the bus (a fault-free one of its own when given an LCM)
  PlannerService(Bus& bus, std::string kb_path, std::string default_home = "");
  ~PlannerService();
  long served() const { return served_; }

 private:
  void onRequest(const lcm::ReceiveBuffer* rb, const std::string& channel);
  chore_msgs::plan_response_t answer(const chore_msgs::plan_request_t& req) const;
  std::unique_ptr<Bus> own_bus_;
  Bus& bus_;
  lcm::LCM& lcm_;
  std::string kb_path_, default_home_;
  lcm::Subscription* sub_ = nullptr;
  long served_ = 0;
  // a prepared request (plan_request_t::prepare): its key (the encoded request without id, time
  // and the prepare flag), the thread planning it and the answer it leaves
  std::vector<uint8_t> prepared_key_;
  std::thread prepared_thread_;
  chore_msgs::plan_response_t prepared_;
  void finishPrepared() {
    if (prepared_thread_.joinable()) prepared_thread_.join();
  }
};

}  // namespace chore
