// Running the `chore` command from tests.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

struct CmdResult {
  int code;
  std::string out, err;
};

// Runs a shell command; stdout and stderr captured, exit code decoded.
inline CmdResult sh(const std::string& cmd) {
  const std::string err = std::string(CHORE_TEST_TMP) + "/stderr_" + std::to_string(::getpid()) + ".txt";
  CmdResult r;
  FILE* p = popen((cmd + " 2>" + err).c_str(), "r");
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  return r;
}
