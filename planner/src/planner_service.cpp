#include "chore/planner_service.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <iostream>

#include "chore/knowledge.hpp"
#include "chore/planner.hpp"
#include "chore_msgs/plan_response_t.hpp"
#include "chore/cpus.hpp"
#include "chore/error.hpp"
#include "chore/home_world.hpp"
#include "chore/plan_api.hpp"
#include "chore/wire.hpp"

namespace chore {

using nlohmann::json;


PlannerService::PlannerService(lcm::LCM& lcm, std::string kb_path, std::string default_home)
    : own_bus_(std::make_unique<Bus>(lcm)), bus_(*own_bus_), lcm_(lcm), kb_path_(std::move(kb_path)), default_home_(std::move(default_home)) {
  sub_ = lcm_.subscribe(channels::kPlanRequest, &PlannerService::onRequest, this);
}

PlannerService::PlannerService(Bus& bus, std::string kb_path, std::string default_home)
    : bus_(bus), lcm_(bus.lcm()), kb_path_(std::move(kb_path)), default_home_(std::move(default_home)) {
  sub_ = lcm_.subscribe(channels::kPlanRequest, &PlannerService::onRequest, this);
}

PlannerService::~PlannerService() {
  lcm_.unsubscribe(sub_);
  finishPrepared();
}

namespace {

// what identifies a request's plan: everything but its id, time and the prepare flag
std::vector<uint8_t> requestKey(chore_msgs::plan_request_t r) {
  r.request_id = 0;
  r.utime = 0;
  r.prepare = 0;
  std::vector<uint8_t> b(static_cast<size_t>(r.getEncodedSize()));
  r.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

}  // namespace

void PlannerService::onRequest(const lcm::ReceiveBuffer* rb, const std::string&) {
  chore_msgs::plan_request_t req;
  chore_msgs::plan_response_t res{};
  res.version = chore_msgs::plan_response_t::VERSION;
  if (!wire::decode(req, rb->data, rb->data_size) ||
      req.version != chore_msgs::plan_request_t::VERSION) {
    res.request_id = -1;
    res.status = chore_msgs::plan_response_t::STATUS_BAD_REQUEST;
    res.reason = "malformed plan request";
    bus_.publish(channels::kPlanResponse, &res);
    return;
  }
  // an executive numbers its requests from 1 in every mission: a first request starts the
  // random sequence over, so a mission in a long-lived service plans as it would in a process of
  // its own (`chore run`)
  finishPrepared();  // whatever comes next, the prepared plan drew its random numbers before it
  if (req.request_id == 1) planner::restartRandomSequence(req.seed > 0 ? static_cast<unsigned>(req.seed) : 1u);
  if (req.prepare) {
    prepared_key_ = requestKey(req);
    prepared_thread_ = std::thread([this, req] {
      // planned beside the 1 kHz loop: at the lowest priority, it takes (with the thread it may
      // start) only the CPU time the loop leaves; the plan is the same whenever it finishes
      setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 19);
      const ScopedAllCpus any_cpu;  // every CPU the process has, not only the one chore run --cpu gave the loop
      try {
        prepared_ = answer(req);
      } catch (...) {  // answer() reports what it knows; anything else is a failed plan
        prepared_ = chore_msgs::plan_response_t{};
        prepared_.version = chore_msgs::plan_response_t::VERSION;
        prepared_.status = chore_msgs::plan_response_t::STATUS_NO_PLAN;
        prepared_.reason = "planner error";
      }
    });
    return;
  }
  const std::vector<uint8_t> key = requestKey(req);
  if (!prepared_key_.empty() && key == prepared_key_) {
    res = prepared_;  // planned while the client did other things
  } else {
    const ScopedAllCpus any_cpu;  // the loop waits for the plan: planning (two threads) may use every CPU
    res = answer(req);
  }
  prepared_key_.clear();
  res.request_id = req.request_id;
  res.utime = req.utime;
  ++served_;
  bus_.publish(channels::kPlanResponse, &res);
}


chore_msgs::plan_response_t PlannerService::answer(const chore_msgs::plan_request_t& req) const {
  chore_msgs::plan_response_t res{};
  res.version = chore_msgs::plan_response_t::VERSION;
  res.request_id = req.request_id;
  res.utime = req.utime;
  try {
    json j;
    MapSpec map(req.map);
    map.home = req.home.empty() ? default_home_ : req.home;
    if (!req.map_options.empty()) {
      // a small object: bounded before it is parsed, its nesting while it is
      if (req.map_options.size() > 4096) throw UsageError("map_options is longer than 4 KiB");
      const json mo = json::parse(req.map_options, [](int depth, json::parse_event_t, json&) { return depth <= 4; }, false);
      if (mo.is_discarded() || !mo.is_object()) throw UsageError("map_options is not a JSON object");
      try {
        map.read = home::parseBeliefOptions(mo, "plan request");
      } catch (const home::HomeError& e) {
        throw UsageError(e.what());
      }
    }
    if (req.n_obstacles < 0 || req.n_obstacles > 1000) throw UsageError("n_obstacles must be in [0, 1000]");
    for (int k = 0; k < req.n_obstacles; ++k) {
      planner::SceneBox b;
      b.name = "learned_" + std::to_string(k);
      b.center = Eigen::Vector3d(req.obstacles[k][0], req.obstacles[k][1], req.obstacles[k][2]);
      b.size = Eigen::Vector3d(req.obstacles[k][3], req.obstacles[k][4], req.obstacles[k][5]);
      map.learned.push_back(b);
    }
    if (req.kind == "base") {
      planner::BasePlanRequest b;
      b.start = req.has_start ? Eigen::Vector3d(req.start[0], req.start[1], req.start[2]) : loadHomeFile(map.home)->dock;
      if (req.has_goal)
        b.goal = Eigen::Vector3d(req.goal[0], req.goal[1], req.goal[2]);
      else if (!req.target.empty())
        b.goal = standoffPose(req.target, map);
      else
        throw UsageError("base request needs a goal or a target");
      if (!b.start.allFinite() || !b.goal.allFinite()) throw UsageError("start and goal must be finite");
      if (!req.planner.empty()) b.planner = req.planner;
      j = planBaseJson(b, map, static_cast<unsigned>(req.seed), 0.03, req.chore, kb_path_);
    } else if (req.kind == "place" || req.kind == "tool") {
      std::vector<Eigen::Vector3d> avoid;
      for (int k = 0; k < req.n_avoid; ++k) avoid.emplace_back(req.avoid[k][0], req.avoid[k][1], req.avoid[k][2]);
      j = planToolJson(req.chore, req.target, map, kb_path_, req.kind == "place", avoid,
                       req.seed > 0 ? static_cast<unsigned>(req.seed) : 1u);
    } else {
      throw UsageError("unknown request kind '" + req.kind + "' (base, place, tool)");
    }
    res.status = j["success"].get<bool>() ? chore_msgs::plan_response_t::STATUS_OK : chore_msgs::plan_response_t::STATUS_NO_PLAN;
    res.reason = j.value("reason", "");
    // the answer is a function of the request: the wall-clock planning time stays out of it, so
    // a mission log is the same bytes for the same command and seed (the executive reports the
    // time it waited for plans as planning_wall_time_s)
    j.erase("time_ms");
    if (j.contains("map_read")) j["map_read"].erase("stage_ms");  // the map's read times, too
    res.result_json = j.dump();
  } catch (const planner::PlannerError& e) {
    res.status = e.kind == planner::PlannerError::Input ? chore_msgs::plan_response_t::STATUS_BAD_REQUEST
                                                         : chore_msgs::plan_response_t::STATUS_NO_PLAN;
    res.reason = e.what();
  } catch (const std::exception& e) {  // UsageError, KbError, ModelError: the request was bad
    res.status = chore_msgs::plan_response_t::STATUS_BAD_REQUEST;
    res.reason = e.what();
  }
  return res;
}

}  // namespace chore
