// What the harnesses whose readers take a path share: the input written to a file of this
// process's own.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

// The bytes as /tmp/chore_fuzz_<pid>_<name>: its path, or "" when it cannot be written.
inline std::string inputFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = "/tmp/chore_fuzz_" + std::to_string(getpid()) + "_" + name;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return "";
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}
