// The transport's fault injection (chore/bus.hpp), on memq://: without rules a publish is
// LCM's; drop, duplicate, corrupt, delay and reorder do what they say at the rates they are
// given, seeded (the same seed, the same losses), inside their window; bad rules are refused.
#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <cstring>
#include <string>
#include <vector>

#include "chore/bus.hpp"

using namespace chore;

namespace {

struct Received {
  std::vector<std::pair<int64_t, std::vector<uint8_t>>> msgs;  // (bus time at handling, bytes)
  const Bus* bus = nullptr;
  void on(const lcm::ReceiveBuffer* rb, const std::string&) {
    const auto* p = static_cast<const uint8_t*>(rb->data);
    msgs.push_back({bus->now(), std::vector<uint8_t>(p, p + rb->data_size)});
  }
};

// n messages on channel "A", one a millisecond (message k carries k), each handled at once
Received run(const std::vector<ChannelFaults>& rules, uint64_t seed, int n, int extra_ms = 100) {
  lcm::LCM lcm("memq://");
  Bus bus(lcm);
  std::string why;
  EXPECT_TRUE(bus.setFaults(rules, seed, &why)) << why;
  Received r;
  r.bus = &bus;
  lcm::Subscription* s = lcm.subscribe("A", &Received::on, &r);
  for (int k = 0; k < n + extra_ms; ++k) {
    bus.advance(int64_t(k) * 1000);
    if (k < n) {
      uint8_t b[16];
      std::memset(b, 0, sizeof b);
      std::memcpy(b, &k, sizeof k);
      EXPECT_EQ(bus.publish("A", b, sizeof b), 0);
    }
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  lcm.unsubscribe(s);
  return r;
}

int idOf(const std::vector<uint8_t>& b) {
  int k;
  std::memcpy(&k, b.data(), sizeof k);
  return k;
}

}  // namespace

TEST(Bus, WithoutFaultsEveryMessageArrivesAtOnceInOrder) {
  const Received r = run({}, 1, 500);
  ASSERT_EQ(r.msgs.size(), 500u);
  for (int k = 0; k < 500; ++k) {
    EXPECT_EQ(idOf(r.msgs[k].second), k);
    EXPECT_EQ(r.msgs[k].first, int64_t(k) * 1000);
  }
}

TEST(Bus, DropsAtItsRateTheSameMessagesForTheSameSeed) {
  ChannelFaults f;
  f.channel = "A";
  f.drop = 0.1;
  const Received a = run({f}, 7, 5000), b = run({f}, 7, 5000), c = run({f}, 8, 5000);
  const double lost = 1.0 - a.msgs.size() / 5000.0;
  EXPECT_NEAR(lost, 0.1, 0.015);  // binomial: sigma 0.4 %
  ASSERT_EQ(a.msgs.size(), b.msgs.size());
  for (size_t k = 0; k < a.msgs.size(); ++k) EXPECT_EQ(a.msgs[k].second, b.msgs[k].second);
  bool differs = a.msgs.size() != c.msgs.size();
  for (size_t k = 0; !differs && k < a.msgs.size(); ++k) differs = a.msgs[k].second != c.msgs[k].second;
  EXPECT_TRUE(differs) << "another seed, the same losses";
}

TEST(Bus, OtherChannelsAndTheWildcard) {
  ChannelFaults f;
  f.channel = "B";
  f.drop = 1.0;
  EXPECT_EQ(run({f}, 1, 300).msgs.size(), 300u);  // a rule for B leaves A alone
  f.channel = "*";
  EXPECT_EQ(run({f}, 1, 300).msgs.size(), 0u);
}

TEST(Bus, DelayJitterKeepsOrderAndStaysInItsBounds) {
  ChannelFaults f;
  f.channel = "A";
  f.delay_min = 0.002, f.delay_max = 0.005;
  const Received r = run({f}, 3, 2000);
  ASSERT_EQ(r.msgs.size(), 2000u);
  int64_t lo = 1 << 30, hi = 0;
  for (size_t k = 0; k < r.msgs.size(); ++k) {
    const int id = idOf(r.msgs[k].second);
    EXPECT_EQ(id, static_cast<int>(k)) << "out of order";
    const int64_t late = r.msgs[k].first - int64_t(id) * 1000;
    lo = std::min(lo, late), hi = std::max(hi, late);
  }
  EXPECT_GE(lo, 2000);
  EXPECT_LE(hi, 5000 + 1000);  // released at the first tick at or after its due time... or held behind an earlier one
  EXPECT_GE(hi, 4000);
}

TEST(Bus, DuplicatesAndCorruptsAtTheirRates) {
  ChannelFaults f;
  f.channel = "A";
  f.duplicate = 0.05;
  Received r = run({f}, 5, 4000);
  EXPECT_NEAR(r.msgs.size() / 4000.0 - 1.0, 0.05, 0.012);
  f.duplicate = 0, f.corrupt = 0.2;
  r = run({f}, 5, 4000);
  ASSERT_EQ(r.msgs.size(), 4000u);
  int bad = 0;
  for (size_t k = 0; k < r.msgs.size(); ++k) {
    uint8_t want[16];
    std::memset(want, 0, sizeof want);
    const int id = static_cast<int>(k);
    std::memcpy(want, &id, sizeof id);
    int diff = 0;
    for (int i = 0; i < 16; ++i) diff += r.msgs[k].second[i] != want[i];
    EXPECT_LE(diff, 1);
    bad += diff;
  }
  EXPECT_NEAR(bad / 4000.0, 0.2, 0.03);
}

TEST(Bus, ReorderPutsAMessageAfterTheNextOne) {
  ChannelFaults f;
  f.channel = "A";
  f.reorder = 0.1;
  const Received r = run({f}, 9, 3000);
  ASSERT_EQ(r.msgs.size(), 3000u);
  int swapped = 0;
  for (size_t k = 1; k < r.msgs.size(); ++k) swapped += idOf(r.msgs[k].second) < idOf(r.msgs[k - 1].second);
  EXPECT_NEAR(swapped / 3000.0, 0.1 * 0.9, 0.025);  // a held one waits for the next, which is not held itself
}

TEST(Bus, FaultsOnlyInsideTheirWindow) {
  ChannelFaults f;
  f.channel = "A";
  f.drop = 1.0, f.after = 0.1, f.until = 0.2;  // messages 100..199 lost
  const Received r = run({f}, 1, 300);
  ASSERT_EQ(r.msgs.size(), 200u);
  EXPECT_EQ(idOf(r.msgs[99].second), 99);
  EXPECT_EQ(idOf(r.msgs[100].second), 200);
}

TEST(Bus, RefusesRulesThatMakeNoSense) {
  lcm::LCM lcm("memq://");
  Bus bus(lcm);
  std::string why;
  auto bad = [&](ChannelFaults f) {
    why.clear();
    return !bus.setFaults({f}, 1, &why) && !why.empty();
  };
  ChannelFaults f;
  f.drop = 1.5;
  EXPECT_TRUE(bad(f));
  f = {}, f.corrupt = -0.1;
  EXPECT_TRUE(bad(f));
  f = {}, f.delay_min = 0.005, f.delay_max = 0.002;
  EXPECT_TRUE(bad(f));
  f = {}, f.delay_max = NAN;
  EXPECT_TRUE(bad(f));
  f = {}, f.after = 2, f.until = 1;
  EXPECT_TRUE(bad(f));
  f = {}, f.channel = "";
  EXPECT_TRUE(bad(f));
  ChannelFaults a, b;
  EXPECT_FALSE(bus.setFaults({a, b}, 1, &why));  // two rules for "*"
  EXPECT_FALSE(bus.faulty());
}
