// Bad input from a person or a file: every library throws it with a one-line message that
// names what was wrong and what would be right; the chore command turns it into exit code 2.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace chore {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// "a, b, c" for a message; `empty` when there is nothing to list
inline std::string joinList(const std::vector<std::string>& v, const std::string& empty = "") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? empty : s;
}

}  // namespace chore
