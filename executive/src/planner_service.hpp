// The planner as an LCM service: requests on CHORE_PLAN_REQUEST, answers on CHORE_PLAN_RESPONSE.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "chore_msgs/plan_request_t.hpp"

namespace chore::cli {

inline constexpr const char* kPlanRequestChannel = "CHORE_PLAN_REQUEST";
inline constexpr const char* kPlanResponseChannel = "CHORE_PLAN_RESPONSE";


class PlannerService {
 public:
  PlannerService(lcm::LCM& lcm, std::string kb_path);
  ~PlannerService();
  long served() const { return served_; }

 private:
  void onRequest(const lcm::ReceiveBuffer* rb, const std::string& channel);
  lcm::LCM& lcm_;
  std::string kb_path_;
  lcm::Subscription* sub_ = nullptr;
  long served_ = 0;
};

}  // namespace chore::cli
