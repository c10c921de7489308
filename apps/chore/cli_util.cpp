#include <cstdlib>
#include "cli_util.hpp"

#include <sched.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <iostream>

namespace chore::cli {

void writeJson(const std::string& path, const nlohmann::json& j) {
  // text from the input (a log's channel names, a command) may hold invalid UTF-8: written as
  // U+FFFD, not an exception that loses the whole output (inspect of such a log exited 1)
  const auto text = [&] { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); };
  if (path == "-") {
    std::cout << text() << "\n";
    return;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw UsageError("cannot write '" + path + "'");
    f << text() << "\n";
    if (!f) throw UsageError("failed writing '" + path + "'");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw UsageError("cannot write '" + path + "'");
}

std::string jsonOutPath(int& i, int argc, char** argv) {
  const std::string path = needValue(i, argc, argv);
  if (path == "-") return path;
  // writeJson writes PATH.tmp and renames it over PATH: that file must be creatable now
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::app);
    if (!f) throw UsageError(std::string(argv[i - 1]) + ": cannot write '" + path + "'");
  }
  std::remove(tmp.c_str());
  return path;
}

std::string needValue(int& i, int argc, char** argv) {
  if (i + 1 >= argc) throw UsageError(std::string(argv[i]) + " needs a value");
  return argv[++i];
}

std::vector<double> parseNumberList(const std::string& flag, const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x)) throw UsageError(flag + ": '" + item + "' is not a finite number");
    v.push_back(x);
  }
  return v;
}

}  // namespace chore::cli
