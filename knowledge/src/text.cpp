#include "chore/text.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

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

namespace {

// "duration_s" -> ("duration", "s"); "stiffness_N_per_m" -> ("stiffness", "N/m")
std::pair<std::string, std::string> nameAndUnit(const std::string& key) {
  static const std::vector<std::pair<std::string, std::string>> units = {
      {"_N_per_m", "N/m"}, {"_Nm", "Nm"}, {"_rad", "rad"}, {"_m", "m"}, {"_s", "s"}, {"_N", "N"}, {"_J", "J"}, {"_W", "W"}};
  std::string name = key, unit;
  for (const auto& [suffix, u] : units)
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      name.erase(name.size() - suffix.size());
      unit = u;
      break;
    }
  for (char& c : name)
    if (c == '_') c = ' ';
  return {name, unit};
}

std::string number(const nlohmann::json& v) {
  char b[32];
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  std::snprintf(b, sizeof b, "%.4g", v.get<double>());
  return b;
}

std::string value(const nlohmann::json& v, const std::string& unit) {
  const std::string u = unit.empty() ? "" : " " + unit;
  if (v.is_null()) return "none";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number()) return number(v) + u;
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    bool numbers = !v.empty();
    for (const auto& x : v) numbers &= x.is_number();
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + (x.is_number() ? number(x) : value(x, ""));
    return numbers ? "(" + s + ")" + u : s.empty() ? "none" : s;
  }
  std::string s;  // an object: its fields
  for (auto it = v.begin(); it != v.end(); ++it) {
    const auto [n, un] = nameAndUnit(it.key());
    s += (s.empty() ? "" : ", ") + n + " " + value(it.value(), un.empty() ? unit : un);
  }
  return "(" + s + ")";
}

}  // namespace

std::string inWords(const nlohmann::json& detail0) {
  if (!detail0.is_object()) return value(readable(detail0), "");
  const nlohmann::json detail = readable(detail0);
  std::string s;
  for (const char* lead : {"action", "status"})
    if (detail.contains(lead) && detail[lead].is_string()) s = detail[lead].get<std::string>();
  for (auto it = detail.begin(); it != detail.end(); ++it) {
    if ((it.key() == "action" || it.key() == "status") && it.value().is_string()) continue;
    const auto [n, unit] = nameAndUnit(it.key());
    s += (s.empty() ? "" : "; ") + n + " " + value(it.value(), unit);
  }
  return s;
}

std::string eventInWords(const std::string& type, const nlohmann::json& detail) {
  std::string t = type;
  for (char& c : t)
    if (c == '_') c = ' ';
  if (type == "phase" && detail.is_object()) {  // the line names the phase already
    nlohmann::json d = detail;
    d.erase("name");
    return t + " " + inWords(d);
  }
  const std::string w = inWords(detail);
  return w.empty() ? t : t + ": " + w;
}

bool parseJsonBounded(const std::string& text, int max_depth, nlohmann::json* out, std::string* why) {
  struct TooDeep {};
  try {
    *out = nlohmann::json::parse(text, [&](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
      if (depth > max_depth) throw TooDeep{};
      return true;
    });
    return true;
  } catch (const TooDeep&) {
    *why = ": nested deeper than " + std::to_string(max_depth) + " levels";
  } catch (const nlohmann::json::parse_error& e) {
    *why = " is not valid JSON (byte " + std::to_string(e.byte) + ")";
  } catch (const nlohmann::json::exception&) {
    *why = " is not valid JSON";
  }
  return false;
}

namespace {
// the length of the well-formed UTF-8 sequence at s[i], 0 when there is none
size_t utf8Length(const std::string& s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  size_t n;
  unsigned lo = 0x80, hi = 0xbf;  // the second byte's range
  if (c >= 0xc2 && c <= 0xdf) {
    n = 2;
  } else if (c >= 0xe0 && c <= 0xef) {
    n = 3;
    if (c == 0xe0) lo = 0xa0;  // overlong
    if (c == 0xed) hi = 0x9f;  // surrogates
  } else if (c >= 0xf0 && c <= 0xf4) {
    n = 4;
    if (c == 0xf0) lo = 0x90;  // overlong
    if (c == 0xf4) hi = 0x8f;  // beyond U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xbf) return 0;
  return n;
}
}  // namespace

bool validUtf8(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8Length(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string printable(const std::string& s, size_t max) {
  std::string o;
  for (size_t i = 0; i < s.size();) {
    if (o.size() >= max) return o + "...";
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const size_t n = utf8Length(s, i);
    if (n == 0 || c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      o += b;
      ++i;
    } else {
      o.append(s, i, n);
      i += n;
    }
  }
  return o;
}

}  // namespace chore
