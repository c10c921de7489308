// Figures for people: what progress lines, events on the terminal and chore kb print.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chore {

// A value for people: numbers to 4 significant digits (23.008000000000003 -> 23.01), a pose's
// heading (keys base, to, goal, back_to, from: [x, y, theta]) wrapped to (-pi, pi]. What
// progress lines and summaries print; the JSON and the logs keep the values.
nlohmann::json readable(const nlohmann::json& j, const std::string& key = "");

// An event's detail in words for a progress line: no JSON. The action (or a phase's status)
// first, then "name value unit" for each field, numbers as readable() gives them, the unit
// taken from the key's suffix (duration_s -> "duration 23.01 s", force_N -> "force 10.4 N",
// stiffness_N_per_m -> "stiffness 500 N/m"), a pose or point in parentheses, a nested object's
// fields in parentheses, true/false as yes/no.
std::string inWords(const nlohmann::json& detail);
// A mission event as a progress line's text: "decision: back out before driving; reason ...",
// "phase start", "phase done; duration 21.5 s; path length 5.2 m" (type in words, then inWords)
std::string eventInWords(const std::string& type, const nlohmann::json& detail);

// JSON text read with its nesting bounded before the parser recurses further (a deeply nested
// input would exhaust the stack): true and the document, or false and why ("nested deeper than
// N levels", "is not valid JSON (byte B)", "is not valid JSON"), to follow the input's name.
bool parseJsonBounded(const std::string& text, int max_depth, nlohmann::json* out, std::string* why);

// A name from input as an error may show it: control characters and bytes that are not UTF-8
// as \xNN (so the text is valid UTF-8, as JSON output needs), at most max characters and then
// "..." (never the whole input).
std::string printable(const std::string& s, size_t max = 60);
// Whether s is well-formed UTF-8 (no overlong forms, surrogates or code points beyond U+10FFFF).
bool validUtf8(const std::string& s);

}  // namespace chore
