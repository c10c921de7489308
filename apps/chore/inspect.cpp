#include "inspect.hpp"

#include "chore/coverage.hpp"
#include "chore/home_world.hpp"
#include "home_svg.hpp"
#include "sim_world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "chore/nodes.hpp"
#include "chore/planner.hpp"
#include "chore_msgs/controller_config_t.hpp"
#include "chore_msgs/controller_status_t.hpp"
#include "chore_msgs/mission_event_t.hpp"
#include "chore_msgs/robot_state_t.hpp"
#include "cli_util.hpp"
#include "log_reader.hpp"
#include "mission_cmd.hpp"
#include "chore/wire.hpp"

namespace chore::cli {

using nlohmann::json;
using Eigen::Vector3d;

namespace {

struct Event {
  double t;
  std::string type, phase;
  json detail;
};

// everything the report shows, from one pass over the log
struct MissionData {
  long id = 0;
  std::vector<Event> events;
  json summary;  // null when the log ends before the mission did
  double t0 = 0;  // sim time of the mission's start [s]
  int64_t first_us = -1, last_us = -1;
  // status series (100 Hz)
  std::vector<double> t, fn, V, Ekin, tcp_err, tcp_rot;
  // the hierarchy of each controller configuration (sim time, the tasks' names per level)
  std::vector<std::pair<double, std::vector<std::string>>> hierarchies;
  // the names of the levels as the chore's work (its execute phase) ran them
  std::vector<std::string> levelNames() const {
    double at = INFINITY;
    for (const auto& e : events)
      if (e.type == "phase" && e.detail.value("name", "") == "execute" && e.detail.value("status", "") != "start")
        at = e.t - 0.5 * e.detail.value("duration_s", 0.0);
    const std::vector<std::string>* best = nullptr;
    for (const auto& [t, names] : hierarchies)
      if (t <= at || !best) best = &names;
    return best ? *best : std::vector<std::string>{};
  }
  std::vector<std::vector<double>> S, Sdot, lerr;
  int levels = 0;
  // base path (10 Hz from the robot state)
  std::vector<Vector3d> base;
  // surface frame for coverage
  bool have_surface = false;
  Vector3d sc, sn, su, sv;
  double sw = 1, sh = 1, footprint = 0.1;
  std::map<std::pair<int, int>, int> heat;  // 2 cm cells of the surface: samples in contact
  // the tool's footprint stamped where the wrist sensor measured contact (2 cm cells, the
  // mission's own coverage raster at a coarser cell)
  exec::Coverage wiped;
  bool cup = false;  // the surface is a cup's inner wall
  // the share of the target's cells the stamped footprint covers
  double wipedShare() const {
    const int i0 = static_cast<int>(std::floor(-sw / 2 / wiped.cell)), i1 = static_cast<int>(std::ceil(sw / 2 / wiped.cell)) - 1;
    const int j0 = static_cast<int>(std::floor(-sh / 2 / wiped.cell)), j1 = static_cast<int>(std::ceil(sh / 2 / wiped.cell)) - 1;
    long in = 0, all = 0;
    for (int i = i0; i <= i1; ++i)
      for (int j = j0; j <= j1; ++j) ++all, in += wiped.done.count(exec::Coverage::key(i, j));
    return all > 0 ? double(in) / all : 0.0;
  }
  double force_limit = NAN, contact_min = 1.0;
};

Vector3d jv(const json& a) { return Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()); }

std::string esc(const std::string& s) { return htmlEscape(s); }

std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// min/max per time bucket: at most 2 * buckets points, spikes kept
void decimate(const std::vector<double>& t, const std::vector<double>& y, int buckets, std::vector<double>* ot,
              std::vector<double>* oy) {
  ot->clear(), oy->clear();
  if (t.empty()) return;
  const double t0 = t.front(), t1 = t.back(), w = std::max((t1 - t0) / buckets, 1e-9);
  size_t i = 0;
  while (i < t.size()) {
    const int b = static_cast<int>((t[i] - t0) / w);
    size_t imin = i, imax = i, j = i;
    while (j < t.size() && static_cast<int>((t[j] - t0) / w) == b) {
      if (std::isfinite(y[j]) && (!std::isfinite(y[imin]) || y[j] < y[imin])) imin = j;
      if (std::isfinite(y[j]) && (!std::isfinite(y[imax]) || y[j] > y[imax])) imax = j;
      ++j;
    }
    for (size_t k : {std::min(imin, imax), std::max(imin, imax)}) {
      if (!std::isfinite(y[k])) continue;
      if (!ot->empty() && ot->back() == t[k]) continue;
      ot->push_back(t[k]);
      oy->push_back(y[k]);
    }
    i = j;
  }
}

struct Line {
  std::string name, color;
  std::vector<double> t, y;
};

// Ticks at 1, 2 or 5 times a power of ten, about n of them over [lo, hi]; the label format with as
// many decimals as the step needs.
struct Ticks {
  std::vector<double> at;
  std::string format;
};
Ticks niceTicks(double lo, double hi, int n = 5) {
  Ticks t;
  const double span = hi - lo;
  if (!(span > 0) || !std::isfinite(span)) return t;
  const double raw = span / n, mag = std::pow(10, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) t.at.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  t.format = "%." + std::to_string(decimals) + "f";
  return t;
}

// A time plot as inline SVG: lines, horizontal limits, phase bands and detection markers.
std::string timePlot(const std::string& id, const std::string& title, const std::string& ylabel, const std::vector<Line>& lines,
                     const MissionData& md, const std::vector<std::pair<double, std::string>>& hlines = {}, bool logy = false) {
  const double W = 1000, H = 270, L = 70, R = 190, T = 38, B = 36;
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto Y = [&](double y) { return logy ? std::log10(std::max(y, 1e-6)) : y; };
  for (const auto& l : lines)
    for (size_t i = 0; i < l.t.size(); ++i) {
      x0 = std::min(x0, l.t[i]), x1 = std::max(x1, l.t[i]);
      y0 = std::min(y0, Y(l.y[i])), y1 = std::max(y1, Y(l.y[i]));
    }
  for (const auto& h : hlines) y0 = std::min(y0, Y(h.first)), y1 = std::max(y1, Y(h.first));
  std::ostringstream o;
  o << "<figure id=\"" << id << "\"><figcaption>" << esc(title) << "</figcaption>\n";
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << " " << H
    << "\">\n<rect x=\"0\" y=\"0\" width=\"" << W << "\" height=\"" << H << "\" fill=\"#ffffff\"/>\n";
  if (!std::isfinite(x0) || x1 <= x0) {
    o << "<text x=\"" << W / 2 << "\" y=\"" << H / 2 << "\" text-anchor=\"middle\">no data</text></svg></figure>\n";
    return o.str();
  }
  if (y1 - y0 < 1e-9) y0 -= 1, y1 += 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad, y1 += pad;
  auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double y) { return T + (1 - (Y(y) - y0) / (y1 - y0)) * (H - T - B); };
  auto pyr = [&](double yr) { return T + (1 - (yr - y0) / (y1 - y0)) * (H - T - B); };
  // phases as bands, each named above the plot where its name fits: in one of two rows, the
  // first free one, else only as the band's tooltip (a short phase between long ones)
  const char* band[] = {"#f2f2f2", "#e6ecf5"};
  int bi = 0;
  double row_end[2] = {-INFINITY, -INFINITY};
  for (const auto& e : md.events)
    if (e.type == "phase" && e.detail.value("status", "") != "start") {
      const double a = e.t - e.detail.value("duration_s", 0.0), b = e.t;
      if (b < x0 || a > x1) continue;
      const std::string name = e.detail.value("name", "");
      const double xa = px(std::max(a, x0)), xb = px(std::min(b, x1));
      o << "<rect x=\"" << xa << "\" y=\"" << T << "\" width=\"" << std::max(0.0, xb - xa) << "\" height=\"" << H - T - B << "\" fill=\""
        << band[bi++ % 2] << "\"><title>" << esc(name) << "</title></rect>\n";
      const double w = 5.2 * name.size();  // 9 px sans-serif
      for (int row = 0; row < 2; ++row)
        if (xa + 2 >= row_end[row] && xa + 2 + w <= W - R) {
          o << "<text class=\"phase\" x=\"" << xa + 2 << "\" y=\"" << T - 12 + 10 * row << "\" font-size=\"9\" fill=\"#666\">" << esc(name)
            << "</text>\n";
          row_end[row] = xa + 2 + w + 4;
          break;
        }
    }
  // axes and ticks
  o << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W - L - R << "\" height=\"" << H - T - B
    << "\" fill=\"none\" stroke=\"#444\"/>\n";
  // ticks: 1, 2, 5 times a power of ten; on a log axis the decades
  if (logy) {
    for (double d = std::ceil(y0 - 1e-9); d <= y1 + 1e-9; d += std::max(1.0, std::ceil((y1 - y0) / 6))) {
      const double v = std::pow(10, d);
      o << "<line x1=\"" << L - 4 << "\" x2=\"" << L << "\" y1=\"" << pyr(d) << "\" y2=\"" << pyr(d) << "\" stroke=\"#444\"/>"
        << "<text class=\"ytick\" x=\"" << L - 6 << "\" y=\"" << pyr(d) + 3 << "\" font-size=\"10\" text-anchor=\"end\">"
        << (d >= 0 && d <= 3 ? fmt("%.0f", v) : d >= -3 && d < 0 ? fmt(("%." + std::to_string(static_cast<int>(-d)) + "f").c_str(), v) : fmt("1e%.0f", d))
        << "</text>\n";
    }
  } else {
    const Ticks yt = niceTicks(y0, y1);
    for (double v : yt.at)
      o << "<line x1=\"" << L - 4 << "\" x2=\"" << L << "\" y1=\"" << pyr(v) << "\" y2=\"" << pyr(v) << "\" stroke=\"#444\"/>"
        << "<text class=\"ytick\" x=\"" << L - 6 << "\" y=\"" << pyr(v) + 3 << "\" font-size=\"10\" text-anchor=\"end\">"
        << fmt(yt.format.c_str(), v) << "</text>\n";
  }
  const Ticks xt = niceTicks(x0, x1, 8);
  for (double v : xt.at)
    o << "<line x1=\"" << px(v) << "\" x2=\"" << px(v) << "\" y1=\"" << H - B << "\" y2=\"" << H - B + 4 << "\" stroke=\"#444\"/>"
      << "<text class=\"xtick\" x=\"" << px(v) << "\" y=\"" << H - B + 15 << "\" font-size=\"10\" text-anchor=\"middle\">"
      << fmt(xt.format.c_str(), v) << "</text>\n";
  o << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 6 << "\" font-size=\"11\" text-anchor=\"middle\">sim time [s]</text>\n";
  o << "<text x=\"14\" y=\"" << (T + H - B) / 2 << "\" font-size=\"11\" text-anchor=\"middle\" transform=\"rotate(-90 14 "
    << (T + H - B) / 2 << ")\">" << esc(ylabel) << "</text>\n";
  for (const auto& h : hlines)
    o << "<line x1=\"" << L << "\" x2=\"" << W - R << "\" y1=\"" << py(h.first) << "\" y2=\"" << py(h.first)
      << "\" stroke=\"#d00000\" stroke-dasharray=\"6 4\"/><text x=\"" << W - R + 4 << "\" y=\"" << py(h.first) + 3
      << "\" font-size=\"10\" fill=\"#d00000\">" << esc(h.second) << "</text>\n";
  // detections
  for (const auto& e : md.events)
    if (e.type != "phase" && e.type != "decision" && e.type != "obstacle_sensed" && e.t >= x0 && e.t <= x1)
      o << "<line x1=\"" << px(e.t) << "\" x2=\"" << px(e.t) << "\" y1=\"" << T << "\" y2=\"" << H - B
        << "\" stroke=\"#ff8800\" stroke-width=\"1.5\"><title>" << esc(e.type) << " at " << fmt("%.2f", e.t) << " s</title></line>\n";
  int li = 0;
  for (const auto& l : lines) {
    if (l.t.empty()) continue;
    o << "<polyline fill=\"none\" stroke=\"" << l.color << "\" stroke-width=\"2\" points=\"";
    for (size_t i = 0; i < l.t.size(); ++i) o << fmt("%.1f", px(l.t[i])) << "," << fmt("%.1f", py(l.y[i])) << " ";
    o << "\"><title>" << esc(l.name) << "</title></polyline>\n";
    o << "<rect x=\"" << W - R + 8 << "\" y=\"" << T + 22 + 14 * li << "\" width=\"10\" height=\"4\" fill=\"" << l.color << "\"/>"
      << "<text x=\"" << W - R + 22 << "\" y=\"" << T + 27 + 14 * li << "\" font-size=\"10\">" << esc(l.name) << "</text>\n";
    ++li;
  }
  o << "</svg></figure>\n";
  return o.str();
}

const char* kLevelColors[] = {"#0050d0", "#00a050", "#a000c0", "#c08000", "#008080", "#804000", "#606060", "#d04080"};

// The home the log's summary names, when its file is there with the same digest (else null:
// the top view then draws the path alone and says why).
std::shared_ptr<const home::Home> recordedHome(const MissionData& md, std::string* why) {
  try {
    return loadHomeFile(recordedHomePath(md.summary, ""));
  } catch (const std::exception& e) {
    *why = e.what();
    return nullptr;
  }
}

std::string topView(const MissionData& md) {
  std::string why;
  const std::shared_ptr<const home::Home> home_held = recordedHome(md, &why);
  const home::Home* home = home_held.get();
  Eigen::Vector2d lo = home ? Eigen::Vector2d(home->min.head<2>()) : Eigen::Vector2d(0, 0), hi = home ? Eigen::Vector2d(home->max.head<2>()) : Eigen::Vector2d(8, 8);
  if (!home)
    for (const auto& b : md.base) lo = lo.cwiseMin(Eigen::Vector2d(b.x() - 1, b.y() - 1)), hi = hi.cwiseMax(Eigen::Vector2d(b.x() + 1, b.y() + 1));
  const TopView v(home, lo, hi);
  auto X = [&](double x) { return v.X(x); };
  auto Yp = [&](double y) { return v.Y(y); };
  const double s = v.scale;
  std::ostringstream o;
  o << "<figure id=\"topview\"><figcaption>Base path over a top view of the home" << (home ? " '" + esc(home->name) + "'" : "")
    << " (grey: the map; red: objects learned from contact; blue: the base path, dots at the work placements; orange: the "
       "chore's target)" << (home ? "" : "; the home is not drawn: " + esc(why)) << "</figcaption>\n";
  o << v.open(md.summary.is_object() ? md.summary.value("target", std::string()) : std::string());
  for (const auto& e : md.events)
    if (e.type == "decision" && e.detail.contains("learned_at"))
      for (const auto& p : e.detail["learned_at"])
        o << "<rect x=\"" << X(p[0].get<double>() - 0.1) << "\" y=\"" << Yp(p[1].get<double>() + 0.1) << "\" width=\"" << 0.2 * s
          << "\" height=\"" << 0.2 * s << "\" fill=\"#e04040\"/>\n";
  if (!md.base.empty()) {
    o << "<polyline fill=\"none\" stroke=\"#1060ff\" stroke-width=\"2.5\" points=\"";
    for (const auto& b : md.base) o << fmt("%.1f", X(b.x())) << "," << fmt("%.1f", Yp(b.y())) << " ";
    o << "\"/>\n";
    // the heading every 1.5 m of the way, the start and the end marked and labelled
    double since = 0;
    for (size_t k = 1; k < md.base.size(); ++k) {
      since += (md.base[k] - md.base[k - 1]).head<2>().norm();
      if (since < 1.5) continue;
      since = 0;
      o << svgArrow(X(md.base[k].x()), Yp(md.base[k].y()), md.base[k].z(), 14, "#1060ff");
    }
    const Vector3d a = md.base.front(), b = md.base.back();
    o << "<circle class=\"start\" cx=\"" << X(a.x()) << "\" cy=\"" << Yp(a.y()) << "\" r=\"5\" fill=\"#00a050\"/>"
      << "<text class=\"label\" x=\"" << X(a.x()) - 8 << "\" y=\"" << Yp(a.y()) + 18 << "\" font-size=\"11\" text-anchor=\"end\" fill=\"#00a050\">start</text>\n";
    o << "<circle class=\"end\" cx=\"" << X(b.x()) << "\" cy=\"" << Yp(b.y()) << "\" r=\"5\" fill=\"none\" stroke=\"#1060ff\" stroke-width=\"2\"/>"
      << "<text class=\"label\" x=\"" << X(b.x()) + 8 << "\" y=\"" << Yp(b.y()) + 18 << "\" font-size=\"11\" fill=\"#1060ff\">end</text>\n";
  }
  for (const auto& e : md.events)
    if (e.type == "phase" && e.detail.value("name", "") == "place_base" && e.detail.contains("base"))
      o << "<circle cx=\"" << X(e.detail["base"][0].get<double>()) << "\" cy=\"" << Yp(e.detail["base"][1].get<double>())
        << "\" r=\"6\" fill=\"#1060ff\"><title>placement</title></circle>\n";
  o << v.close() << "</figure>\n";
  return o.str();
}

std::string heatMap(const MissionData& md) {
  std::ostringstream o;
  const double share = md.cup ? NAN : md.wipedShare();
  o << "<figure id=\"coverage\"" << (md.cup ? std::string() : " data-covered-share=\"" + fmt("%.4f", share) + "\"")
    << "><figcaption>Coverage of the surface, seen from the robot: "
    << (md.cup ? std::string("the tool's centre line where the wrist sensor measured contact")
               : "light green, the tool's footprint where the wrist sensor measured contact (" + fmt("%.1f", 100 * share) +
                     " % of the target); darker, the tool's centre line")
    << " (darker: longer); 2 cm cells</figcaption>\n";
  if (!md.have_surface || md.heat.empty()) {
    o << "<p>no contact on the surface in this log</p></figure>\n";
    return o.str();
  }
  const double cell = 0.02;
  int i0 = 1 << 30, i1 = -(1 << 30), j0 = 1 << 30, j1 = -(1 << 30), mx = 1;
  for (const auto& [k, n] : md.heat) i0 = std::min(i0, k.first), i1 = std::max(i1, k.first), j0 = std::min(j0, k.second),
                                     j1 = std::max(j1, k.second), mx = std::max(mx, n);
  // the target's extent around its centre, so that gaps show
  i0 = std::min(i0, static_cast<int>(std::floor(-md.sw / 2 / cell))), i1 = std::max(i1, static_cast<int>(std::ceil(md.sw / 2 / cell)));
  j0 = std::min(j0, static_cast<int>(std::floor(-md.sh / 2 / cell))), j1 = std::max(j1, static_cast<int>(std::ceil(md.sh / 2 / cell)));
  const double px = std::min(12.0, 640.0 / std::max(1, i1 - i0 + 1));
  const double W = (i1 - i0 + 1) * px + 40, H = (j1 - j0 + 1) * px + 40;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << " " << H << "\">\n";
  o << "<rect width=\"" << W << "\" height=\"" << H << "\" fill=\"#ffffff\"/>\n";
  o << "<rect x=\"" << 20 + (std::floor(-md.sw / 2 / cell) - i0) * px << "\" y=\"" << 20 + (j1 - std::ceil(md.sh / 2 / cell)) * px
    << "\" width=\"" << md.sw / cell * px << "\" height=\"" << md.sh / cell * px << "\" fill=\"#fff4d0\" stroke=\"#888\"/>\n";
  if (!md.cup)
    for (long k : md.wiped.done) {
      const auto [i, j] = exec::Coverage::cellOf(k);
      if (i < i0 || i > i1 || j < j0 || j > j1) continue;
      o << "<rect class=\"wiped\" x=\"" << 20 + (i - i0) * px << "\" y=\"" << 20 + (j1 - j) * px << "\" width=\"" << px << "\" height=\"" << px
        << "\" fill=\"#e5f5e0\"/>\n";
    }
  for (const auto& [k, n] : md.heat) {
    // four shades by the time in contact (log scale)
    static const char* shade[] = {"#c7e9c0", "#74c476", "#31a354", "#006d2c"};
    const int b = std::min(3, static_cast<int>(4 * std::log1p(n) / std::log1p(mx + 1e-9)));
    o << "<rect x=\"" << 20 + (k.first - i0) * px << "\" y=\"" << 20 + (j1 - k.second) * px << "\" width=\"" << px << "\" height=\"" << px
      << "\" fill=\"" << shade[b] << "\"/>\n";
  }
  o << "</svg></figure>\n";
  return o.str();
}

std::string renderHtml(const MissionData& md, const json& out) {
  std::ostringstream h;
  const json& s = md.summary;
  const std::string cmd = s.is_object() ? s.value("command", "") : "";
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>chore mission report: " << esc(cmd) << "</title>\n"
    << "<style>body{font-family:sans-serif;margin:24px;color:#222;max-width:1100px}h1{font-size:22px}h2{font-size:17px;margin-top:28px}"
       "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}"
       "figure{margin:12px 0}figcaption{font-size:13px;color:#444;margin-bottom:4px}.ok{color:#070}.fail{color:#b00}"
       "code{font-size:12px}</style></head><body>\n";
  h << "<h1>Mission report: &ldquo;" << esc(cmd) << "&rdquo;</h1>\n";
  if (s.is_object()) {
    const bool ok = s.value("success", false);
    h << "<p class=\"" << (ok ? "ok" : "fail") << "\"><b>" << (ok ? "done" : "FAILED: " + esc(s.value("reason", ""))) << "</b></p>\n";
  } else {
    h << "<p class=\"fail\"><b>the log ends before the mission did</b></p>\n";
  }
  if (!out["damage"].is_null())
    h << "<p class=\"fail\">log damaged: " << esc(out["damage"]["reason"].get<std::string>()) << "; read up to there</p>\n";
  h << "<h2>Key figures</h2><table>\n";
  // rounded for people (the JSON keeps every digit); an empty text as a dash
  for (const auto& [k, v] : out["key_figures"].items())
    h << "<tr><th>" << esc(k) << "</th><td>"
      << esc(v.is_string() ? (v.get<std::string>().empty() ? "-" : v.get<std::string>()) : v.is_null() ? "none" : readable(v, k).dump()) << "</td></tr>\n";
  h << "</table>\n<h2>Timeline</h2><table><tr><th>sim time [s]</th><th>phase</th><th>event</th><th>detail</th></tr>\n";
  for (const auto& e : out["timeline"]) {
    // in words (chore::eventInWords without the type: it has its column)
    json detail = e["detail"];
    if (e["type"] == "phase" && detail.is_object()) detail.erase("name");
    std::string d = inWords(detail);
    if (d.size() > 600) d = d.substr(0, 600) + " …";
    h << "<tr><td>" << fmt("%.2f", e["t"].get<double>()) << "</td><td>" << esc(e["phase"].get<std::string>()) << "</td><td>"
      << esc(e["type"].get<std::string>()) << "</td><td>" << esc(d) << "</td></tr>\n";
  }
  h << "</table>\n<h2>Plots</h2>\n";
  std::vector<double> dt, dy;
  std::vector<Line> S, Sd;
  // each level by its tasks (as the chore's execute phase ran them)
  const std::vector<std::string> names = md.levelNames();
  auto levelName = [&](int l) {
    std::string n = l < static_cast<int>(names.size()) && !names[l].empty() ? names[l] : "";
    if (n.size() > 28) n = n.substr(0, 27) + "…";
    return "S" + std::to_string(l + 1) + (n.empty() ? "" : " " + n);
  };
  for (int l = 0; l < md.levels; ++l) {
    decimate(md.t, md.S[l], 600, &dt, &dy);
    S.push_back({levelName(l), kLevelColors[l % 8], dt, dy});
    decimate(md.t, md.Sdot[l], 600, &dt, &dy);
    Sd.push_back({"d" + levelName(l), kLevelColors[l % 8], dt, dy});
  }
  h << timePlot("storage", "Storage function per priority level S_i [J], each level named by its tasks (orange lines: detections)", "S_i [J]", S, md, {}, true);
  h << timePlot("storage_rate", "Rate of the storage functions dS_i/dt [W]", "dS_i/dt [W]", Sd, md);
  decimate(md.t, md.tcp_err, 600, &dt, &dy);
  h << timePlot("errors", "Tool (right TCP) position error [m]", "position error [m]", {{"TCP position", "#e00000", dt, dy}}, md);
  decimate(md.t, md.tcp_rot, 600, &dt, &dy);
  h << timePlot("rot_errors", "Tool (right TCP) orientation error [rad]", "orientation error [rad]", {{"TCP orientation", "#8000c0", dt, dy}}, md);
  decimate(md.t, md.fn, 1000, &dt, &dy);
  std::vector<std::pair<double, std::string>> lim;
  if (std::isfinite(md.force_limit)) lim.push_back({md.force_limit, "limit " + fmt("%.1f N", md.force_limit)}),
                                      lim.push_back({1.05 * md.force_limit, "+5 %"});
  h << timePlot("force", "Normal contact force at the tool (wrist sensor along the surface normal) [N]", "force [N]",
                {{"normal force", "#e0007f", dt, dy}}, md, lim);
  h << topView(md) << heatMap(md);
  h << "<p style=\"font-size:11px;color:#777\">chore inspect, " << md.events.size() << " events from " << esc(out["log"].get<std::string>())
    << "</p>\n</body></html>\n";
  return h.str();
}

}  // namespace

json inspectLog(const InspectRequest& req) {
  const auto w0 = std::chrono::steady_clock::now();
  LogReader lr(req.log_path);
  LogRecord r;
  std::map<std::string, long> channels;
  std::map<long, MissionData> missions;
  std::vector<long> order;
  chore_msgs::mission_event_t ev;
  // pass 1: the mission events (few)
  while (lr.next(&r)) {
    ++channels[r.channelName()];
    if (!r.is(channels::kEvent)) continue;
    if (!wire::decode(ev, r.data, r.data_len)) continue;
    if (ev.type == "progress" || ev.type == "status" || ev.type == "rejected") continue;
    // the executive answers a repeated command of an ended mission with its summary again
    // (chore send --id, or a send whose end was lost): the first one is the mission's
    if (ev.type == "summary" && missions.count(ev.mission_id) && missions[ev.mission_id].summary.is_object()) continue;
    if (!missions.count(ev.mission_id)) order.push_back(ev.mission_id);
    MissionData& md = missions[ev.mission_id];
    md.id = ev.mission_id;
    json d = json::parse(ev.detail_json, nullptr, false);
    if (d.is_discarded()) d = json::object();
    if (md.first_us < 0) md.first_us = ev.utime;
    md.last_us = ev.utime;
    if (ev.type == "summary") {
      md.summary = d;
      continue;
    }
    md.events.push_back({ev.utime * 1e-6, ev.type, ev.phase, d});
  }
  json damage = nullptr;
  if (lr.damaged()) damage = {{"offset", lr.damageOffset()}, {"reason", lr.damage()}};
  const long records = lr.records();
  if (order.empty()) {
    if (lr.damaged()) throw UsageError("'" + req.log_path + "': no mission events before the damage: " + lr.damage());
    throw UsageError("'" + req.log_path + "' has no mission events (CHORE_MISSION_EVENT): not a chore mission log");
  }
  const long id = req.mission_id >= 0 ? req.mission_id : order.front();
  if (!missions.count(id)) throw UsageError("no mission " + std::to_string(id) + " in '" + req.log_path + "'");
  MissionData& md = missions[id];
  // the mission's clock: relative to its start
  md.t0 = md.summary.is_object() && md.summary.contains("sim_start_s") ? md.summary["sim_start_s"].get<double>() : 0.0;
  if (!md.summary.is_object() && md.first_us > 2'000'000) md.t0 = md.first_us * 1e-6 - 0.2;
  for (auto& e : md.events) {
    e.t -= md.t0;
    if (e.type == "phase" && e.detail.value("name", "") == "plan" && e.detail.contains("surface") && e.detail["surface"].is_object()) {
      const json& s = e.detail["surface"];
      md.have_surface = true;
      md.sc = jv(s["center"]), md.sn = jv(s["normal"]), md.su = jv(s["u"]), md.sv = jv(s["v"]);
      if (s["size"].is_array()) md.sw = s["size"][0].get<double>(), md.sh = s["size"][1].get<double>();
      md.footprint = s.value("footprint_m", 0.1);
      md.wiped = exec::Coverage();
      md.wiped.c = md.sc, md.wiped.n = md.sn, md.wiped.u = md.su, md.wiped.v = md.sv;
      md.wiped.cell = 0.02, md.wiped.radius = 0.5 * md.footprint;
      // a cup's inner wall: the plane map does not draw it (its wiped band is not in the log)
      md.cup = s.contains("cylinder_radius_m") && s["cylinder_radius_m"].is_number();
    }
  }
  if (md.summary.is_object()) {
    if (md.summary["force_limit"].is_number()) md.force_limit = md.summary["force_limit"].get<double>();
    md.contact_min = md.summary.value("contact_force_min", 1.0);
  }
  const int64_t from_us = md.first_us - 300'000, to_us = md.summary.is_object() ? md.last_us : INT64_MAX;
  // phases by time, for the coverage (execute only)
  std::vector<std::pair<double, double>> execute;
  for (const auto& e : md.events)
    if (e.type == "phase" && e.detail.value("name", "") == "execute" && e.detail.value("status", "") != "start")
      execute.push_back({e.t - e.detail.value("duration_s", 0.0), e.t});
  auto executing = [&](double t) {
    for (const auto& [a, b] : execute)
      if (t >= a && t <= b) return true;
    return false;
  };
  // pass 2: status at its rate, the state every 100 ms
  lr.rewind();
  chore_msgs::controller_status_t st;
  chore_msgs::robot_state_t rs;
  int64_t next_state_us = 0;
  Vector3d n = md.have_surface ? md.sn : Vector3d::UnitZ();
  double max_fn = 0, max_fn_t = 0, d_min_self = INFINITY;
  long statuses = 0;
  std::vector<double> S_min;  // per level, over the mission's statuses
  double tau_mu_max = 0, tank_min = INFINITY;
  long tank_limited = 0, tank_limited_first = -1;
  while (lr.next(&r)) {
    if (r.is(channels::kConfig)) {
      chore_msgs::controller_config_t cfg;
      if (!wire::decode(cfg, r.data, r.data_len) || cfg.utime < from_us || cfg.utime > to_us) continue;
      std::map<int, std::string> lv;
      auto add = [&](int level, const std::string& name) {
        if (level < 1 || level > 64) return;
        std::string& n = lv[level];
        if (n.find(name) == std::string::npos) n += (n.empty() ? "" : ", ") + name;
      };
      for (const auto& c : cfg.cartesian) add(c.level, "cartesian " + c.name);
      for (const auto& k : cfg.tasks)
        if (k.active) add(k.level, k.name);
      std::vector<std::string> names;
      for (const auto& [level, n] : lv) {
        if (static_cast<int>(names.size()) < level - 1) names.resize(level - 1);
        names.push_back(n);
      }
      md.hierarchies.push_back({cfg.utime * 1e-6 - md.t0, names});
    } else if (r.is(channels::kStatus)) {
      if (!wire::decode(st, r.data, r.data_len) || st.utime < from_us || st.utime > to_us) continue;
      const double t = st.utime * 1e-6 - md.t0;
      ++statuses;
      if (md.levels == 0 && st.n_levels > 0) {
        md.levels = std::min<int>(st.n_levels, 8);
        md.S.assign(md.levels, std::vector<double>(md.t.size(), NAN));
        md.Sdot = md.lerr = md.S;
      }
      md.t.push_back(t);
      if (std::isfinite(st.tau_mu_norm)) tau_mu_max = std::max(tau_mu_max, st.tau_mu_norm);
      for (int s = 0; s < 2; ++s)
        if (std::isfinite(st.ff_tank[s])) tank_min = std::min(tank_min, st.ff_tank[s]);
      if (tank_limited_first < 0) tank_limited_first = st.ff_tank_limited;
      tank_limited = st.ff_tank_limited - tank_limited_first;  // in this mission
      for (int l = 0; l < st.n_levels && l < 64; ++l) {
        if (static_cast<int>(S_min.size()) <= l) S_min.resize(l + 1, INFINITY);
        S_min[l] = std::min(S_min[l], st.S[l]);
      }
      for (int l = 0; l < md.levels; ++l) {
        const bool have = l < st.n_levels;
        md.S[l].push_back(have ? st.S[l] : NAN);
        md.Sdot[l].push_back(have ? st.Sdot[l] : NAN);
        md.lerr[l].push_back(have ? st.level_err[l] : NAN);
      }
      const Eigen::Quaterniond q(st.tcp_pose[0][3], st.tcp_pose[0][4], st.tcp_pose[0][5], st.tcp_pose[0][6]);
      const Vector3d f = (q.norm() > 0.5 ? q.normalized() : Eigen::Quaterniond::Identity()) *
                         Vector3d(st.wrench_estimate[0][0], st.wrench_estimate[0][1], st.wrench_estimate[0][2]);
      const double fn = f.dot(n);
      md.fn.push_back(fn);
      md.V.push_back(st.V);
      md.Ekin.push_back(st.E_kin);
      const double e = st.tcp_pos_err[0];
      md.tcp_err.push_back(e);
      md.tcp_rot.push_back(st.tcp_rot_err[0]);
      if (fn > max_fn) max_fn = fn, max_fn_t = t;
      if (std::isfinite(st.d_min_self)) d_min_self = std::min(d_min_self, st.d_min_self);
      if (md.have_surface && fn >= md.contact_min && executing(t)) {
        const Vector3d p(st.tcp_pose[0][0], st.tcp_pose[0][1], st.tcp_pose[0][2]);
        const Vector3d d = p - md.sc;
        ++md.heat[{static_cast<int>(std::floor(d.dot(md.su) / 0.02)), static_cast<int>(std::floor(d.dot(md.sv) / 0.02))}];
        md.wiped.stamp(md.wiped.done, p);
      }
    } else if (r.is(channels::kState)) {
      // the utime is the 13th byte on: hash (8), version (4), utime (8)
      if (r.data_len < 20) continue;
      int64_t ut = 0;
      for (int k = 0; k < 8; ++k) ut = (ut << 8) | r.data[12 + k];
      if (ut < next_state_us || ut < from_us || ut > to_us) continue;
      if (!wire::decode(rs, r.data, r.data_len) || rs.q.size() < 3) continue;
      next_state_us = ut + 100'000;
      md.base.push_back(Vector3d(rs.q[0], rs.q[1], rs.q[2]));
    }
  }
  // ---- the result
  json timeline = json::array();
  for (const auto& e : md.events) {
    if (e.type == "phase" && e.detail.value("status", "") == "start") continue;
    timeline.push_back({{"t", e.t}, {"type", e.type}, {"phase", e.phase}, {"detail", e.detail}});
  }
  json kf = json::object();
  if (md.summary.is_object()) {
    for (const char* k : {"success", "reason", "chore", "target", "coverage", "replans", "max_contact_force", "force_limit", "sim_time_s",
                          "wall_time_s", "real_time_factor", "d_min_self", "seed", "variant"})
      if (md.summary.contains(k)) kf[k] = md.summary[k];
  }
  kf["max_normal_force_from_status"] = max_fn;
  kf["max_normal_force_at_s"] = max_fn_t;
  kf["d_min_self_from_status"] = std::isfinite(d_min_self) ? json(d_min_self) : json(nullptr);
  long n_det = 0, n_dec = 0;
  for (const auto& e : md.events) {
    if (e.type == "decision") ++n_dec;
    else if (e.type != "phase") ++n_det;
  }
  kf["detections"] = n_det;
  kf["decisions"] = n_dec;
  kf["status_messages"] = statuses;
  kf["S_min_per_level_J"] = S_min;  // (5.64) is >= 0: a negative one is a defect
  kf["tau_mu_max_Nm"] = tau_mu_max;  // the largest |tau_mu| (5.60) at the statuses
  kf["force_feedback_tank_min_J"] = std::isfinite(tank_min) ? json(tank_min) : json(nullptr);
  kf["force_feedback_tank_limited_cycles"] = tank_limited;
  double len = 0;
  for (size_t i = 1; i < md.base.size(); ++i) len += (md.base[i] - md.base[i - 1]).head<2>().norm();
  kf["base_path_m"] = len;
  if (md.have_surface) kf["contact_cells_2cm"] = md.heat.size();
  // of the target, as the coverage map draws it (a plane target; none for a cup's wall)
  if (md.have_surface) kf["coverage_map_share"] = md.cup ? json(nullptr) : json(md.wipedShare());
  json mids = json::array();
  for (long m : order) mids.push_back(m);
  json out = {{"log", req.log_path},   {"bytes", lr.size()},   {"records", records}, {"channels", channels},
              {"damage", damage},      {"missions", mids},     {"mission_id", id},   {"mission", md.summary},
              {"timeline", timeline}, {"key_figures", kf}};
  if (req.with_series) {
    std::vector<double> dt, dy;
    json series = json::object();
    for (int l = 0; l < md.levels; ++l) {
      decimate(md.t, md.S[l], 300, &dt, &dy);
      series["S." + std::to_string(l + 1)] = {{"t", dt}, {"y", dy}};
    }
    decimate(md.t, md.fn, 300, &dt, &dy);
    series["normal_force"] = {{"t", dt}, {"y", dy}};
    out["series"] = series;
  }
  if (!req.html_path.empty()) {
    const std::string html = renderHtml(md, out);
    std::ofstream f(req.html_path);
    if (!f) throw UsageError("cannot write '" + req.html_path + "'");
    f << html;
    if (!f) throw UsageError("cannot write '" + req.html_path + "'");
    out["html"] = req.html_path;
  }
  out["inspect_wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  return out;
}

namespace {
const char* kInspectHelp =
    "usage: chore inspect LOG [--html FILE] [--json FILE|-] [--mission ID] [--series]\n"
    "\n"
    "Reads a mission's LCM log (chore run --log, or lcm-logger on a multi-process run) and prints\n"
    "its timeline (phases, detections, decisions, replans, failure) and key figures. --html writes\n"
    "a self-contained report readable offline: storage functions and their rates per priority\n"
    "level, task errors, the contact force against its limit, the base path over a top view of\n"
    "the home, a coverage heat map of the surface. A truncated or corrupt log is read up to the\n"
    "damage, whose position is reported; then exit 1. --mission ID picks one mission of a log that\n"
    "holds several (chore serve); --series adds the decimated plot series to the JSON.\n";
}

int cmdInspect(int argc, char** argv) {
  InspectRequest req;
  std::string json_path;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kInspectHelp;
      return 0;
    } else if (a == "--html") {
      req.html_path = needValue(i, argc, argv);
    } else if (a == "--json") {
      json_path = jsonOutPath(i, argc, argv);
    } else if (a == "--series") {
      req.with_series = true;
    } else if (a == "--mission") {
      const std::string v = needValue(i, argc, argv);
      char* end = nullptr;
      req.mission_id = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end || req.mission_id < 0) throw UsageError("--mission: expects a mission id (chore inspect lists them)");
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("chore inspect: unknown option '" + a + "' (see chore inspect --help)");
    } else if (req.log_path.empty()) {
      req.log_path = a;
    } else {
      throw UsageError("chore inspect: one log at a time");
    }
  }
  if (req.log_path.empty()) {
    std::cerr << kInspectHelp;
    return 2;
  }
  const json r = inspectLog(req);
  FILE* out = json_path == "-" ? stderr : stdout;
  const json& m = r["mission"];
  std::fprintf(out, "%s: %ld records, %zu missions%s\n", req.log_path.c_str(), r["records"].get<long>(), r["missions"].size(),
               r["damage"].is_null() ? "" : "; DAMAGED");
  if (m.is_object())
    std::fprintf(out, "mission %ld \"%s\": %s%s\n", r["mission_id"].get<long>(), m.value("command", "").c_str(),
                 m.value("success", false) ? "done" : "FAILED: ", m.value("success", false) ? "" : m.value("reason", "").c_str());
  else
    std::fprintf(out, "mission %ld: the log ends before the mission did\n", r["mission_id"].get<long>());
  for (const auto& e : r["timeline"]) {
    const std::string type = e["type"].get<std::string>();
    std::string d;
    if (type == "phase") d = e["detail"].value("name", "") + " " + e["detail"].value("status", "");
    else d = e["detail"].dump();
    if (d.size() > 140) d = d.substr(0, 140) + "...";
    std::fprintf(out, "  %8.2f s  %-10s %-20s %s\n", e["t"].get<double>(), e["phase"].get<std::string>().c_str(), type.c_str(), d.c_str());
  }
  std::fprintf(out, "key figures:\n");
  for (const auto& [k, v] : r["key_figures"].items()) std::fprintf(out, "  %-30s %s\n", k.c_str(), v.dump().c_str());
  if (!r["damage"].is_null()) std::fprintf(out, "log damaged: %s; read up to there\n", r["damage"]["reason"].get<std::string>().c_str());
  if (!req.html_path.empty()) std::fprintf(out, "HTML report: %s\n", req.html_path.c_str());
  if (!json_path.empty()) writeJson(json_path, r);
  return r["damage"].is_null() ? 0 : 1;
}

}  // namespace chore::cli
