// Checked decoding (chore/wire.hpp): every message type's definition is read, a well-formed
// message passes, and the packets that crashed LCM 1.3's generated decoders (a huge, negative or
// INT_MIN array length, a string length of zero or INT_MIN) are refused with a reason; random
// mutations of every type never crash, and what check() passes decodes.
#include <gtest/gtest.h>

#include <climits>
#include <cstring>
#include <dirent.h>
#include <random>
#include <string>
#include <vector>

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

using namespace chore;

namespace {

template <class T>
std::vector<uint8_t> bytes(const T& m) {
  std::vector<uint8_t> b(m.getEncodedSize());
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

void putInt32(std::vector<uint8_t>& b, size_t at, int32_t v) {
  const uint32_t u = static_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) b[at + k] = static_cast<uint8_t>(u >> (24 - 8 * k));
}

// the offset of a string field's length: the 4 bytes before its text
size_t stringLengthAt(const std::vector<uint8_t>& b, const std::string& text) {
  const std::string needle = text + std::string(1, '\0');
  for (size_t i = 4; i + needle.size() <= b.size(); ++i)
    if (std::memcmp(b.data() + i, needle.data(), needle.size()) == 0) return i - 4;
  ADD_FAILURE() << "no " << text;
  return 0;
}

chore_msgs::robot_state_t state(int n) {
  chore_msgs::robot_state_t s{};
  s.version = chore_msgs::robot_state_t::VERSION;
  s.n = n;
  s.q.assign(n, 0.5);
  s.qd.assign(n, -0.25);
  s.tau_measured.assign(n, 1.0);
  return s;
}

chore_msgs::controller_config_t config() {
  chore_msgs::controller_config_t c{};
  c.version = chore_msgs::controller_config_t::VERSION;
  c.projector = "augmented-dynamic";
  chore_msgs::cartesian_task_t ct{};
  ct.name = "cartesian_right";
  c.cartesian.push_back(ct);
  c.n_cartesian = 1;
  chore_msgs::task_spec_t t{};
  t.name = "posture";
  t.type = "joint_impedance";
  c.tasks.push_back(t);
  c.n_tasks = 1;
  chore_msgs::box_obstacle_t o{};
  o.name = "table";
  c.obstacles.push_back(o);
  c.n_obstacles = 1;
  return c;
}

template <class T>
void fuzz(const T& valid, unsigned seed, int rounds) {
  const std::vector<uint8_t> good = bytes(valid);
  ASSERT_TRUE(wire::check(T::getTypeName(), T::getHash(), good.data(), good.size())) << T::getTypeName();
  std::mt19937 rng(seed);
  const int32_t special[] = {INT_MIN, -1, 0, 1, INT_MAX, 1 << 28, 1 << 20, 255};
  int passed = 0;
  for (int r = 0; r < rounds; ++r) {
    std::vector<uint8_t> b = good;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      switch (rng() % 4) {
        case 0:  // a byte
          b[8 + rng() % (b.size() - 8)] = static_cast<uint8_t>(rng());
          break;
        case 1:  // a length-like word
          if (b.size() >= 12) putInt32(b, 8 + rng() % (b.size() - 11), special[rng() % 8]);
          break;
        case 2:  // truncated
          b.resize(rng() % b.size());
          break;
        default:  // extended
          b.resize(b.size() + 1 + rng() % 16, static_cast<uint8_t>(rng()));
      }
      if (b.size() < 12) break;
    }
    T m;
    std::string why;
    const bool ok = wire::check(T::getTypeName(), T::getHash(), b.data(), b.size(), &why);
    if (ok) {
      ++passed;
      EXPECT_EQ(m.decode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size())) << T::getTypeName();
    } else {
      EXPECT_FALSE(why.empty());
    }
    EXPECT_EQ(wire::decode(m, b.data(), b.size()), ok);
  }
  EXPECT_GT(passed, 0) << T::getTypeName();  // some mutations (a value's byte) stay well-formed
  EXPECT_LT(passed, rounds) << T::getTypeName();
}

}  // namespace

TEST(Wire, EveryMessageTypeIsRead) {
  int n = 0;
  const char* const* names = wire::typeNames(&n);
  int files = 0;
  DIR* d = opendir(CHORE_MESSAGES_DIR);
  ASSERT_NE(d, nullptr);
  while (dirent* e = readdir(d)) {
    const std::string f = e->d_name;
    files += f.size() > 4 && f.compare(f.size() - 4, 4, ".lcm") == 0;
  }
  closedir(d);
  EXPECT_EQ(n, files);
  std::vector<std::string> v(names, names + n);
  for (const char* t : {"robot_state_t", "controller_config_t", "controller_status_t", "mission_event_t", "contact_sensor_t"})
    EXPECT_NE(std::find(v.begin(), v.end(), t), v.end()) << t;
  // a well-formed message of each type passes
  auto ok = [](const auto& m) {
    const auto b = bytes(m);
    std::string why;
    EXPECT_TRUE(wire::check(m.getTypeName(), m.getHash(), b.data(), b.size(), &why)) << m.getTypeName() << ": " << why;
  };
  ok(state(22));
  ok(config());
  ok(chore_msgs::controller_status_t{});
  ok(chore_msgs::joint_command_t{});
  ok(chore_msgs::contact_sensor_t{});
  ok(chore_msgs::mission_command_t{});
  ok(chore_msgs::mission_event_t{});
  ok(chore_msgs::plan_request_t{});
  ok(chore_msgs::plan_response_t{});
  ok(chore_msgs::plant_disturbance_t{});
  ok(chore_msgs::plant_tool_t{});
  ok(chore_msgs::task_spec_t{});
  ok(chore_msgs::cartesian_task_t{});
  ok(chore_msgs::box_obstacle_t{});
}

// The packets of the robustness campaign: each is refused with a reason, and the generated
// decoder is never reached.
TEST(Wire, RefusesTheLengthsThatCrashedTheDecoders) {
  std::string why;
  // robot_state_t: n at byte 28 (fingerprint 8, version 4, utime 8, seq 8)
  for (int32_t n : {1 << 28, -1, INT_MIN, 23}) {
    std::vector<uint8_t> b = bytes(state(22));
    putInt32(b, 28, n);
    chore_msgs::robot_state_t m;
    EXPECT_FALSE(wire::decode(m, b.data(), b.size(), &why)) << n;
    EXPECT_NE(why.find("at byte"), std::string::npos) << why;
  }
  // controller_config_t's projector length: INT_MIN, 0, -5, past the end
  for (int32_t len : {INT_MIN, 0, -5, 1 << 20}) {
    std::vector<uint8_t> b = bytes(config());
    putInt32(b, stringLengthAt(b, "augmented-dynamic"), len);
    chore_msgs::controller_config_t m;
    EXPECT_FALSE(wire::decode(m, b.data(), b.size(), &why)) << len;
  }
  // a nested task's name
  {
    std::vector<uint8_t> b = bytes(config());
    putInt32(b, stringLengthAt(b, "posture"), INT_MIN);
    chore_msgs::controller_config_t m;
    EXPECT_FALSE(wire::decode(m, b.data(), b.size(), &why));
  }
  // mission_event_t's type string: INT_MIN
  {
    chore_msgs::mission_event_t e{};
    e.type = "phase";
    e.detail_json = "{}";
    std::vector<uint8_t> b = bytes(e);
    putInt32(b, stringLengthAt(b, "phase"), INT_MIN);
    chore_msgs::mission_event_t m;
    EXPECT_FALSE(wire::decode(m, b.data(), b.size(), &why));
    EXPECT_NE(why.find("string"), std::string::npos) << why;
  }
  // another type's bytes, a trailing byte, a string without its NUL
  {
    const std::vector<uint8_t> b = bytes(state(22));
    chore_msgs::joint_command_t c;
    EXPECT_FALSE(wire::decode(c, b.data(), b.size(), &why));
    EXPECT_NE(why.find("fingerprint"), std::string::npos) << why;
    std::vector<uint8_t> longer = b;
    longer.push_back(0);
    chore_msgs::robot_state_t m;
    EXPECT_FALSE(wire::decode(m, longer.data(), longer.size(), &why));
    EXPECT_TRUE(wire::decode(m, b.data(), b.size(), &why));
    EXPECT_EQ(m.n, 22);
    EXPECT_EQ(m.q[3], 0.5);
  }
  {
    chore_msgs::mission_event_t e{};
    e.type = "phase";
    std::vector<uint8_t> b = bytes(e);
    b[stringLengthAt(b, "phase") + 4 + 5] = 'x';  // its NUL
    chore_msgs::mission_event_t m;
    EXPECT_FALSE(wire::decode(m, b.data(), b.size(), &why));
  }
}

TEST(Wire, RandomMutationsNeverCrashAndWhatPassesDecodes) {
  fuzz(state(22), 1, 4000);
  fuzz(config(), 2, 4000);
  chore_msgs::contact_sensor_t c{};
  c.n = 2;
  c.volume = {"left_elbow", "tool_right"};
  c.point = {{1, 2, 3}, {4, 5, 6}};
  c.force = {{0, 0, 1}, {0, 1, 0}};
  fuzz(c, 3, 4000);
  chore_msgs::mission_event_t e{};
  e.type = "decision";
  e.detail_json = "{\"action\":\"x\"}";
  fuzz(e, 4, 4000);
  chore_msgs::controller_status_t s{};
  fuzz(s, 5, 2000);
  chore_msgs::plan_request_t r{};
  fuzz(r, 6, 2000);
}
