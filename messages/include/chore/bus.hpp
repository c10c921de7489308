// The transport every component publishes through: LCM's publish, with optional seeded faults
// per channel for robustness runs (drop, delay, reorder, duplicate, corrupt). Without faults a
// publish is LCM's publish and nothing else. With faults, held messages wait in slots allocated
// when the faults are set and are released by advance(now) on the bus's clock (simulation time
// in process). Subscribing stays LCM's (bus.lcm()). No exceptions and no allocation on publish
// (a held message longer than its slot grows the slot once).
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace chore {

// One rule: what happens to the messages of one channel (or of every channel without a rule of
// its own, channel "*") while the bus's clock is in [after, until).
struct ChannelFaults {
  std::string channel = "*";
  double drop = 0;       // probability a message is lost
  double duplicate = 0;  // probability it arrives twice
  double corrupt = 0;    // probability one of its bytes is changed
  double reorder = 0;    // probability it is held back until after the channel's next message
  double delay_min = 0, delay_max = 0;  // [s] every message waits a uniform draw from [min, max] (in order)
  double after = 0, until = INFINITY;   // [s] of the bus's clock
};

struct BusCounters {
  long sent = 0;        // publish calls
  long delivered = 0;   // messages handed to LCM (a duplicate counts twice)
  long dropped = 0, duplicated = 0, corrupted = 0, delayed = 0, reordered = 0;
  long overflow = 0;    // would have been held, but every slot was busy: delivered at once
};

class Bus {
 public:
  explicit Bus(lcm::LCM& lcm);
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;
  lcm::LCM& lcm() { return lcm_; }

  // Faults from now on (an empty list: none). False and why on a rule that makes no sense (a
  // probability outside [0, 1], delays negative or min > max, an empty channel, a window that
  // ends before it starts). Configuration time: it allocates.
  bool setFaults(const std::vector<ChannelFaults>& rules, uint64_t seed, std::string* why);
  // What setFaults checks, without a bus.
  static bool validate(const std::vector<ChannelFaults>& rules, std::string* why);
  bool faulty() const { return !rules_.empty(); }

  // LCM's publish through the faults: 0 when the message was taken (delivered, held or lost on
  // purpose), LCM's error otherwise.
  int publish(const char* channel, const void* data, int len);
  int publish(const std::string& channel, const void* data, int len) { return publish(channel.c_str(), data, len); }
  template <class T>
  int publish(const char* channel, const T* msg) {  // encodes: not for the 1 kHz path
    std::vector<uint8_t> b(static_cast<size_t>(msg->getEncodedSize()));
    const int n = msg->encode(b.data(), 0, static_cast<int>(b.size()));
    return n < 0 ? -1 : publish(channel, b.data(), n);
  }

  // The bus's clock [us]: releases what is due by now.
  void advance(int64_t now_us);
  int64_t now() const { return now_us_; }

  // A channel's number on this bus (registered now if it is new: configuration time), and the
  // messages handed to LCM on it; in all.
  int channel(const char* name) { return channelIndex(name); }
  long delivered(int channel) const { return channels_[channel].c.delivered; }
  long deliveredTotal() const { return delivered_total_; }
  // Per channel, the channels published on, in order of their first message.
  std::vector<std::pair<std::string, BusCounters>> counters() const;

 private:
  struct Channel {
    std::string name;
    int rule = -1;  // index in rules_, -1 none
    BusCounters c;
    std::mt19937_64 rng;
    int64_t last_due = 0;  // delayed messages keep their order
    int reorder_slot = -1;  // a message held until this channel's next one
  };
  struct Slot {
    bool used = false;
    int channel = -1;
    int64_t due = 0;
    long order = 0;
    std::vector<uint8_t> data;
    int len = 0;
  };
  int channelIndex(const char* name);
  int ruleFor(const std::string& channel) const;  // its own rule, else "*"'s, else -1
  int deliver(int ch, const void* data, int len);
  int hold(int ch, const void* data, int len, int64_t due);
  void release(int slot);

  lcm::LCM& lcm_;
  std::vector<ChannelFaults> rules_;
  uint64_t seed_ = 0;
  std::vector<Channel> channels_;
  std::vector<Slot> slots_;
  std::vector<uint8_t> scratch_;
  long order_ = 0, delivered_total_ = 0;
  int64_t now_us_ = 0;
};

}  // namespace chore
