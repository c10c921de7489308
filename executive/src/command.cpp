// The household command parser (parseCommand, chore/executive.hpp): a line of text to a chore of
// the knowledge base and a target of the home.
#include <algorithm>
#include <cctype>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "chore/error.hpp"
#include "chore/executive.hpp"
#include "chore/home_world.hpp"
#include "chore/knowledge.hpp"

namespace chore {

// ---- commands -----------------------------------------------------------------------------
namespace {

std::vector<std::string> words(const std::string& text) {
  std::vector<std::string> w;
  std::string cur;
  for (char ch : text) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') {
      cur += c;
    } else if (!cur.empty()) {
      w.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) w.push_back(cur);
  return w;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, sep))
    if (!x.empty()) out.push_back(x);
  return out;
}

}  // namespace

ParsedCommand parseCommand(const std::string& text, const kb::KnowledgeBase& kb, const home::Home& home) {
  // a household command is a line of text: its errors quote it, so no control characters
  // (newlines, terminal escapes) and no essay (a 120 KB one came back whole in the error)
  constexpr size_t kMaxCommand = 200;
  if (text.size() > kMaxCommand)
    throw UsageError("a command is at most " + std::to_string(kMaxCommand) + " characters (this one has " + std::to_string(text.size()) + ")");
  for (size_t i = 0; i < text.size(); ++i)
    if (static_cast<unsigned char>(text[i]) < 0x20 || text[i] == 0x7f)
      throw UsageError("a command is printable text on one line (character " + std::to_string(i + 1) + " is a control character)");
  const auto w = words(text);
  if (w.empty()) throw UsageError("empty command (try \"wipe the window\")");
  if (w.size() == 1 && (w[0] == "stop" || w[0] == "status")) return {w[0], "", ""};
  static const std::set<std::string> stop = {"the", "a", "an", "please", "in", "on", "of", "my", "room", "now", "up", "and"};
  // verbs -> the chores' activity classes
  static const std::map<std::string, std::string> verbs = {{"wipe", "wiping"},   {"wash", "wiping"},   {"sweep", "sweeping"},
                                                          {"clean", ""},         {"scrub", "cleaning"}, {"brush", "cleaning"}};
  std::vector<kb::Entity> chores, targets;
  for (const auto& e : kb.list())
    if (e.kind == "chore") chores.push_back(e);
  for (const auto& o : home.objects) targets.push_back(targetEntity(o));
  // a chore by its name, as scripts give it ("sweep_floor", "wipe_window bedroom_window")
  for (const auto& c : chores)
    if (!w.empty() && w.size() <= 2 && w[0] == c.name) {
      const std::vector<std::string> ts = targetsOf(home, c.at("target_class").str);
      if (ts.empty()) throw UsageError("home '" + home.name + "' has no " + c.at("target_class").str + " for " + c.name);
      if (w.size() == 2 && std::find(ts.begin(), ts.end(), w[1]) == ts.end())
        throw UsageError("home '" + home.name + "' has no " + c.at("target_class").str + " named '" + w[1] + "' (its " + c.at("target_class").str + "s: " + joinList(ts) + ")");
      return {"chore", c.name, w.size() == 2 ? w[1] : ts.front()};
    }
  std::set<std::string> target_words, classes;
  for (const auto& c : chores) classes.insert(c.at("target_class").str);  // a class this home may lack
  for (const auto& t : targets) {
    classes.insert(t.cls);
    for (const auto& x : split(t.name, '_')) target_words.insert(x);
  }
  std::string verb_class;
  bool have_verb = false;
  std::vector<std::string> objs;
  std::string cls;
  for (const auto& x : w) {
    if (stop.count(x)) continue;
    if (verbs.count(x)) {
      have_verb = true;
      verb_class = verbs.at(x);
      continue;
    }
    std::string s = x;
    if (s.size() > 3 && s.back() == 's' && !classes.count(s) && classes.count(s.substr(0, s.size() - 1))) s.pop_back();
    if (classes.count(s)) {
      cls = s;
      objs.push_back(s);
      continue;
    }
    if (target_words.count(s)) {
      objs.push_back(s);
      continue;
    }
    std::vector<std::string> kc, ko;
    for (const auto& c : chores) kc.push_back(c.name);
    for (const auto& t : targets) ko.push_back(t.name);
    throw UsageError("unknown word '" + x + "' in \"" + text + "\"; known chores: " + joinList(kc) +
                     "; known objects: " + joinList(ko) + " (e.g. \"wipe the window\", \"sweep the floor\", \"clean the mug\")");
  }
  // candidate chores: by the object's class, then by the verb's activity
  std::vector<const kb::Entity*> cand;
  for (const auto& c : chores) {
    const std::string tc = c.at("target_class").str;
    if (!cls.empty() && tc != cls) continue;
    if (have_verb && !verb_class.empty() && c.cls != verb_class) continue;
    cand.push_back(&c);
  }
  if (cand.empty()) {
    std::vector<std::string> kc;
    for (const auto& c : chores) kc.push_back(c.name + " (" + c.at("target_class").str + ")");
    throw UsageError("no chore does \"" + text + "\"; known chores: " + joinList(kc));
  }
  if (cand.size() > 1) {
    std::vector<std::string> kc;
    for (const auto* c : cand) kc.push_back(c->name);
    throw UsageError("\"" + text + "\" is ambiguous: " + joinList(kc) + " (name the object)");
  }
  const kb::Entity& chore = *cand.front();
  kb::ResolvedChore rc = kb.resolve(chore.name);
  rc.targets = targetsOf(home, rc.target_class);
  if (rc.targets.empty())
    throw UsageError("home '" + home.name + "' has no " + rc.target_class + " for " + chore.name + " (\"" + text + "\"; its objects: " +
                     [&] { std::vector<std::string> v; for (const auto& o : home.objects) v.push_back(o.name + " (" + o.cls + ")"); return joinList(v); }() + ")");
  // a target whose name words (other than the class) are all in the command; else the first
  std::string target = rc.targets.front();
  int best = 0;
  for (const auto& t : rc.targets) {
    int score = 0;
    bool all = true;
    for (const auto& part : split(t, '_')) {
      if (part == rc.target_class) continue;
      const bool in = std::find(objs.begin(), objs.end(), part) != objs.end();
      all &= in;
      score += in;
    }
    if (score > best && all) best = score, target = t;
  }
  // qualifiers that match no target of this chore
  for (const auto& o : objs) {
    if (o == rc.target_class) continue;
    bool used = false;
    for (const auto& part : split(target, '_')) used |= part == o;
    if (!used) {
      throw UsageError("\"" + o + "\" names no " + rc.target_class + " for " + chore.name + " (candidates: " + joinList(rc.targets) + ")");
    }
  }
  return {"chore", chore.name, target};
}

}  // namespace chore
