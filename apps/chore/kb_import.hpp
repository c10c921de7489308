// What `chore kb import` reads: a JSON or YAML file as the JSON document importJson takes, bounded
// (nesting, alias expansion, integers) so that no file can exhaust the stack or the memory.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chore::cli {

// The text as JSON (its nesting bounded), else as YAML (at most kYamlValues values after alias
// expansion, kYamlDepth levels; integers beyond 2^53 stay numbers). UsageError with a short
// reason naming `name` (never the input) when it is neither or exceeds a bound.
nlohmann::json parseImport(const std::string& text, const std::string& name);

}  // namespace chore::cli
