// chore campaign: a matrix of missions (homes x chores x seeds x fault settings), one chore run
// process per mission, on every core or as a Slurm job array; resumable; a results table (CSV,
// JSON) and an HTML summary.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "chore/error.hpp"
#include "chore/home.hpp"
#include "chore/knowledge.hpp"
#include "chore/text.hpp"
#include "cli_util.hpp"
#include "faults.hpp"
#include "jobs.hpp"
#include "sim_world.hpp"

namespace chore::cli {

using nlohmann::json;

namespace {

const std::string kCampaignHelp =
    std::string(
        "usage: chore campaign [--homes FILE,...|none] [--generated A-B|none] [--chores A,B] [--seeds A-B]\n"
        "                      [--faults F,...] [--jobs N] [--out DIR] [--html FILE] [--json FILE|-]\n"
        "                      [--slurm] [--slurm-args \"...\"] [--logs] [--keep-logs]\n"
        "\n"
        "Runs every mission of a matrix, each as a chore run process of its own: the homes (--homes\n"
        "files, default the built-in home; and the homes chore home generate makes for the seeds\n"
        "--generated, default 1-10) x the chores each home has a target for and chore home check finds\n"
        "feasible (--chores, default all) x mission seeds (--seeds, default 1-3) x fault settings\n"
        "(--faults: presets or fault files as chore run --faults takes them; default\n"
        "none,loss10,jitter,ft_noise,offset3cm,mass10). --jobs N missions at a time (default: every\n"
        "core). Everything stays in --out (default ./chore_campaign): the homes, a copy of the\n"
        "knowledge base the missions read, each mission's result and stderr; run again with the same\n"
        "--out, finished missions are not run again (resumable).\n"
        "A mission succeeds by its chore's criteria (chore bench homes --help); a failed one either\n"
        "stopped with a reason (exit 1: the robot held) or did not end properly (no result, or another\n"
        "exit code: counted as crashed). Writes OUT/results.csv, OUT/results.json and an HTML summary\n"
        "(--html, default OUT/report.html): success per chore and fault, failure causes, coverage and\n"
        "peak force distributions, the plant's torque-rate violations; and checks that the knowledge\n"
        "base is unchanged. --slurm submits the missions as a Slurm job array (sbatch --wait, one\n"
        "mission a task; --slurm-args adds sbatch options) and collects them the same way.\n"
        "--logs records each mission's log (chore run --log-rate 50) and reads it back with chore\n"
        "inspect: a log that is damaged, or whose outcome differs from the mission's, is counted;\n"
        "the logs are removed after (--keep-logs keeps them, about 20 MB a window mission).\n"
        "Presets:\n") +
    kFaultPresetHelp + "Exit: 0 the campaign ran (the table is the result), 2 bad input.\n";

struct Cell {
  std::string id, home, home_label, chore, target_class, fault, fault_label;
  unsigned seed = 1;
  std::vector<std::string> args;
  json result;
  int code = -1;
};

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

std::string html(const std::string& s) { return htmlEscape(s); }

// a failure's cause without its figures, for grouping ("the contact force reached # N at # s ...")
std::string causeClass(const std::string& cause) {
  static const std::regex num("-?[0-9]+(\\.[0-9]+)?");
  std::string c = std::regex_replace(cause, num, "#");
  if (c.size() > 110) c = c.substr(0, 110) + "...";
  return c;
}

// a histogram as an inline SVG: values in [lo, hi] in `bins` bins
std::string histogram(const std::vector<double>& v, double lo, double hi, int bins, const std::string& xlabel) {
  std::vector<int> n(bins, 0);
  for (double x : v) {
    if (!std::isfinite(x)) continue;
    int b = static_cast<int>(std::floor((x - lo) / (hi - lo) * bins));
    n[std::clamp(b, 0, bins - 1)]++;
  }
  const int top = std::max(1, *std::max_element(n.begin(), n.end()));
  const double W = 360, H = 140, L = 44, B = 30;
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W + L + 10 << "' height='" << H + B + 10 << "'>";
  for (int b = 0; b < bins; ++b) {
    const double h = H * n[b] / top, x = L + W * b / bins;
    s << "<rect x='" << x + 1 << "' y='" << 5 + H - h << "' width='" << W / bins - 2 << "' height='" << h << "' fill='#4a7ab5'/>";
  }
  s << "<line x1='" << L << "' y1='" << 5 + H << "' x2='" << L + W << "' y2='" << 5 + H << "' stroke='black'/>";
  char b[64];
  for (int k = 0; k <= 4; ++k) {
    const double x = lo + (hi - lo) * k / 4;
    std::snprintf(b, sizeof b, "%g", std::round(x * 1000) / 1000);
    s << "<text x='" << L + W * k / 4 << "' y='" << H + 20 << "' font-size='11' text-anchor='middle'>" << b << "</text>";
  }
  s << "<text x='" << L - 4 << "' y='14' font-size='11' text-anchor='end'>" << top << "</text>";
  s << "<text x='" << L - 4 << "' y='" << 5 + H << "' font-size='11' text-anchor='end'>0</text>";
  s << "<text x='" << L + W / 2 << "' y='" << H + B + 6 << "' font-size='11' text-anchor='middle'>" << html(xlabel) << "</text>";
  s << "<text x='10' y='" << 5 + H / 2 << "' font-size='11' text-anchor='middle' transform='rotate(-90 10 " << 5 + H / 2
    << ")'>missions</text>";
  s << "</svg>";
  return s.str();
}

// the missions' arguments, one cell a file (for a Slurm task: chore campaign --run-cell DIR K)
void writeCellArgs(const std::string& dir, size_t k, const std::vector<std::string>& args) {
  std::ofstream f(dir + "/" + std::to_string(k) + ".args", std::ios::binary);
  for (const auto& a : args) f << a << '\0';
}

int runCell(const std::string& dir, const std::string& k) {
  std::ifstream f(dir + "/" + k + ".args", std::ios::binary);
  if (!f) throw UsageError("--run-cell: no cell " + printable(k) + " in " + printable(dir));
  std::vector<std::string> args;
  std::string a;
  while (std::getline(f, a, '\0')) args.push_back(a);
  if (args.size() < 2) throw UsageError("--run-cell: cell " + printable(k) + " is empty");
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<char*> av;
  std::string s = self;
  av.push_back(s.data());
  for (auto& x : args) av.push_back(x.data());
  av.push_back(nullptr);
  execv(self.c_str(), av.data());
  std::perror("chore campaign --run-cell: exec");
  return 2;
}

}  // namespace

int cmdCampaign(int argc, char** argv) {
  if (argc >= 5 && std::string(argv[2]) == "--run-cell") return runCell(argv[3], argv[4]);
  std::vector<std::string> home_files, chores_only, fault_specs = {"none", "loss10", "jitter", "ft_noise", "offset3cm", "mass10"};
  long long gen_a = 1, gen_b = 10, seed_a = 1, seed_b = 3;
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string out = "chore_campaign", json_path, html_path, slurm_args;
  bool slurm = false, logs = false, keep_logs = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kCampaignHelp;
      return 0;
    } else if (a == "--homes") {
      home_files = splitList(needValue(i, argc, argv));
    } else if (a == "--generated") {
      const std::string v = needValue(i, argc, argv);
      if (v == "none") gen_a = 1, gen_b = 0;
      else std::tie(gen_a, gen_b) = parseSeedRange("--generated", v);
    } else if (a == "--chores") {
      chores_only = splitList(needValue(i, argc, argv));
    } else if (a == "--seeds") {
      std::tie(seed_a, seed_b) = parseSeedRange("--seeds", needValue(i, argc, argv));
      if (seed_a < 1) throw UsageError("--seeds: mission seeds start at 1");
    } else if (a == "--faults") {
      fault_specs = splitList(needValue(i, argc, argv));
    } else if (a == "--jobs") {
      const std::vector<double> v = parseNumberList("--jobs", needValue(i, argc, argv));
      if (v.size() != 1 || v[0] < 1 || v[0] > 256 || v[0] != std::floor(v[0])) throw UsageError("--jobs: expects 1 to 256");
      jobs = static_cast<int>(v[0]);
    } else if (a == "--out") {
      out = needValue(i, argc, argv);
    } else if (a == "--html") {
      html_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--slurm") {
      slurm = true;
    } else if (a == "--logs") {
      logs = true;
    } else if (a == "--keep-logs") {
      logs = keep_logs = true;
    } else if (a == "--slurm-args") {
      slurm_args = needValue(i, argc, argv);
    } else {
      throw UsageError("chore campaign: unknown option '" + printable(a) + "' (see chore campaign --help)");
    }
  }
  if (home_files.empty()) home_files = {home::defaultHomePath()};
  if (home_files.size() == 1 && home_files[0] == "none") home_files.clear();
  if (home_files.empty() && gen_b < gen_a) throw UsageError("chore campaign: no homes (--homes none and --generated none)");
  if (fault_specs.empty()) throw UsageError("--faults: expects at least one setting (none: no fault)");
  std::vector<std::pair<std::string, std::string>> faults;  // (as given, label)
  for (const auto& f : fault_specs) {
    const FaultSpec spec = parseFaults(f);  // a bad one fails now
    std::string label = spec.name == "custom" ? std::filesystem::path(f).stem().string() : spec.name;
    for (char& c : label)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') c = '_';
    for (const auto& g : faults)
      if (g.second == label) throw UsageError("--faults: two settings named '" + label + "'");
    faults.push_back({f, label});
  }
  for (const auto& f : home_files) loadHomeFile(f);  // a bad file fails now
  std::error_code ec;
  for (const char* d : {"", "/homes", "/checks", "/runs", "/cells"}) {
    std::filesystem::create_directories(out + d, ec);
    if (ec) throw UsageError("--out: cannot create '" + printable(out + d) + "'");
  }
  std::ostream& o = json_path == "-" ? std::cerr : std::cout;
  const auto wall0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  // the knowledge base every mission reads: a copy of the user's, made once
  const std::string kb_path = out + "/kb.sqlite";
  if (!std::filesystem::exists(kb_path)) {
    const kb::KnowledgeBase user(kb::KnowledgeBase::defaultPath());
    kb::KnowledgeBase copy(kb_path);
    copy.importJson(user.exportJson(), false);
  }
  const std::string kb_before = kb::KnowledgeBase(kb_path).exportJson().dump();
  std::vector<std::string> chores;
  {
    const kb::KnowledgeBase kb(kb_path);
    for (const auto& e : kb.list())
      if (e.kind == "chore" && (chores_only.empty() || std::count(chores_only.begin(), chores_only.end(), e.name))) chores.push_back(e.name);
    for (const auto& c : chores_only)
      if (!std::count(chores.begin(), chores.end(), c)) throw UsageError("--chores: unknown chore '" + printable(c) + "'");
  }
  // the homes: the given files, then the generated ones
  std::vector<std::pair<std::string, std::string>> homes;  // (file, label)
  for (const auto& f : home_files) homes.push_back({f, std::filesystem::path(f).stem().string()});
  for (long long s = gen_a; s <= gen_b; ++s) {
    const std::string f = out + "/homes/generated_" + std::to_string(s) + ".json";
    if (!std::filesystem::exists(f)) {
      home::GenerateOptions g;
      g.seed = static_cast<unsigned long long>(s);
      home::saveHome(home::generate(g), f);
    }
    homes.push_back({f, "generated_" + std::to_string(s)});
  }
  std::string chore_list;
  for (const auto& c : chores) chore_list += (chore_list.empty() ? "" : ",") + c;
  o << "chore campaign: " << homes.size() << " homes x chores " << chore_list << " x seeds " << seed_a << "-" << seed_b << " x "
    << faults.size() << " fault settings, in " << out << "\n";
  // which chores each home can have (chore home check), resumable
  std::vector<json> checks(homes.size());
  std::deque<Job> cq;
  for (size_t k = 0; k < homes.size(); ++k) {
    const std::string f = out + "/checks/" + homes[k].second + ".json";
    checks[k] = readJsonFile(f);
    if (checks[k].is_object() && checks[k].contains("chores")) continue;
    Job j;
    j.args = {"home", "check", homes[k].first, "--kb", kb_path, "--chores", chore_list, "--json", f};
    j.out_json = f;
    j.err_file = out + "/checks/" + homes[k].second + ".err";
    j.done = [&checks, k, f](int) { checks[k] = readJsonFile(f); };
    cq.push_back(std::move(j));
  }
  if (!cq.empty()) o << "  checking " << cq.size() << " homes\n";
  runJobs(std::move(cq), jobs, [&](size_t d, size_t n) {
    if (d == n) o << "  checked " << d << "/" << n << " (" << static_cast<int>(elapsed()) << " s)\n";
  });
  const kb::KnowledgeBase kb(kb_path);
  std::vector<Cell> cells;
  json not_feasible = json::array();
  for (size_t k = 0; k < homes.size(); ++k)
    for (const auto& ch : chores) {
      const json& c = checks[k];
      const json cc = c.is_object() && c["chores"].contains(ch) ? c["chores"][ch] : json();
      if (!cc.is_object() || !cc.value("applicable", false)) continue;  // the home has no target for it
      if (!cc.value("feasible", false)) {
        not_feasible.push_back({{"home", homes[k].second}, {"chore", ch}, {"reason", cc.value("reason", "")}});
        continue;
      }
      for (long long s = seed_a; s <= seed_b; ++s)
        for (const auto& [spec, label] : faults) {
          Cell x;
          x.home = homes[k].first, x.home_label = homes[k].second, x.chore = ch, x.seed = static_cast<unsigned>(s);
          x.fault = spec, x.fault_label = label, x.target_class = kb.resolve(ch).target_class;
          x.id = x.home_label + "_" + ch + "_s" + std::to_string(s) + "_" + label;
          x.args = {"run", ch, "--home", x.home, "--kb", kb_path, "--seed", std::to_string(s), "--faults", spec, "--quiet",
                    "--json", out + "/runs/" + x.id + ".json"};
          if (logs) x.args.insert(x.args.end(), {"--log", out + "/runs/" + x.id + ".lcm", "--log-rate", "50"});
          cells.push_back(std::move(x));
        }
    }
  // what is left to run
  std::vector<size_t> todo;
  for (size_t k = 0; k < cells.size(); ++k) {
    const json r = readJsonFile(out + "/runs/" + cells[k].id + ".json");
    if (r.is_object() && r.contains("success")) cells[k].result = r, cells[k].code = r.value("exit_code", 0);
    else todo.push_back(k);
  }
  o << "  " << cells.size() << " missions, " << cells.size() - todo.size() << " done before, " << todo.size() << " to run"
    << (slurm ? " as a Slurm job array" : " (" + std::to_string(jobs) + " at a time)") << "\n";
  const double run0 = elapsed();
  if (!todo.empty() && slurm) {
    const std::string cdir = out + "/cells";
    for (size_t i = 0; i < todo.size(); ++i) writeCellArgs(cdir, i, cells[todo[i]].args);
    const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
    const std::string script = out + "/slurm_job.sh";
    {
      std::ofstream f(script);
      f << "#!/bin/sh\n#SBATCH --job-name=chore_campaign\n#SBATCH --array=0-" << todo.size() - 1 << "\n#SBATCH --ntasks=1\n"
        << "#SBATCH --output=" << std::filesystem::absolute(cdir).string() << "/%a.out\n"
        << "exec '" << self << "' campaign --run-cell '" << std::filesystem::absolute(cdir).string() << "' \"$SLURM_ARRAY_TASK_ID\"\n";
    }
    const std::string cmd = "sbatch --wait --parsable " + slurm_args + " '" + script + "'";
    o << "  " << cmd << "\n";
    std::fflush(nullptr);
    const int rc = std::system(cmd.c_str());
    if (rc != 0) o << "  sbatch ended with status " << rc << " (the missions that wrote results are counted)\n";
    for (size_t k : todo) {
      cells[k].result = readJsonFile(out + "/runs/" + cells[k].id + ".json");
      cells[k].code = cells[k].result.is_object() ? cells[k].result.value("exit_code", 0) : -1;
    }
  } else if (!todo.empty()) {
    std::deque<Job> q;
    for (size_t k : todo) {
      Job j;
      j.args = cells[k].args;
      j.out_json = out + "/runs/" + cells[k].id + ".json";
      j.err_file = out + "/runs/" + cells[k].id + ".err";
      Cell* c = &cells[k];
      j.done = [c, f = j.out_json](int code) {
        c->result = readJsonFile(f);
        c->code = code;
      };
      q.push_back(std::move(j));
    }
    double next = 10;
    runJobs(std::move(q), jobs, [&](size_t d, size_t n) {
      const double w = elapsed() - run0;
      if (w < next && d < n) return;
      next = w + 10;
      const double left = d > 0 ? w / d * (n - d) : 0;
      o << "  missions " << d << "/" << n << " (" << static_cast<int>(w) << " s, about " << static_cast<int>(left) << " s left)\n";
    });
  }
  const double run_wall = elapsed() - run0;
  // the logs read back: intact (no damage) and telling the mission's outcome
  long logs_checked = 0, logs_intact = 0;
  json bad_logs = json::array();
  if (logs) {
    std::deque<Job> iq;
    std::vector<json> inspected(cells.size());
    for (size_t k = 0; k < cells.size(); ++k) {
      const std::string base = out + "/runs/" + cells[k].id;
      inspected[k] = readJsonFile(base + ".inspect.json");
      if (inspected[k].is_object() || !std::filesystem::exists(base + ".lcm")) continue;
      Job j;
      j.args = {"inspect", base + ".lcm", "--json", base + ".inspect.json"};
      j.out_json = base + ".inspect.json";
      j.err_file = base + ".inspect.err";
      j.done = [&inspected, k, f = j.out_json](int) { inspected[k] = readJsonFile(f); };
      iq.push_back(std::move(j));
    }
    if (!iq.empty()) o << "  reading " << iq.size() << " logs back (chore inspect)\n";
    runJobs(std::move(iq), jobs, [](size_t, size_t) {});
    for (size_t k = 0; k < cells.size(); ++k) {
      const std::string base = out + "/runs/" + cells[k].id;
      if (!inspected[k].is_object() && !cells[k].result.is_object()) continue;
      ++logs_checked;
      const json& i = inspected[k];
      const bool same = i.is_object() && i["damage"].is_null() && cells[k].result.is_object() &&
                        i.value("mission", json::object()).value("success", !cells[k].result.value("success", false)) ==
                            cells[k].result.value("success", false);
      if (same) ++logs_intact;
      else bad_logs.push_back({{"mission", cells[k].id}, {"inspect", i.is_object() ? i.value("damage", json()) : json("no result")}});
      if (!keep_logs) std::filesystem::remove(base + ".lcm", ec);
    }
  }
  // the table
  struct Tally {
    int n = 0, ok = 0, stopped = 0, crashed = 0;
  };
  std::map<std::string, std::map<std::string, Tally>> by;  // chore -> fault -> tally
  std::map<std::string, Tally> by_fault;
  std::map<std::string, int> causes;
  std::map<std::string, std::vector<double>> coverage, force;  // by chore
  long rate_violations = 0, rate_missions = 0, timeouts = 0, rate_limited = 0;
  std::ofstream csv(out + "/results.csv");
  csv << "home,chore,seed,fault,success,outcome,exit_code,cause,coverage,max_contact_force_N,force_limit_N,torque_rate_violations,"
         "max_torque_rate_Nm_per_s,command_timeouts,rate_limited_commands,sim_time_s,wall_time_s\n";
  json rows = json::array();
  for (auto& c : cells) {
    const json& r = c.result;
    const std::string miss = criteriaMiss(r, c.target_class);
    const bool ok = miss.empty();
    const bool crashed = !r.is_object() || (c.code != 0 && c.code != 1);
    const std::string outcome = ok ? "success" : crashed ? "crashed" : "stopped";
    Tally& t = by[c.chore][c.fault_label];
    Tally& tf = by_fault[c.fault_label];
    for (Tally* x : {&t, &tf}) ++x->n, x->ok += ok, x->stopped += !ok && !crashed, x->crashed += crashed;
    if (!ok) causes[c.fault_label + ": " + causeClass(miss)]++;
    const json ps = r.is_object() ? r.value("plant_safety", json::object()) : json::object();
    const long rv = ps.value("torque_rate_violations", 0L);
    rate_violations += rv, rate_missions += rv > 0, timeouts += ps.value("command_timeouts", 0L);
    rate_limited += ps.value("rate_limited_commands", 0L);
    const double cov = r.is_object() ? (c.target_class == "mug" ? r.value("coverage_of_planned", NAN) : r.value("coverage", NAN)) : NAN;
    const double fmax = r.is_object() ? r.value("max_contact_force", NAN) : NAN;
    coverage[c.chore].push_back(cov), force[c.chore].push_back(fmax);
    json row = {{"home", c.home_label}, {"chore", c.chore}, {"seed", c.seed}, {"fault", c.fault_label}, {"success", ok},
                {"outcome", outcome}, {"exit_code", c.code}, {"cause", miss}};
    for (const char* k : {"coverage", "coverage_of_planned", "max_contact_force", "force_limit", "sim_time_s", "wall_time_s"})
      if (r.is_object() && r.contains(k)) row[k] = r[k];
    row["plant_safety"] = ps;
    rows.push_back(row);
    // (the cause, as long as it is, in one field)
    char figs[192];
    std::snprintf(figs, sizeof figs, "%.4f,%.3f,%s,%ld,%.0f,%ld,%ld,%.3f,%.2f", cov, fmax,
                  r.is_object() && r.contains("force_limit") && r["force_limit"].is_number() ? shortNumber(r["force_limit"].get<double>()).c_str() : "",
                  rv, ps.value("max_torque_rate_Nm_per_s", 0.0), ps.value("command_timeouts", 0L), ps.value("rate_limited_commands", 0L),
                  r.is_object() ? r.value("sim_time_s", NAN) : NAN, r.is_object() ? r.value("wall_time_s", NAN) : NAN);
    csv << csvField(c.home_label) << ',' << c.chore << ',' << c.seed << ',' << c.fault_label << ',' << (ok ? 1 : 0) << ',' << outcome << ','
        << c.code << ',' << csvField(miss) << ',' << figs << '\n';
  }
  const bool kb_intact = kb::KnowledgeBase(kb_path).exportJson().dump() == kb_before;
  // the terminal table: success per chore and fault
  o << "\nsuccess by chore and fault (succeeded / missions; stopped with a reason, crashed):\n";
  char b[512];
  std::snprintf(b, sizeof b, "%-16s", "chore");
  o << b;
  for (const auto& f : faults) std::snprintf(b, sizeof b, " %14s", f.second.c_str()), o << b;
  o << "\n";
  json table = json::object();
  for (const auto& ch : chores) {
    std::snprintf(b, sizeof b, "%-16s", ch.c_str());
    o << b;
    for (const auto& f : faults) {
      const Tally t = by[ch][f.second];
      if (t.n == 0) std::snprintf(b, sizeof b, " %14s", "-");
      else std::snprintf(b, sizeof b, " %7d/%-3d%3.0f%%", t.ok, t.n, 100.0 * t.ok / t.n);
      o << b;
      table[ch][f.second] = {{"missions", t.n}, {"succeeded", t.ok}, {"stopped", t.stopped}, {"crashed", t.crashed},
                             {"success_rate", t.n ? double(t.ok) / t.n : 0.0}};
    }
    o << "\n";
  }
  std::snprintf(b, sizeof b, "%-16s", "all");
  o << b;
  json per_fault = json::object();
  for (const auto& f : faults) {
    const Tally t = by_fault[f.second];
    std::snprintf(b, sizeof b, " %7d/%-3d%3.0f%%", t.ok, t.n, t.n ? 100.0 * t.ok / t.n : 0.0);
    o << b;
    per_fault[f.second] = {{"missions", t.n}, {"succeeded", t.ok}, {"stopped", t.stopped}, {"crashed", t.crashed},
                           {"success_rate", t.n ? double(t.ok) / t.n : 0.0}};
  }
  o << "\n\n";
  int crashed_all = 0;
  for (const auto& [f, t] : by_fault) crashed_all += t.crashed;
  std::snprintf(b, sizeof b, "%zu missions in %.0f s (%d at a time); %d crashed; torque-rate violations %ld in %ld missions "
                "(commands the controller's limiter cut: %ld); command timeouts %ld; knowledge base %s\n",
                cells.size(), run_wall, slurm ? 0 : jobs, crashed_all, rate_violations, rate_missions, rate_limited, timeouts, kb_intact ? "unchanged" : "CHANGED");
  o << b;
  if (logs) o << "logs: " << logs_intact << " of " << logs_checked << " read back intact, with the mission's outcome\n";
  std::vector<std::pair<int, std::string>> cs;
  for (const auto& [k, n] : causes) cs.push_back({n, k});
  std::sort(cs.rbegin(), cs.rend());
  if (!cs.empty()) o << "failure causes (fault: cause, missions):\n";
  for (size_t i = 0; i < cs.size() && i < 15; ++i) o << "  " << cs[i].first << "  " << cs[i].second << "\n";
  if (!not_feasible.empty()) o << not_feasible.size() << " home and chore pairs not feasible (chore home check), not run\n";
  // HTML
  if (html_path.empty()) html_path = out + "/report.html";
  {
    std::ofstream h(html_path);
    h << "<!doctype html><html><head><meta charset='utf-8'><title>chore campaign</title><style>"
         "body{font-family:sans-serif;margin:24px;max-width:1100px}table{border-collapse:collapse;margin:8px 0}"
         "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}th{background:#eee}td.l,th.l{text-align:left}"
         ".bad{background:#f6d5d5}.ok{background:#d9f0d9}</style></head><body>";
    h << "<h1>chore campaign</h1><p>" << cells.size() << " missions: " << homes.size() << " homes &times; chores " << html(chore_list)
      << " &times; seeds " << seed_a << "&ndash;" << seed_b << " &times; " << faults.size() << " fault settings. Ran in "
      << static_cast<int>(run_wall) << " s" << (slurm ? " as a Slurm job array" : " with " + std::to_string(jobs) + " at a time")
      << ". Knowledge base " << (kb_intact ? "unchanged" : "<b>changed</b>") << ".";
    if (logs) h << " Logs read back intact with the mission's outcome: " << logs_intact << " of " << logs_checked << ".";
    h << "</p>";
    h << "<h2>Success by chore and fault</h2><table><tr><th class='l'>chore</th>";
    for (const auto& f : faults) h << "<th>" << html(f.second) << "</th>";
    h << "</tr>";
    for (const auto& ch : chores) {
      h << "<tr><td class='l'>" << html(ch) << "</td>";
      for (const auto& f : faults) {
        const Tally t = by[ch][f.second];
        if (t.n == 0) {
          h << "<td>&ndash;</td>";
          continue;
        }
        const double r = double(t.ok) / t.n;
        h << "<td class='" << (r >= 0.95 ? "ok" : r < 0.85 ? "bad" : "") << "'>" << t.ok << " / " << t.n << " (" << std::lround(100 * r) << " %)";
        if (t.crashed) h << ", " << t.crashed << " crashed";
        h << "</td>";
      }
      h << "</tr>";
    }
    h << "</table><p>A mission that did not succeed stopped with a reason (the robot held), unless counted as crashed. Torque-rate "
         "violations (1 Nm/ms at the plant): "
      << rate_violations << " in " << rate_missions << " missions; command timeouts: " << timeouts << ".</p>";
    h << "<h2>Failure causes</h2><table><tr><th>missions</th><th class='l'>fault: cause</th></tr>";
    for (const auto& [n, k] : cs) h << "<tr><td>" << n << "</td><td class='l'>" << html(k) << "</td></tr>";
    h << "</table><h2>Distributions</h2>";
    for (const auto& ch : chores) {
      if (coverage[ch].empty()) continue;
      h << "<h3>" << html(ch) << "</h3><div style='display:flex;gap:24px'><div>" << histogram(coverage[ch], 0, 1, 20, "coverage")
        << "</div><div>" << histogram(force[ch], 0, 20, 20, "peak contact force [N]") << "</div></div>";
    }
    h << "<h2>Missions</h2><table><tr><th class='l'>home</th><th class='l'>chore</th><th>seed</th><th class='l'>fault</th>"
         "<th class='l'>outcome</th><th>coverage</th><th>peak force [N]</th><th>rate violations</th><th class='l'>cause</th></tr>";
    for (const auto& r : rows) {
      char cv[32], fv[32];
      const double cov = r.contains("coverage_of_planned") ? r["coverage_of_planned"].get<double>() : r.value("coverage", NAN);
      std::snprintf(cv, sizeof cv, "%.1f %%", 100 * cov);
      std::snprintf(fv, sizeof fv, "%.2f", r.value("max_contact_force", NAN));
      h << "<tr><td class='l'>" << html(r["home"].get<std::string>()) << "</td><td class='l'>" << html(r["chore"].get<std::string>())
        << "</td><td>" << r["seed"].get<unsigned>() << "</td><td class='l'>" << html(r["fault"].get<std::string>()) << "</td><td class='l "
        << (r["success"].get<bool>() ? "ok" : "bad") << "'>" << r["outcome"].get<std::string>() << "</td><td>" << cv << "</td><td>" << fv
        << "</td><td>" << r["plant_safety"].value("torque_rate_violations", 0L) << "</td><td class='l'>" << html(r["cause"].get<std::string>())
        << "</td></tr>";
    }
    h << "</table></body></html>\n";
  }
  o << "results: " << out << "/results.csv, " << out << "/results.json; report: " << html_path << "\n";
  json doc = {{"missions", cells.size()}, {"homes", homes.size()}, {"chores", chores}, {"seeds", {seed_a, seed_b}},
              {"faults", json::array()}, {"table", table}, {"per_fault", per_fault}, {"rows", rows}, {"not_feasible", not_feasible},
              {"torque_rate_violations", rate_violations}, {"missions_with_torque_rate_violations", rate_missions},
              {"command_timeouts", timeouts}, {"rate_limited_commands", rate_limited}, {"crashed", crashed_all}, {"knowledge_base_unchanged", kb_intact},
              {"run_wall_time_s", run_wall}, {"jobs", slurm ? json(nullptr) : json(jobs)}, {"slurm", slurm}};
  if (logs) doc["logs"] = {{"checked", logs_checked}, {"intact", logs_intact}, {"bad", bad_logs}};
  for (const auto& f : faults) doc["faults"].push_back({{"setting", f.first}, {"label", f.second}});
  {
    std::ofstream f(out + "/results.json");
    f << doc.dump(1) << "\n";
  }
  if (!json_path.empty()) writeJson(json_path, doc);
  return 0;
}

}  // namespace chore::cli
