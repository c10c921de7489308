// Small helpers shared by the `chore` subcommands.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chore/cpus.hpp"
#include "chore/text.hpp"
#include "params.hpp"

namespace chore::cli {

// Writes JSON to a file, or to stdout for "-"; UsageError when the file cannot be written.
void writeJson(const std::string& path, const nlohmann::json& j);
// The value after option argv[i] (advancing i); UsageError when there is none.
std::string needValue(int& i, int argc, char** argv);
// The value after --json (advancing i): "-" or a file writeJson() will be able to write (checked
// now, so that a long run does not end in "cannot write"); UsageError else.
std::string jsonOutPath(int& i, int argc, char** argv);
// "1,2.5,-3" as finite numbers; UsageError naming the flag for anything else.
std::vector<double> parseNumberList(const std::string& flag, const std::string& text);


int cmdKb(int argc, char** argv);
int cmdScene(int argc, char** argv);
int cmdPlan(int argc, char** argv);
int cmdNode(int argc, char** argv);
int cmdUp(int argc, char** argv);    // up_cmd.cpp
int cmdDown(int argc, char** argv);

}  // namespace chore::cli
