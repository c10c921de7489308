// Reading LCM log files record by record, knowing where each record lies and where the file is
// damaged: a truncated or corrupt log is read up to the damage, and the damage is reported
// (lcm::LogFile only says "no more events").
#pragma once

#include <cstdint>
#include <string>

namespace chore::cli {

struct LogRecord {
  int64_t eventnum = 0;
  int64_t timestamp = 0;  // as the logger stamped it [us] (chore: sim time; lcm-logger: wall clock)
  const char* channel = nullptr;
  int channel_len = 0;
  const uint8_t* data = nullptr;
  int data_len = 0;
  uint64_t offset = 0;  // of the record in the file [bytes]
  std::string channelName() const { return std::string(channel, static_cast<size_t>(channel_len)); }
  bool is(const char* ch) const;
};

// The whole file mapped read-only; next() walks the records.
class LogReader {
 public:
  // UsageError for a missing or unreadable file
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  // the next record; false at the end of the file or at damage (then damaged() is true)
  bool next(LogRecord* r);
  void rewind();
  bool damaged() const { return !damage_.empty(); }
  const std::string& damage() const { return damage_; }  // what and where, or empty
  uint64_t damageOffset() const { return damage_offset_; }
  uint64_t size() const { return size_; }
  long records() const { return records_; }

 private:
  const uint8_t* base_ = nullptr;
  uint64_t size_ = 0, pos_ = 0, damage_offset_ = 0;
  long records_ = 0;
  std::string damage_;
  int fd_ = -1;
};

}  // namespace chore::cli
