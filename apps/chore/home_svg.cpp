#include "home_svg.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "cli_util.hpp"
#include "params.hpp"

namespace chore::cli {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : c == '"' ? "&quot;" : std::string(1, c);
  return o;
}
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

std::string TopView::open(const std::string& highlight) const {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
    << height << "\" font-family=\"sans-serif\">\n";
  o << "<rect width=\"" << width << "\" height=\"" << height << "\" fill=\"#ffffff\"/>\n";
  if (!home) return o.str();
  for (const auto& b : home->solids)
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
      << "\" fill=\"" << (hl ? "#ff8000" : "#202020") << "\"/><text class=\"label\" x=\"" << num(X(ob.position.x()) + 6) << "\" y=\""
      << num(Y(ob.position.y()) - 5) << "\" font-size=\"11\" fill=\"" << (hl ? "#b05000" : "#202020") << "\">" << esc(ob.name) << "</text>\n";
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

void writeHomePng(const home::Home& h, const std::string& path) {
  const std::string svg = path + ".tmp.svg";
  writeHomeSvg(h, svg);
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

}  // namespace chore::cli
