// chore kb import's reader (kb_import.hpp).
#include "kb_import.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>

#include "chore/error.hpp"
#include "chore/text.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

// A YAML document as JSON, within a budget: an alias repeats a whole subtree, so nested aliases
// expand exponentially (a 524-byte file of nine levels is 9^9 strings, gigabytes); at most
// kYamlValues values and kYamlDepth levels are taken, else the import is refused.
constexpr long kYamlValues = 200000;
constexpr int kYamlDepth = 64;
json fromYaml(const YAML::Node& n, long* budget, int depth = 0) {
  if (--*budget < 0) throw UsageError("import: the YAML expands to more than " + std::to_string(kYamlValues) + " values (nested aliases?)");
  if (depth > kYamlDepth) throw UsageError("import: the YAML is nested deeper than " + std::to_string(kYamlDepth) + " levels");
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      json o = json::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = fromYaml(kv.second, budget, depth + 1);
      return o;
    }
    case YAML::NodeType::Sequence: {
      json a = json::array();
      for (const auto& e : n) a.push_back(fromYaml(e, budget, depth + 1));
      return a;
    }
    case YAML::NodeType::Scalar: {
      const std::string s = n.Scalar();
      if (n.Tag() == "!") return s;  // quoted
      if (s == ".inf" || s == "+.inf") return "inf";
      if (s == "-.inf") return "-inf";
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (!s.empty() && *end == '\0' && s.find_first_of("0123456789") != std::string::npos) {
        // an integer as one where it is exactly one (beyond 2^53 it stays a number, never a
        // wrapped or sign-flipped long)
        if (s.find_first_of(".eE") == std::string::npos && std::abs(v) <= 9007199254740992.0) return static_cast<long>(v);
        return v;
      }
      return s;
    }
    default:
      return nullptr;
  }
}

}  // namespace

json parseImport(const std::string& text, const std::string& name) {
  json doc;
  std::string why;
  if (parseJsonBounded(text, kYamlDepth, &doc, &why)) return doc;
  if (why.find("nested deeper") != std::string::npos) throw UsageError("import: '" + printable(name) + "'" + why);
  try {
    long budget = kYamlValues;
    return fromYaml(YAML::Load(text), &budget);
  } catch (const YAML::Exception& e) {
    throw UsageError("import: '" + printable(name) + "' is neither JSON nor YAML: " + printable(e.what(), 120));
  }
}

}  // namespace chore::cli
