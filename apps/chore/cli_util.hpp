// Small helpers shared by the `chore` subcommands.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "chore/cpus.hpp"
#include "chore/home.hpp"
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
// "a,b,c" as its non-empty items.
std::vector<std::string> splitList(const std::string& v);
// "A-B" (or "N": N-N) as whole numbers 0 <= A <= B <= 1000000; UsageError naming the flag.
std::pair<long long, long long> parseSeedRange(const std::string& flag, const std::string& text);
// Text for HTML and SVG: <, >, & and " as entities.
std::string htmlEscape(const std::string& s);
// A number as %g writes it ("0.001", "1e+06"), for the ranges errors name.
std::string shortNumber(double v);
// A time: seconds, or with a unit (500ms, 2s, 5min, 1h), within [lo, hi] s; UsageError naming
// the flag and the range otherwise. Every option that takes a time reads it so.
double parseSeconds(const std::string& flag, const std::string& text, double lo, double hi);
// An angle in radians ("1.57", within 2 pi) or degrees ("90deg", within 360), in (-pi, pi];
// UsageError naming the flag for anything else (a radian value beyond 2 pi suggests deg).
double parseAngle(const std::string& flag, const std::string& item);
// "x,y,theta": metres and parseAngle's angle.
Eigen::Vector3d parsePose(const std::string& flag, const std::string& text);
// The options that say how a map file is read into the home, for every command that reads a
// map: --map-origin x,y,z,yaw|x,y,yaw, --floor-z Z, --floor-clearance M, --unknown free|occupied,
// --speckle N. True when argv[i] was one of them (advancing i past its value); UsageError for a
// bad value.
bool mapReadOption(int& i, int argc, char** argv, home::BeliefOptions& o);
// Their lines for a command's --help.
extern const char* kMapReadHelp;

int cmdKb(int argc, char** argv);
int cmdScene(int argc, char** argv);
int cmdPlan(int argc, char** argv);
int cmdNode(int argc, char** argv);
int cmdUp(int argc, char** argv);    // up_cmd.cpp
int cmdCampaign(int argc, char** argv);  // campaign_cmd.cpp
int cmdDown(int argc, char** argv);

}  // namespace chore::cli
