#include "cli_util.hpp"

#include <fstream>
#include <iostream>

namespace chore::cli {

void writeJson(const std::string& path, const nlohmann::json& j) {
  if (path == "-") {
    std::cout << j.dump() << "\n";
    return;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw UsageError("cannot write '" + path + "'");
    f << j.dump() << "\n";
    if (!f) throw UsageError("failed writing '" + path + "'");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw UsageError("cannot write '" + path + "'");
}

std::string needValue(int& i, int argc, char** argv) {
  if (i + 1 >= argc) throw UsageError(std::string(argv[i]) + " needs a value");
  return argv[++i];
}

}  // namespace chore::cli
