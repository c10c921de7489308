#include "home_svg.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cli_util.hpp"
#include "params.hpp"

namespace chore::cli {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {
std::string esc(const std::string& s) { return htmlEscape(s); }
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}
}  // namespace

TopView::TopView(const home::Home* h, Eigen::Vector2d lo_, Eigen::Vector2d hi_, double width_px) : home(h), lo(lo_), hi(hi_), width(width_px) {
  scale = (width - 2 * pad) / std::max(hi.x() - lo.x(), hi.y() - lo.y());
  height = (hi.y() - lo.y()) * scale + 2 * pad + 18;
}

std::string TopView::open(const std::string& highlight, bool solids) const {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
    << height << "\" font-family=\"sans-serif\">\n";
  o << "<rect width=\"" << width << "\" height=\"" << height << "\" fill=\"#ffffff\"/>\n";
  if (!home) return o.str();
  for (const auto& b : solids ? home->solids : std::vector<home::Solid>{})
    o << "<rect x=\"" << num(X(b.center.x() - b.size.x() / 2)) << "\" y=\"" << num(Y(b.center.y() + b.size.y() / 2)) << "\" width=\""
      << num(b.size.x() * scale) << "\" height=\"" << num(b.size.y() * scale) << "\" fill=\"" << (b.kind == "wall" ? "#707070" : "#b0b0b0")
      << "\" transform=\"rotate(" << num(-b.yaw * 180 / M_PI) << " " << num(X(b.center.x())) << " " << num(Y(b.center.y())) << ")\"><title>"
      << esc(b.name) << "</title></rect>\n";
  for (const auto& ob : home->objects) {
    const bool hl = ob.name == highlight;
    if (ob.cls == "floor")  // the area to sweep
      o << "<rect x=\"" << num(X(ob.position.x() - ob.size.x() / 2)) << "\" y=\"" << num(Y(ob.position.y() + ob.size.y() / 2)) << "\" width=\""
        << num(ob.size.x() * scale) << "\" height=\"" << num(ob.size.y() * scale) << "\" fill=\"none\" stroke=\"" << (hl ? "#ff8000" : "#60a060")
        << "\" stroke-dasharray=\"6 4\"/>\n";
    if (ob.cls == "window") {  // the pane along its wall
      const Vector2d t(-ob.normal.y(), ob.normal.x()), a = ob.position.head<2>() - 0.5 * ob.size.x() * t, b = ob.position.head<2>() + 0.5 * ob.size.x() * t;
      o << "<line x1=\"" << num(X(a.x())) << "\" y1=\"" << num(Y(a.y())) << "\" x2=\"" << num(X(b.x())) << "\" y2=\"" << num(Y(b.y()))
        << "\" stroke=\"" << (hl ? "#ff8000" : "#3090ff") << "\" stroke-width=\"5\"/>\n";
    }
    o << "<circle class=\"object\" cx=\"" << num(X(ob.position.x())) << "\" cy=\"" << num(Y(ob.position.y())) << "\" r=\"" << (hl ? 6 : 3)
      << "\" fill=\"" << (hl ? "#ff8000" : "#202020") << "\"/>";
    // a label that would run past the right edge ends at its mark instead
    const bool left = X(ob.position.x()) + 6 + 6.5 * ob.name.size() > width;
    o << "<text class=\"label\" x=\"" << num(X(ob.position.x()) + (left ? -6 : 6)) << "\" y=\"" << num(Y(ob.position.y()) - 5)
      << "\" font-size=\"11\"" << (left ? " text-anchor=\"end\"" : "") << " fill=\"" << (hl ? "#b05000" : "#202020") << "\">"
      << esc(ob.name) << "</text>\n";
  }
  const Vector3d& d = home->dock;
  o << "<circle cx=\"" << num(X(d.x())) << "\" cy=\"" << num(Y(d.y())) << "\" r=\"5\" fill=\"none\" stroke=\"#00a050\" stroke-width=\"2\"/>"
    << "<text class=\"label\" x=\"" << num(X(d.x()) + 7) << "\" y=\"" << num(Y(d.y()) + 4) << "\" font-size=\"11\" fill=\"#00a050\">dock</text>\n";
  return o.str();
}

std::string TopView::close() const {
  std::ostringstream o;
  const double y0 = height - 14;
  o << "<line class=\"scalebar\" x1=\"" << num(pad) << "\" y1=\"" << num(y0) << "\" x2=\"" << num(pad + scale) << "\" y2=\"" << num(y0)
    << "\" stroke=\"#000\" stroke-width=\"2\"/><text x=\"" << num(pad + scale + 4) << "\" y=\"" << num(y0 + 4)
    << "\" font-size=\"11\">1 m</text>\n";
  o << "<text x=\"" << num(width - pad) << "\" y=\"" << num(y0 + 4) << "\" font-size=\"11\" text-anchor=\"end\">x " << num(lo.x()) << " to "
    << num(hi.x()) << " m (east), y " << num(lo.y()) << " to " << num(hi.y()) << " m (north)</text>\n";
  o << "</svg>\n";
  return o.str();
}

void writeHomeSvg(const home::Home& h, const std::string& path) {
  const TopView v(&h, h.min.head<2>(), h.max.head<2>());
  std::ofstream f(path, std::ios::trunc);
  if (!f) throw UsageError("cannot write '" + path + "'");
  f << v.open() << v.close();
  if (!f.good()) throw UsageError("cannot write '" + path + "'");
}

namespace {
void renderPng(const std::string& svg, const std::string& path) {
  const pid_t pid = fork();
  if (pid == 0) {
    execlp("rsvg-convert", "rsvg-convert", "-o", path.c_str(), svg.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  if (pid > 0) waitpid(pid, &status, 0);
  std::remove(svg.c_str());
  if (pid < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw UsageError(WIFEXITED(status) && WEXITSTATUS(status) == 127 ? "--png needs rsvg-convert (scripts/bootstrap installs librsvg2-bin)"
                                                                      : "rsvg-convert could not write '" + path + "'");
}

}  // namespace

std::string svgArrow(double x, double y, double th, double len, const char* colour) {
  const double ex = x + len * std::cos(th), ey = y - len * std::sin(th);
  const double a = 0.45, h = 0.35 * len;
  std::ostringstream o;
  o << "<line class=\"heading\" x1=\"" << num(x) << "\" y1=\"" << num(y) << "\" x2=\"" << num(ex) << "\" y2=\"" << num(ey) << "\" stroke=\""
    << colour << "\" stroke-width=\"2\"/><polygon points=\"" << num(ex) << "," << num(ey) << " " << num(ex - h * std::cos(th - a)) << ","
    << num(ey + h * std::sin(th - a)) << " " << num(ex - h * std::cos(th + a)) << "," << num(ey + h * std::sin(th + a)) << "\" fill=\"" << colour
    << "\"/>\n";
  return o.str();
}

void writeHomePng(const home::Home& h, const std::string& path) {
  const std::string svg = path + ".tmp.svg";
  writeHomeSvg(h, svg);
  renderPng(svg, path);
}

void writeMapView(const planner::Map& m, const home::Home* h, const MapDrawing& d, const std::string& file) {
  const Vector2d lo = h ? Vector2d(std::min(h->min.x(), m.min().x()), std::min(h->min.y(), m.min().y())) : m.min().head<2>();
  const Vector2d hi = h ? Vector2d(std::max(h->max.x(), m.max().x()), std::max(h->max.y(), m.max().y())) : m.max().head<2>();
  const TopView v(h, lo, hi, std::clamp((hi - lo).maxCoeff() * 80.0, 640.0, 2400.0));
  // the map's cells, a rect per run of equal shade along x (a row of a large map in a few)
  const double r = m.resolution();
  auto shade = [](float z) { return std::isfinite(z) ? static_cast<int>(200 - 170 * std::clamp(z / 2.0, 0.0, 1.0)) : -1; };
  std::string cells;
  for (double y = m.min().y() + r / 2; y < m.max().y(); y += r) {
    int run_g = -1;
    double run_x = 0;
    for (double x = m.min().x() + r / 2;; x += r) {
      const bool end = x >= m.max().x();
      const int g = end ? -1 : shade(m.columnTop(x, y));
      if (g != run_g) {
        if (run_g >= 0)
          cells += "<rect x=\"" + num(v.X(run_x - r / 2)) + "\" y=\"" + num(v.Y(y + r / 2)) + "\" width=\"" + num((x - run_x) * v.scale + 0.5) +
                   "\" height=\"" + num(r * v.scale + 0.5) + "\" fill=\"rgb(" + std::to_string(run_g) + "," + std::to_string(run_g) + "," +
                   std::to_string(run_g) + ")\"/>\n";
        run_g = g, run_x = x;
      }
      if (end) break;
    }
  }
  // the cells under the labels (the header drew the objects first: draw the map, then them again)
  const std::string header = v.open(d.highlight, false);
  const size_t body = header.find('\n', header.find("<rect width=")) + 1;
  std::ostringstream out;
  out << header.substr(0, body) << "<g class=\"map\">\n" << cells << "</g>\n" << header.substr(body);
  if (!d.path.empty()) {
    out << "<polyline class=\"path\" fill=\"none\" stroke=\"#d62728\" stroke-width=\"3\" points=\"";
    for (const auto& p : d.path) out << num(v.X(p.x())) << "," << num(v.Y(p.y())) << " ";
    out << "\"/>\n";
    for (size_t k = 1; k + 1 < d.path.size(); ++k) out << svgArrow(v.X(d.path[k].x()), v.Y(d.path[k].y()), d.path[k].z(), 14, "#d62728");
    const Vector3d s = d.path.front(), g = d.path.back();
    out << "<circle class=\"start\" cx=\"" << num(v.X(s.x())) << "\" cy=\"" << num(v.Y(s.y())) << "\" r=\"6\" fill=\"#00a050\"/>"
        << svgArrow(v.X(s.x()), v.Y(s.y()), s.z(), 22, "#00a050") << "<text class=\"label\" x=\"" << num(v.X(s.x()) - 8) << "\" y=\""
        << num(v.Y(s.y()) + 18) << "\" font-size=\"12\" text-anchor=\"end\" fill=\"#00a050\">start</text>\n";
    out << "<circle class=\"goal\" cx=\"" << num(v.X(g.x())) << "\" cy=\"" << num(v.Y(g.y())) << "\" r=\"6\" fill=\"#d62728\"/>"
        << svgArrow(v.X(g.x()), v.Y(g.y()), g.z(), 22, "#d62728") << "<text class=\"label\" x=\"" << num(v.X(g.x()) + 8) << "\" y=\""
        << num(v.Y(g.y()) + 16) << "\" font-size=\"12\" fill=\"#d62728\">goal</text>\n";
  }
  out << v.close();
  const bool png = file.size() > 4 && file.compare(file.size() - 4, 4, ".png") == 0;
  const std::string svg = png ? file + ".tmp.svg" : file;
  {
    std::ofstream f(svg, std::ios::trunc);
    if (!f) throw UsageError("cannot write '" + svg + "'");
    f << out.str();
    if (!f.good()) throw UsageError("cannot write '" + svg + "'");
  }
  if (png) renderPng(svg, file);
}

}  // namespace chore::cli
