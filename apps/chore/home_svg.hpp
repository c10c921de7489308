// A home's top view as SVG and PNG (chore home show, the mission report).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "chore/home.hpp"
#include "chore/planner.hpp"

namespace chore::cli {

// A top view of a home in SVG: the solids in grey, each object marked and labelled (the
// highlighted one in orange), a 1 m scale bar and the axes' extent in metres. X and Y map metres
// to the picture; open() writes the header and the home, close() the scale bar and the end, and
// whatever a caller draws goes between them.
struct TopView {
  TopView(const home::Home* h, Eigen::Vector2d lo, Eigen::Vector2d hi, double width_px = 640);
  double X(double x) const { return pad + (x - lo.x()) * scale; }
  double Y(double y) const { return height - pad - 18 - (y - lo.y()) * scale; }
  // the header, and the home: its solids (unless solids is false: a map drawn under it shows
  // the geometry), each object marked and labelled, the dock
  std::string open(const std::string& highlight = "", bool solids = true) const;
  std::string close() const;
  const home::Home* home;
  Eigen::Vector2d lo, hi;
  double width, height, scale, pad = 28;
};
// An arrow (class "heading") from (x, y) [px] along the heading th [rad, world: counterclockwise
// from east], len pixels long.
std::string svgArrow(double x, double y, double th, double len, const char* colour);
// The home's top view as a standalone SVG file, and as PNG (rendered by rsvg-convert).
void writeHomeSvg(const home::Home& h, const std::string& path);
void writeHomePng(const home::Home& h, const std::string& path);

// A map's top view (chore scene show, chore plan base): its occupied cells below the robot's 2 m,
// darker when taller; the home's objects labelled and the dock; a base path with its start and
// goal marked, an arrow for the heading at each and at the path's waypoints; the scale bar and the
// axes' extent. As SVG, or PNG when the file name ends in .png (rsvg-convert).
struct MapDrawing {
  std::vector<Eigen::Vector3d> path;  // waypoints x, y, heading (none: the map alone)
  std::string highlight;              // an object of the home drawn in orange
};
void writeMapView(const planner::Map& m, const home::Home* h, const MapDrawing& d, const std::string& file);

}  // namespace chore::cli
