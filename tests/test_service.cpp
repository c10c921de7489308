// The planner as an LCM service, in one process on memq://.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "chore_msgs/plan_response_t.hpp"
#include "mission_cmd.hpp"
#include "sim_host.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"
#include "chore/planner_service.hpp"

using namespace chore;
using namespace chore::cli;
using nlohmann::json;

namespace {

struct Client {
  std::vector<chore_msgs::plan_response_t> got;
  void on(const lcm::ReceiveBuffer* rb, const std::string&, const chore_msgs::plan_response_t* m) { got.push_back(*m); }
};

// a planner service and a client on one memq:// LCM, with a fresh knowledge base
struct Rig {
  std::string kb;
  lcm::LCM lcm{"memq://"};
  std::unique_ptr<PlannerService> svc;
  Client client;
  explicit Rig(const std::string& kb_name) : kb(std::string(CHORE_TEST_TMP) + "/" + kb_name) {
    std::remove(kb.c_str());
    svc = std::make_unique<PlannerService>(lcm, kb);
    lcm.subscribe(channels::kPlanResponse, &Client::on, &client);
  }
  void send(chore_msgs::plan_request_t r) {
    r.version = chore_msgs::plan_request_t::VERSION;
    lcm.publish(channels::kPlanRequest, &r);
    while (lcm.handleTimeout(0) > 0) {
    }
  }
};

chore_msgs::plan_request_t toolRequest(int64_t id, const std::string& chore, const std::string& target) {
  chore_msgs::plan_request_t r{};
  r.request_id = id;
  r.kind = "tool";
  r.chore = chore;
  r.target = target;
  r.seed = 1;
  return r;
}

}  // namespace

TEST(PlannerService, AnswersRequestsOverLcm) {
  Rig rig("service_kb.sqlite");
  ASSERT_TRUE(rig.lcm.good());
  auto ask = [&](const chore_msgs::plan_request_t& r) {
    rig.send(r);
    return rig.client.got.back();
  };
  chore_msgs::plan_request_t base{};
  base.request_id = 1;
  base.kind = "base";
  base.has_goal = 1;
  base.goal[0] = 6.5, base.goal[1] = 6.5, base.goal[2] = 0;
  base.seed = 3;
  const auto r1 = ask(base);
  EXPECT_EQ(r1.request_id, 1);
  EXPECT_EQ(r1.status, int(chore_msgs::plan_response_t::STATUS_OK)) << r1.reason;
  const json j1 = json::parse(r1.result_json);
  EXPECT_TRUE(j1["success"].get<bool>());
  EXPECT_GT(j1["path"].size(), 1u);

  chore_msgs::plan_request_t place{};
  place.request_id = 2;
  place.kind = "place";
  place.chore = "wipe_window";
  place.target = "living_window";
  const auto r2 = ask(place);
  EXPECT_EQ(r2.status, int(chore_msgs::plan_response_t::STATUS_OK)) << r2.reason;
  EXPECT_TRUE(json::parse(r2.result_json)["placement"]["success"].get<bool>());

  chore_msgs::plan_request_t bad{};
  bad.request_id = 3;
  bad.kind = "teleport";
  EXPECT_EQ(ask(bad).status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST));
  bad.kind = "tool";
  bad.chore = "nosuch";
  EXPECT_EQ(ask(bad).status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST));
  base.goal[0] = 0.05;  // inside a wall
  base.request_id = 5;
  const auto r5 = ask(base);
  EXPECT_EQ(r5.status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST));
  EXPECT_NE(r5.reason.find("collision"), std::string::npos);
  // an obstacle the client learned, sent with the request, is in the map the planner plans on
  // (the goal of the first request now lies in it); one that is no box is a bad request
  base.goal[0] = 6.5;
  base.request_id = 6;
  base.n_obstacles = 1;
  base.obstacles = {{6.5, 6.5, 0.5, 0.3, 0.3, 0.3}};
  const auto r6 = ask(base);
  EXPECT_EQ(r6.status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST)) << r6.reason;
  EXPECT_NE(r6.reason.find("collision"), std::string::npos) << r6.reason;
  base.obstacles = {{6.5, 6.5, 0.5, NAN, 0.3, 0.3}};
  const auto r7 = ask(base);
  EXPECT_EQ(r7.status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST));
  EXPECT_NE(r7.reason.find("finite"), std::string::npos) << r7.reason;
  base.n_obstacles = 0;
  base.obstacles.clear();
  // garbage on the request channel is answered, not fatal
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  rig.lcm.publish(channels::kPlanRequest, junk, sizeof junk);
  while (rig.lcm.handleTimeout(0) > 0) {
  }
  EXPECT_EQ(rig.client.got.back().status, int(chore_msgs::plan_response_t::STATUS_BAD_REQUEST));
  EXPECT_EQ(rig.svc->served(), 7);
  // a long-lived service plans each mission as a fresh process would: a request numbered 1
  // starts a mission, and the random sequence over, so the first base request again (after
  // others drew from OMPL's random numbers) gives the same bytes, with no wall-clock time in
  // them; within a mission the sequence goes on, and another seed gives another path
  EXPECT_FALSE(j1.contains("time_ms"));
  base.goal[0] = 6.5;
  base.request_id = 8;
  const std::string later = ask(base).result_json;
  EXPECT_NE(later, r1.result_json);
  base.request_id = 1;
  EXPECT_EQ(ask(base).result_json, r1.result_json);
  base.seed = 4;
  EXPECT_NE(ask(base).result_json, r1.result_json);
}

// A prepared request (plan_request_t::prepare) is planned on another thread and answered
// nothing; the same request later gets that plan, the same bytes it would get unprepared. Another
// request in between waits for the prepared one (the random numbers keep their order).
TEST(PlannerService, PreparedRequestIsAnsweredLaterWithTheSamePlan) {
  Rig rig("service_prepare_kb.sqlite");
  ASSERT_TRUE(rig.lcm.good());
  auto send = [&](const chore_msgs::plan_request_t& r) { rig.send(r); };
  auto& client = rig.client;
  chore_msgs::plan_request_t base{};
  base.request_id = 1;  // a mission's first request: the random sequence starts over
  base.kind = "base";
  base.has_goal = 1;
  base.goal[0] = 6.5, base.goal[1] = 6.5, base.goal[2] = 0;
  base.seed = 1;
  chore_msgs::plan_request_t tool = toolRequest(2, "wipe_window", "living_window");
  // unprepared
  send(base);
  send(tool);
  ASSERT_EQ(client.got.size(), 2u);
  const chore_msgs::plan_response_t plain = client.got.back();
  ASSERT_EQ(plain.status, int(chore_msgs::plan_response_t::STATUS_OK)) << plain.reason;
  // prepared after the first answer, then asked for (under another id)
  send(base);
  chore_msgs::plan_request_t prep = tool;
  prep.request_id = 0;
  prep.prepare = 1;
  send(prep);
  EXPECT_EQ(client.got.size(), 3u);  // no answer to the preparation
  tool.request_id = 9;
  send(tool);
  ASSERT_EQ(client.got.size(), 4u);
  EXPECT_EQ(client.got.back().request_id, 9);
  EXPECT_EQ(client.got.back().result_json, plain.result_json);
  // a different request after a preparation gets its own answer
  send(base);
  send(prep);
  chore_msgs::plan_request_t other = tool;
  other.kind = "place";
  other.request_id = 10;
  send(other);
  ASSERT_EQ(client.got.size(), 6u);
  EXPECT_EQ(client.got.back().request_id, 10);
  const json jo = json::parse(client.got.back().result_json);
  EXPECT_FALSE(jo.contains("path"));  // a placement, not the prepared tool plan
  EXPECT_TRUE(jo["placement"]["success"].get<bool>());
}

// Two missions in one process (what `chore serve` does with each command it gets): the second
// plans, simulates and logs exactly what the first did, to the byte.
TEST(PlannerService, SecondMissionInOneProcessRepeatsTheFirst) {
  const std::string dir = std::string(CHORE_TEST_TMP);
  const std::string kb = dir + "/service_mission_kb.sqlite";
  std::remove(kb.c_str());
  const std::string log = dir + "/service_mission.lcmlog";
  auto once = [&](std::string* bytes) {
    MissionRequest req;
    req.command = "clean the mug";
    req.kb_path = kb;
    req.log_path = log;
    req.progress = false;
    const json r = runInProcess(req);
    std::ifstream f(log, std::ios::binary);
    *bytes = std::string((std::istreambuf_iterator<char>(f)), {});
    return r;
  };
  std::string la, lb;
  const json a = once(&la), b = once(&lb);
  ASSERT_TRUE(a["success"].get<bool>()) << a.dump();
  for (const char* k : {"success", "coverage", "max_contact_force", "sim_time_s", "phases", "detections", "replans"})
    EXPECT_EQ(a[k], b[k]) << k;
  EXPECT_GT(la.size(), 1000000u);
  EXPECT_TRUE(la == lb) << "the two mission logs differ";
}

// A tool plan that cannot be made says why: every base pose within 2 m of the mug marked as
// failed before (the `avoid` list of a stalled mission's replan) leaves no placement.
TEST(PlannerService, FailedToolPlanSaysWhy) {
  Rig rig("service_fail_kb.sqlite");
  ASSERT_TRUE(rig.lcm.good());
  chore_msgs::plan_request_t tool = toolRequest(1, "clean_mug", "mug");
  for (double x = 2.2 - 2.0; x <= 2.2 + 2.0; x += 0.3)
    for (double y = 5.8 - 2.0; y <= 5.8 + 2.0; y += 0.3) tool.avoid.push_back({x, y, 0.0});
  tool.n_avoid = static_cast<int32_t>(tool.avoid.size());
  rig.send(tool);
  ASSERT_EQ(rig.client.got.size(), 1u);
  const chore_msgs::plan_response_t& r = rig.client.got.back();
  EXPECT_EQ(r.status, int(chore_msgs::plan_response_t::STATUS_NO_PLAN));
  EXPECT_EQ(r.reason.rfind("no base placement: ", 0), 0u) << r.reason;
  EXPECT_GT(r.reason.size(), std::string("no base placement: ").size()) << r.reason;
  EXPECT_FALSE(json::parse(r.result_json)["success"].get<bool>());
}

// The homes a long-lived node reads are cached by path and file stamp, at most 8: a planner node
// asked for many homes, or for one whose file keeps changing, kept every one it ever read. A home
// stays valid while it is held, also after the cache dropped it or its file changed.
TEST(Service, HomeCacheIsBoundedAndHeldHomesStayValid) {
  const std::string src = std::string(CHORE_SOURCE_DIR) + "/tests/homes/corridor.json";
  std::ifstream in(src);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(text.empty());
  const std::string dir = std::string(CHORE_TEST_TMP) + "/home_cache";
  std::system(("mkdir -p " + dir).c_str());
  std::shared_ptr<const chore::home::Home> first;
  for (int k = 0; k < 20; ++k) {
    const std::string f = dir + "/h" + std::to_string(k) + ".json";
    std::ofstream(f) << text;
    const auto h = loadHomeFile(f);
    if (k == 0) first = h;
    EXPECT_EQ(loadHomeFile(f).get(), h.get());  // the same file again: the cached one
    EXPECT_LE(cachedHomes(), 8u);
  }
  EXPECT_EQ(cachedHomes(), 8u);
  EXPECT_EQ(first->name, "corridor");  // dropped from the cache, still held
  // a file that changes is read anew; the old home stays with its holder
  const std::string f = dir + "/changing.json";
  std::ofstream(f) << text;
  const auto v1 = loadHomeFile(f);
  std::string renamed = text;
  renamed.replace(renamed.find("\"corridor\""), 10, "\"hall\"");  // another size: a new stamp
  std::ofstream(f) << renamed;
  const auto v2 = loadHomeFile(f);
  EXPECT_EQ(v1->name, "corridor");
  EXPECT_EQ(v2->name, "hall");
  EXPECT_LE(cachedHomes(), 8u);
}
