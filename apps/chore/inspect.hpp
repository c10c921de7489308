// `chore inspect LOG`: a mission's timeline, key figures and a self-contained HTML report with
// plots, from its LCM log (chore run --log, or lcm-logger on a multi-process run).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chore::cli {

struct InspectRequest {
  std::string log_path, html_path;
  long mission_id = -1;  // -1: the first mission in the log
  bool with_series = false;  // the decimated plot series in the JSON too
};

// The result has log, records, channels, damage (null or {offset, reason}), missions (ids),
// mission (the summary when the log has it), timeline, key_figures. UsageError for a missing
// file or a log with no mission events.
nlohmann::json inspectLog(const InspectRequest& req);

int cmdInspect(int argc, char** argv);

}  // namespace chore::cli
