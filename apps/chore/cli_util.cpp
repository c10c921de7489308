#include <cstdlib>
#include "cli_util.hpp"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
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

std::vector<std::string> splitList(const std::string& v) {
  std::vector<std::string> r;
  size_t p = 0;
  while (p <= v.size()) {
    const size_t q = std::min(v.find(',', p), v.size());
    if (q > p) r.push_back(v.substr(p, q - p));
    p = q + 1;
  }
  return r;
}

std::pair<long long, long long> parseSeedRange(const std::string& flag, const std::string& v) {
  const size_t dash = v.find('-');
  const std::vector<double> ab = parseNumberList(flag, dash != std::string::npos ? v.substr(0, dash) + "," + v.substr(dash + 1) : v + "," + v);
  if (ab.size() != 2 || ab[0] < 0 || ab[1] < ab[0] || ab[1] > 1e6 || ab[0] != std::floor(ab[0]) || ab[1] != std::floor(ab[1]))
    throw UsageError(flag + ": expects A-B, whole numbers 0 <= A <= B <= 1000000 (or none: 1-0)");
  return {static_cast<long long>(ab[0]), static_cast<long long>(ab[1])};
}

std::string htmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string shortNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

double parseSeconds(const std::string& flag, const std::string& text, double lo, double hi) {
  double scale = 1;
  std::string num = text;
  for (const auto& [suffix, f] : {std::pair<const char*, double>{"ms", 1e-3}, {"min", 60.0}, {"s", 1.0}, {"h", 3600.0}}) {
    const size_t n = std::strlen(suffix);
    if (text.size() > n && text.compare(text.size() - n, n, suffix) == 0) {
      num = text.substr(0, text.size() - n);
      scale = f;
      break;
    }
  }
  char* end = nullptr;
  const double x = std::strtod(num.c_str(), &end) * scale;
  if (num.empty() || *end != '\0' || !std::isfinite(x) || !(x >= lo && x <= hi))
    throw UsageError(flag + ": expects a time in [" + shortNumber(lo) + ", " + shortNumber(hi) + "] s (seconds, or with a unit: 500ms, 2s, 5min), got '" +
                     text.substr(0, 40) + "'");
  return x;
}

double parseAngle(const std::string& flag, const std::string& item) {
  const bool deg = item.size() > 3 && item.compare(item.size() - 3, 3, "deg") == 0;
  const std::string num = deg ? item.substr(0, item.size() - 3) : item;
  char* end = nullptr;
  const double x = std::strtod(num.c_str(), &end);
  if (num.empty() || *end != '\0' || !std::isfinite(x))
    throw UsageError(flag + ": '" + item + "' is not an angle (radians, or degrees with deg: 1.57 or 90deg)");
  if (deg) {
    if (std::abs(x) > 360) throw UsageError(flag + ": " + item + " is beyond 360deg");
    return std::remainder(x * M_PI / 180, 2 * M_PI);
  }
  if (std::abs(x) > 2 * M_PI + 1e-9)
    throw UsageError(flag + ": the angle " + item + " is in radians and beyond 2 pi (6.28); for degrees write " + item + "deg");
  return std::remainder(x, 2 * M_PI);
}

Eigen::Vector3d parsePose(const std::string& flag, const std::string& text) {
  std::vector<std::string> items;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) items.push_back(item);
  if (items.size() != 3) throw UsageError(flag + ": expects x,y,theta (m, m, rad; or degrees with deg: 2,6.8,90deg)");
  const std::vector<double> xy = parseNumberList(flag, items[0] + "," + items[1]);
  return Eigen::Vector3d(xy[0], xy[1], parseAngle(flag, items[2]));
}

const char* kMapReadHelp =
    "How a map file (--map, or the home's belief) is read into the home (the home file's belief\n"
    "options, these over them):\n"
    "  --map-origin x,y,z,yaw   the map's frame in the home [m, m, m, rad or 90deg]: a map point p lands at\n"
    "                           R(yaw) p + (x, y, z); x,y,yaw: z moves the map's floor to 0\n"
    "  --floor-z Z              the floor's level in the map's frame [m] (default: estimated from the\n"
    "                           map, the lowest layer of voxels covering 40 % of its extent; none in a\n"
    "                           map drawn from boxes)\n"
    "  --floor-clearance M      occupied voxels up to M above the floor are the floor [m] (default one\n"
    "                           voxel + 4 cm)\n"
    "  --unknown free|occupied  unknown space in the map's bounds above the floor (default free)\n"
    "  --speckle N              occupied clusters of fewer than N voxels are noise (default 3; 0: keep)\n";

bool mapReadOption(int& i, int argc, char** argv, home::BeliefOptions& o) {
  const std::string a = argv[i];
  if (a == "--map-origin") {
    const std::string text = needValue(i, argc, argv);
    const size_t last = text.rfind(',');
    std::vector<double> v = parseNumberList(a, last == std::string::npos ? text : text.substr(0, last));
    if (last == std::string::npos || (v.size() != 2 && v.size() != 3))
      throw UsageError("--map-origin: expects x,y,z,yaw or x,y,yaw (m, rad; or the yaw in degrees: 90deg)");
    const double yaw = parseAngle(a, text.substr(last + 1));
    v.push_back(yaw);
    const bool z = v.size() == 4;
    for (double x : v)
      if (std::abs(x) > 1e4) throw UsageError("--map-origin: values within 10 km");
    o.origin = Eigen::Vector4d(v[0], v[1], z ? v[2] : NAN, yaw);
    return true;
  }
  if (a == "--floor-z" || a == "--floor-clearance") {
    const std::vector<double> v = parseNumberList(a, needValue(i, argc, argv));
    if (v.size() != 1) throw UsageError(a + ": expects one number [m]");
    if (a == "--floor-z") {
      if (std::abs(v[0]) > 1e4) throw UsageError("--floor-z: within 10 km");
      o.floor_z = v[0];
    } else {
      if (!(v[0] >= 0 && v[0] <= 0.5)) throw UsageError("--floor-clearance: expects a height in [0, 0.5] m");
      o.floor_clearance = v[0];
    }
    return true;
  }
  if (a == "--unknown") {
    const std::string v = needValue(i, argc, argv);
    if (v != "free" && v != "occupied") throw UsageError("--unknown: expects free or occupied");
    o.unknown_occupied = v == "occupied";
    return true;
  }
  if (a == "--speckle") {
    const std::string v = needValue(i, argc, argv);
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || n < 0 || n > 1000) throw UsageError("--speckle: expects a voxel count in [0, 1000]");
    o.speckle_voxels = static_cast<int>(n);
    return true;
  }
  return false;
}

}  // namespace chore::cli
