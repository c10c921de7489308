// `chore home generate|check|show` and `chore bench homes`.
#pragma once

#include <string>

namespace chore::cli {

int cmdHome(int argc, char** argv);
int cmdBenchHomes(int argc, char** argv);  // chore bench homes

}  // namespace chore::cli
