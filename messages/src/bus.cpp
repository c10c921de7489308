#include "chore/bus.hpp"

#include <cstring>

#include "chore/channels.hpp"

namespace chore {

namespace {

constexpr int kSlots = 256;              // messages held at once (5 ms of four 1 kHz channels is 20)
constexpr size_t kSlotBytes = 16 * 1024; // a robot state is 1 KiB, a status 3 KiB
constexpr int64_t kReorderWaitUs = 50000;  // a held-back message waits for the channel's next one at most this long

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : s) h = (h ^ ch) * 1099511628211ull;
  return h;
}

bool probability(double p) { return std::isfinite(p) && p >= 0 && p <= 1; }

}  // namespace

Bus::Bus(lcm::LCM& lcm) : lcm_(lcm) {
  channels_.reserve(64);
  for (const char* c : {channels::kState, channels::kContacts, channels::kCommand, channels::kStatus, channels::kConfig,
                        channels::kDisturbance, channels::kTool, channels::kPlanRequest, channels::kEvent,
                        channels::kPlanResponse, channels::kMissionCommand})
    channelIndex(c);
}

bool Bus::validate(const std::vector<ChannelFaults>& rules, std::string* why) {
  for (const auto& r : rules) {
    const std::string tag = "fault rule for channel '" + r.channel + "': ";
    std::string w;
    if (r.channel.empty()) w = "fault rule without a channel (a name, or * for every channel)";
    else if (!probability(r.drop) || !probability(r.duplicate) || !probability(r.corrupt) || !probability(r.reorder))
      w = tag + "drop, duplicate, corrupt and reorder are probabilities in [0, 1]";
    else if (!std::isfinite(r.delay_min) || !std::isfinite(r.delay_max) || r.delay_min < 0 || r.delay_max < r.delay_min ||
             r.delay_max > 60)
      w = tag + "delay must satisfy 0 <= min <= max <= 60 s";
    else if (!std::isfinite(r.after) || r.after < 0 || std::isnan(r.until) || r.until <= r.after)
      w = tag + "its window must satisfy 0 <= after < until";
    if (!w.empty()) {
      if (why) *why = w;
      return false;
    }
  }
  for (size_t i = 0; i < rules.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (rules[i].channel == rules[k].channel) {
        if (why) *why = "two fault rules for channel '" + rules[i].channel + "'";
        return false;
      }
  return true;
}

bool Bus::setFaults(const std::vector<ChannelFaults>& rules, uint64_t seed, std::string* why) {
  if (!validate(rules, why)) return false;
  // what was held under the old rules goes out now
  for (int s = 0; s < static_cast<int>(slots_.size()); ++s)
    if (slots_[s].used) release(s);
  rules_ = rules;
  seed_ = seed;
  bool holds = false;
  for (const auto& r : rules_) holds |= r.delay_max > 0 || r.reorder > 0;
  if (holds && slots_.empty()) {
    slots_.resize(kSlots);
    for (auto& s : slots_) s.data.resize(kSlotBytes);
  }
  if (!rules_.empty() && scratch_.empty()) scratch_.resize(64 * 1024);
  for (auto& c : channels_) {
    c.rule = ruleFor(c.name);
    c.rng.seed(seed_ ^ fnv1a(c.name));
    c.last_due = 0;
    c.reorder_slot = -1;
  }
  return true;
}

int Bus::ruleFor(const std::string& channel) const {
  for (size_t k = 0; k < rules_.size(); ++k)
    if (rules_[k].channel == channel) return static_cast<int>(k);
  for (size_t k = 0; k < rules_.size(); ++k)
    if (rules_[k].channel == "*") return static_cast<int>(k);
  return -1;
}

int Bus::channelIndex(const char* name) {
  for (size_t k = 0; k < channels_.size(); ++k)
    if (channels_[k].name == name) return static_cast<int>(k);
  Channel c;
  c.name = name;
  c.rule = ruleFor(c.name);
  c.rng.seed(seed_ ^ fnv1a(c.name));
  channels_.push_back(std::move(c));
  return static_cast<int>(channels_.size()) - 1;
}

int Bus::deliver(int ch, const void* data, int len) {
  const int rc = lcm_.publish(channels_[ch].name, data, static_cast<unsigned>(len));
  if (rc == 0) ++channels_[ch].c.delivered, ++delivered_total_;
  return rc;
}

int Bus::hold(int ch, const void* data, int len, int64_t due) {
  for (int s = 0; s < static_cast<int>(slots_.size()); ++s) {
    Slot& sl = slots_[s];
    if (sl.used) continue;
    if (sl.data.size() < static_cast<size_t>(len)) sl.data.resize(static_cast<size_t>(len));
    std::memcpy(sl.data.data(), data, static_cast<size_t>(len));
    sl.len = len;
    sl.used = true;
    sl.channel = ch;
    sl.due = due;
    sl.order = ++order_;
    return s;
  }
  ++channels_[ch].c.overflow;
  deliver(ch, data, len);
  return -1;
}

void Bus::release(int s) {
  Slot& sl = slots_[s];
  sl.used = false;
  Channel& c = channels_[sl.channel];
  if (c.reorder_slot == s) c.reorder_slot = -1;
  deliver(sl.channel, sl.data.data(), sl.len);
}

int Bus::publish(const char* channel, const void* data, int len) {
  const int ch = channelIndex(channel);
  Channel& c = channels_[ch];
  ++c.c.sent;
  if (c.rule < 0) return deliver(ch, data, len);
  const ChannelFaults& r = rules_[c.rule];
  // the window in whole microseconds (now_us * 1e-6 < 0.1 at 100 ms)
  const bool before = now_us_ < std::llround(r.after * 1e6);
  const bool past = std::isfinite(r.until) && r.until < 1e12 && now_us_ >= std::llround(r.until * 1e6);
  if (before || past) return deliver(ch, data, len);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // the draws are made whether or not they apply, so one fault's probability does not shift
  // another's sequence
  const double p_drop = u(c.rng), p_dup = u(c.rng), p_bad = u(c.rng), p_reorder = u(c.rng), p_delay = u(c.rng);
  const uint64_t pick = c.rng();
  if (p_drop < r.drop) {
    ++c.c.dropped;
    return 0;
  }
  const void* msg = data;
  if (p_bad < r.corrupt && len > 0) {
    if (scratch_.size() < static_cast<size_t>(len)) scratch_.resize(static_cast<size_t>(len));
    std::memcpy(scratch_.data(), data, static_cast<size_t>(len));
    const size_t at = static_cast<size_t>(pick % static_cast<uint64_t>(len));
    const uint8_t flip = static_cast<uint8_t>(1u + (pick >> 32) % 255u);  // never zero: the byte changes
    scratch_[at] ^= flip;
    msg = scratch_.data();
    ++c.c.corrupted;
  }
  const int copies = p_dup < r.duplicate ? 2 : 1;
  if (copies == 2) ++c.c.duplicated;
  const int waiting = c.reorder_slot;  // a message held back for this one
  int rc = 0;
  if (!slots_.empty() && p_reorder < r.reorder && waiting < 0) {
    ++c.c.reordered;
    for (int k = 0; k < copies; ++k) {
      const int s = hold(ch, msg, len, now_us_ + kReorderWaitUs);
      if (s >= 0 && k == 0) c.reorder_slot = s;
    }
    return 0;
  }
  int64_t due = now_us_;
  if (!slots_.empty() && r.delay_max > 0) {
    due = now_us_ + static_cast<int64_t>(std::llround(1e6 * (r.delay_min + p_delay * (r.delay_max - r.delay_min))));
    if (due < c.last_due) due = c.last_due;  // in order
  }
  if (due > now_us_) {
    ++c.c.delayed;
    c.last_due = due;
    for (int k = 0; k < copies; ++k) hold(ch, msg, len, due);
  } else {
    for (int k = 0; k < copies; ++k) rc = deliver(ch, msg, len);
  }
  if (waiting >= 0 && slots_[waiting].used) {  // the held-back message comes after this one
    if (due > now_us_) {
      slots_[waiting].due = due;
      slots_[waiting].order = ++order_;
    } else {
      release(waiting);
    }
  }
  return rc;
}

void Bus::advance(int64_t now_us) {
  now_us_ = now_us;
  if (slots_.empty()) return;
  for (;;) {
    int best = -1;
    for (int s = 0; s < static_cast<int>(slots_.size()); ++s) {
      const Slot& sl = slots_[s];
      if (!sl.used || sl.due > now_us) continue;
      if (best < 0 || sl.due < slots_[best].due || (sl.due == slots_[best].due && sl.order < slots_[best].order)) best = s;
    }
    if (best < 0) return;
    release(best);
  }
}

std::vector<std::pair<std::string, BusCounters>> Bus::counters() const {
  std::vector<std::pair<std::string, BusCounters>> v;
  for (const auto& c : channels_)
    if (c.c.sent > 0) v.push_back({c.name, c.c});
  return v;
}

}  // namespace chore
