// OctoMap reports on std::cout, std::cerr and, in writeBinaryConst, with fwrite on stderr
// (" done."). While one of these lives, all of that goes nowhere: std::cout and std::cerr are
// redirected to a sink and file descriptor 2 to /dev/null (for the call's duration: what
// another thread writes to stderr then is lost; the calls are short and the commands that make
// them single-threaded).
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <sstream>

namespace chore::planner {

class QuietOctomap {
 public:
  QuietOctomap() : out_(std::cout.rdbuf(sink_.rdbuf())), err_(std::cerr.rdbuf(sink_.rdbuf())) {
    std::fflush(stderr);
    saved_ = dup(2);
    const int null = open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) dup2(null, 2);
    if (null >= 0) close(null);
  }
  ~QuietOctomap() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      dup2(saved_, 2);
      close(saved_);
    }
    std::cout.rdbuf(out_);
    std::cerr.rdbuf(err_);
  }
  QuietOctomap(const QuietOctomap&) = delete;
  QuietOctomap& operator=(const QuietOctomap&) = delete;

 private:
  std::ostringstream sink_;
  std::streambuf* out_;
  std::streambuf* err_;
  int saved_ = -1;
};

}  // namespace chore::planner
