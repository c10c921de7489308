#include "chore/text.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace chore {

nlohmann::json readable(const nlohmann::json& j, const std::string& key) {
  using nlohmann::json;
  if (j.is_number_float()) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", j.get<double>());
    return std::strtod(b, nullptr);
  }
  if (j.is_object()) {
    json o = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = readable(it.value(), it.key());
    return o;
  }
  if (j.is_array()) {
    json a = json::array();
    const bool pose = (key == "base" || key == "to" || key == "goal" || key == "back_to" || key == "from") && j.size() == 3 && j[2].is_number();
    for (size_t i = 0; i < j.size(); ++i)
      a.push_back(readable(pose && i == 2 ? json(std::remainder(j[i].get<double>(), 2 * M_PI)) : j[i]));
    return a;
  }
  return j;
}

}  // namespace chore
