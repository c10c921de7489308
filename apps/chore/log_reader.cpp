#include "log_reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

#include "params.hpp"

namespace chore::cli {

namespace {
constexpr uint32_t kSync = 0xEDA1DA01u;  // LCM's event log sync word
uint32_t be32(const uint8_t* p) { return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3]; }
int64_t be64(const uint8_t* p) { return static_cast<int64_t>((uint64_t(be32(p)) << 32) | be32(p + 4)); }
}  // namespace

bool LogRecord::is(const char* ch) const {
  const size_t n = std::strlen(ch);
  return static_cast<size_t>(channel_len) == n && std::memcmp(channel, ch, n) == 0;
}

LogReader::LogReader(const std::string& path) {
  fd_ = ::open(path.c_str(), O_RDONLY);
  if (fd_ < 0) throw UsageError("cannot read log '" + path + "': " + std::strerror(errno));
  struct stat st;
  if (fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw UsageError("'" + path + "' is not a regular file");
  }
  size_ = static_cast<uint64_t>(st.st_size);
  if (size_ > 0) {
    void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) {
      ::close(fd_);
      throw UsageError("cannot map log '" + path + "'");
    }
    base_ = static_cast<const uint8_t*>(p);
    madvise(p, size_, MADV_SEQUENTIAL);
  }
}

LogReader::~LogReader() {
  if (base_) munmap(const_cast<uint8_t*>(base_), size_);
  if (fd_ >= 0) ::close(fd_);
}

void LogReader::rewind() {
  pos_ = 0;
  records_ = 0;
  damage_.clear();
  damage_offset_ = 0;
}

bool LogReader::next(LogRecord* r) {
  if (!damage_.empty() || pos_ >= size_) return false;
  auto fail = [&](const std::string& why) {
    damage_offset_ = pos_;
    damage_ = why + " at byte " + std::to_string(pos_) + " (after record " + std::to_string(records_) + ")";
    return false;
  };
  const uint64_t left = size_ - pos_;
  if (left < 28) return fail("truncated record header (" + std::to_string(left) + " bytes left)");
  const uint8_t* p = base_ + pos_;
  if (be32(p) != kSync) return fail("bad sync word");
  const int64_t ch_len = static_cast<int32_t>(be32(p + 20)), data_len = static_cast<int32_t>(be32(p + 24));
  if (ch_len <= 0 || ch_len > 256 || data_len < 0) return fail("implausible record lengths");
  if (static_cast<uint64_t>(28 + ch_len + data_len) > left) return fail("truncated record");
  r->eventnum = be64(p + 4);
  r->timestamp = be64(p + 12);
  r->channel = reinterpret_cast<const char*>(p + 28);
  r->channel_len = static_cast<int>(ch_len);
  r->data = p + 28 + ch_len;
  r->data_len = static_cast<int>(data_len);
  r->offset = pos_;
  pos_ += 28 + static_cast<uint64_t>(ch_len + data_len);
  ++records_;
  return true;
}

}  // namespace chore::cli
