#include "chore/tool_paths.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <octomap/OcTree.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <thread>
#include <map>
#include <set>

namespace chore::planner {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// Coverage raster over a rectangle [u0, u1] x [v0, v1] in metres, 1 cm cells; a cell remembers
// the lanes that swept it.
struct Raster {
  double u0, v0, cell = 0.01;
  int nu, nv;
  std::vector<uint8_t> valid;             // cells that count (free floor, the surface itself)
  std::vector<std::set<int>> lanes;
  Raster(double u0_, double u1, double v0_, double v1) : u0(u0_), v0(v0_) {
    nu = std::max(1, static_cast<int>(std::round((u1 - u0) / cell)));
    nv = std::max(1, static_cast<int>(std::round((v1 - v0) / cell)));
    valid.assign(static_cast<size_t>(nu) * nv, 1);
    lanes.resize(valid.size());
  }
  void mark(double u, double v, double half_u, double half_v, int lane) {
    const int i0 = std::max(0, static_cast<int>(std::floor((u - half_u - u0) / cell + 1e-9)));
    const int i1 = std::min(nu - 1, static_cast<int>(std::ceil((u + half_u - u0) / cell - 1e-9)) - 1);
    const int j0 = std::max(0, static_cast<int>(std::floor((v - half_v - v0) / cell + 1e-9)));
    const int j1 = std::min(nv - 1, static_cast<int>(std::ceil((v + half_v - v0) / cell - 1e-9)) - 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) lanes[static_cast<size_t>(j) * nu + i].insert(lane);
  }
  bool anyUncovered(double u, double v, double half_u, double half_v) const {
    const int i0 = std::max(0, static_cast<int>(std::floor((u - half_u - u0) / cell + 1e-9)));
    const int i1 = std::min(nu - 1, static_cast<int>(std::ceil((u + half_u - u0) / cell - 1e-9)) - 1);
    const int j0 = std::max(0, static_cast<int>(std::floor((v - half_v - v0) / cell + 1e-9)));
    const int j1 = std::min(nv - 1, static_cast<int>(std::ceil((v + half_v - v0) / cell - 1e-9)) - 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const size_t k = static_cast<size_t>(j) * nu + i;
        if (valid[k] && lanes[k].empty()) return true;
      }
    return false;
  }
  void result(ToolPath& tp) const {
    size_t total = 0, covered = 0, multi = 0;
    for (size_t k = 0; k < valid.size(); ++k) {
      if (!valid[k]) continue;
      ++total;
      if (!lanes[k].empty()) ++covered;
      if (lanes[k].size() >= 2) ++multi;
    }
    tp.area = total * cell * cell;
    tp.coverage = total ? double(covered) / total : 0;
    tp.overlap = covered ? double(multi) / covered : 0;
  }
};

Quaterniond toolOrientation(const Vector3d& x_axis, const Vector3d& z_hint) {
  const Vector3d x = x_axis.normalized();
  Vector3d z = (z_hint - z_hint.dot(x) * x).normalized();
  const Vector3d y = z.cross(x);
  Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return Quaterniond(R).normalized();
}

// Time along the path: the pattern speed, slowed into and out of corners with the
// acceleration limit (at a corner of angle theta the speed is at most speed * cos(theta), at
// rest for 90 degrees and more): a sharp corner taken at speed shakes the arm, and the
// coupling of its inertia pushes the tool into the surface beyond the force limit.
void finish(ToolPath& tp, double speed, double accel) {
  const size_t n = tp.poses.size();
  if (n == 0) return;
  std::vector<double> d(n, 0.0), v(n, speed);
  for (size_t i = 1; i < n; ++i) {
    d[i] = (tp.poses[i].contact - tp.poses[i - 1].contact).norm();
    if (tp.poses[i].in_contact && tp.poses[i - 1].in_contact) tp.length += d[i];
  }
  v[0] = v[n - 1] = 0;
  for (size_t i = 1; i + 1 < n; ++i) {
    const Vector3d a = tp.poses[i].contact - tp.poses[i - 1].contact, b = tp.poses[i + 1].contact - tp.poses[i].contact;
    if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
    const double c = a.normalized().dot(b.normalized());
    if (c < 0.999) v[i] = speed * std::max(0.0, c);
  }
  if (accel > 0 && std::isfinite(accel)) {
    for (size_t i = 1; i < n; ++i) v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2 * accel * d[i]));
    for (size_t i = n - 1; i-- > 0;) v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2 * accel * d[i + 1]));
  } else {
    std::fill(v.begin(), v.end(), speed);
  }
  // the fastest motion over a distance from speed v0 to v1 within the acceleration and vmax
  auto profileTime = [accel](double v0, double v1, double dist, double vmax) {
    const double vp = std::sqrt(accel * dist + 0.5 * (v0 * v0 + v1 * v1));
    return vp <= vmax ? (2 * vp - v0 - v1) / accel
                      : (2 * vmax - v0 - v1) / accel + (dist - (2 * vmax * vmax - v0 * v0 - v1 * v1) / (2 * accel)) / vmax;
  };
  const bool limited = accel > 0 && std::isfinite(accel);
  // A moving base (floor strokes): at most 0.3 m/s and 0.4 rad/s between poses, and slowed into
  // the corners of its own path like the tool. The base steps sideways within a stroke where it
  // cannot stand behind the lane (beside a wall, 0.25 m): a 90-degree turn of the base at full
  // speed jerked the broom into the floor (11.3-11.5 N against its 10 N limit at every such turn).
  constexpr double kBaseSpeed = 0.3, kTouchSpeed = 0.075;
  bool moving_base = limited;
  for (size_t i = 0; i < n && moving_base; ++i) moving_base = tp.poses[i].base.allFinite();
  std::vector<double> db(n, 0.0), vb(n, kBaseSpeed);
  if (moving_base) {
    for (size_t i = 1; i < n; ++i) db[i] = (tp.poses[i].base - tp.poses[i - 1].base).head<2>().norm();
    vb[0] = vb[n - 1] = 0;
    Eigen::Vector2d dir = Eigen::Vector2d::Zero();  // the base's last direction of travel
    for (size_t i = 1; i + 1 < n; ++i) {
      const Eigen::Vector2d a = (tp.poses[i].base - tp.poses[i - 1].base).head<2>(), b = (tp.poses[i + 1].base - tp.poses[i].base).head<2>();
      if (a.norm() > 1e-9) dir = a.normalized();
      if (b.norm() < 1e-9 || dir.isZero()) continue;
      const double c = dir.dot(b.normalized());
      if (c < 0.999) vb[i] = kBaseSpeed * std::max(0.0, c);
    }
    for (size_t i = 1; i < n; ++i) vb[i] = std::min(vb[i], std::sqrt(vb[i - 1] * vb[i - 1] + 2 * accel * db[i]));
    for (size_t i = n - 1; i-- > 0;) vb[i] = std::min(vb[i], std::sqrt(vb[i + 1] * vb[i + 1] + 2 * accel * db[i + 1]));
  }
  double t = 0;
  tp.poses[0].t = 0;
  for (size_t i = 1; i < n; ++i) {
    const double vm = 0.5 * (v[i - 1] + v[i]);
    double dt = vm > 1e-9 ? d[i] / vm : INFINITY;
    if (limited) {
      // at most the fastest profile from v[i-1] to v[i] within the acceleration and the speed
      // (two slow poses around a shallow corner would otherwise crawl at their speed between them)
      dt = std::min(dt, profileTime(v[i - 1], v[i], d[i], speed));
    }
    if (!std::isfinite(dt)) dt = d[i] / speed;
    const Vector3d dbase = tp.poses[i].base - tp.poses[i - 1].base;
    if (dbase.allFinite()) dt = std::max({dt, dbase.head<2>().norm() / kBaseSpeed, std::abs(std::remainder(dbase.z(), 2 * M_PI)) / 0.4});
    if (moving_base) dt = std::max(dt, profileTime(vb[i - 1], vb[i], db[i], kBaseSpeed));
    // a touch-down (from a pose off the surface to one on it): the reference, which lies behind
    // the surface, at most kTouchSpeed (a stroke's start lowered the broom's reference through
    // the floor at 0.11-0.15 m/s, and the force overshot its 10 N limit by up to 1.4 N)
    if (!tp.poses[i - 1].in_contact && tp.poses[i].in_contact)
      dt = std::max(dt, (tp.poses[i].reference - tp.poses[i - 1].reference).norm() / kTouchSpeed);
    t += dt;
    tp.poses[i].t = t;
  }
  tp.duration = t;
}

}  // namespace

ToolPath windowMeander(const Surface& win, const PatternParams& p) {
  ToolPath tp;
  tp.pattern = "meander";
  const Vector3d n = win.normal.normalized(), V = Vector3d::UnitZ(), U = V.cross(n).normalized();
  const double W = win.size.x(), H = win.size.y(), w = p.footprint.x(), l = p.footprint.y();
  const Quaterniond q = toolOrientation(-n, V);
  const int lanes = std::max(1, static_cast<int>(std::ceil((H - w) / p.lane_spacing - 1e-9)) + 1);
  const double s = lanes > 1 ? (H - w) / (lanes - 1) : 0;
  Raster r(-W / 2, W / 2, -H / 2, H / 2);
  const double step = 0.01;
  auto add = [&](double u, double v, int lane) {
    ToolPose tpz;
    tpz.contact = win.center + u * U + v * V;
    tpz.reference = tpz.contact - p.reference_offset * n;
    tpz.q = q;
    tpz.lane = lane;
    tp.poses.push_back(tpz);
    r.mark(u, v, l / 2, w / 2, lane);
  };
  for (int k = 0; k < lanes; ++k) {
    const double v = H / 2 - w / 2 - k * s;
    const double ua = -W / 2 + l / 2, ub = W / 2 - l / 2;
    const bool fwd = k % 2 == 0;
    const int n_u = std::max(1, static_cast<int>(std::ceil((ub - ua) / step)));
    for (int i = 0; i <= n_u; ++i) {
      const double f = double(i) / n_u;
      add(fwd ? ua + f * (ub - ua) : ub - f * (ub - ua), v, k);
    }
    if (k + 1 < lanes) {  // down to the next lane at the end, still in contact
      const int n_v = std::max(1, static_cast<int>(std::ceil(s / step)));
      for (int i = 1; i < n_v; ++i) add(fwd ? ub : ua, v - s * i / n_v, k);
    }
  }
  r.result(tp);
  finish(tp, p.speed, p.acceleration);
  return tp;
}

ToolPath windowPanels(const Surface& win, const PatternParams& p, int n) {
  ToolPath all;
  all.pattern = "meander in " + std::to_string(n) + " panels";
  const Vector3d nrm = win.normal.normalized(), V = Vector3d::UnitZ(), U = V.cross(nrm).normalized();
  const double W = win.size.x(), H = win.size.y(), w = p.footprint.x(), l = p.footprint.y();
  const double ov = std::max(0.05, p.overlap * w);
  const double Wp = (W + (n - 1) * ov) / n;
  Raster r(-W / 2, W / 2, -H / 2, H / 2);
  int lane0 = 0;
  for (int i = 0; i < n; ++i) {
    Surface s = win;
    s.size.x() = Wp;
    s.center = win.center + (-W / 2 + Wp / 2 + i * (Wp - ov)) * U;
    ToolPath tp = windowMeander(s, p);
    for (ToolPose& pz : tp.poses) {
      pz.panel = i;
      pz.lane += lane0;
      const Vector3d d = pz.contact - win.center;
      r.mark(d.dot(U), d.dot(V), l / 2, w / 2, pz.lane);
      all.poses.push_back(pz);
    }
    lane0 = all.poses.empty() ? 0 : all.poses.back().lane + 1;
  }
  r.result(all);
  finish(all, p.speed, p.acceleration);
  return all;
}

ToolPath mugCircles(const Surface& mug, const PatternParams& p) {
  ToolPath tp;
  tp.pattern = "circles";
  const double R = mug.size.x() / 2 - 0.005;         // inner wall
  const double rb = p.footprint.x() / 2;             // brush radius
  const double rc = std::max(0.0, R - rb);           // brush centre circle
  const double top = mug.center.z() + mug.size.z() / 2 - rb, bottom = mug.center.z() - mug.size.z() / 2 + 0.01 + rb;
  // the brush points down, its other axis to the right of a robot facing +y; placeBase turns it
  // to the side the robot stands on
  const Quaterniond q = toolOrientation(-Vector3d::UnitZ(), Vector3d::UnitX());
  tp.facing = M_PI / 2;
  const double circ = 2 * M_PI * R, depth = mug.size.z() - 0.01;
  Raster r(0, circ, 0, depth);  // the unrolled inner wall
  const double pitch = p.lane_spacing;               // descent per turn
  const int turns = std::max(1, static_cast<int>(std::ceil((top - bottom) / pitch))) + 1;
  const int per_turn = std::max(12, static_cast<int>(std::ceil(2 * M_PI * std::max(rc, 0.01) / 0.005)));
  for (int k = 0; k <= turns * per_turn; ++k) {
    const double phi = 2 * M_PI * k / per_turn;
    const double z = std::max(bottom, top - pitch * k / per_turn);
    const Vector3d radial(std::cos(phi), std::sin(phi), 0);
    ToolPose tpz;
    tpz.contact = Vector3d(mug.center.x(), mug.center.y(), z) + rc * radial;
    tpz.reference = tpz.contact + p.reference_offset * radial;  // beyond the wall
    tpz.q = q;
    tpz.lane = k / per_turn;
    tp.poses.push_back(tpz);
    const double u = std::fmod(phi, 2 * M_PI) * R, v = z - (mug.center.z() - mug.size.z() / 2 + 0.01);
    // the brush touches the wall over its length along the circumference and its width in depth
    for (double du : {-circ, 0.0, circ}) r.mark(u + du, v, p.footprint.y() / 2, rb, tpz.lane);
  }
  r.result(tp);
  finish(tp, p.speed, p.acceleration);
  return tp;
}

ToolPath floorStrokes(const Surface& floor, const PatternParams& p, const Map& map, const CollisionChecker& platform,
                      const std::function<bool(const Vector3d&, const ToolPose&)>& accept,
                      const std::function<bool(const Vector3d&)>& start_ok) {
  ToolPath tp;
  tp.pattern = "strokes";
  const Vector2d lo = floor.center.head<2>() - floor.size.head<2>() / 2, hi = floor.center.head<2>() + floor.size.head<2>() / 2;
  const double w = p.footprint.x(), l = p.footprint.y(), step = 0.02;
  Raster r(lo.x(), hi.x(), lo.y(), hi.y());
  // free and seen: in a scanned map the floor inside a piece of furniture whose top the scan
  // missed is unknown, and no floor to sweep
  auto freeCell = [&](const Vector2d& c) { return !map.columnOccupied(c.x(), c.y(), 0.0, 0.4) && map.floorKnown(c.x(), c.y()); };
  for (int j = 0; j < r.nv; ++j)
    for (int i = 0; i < r.nu; ++i)
      r.valid[static_cast<size_t>(j) * r.nu + i] = freeCell(Vector2d(lo.x() + (i + 0.5) * r.cell, lo.y() + (j + 0.5) * r.cell));
  // the broom leans toward the robot: the head is tool_reach ahead of the hand, the base stands
  // 0.55 m behind the hand
  const double reach = p.tool_reach + 0.55;
  int lane = 0;
  // A lifted move between two poses: the base pose and the tool pose relative to the base are
  // interpolated (the tool turns with the base; a world-linear tool path while the base turns
  // half round would leave the arm's workspace), one pose per 0.25 rad or 0.1 m of the base.
  // Where the straight move is blocked (a base pose on it collides, the head's way from pose to
  // pose crosses furniture, or the arm cannot hold the tool there clear of it: accept), the head
  // goes over at 55 cm (over the coffee table), then in two stages at 10 cm (tool first, or base
  // first), then sideways round the furniture at 10 cm, then the base round by an OMPL path
  // (seeded), at 10 cm and at 55 cm, all with both ends of the head clear; false when all are
  // blocked (the stroke is then left out: later passes come from other sides).
  // The broom's head clear of the furniture while it moves lifted between strokes (the IK checks
  // the arm, not the tool: a straight move at 10 cm went through the coffee table)
  // The whole head is checked, its centre and its two ends (the head is w wide along the tool's
  // y axis): coming down from 55 cm beside the coffee table, a head whose centre was clear set
  // its end on the table's edge (22 N), and where a lane is cut by furniture, a move between its
  // runs checked by the centre alone below 30 cm took the head's end along the coffee table's
  // side (12.65 N at its corner). Until the OMPL round checked the ends too, that centre-only
  // fallback was what kept the first round's coverage (planned 86-92 % without it; with the
  // second round of passes and the OMPL round, the default plan 94.1 -> 92.6 %, seeds 1-7
  // 92.4-95.7 -> 92.6-95.5 %, and no head end in the map on any move, 77 points before).
  // Above the low lift (10 cm) with the clearance sideways: the head lags its reference by a few
  // cm on a lifted move, and one coming down beside a low table's edge from above its top set
  // itself on the edge (11 N). Not at or below it: a stroke's poses on the floor come as near
  // furniture as the free cells let them, and the head is lifted from there and lowered there
  // (with the clearance at 10 cm, a stroke ending beside the tool storage could not be left, and
  // every later transfer began from it: 3 % coverage).
  const double hc = p.head_clearance;
  auto pointFree = [&](const Vector3d& c) {
    const double m = c.z() > 0.15 ? hc : 0.0;
    return !map.columnsOccupied(c.x() - m, c.y() - m, c.x() + m, c.y() + m, std::max(0.0, c.z() - 0.05), c.z() + 0.05);
  };
  auto headFree = [&](const Vector3d& c, const Quaterniond& q) {
    if (!pointFree(c)) return false;
    const Vector3d half = 0.5 * w * (q * Vector3d::UnitY());
    return pointFree(c + half) && pointFree(c - half);
  };
  auto toolFree = [&](const ToolPose& m) { return headFree(m.contact, m.q); };
  int relocations = 0;
  // [m] the head over low furniture: 10 cm over the highest top of an obstacle on the floor area
  // that ends below 0.75 m (a coffee table; what rises higher the head goes round); 0.3 m where
  // there is none
  const double kHighLift = [&] {
    const double res = map.resolution();
    double top = 0.2;
    for (double x = lo.x() + 0.5 * res; x < hi.x(); x += res)
      for (double y = lo.y() + 0.5 * res; y < hi.y(); y += res) {
        if (!map.columnOccupied(x, y, 0.0, 0.75) || map.columnOccupied(x, y, 0.75, 0.75 + res)) continue;
        double z = 0.75;  // the column's top: the highest occupied layer below 0.75 m
        while (z > res && !map.columnOccupied(x, y, z - res, z)) z -= res;
        top = std::max(top, z);
      }
    return top + 0.1;
  }();
  // the straight move between two samples of a lifted move, as the controller follows it: its
  // points every 1 cm (the samples can lie 25 cm apart where the base turns, the tool 1-1.5 m
  // from it: such a move went through a 10 cm wall between two free samples)
  // (the head's orientation on it: q, the pose's at its end)
  auto segmentFree = [&](const Vector3d& a, const Vector3d& b, const Quaterniond& q) {
    const int n = static_cast<int>(std::ceil((b - a).norm() / 0.01));
    for (int i = 1; i < n; ++i)
      if (!headFree(a + (b - a) * (double(i) / n), q)) return false;
    return true;
  };
  auto transfer = [&](const ToolPose& from, const ToolPose& to, std::vector<ToolPose>& out) {
    auto rel = [](const ToolPose& x, Vector3d& pr, Quaterniond& qr) {
      const Quaterniond Rz(Eigen::AngleAxisd(x.base.z(), Vector3d::UnitZ()));
      pr = Rz.conjugate() * (x.contact - Vector3d(x.base.x(), x.base.y(), 0));
      qr = Rz.conjugate() * x.q;
    };
    Vector3d p0, p1;
    Quaterniond q0, q1;
    rel(from, p0, q0);
    rel(to, p1, q1);
    // one lifted pose of the move: the base there, the tool's pose relative to it by the
    // fraction s of the way from the first relative pose to the last; false where it is blocked
    // (shifted by the world offset dw: the detour round furniture below)
    auto place = [&](const Vector3d& base, double s, const Vector3d& dw = Vector3d::Zero()) {
      ToolPose m = to;
      m.in_contact = false;
      m.base = base;
      const Quaterniond Rz(Eigen::AngleAxisd(m.base.z(), Vector3d::UnitZ()));
      m.contact = m.reference = Vector3d(m.base.x(), m.base.y(), 0) + Rz * (p0 + s * (p1 - p0)) + dw;
      m.q = Rz * q0.slerp(s, q1);
      if (!platform.free(m.base) || !toolFree(m) || !segmentFree(out.empty() ? from.contact : out.back().contact, m.contact, m.q) ||
          (accept && !accept(m.base, m)))
        return false;
      out.push_back(m);
      return true;
    };
    // along base waypoints: the tool's relative pose by the fraction of the way, lifted to at
    // least lift (10 cm; over low furniture higher)
    auto along = [&](const std::vector<Vector3d>& bases, double lift) {
      out.clear();
      p0.z() = std::max(from.contact.z(), lift), p1.z() = std::max(to.contact.z(), lift);
      std::vector<double> len(bases.size(), 0.0);
      for (size_t k = 1; k < bases.size(); ++k)
        len[k] = len[k - 1] + (bases[k] - bases[k - 1]).head<2>().norm() + 0.3 * std::abs(std::remainder(bases[k].z() - bases[k - 1].z(), 2 * M_PI));
      for (size_t k = 0; k + 1 < bases.size(); ++k) {
        const Vector3d &b0 = bases[k], &b1 = bases[k + 1];
        const double dth = std::remainder(b1.z() - b0.z(), 2 * M_PI);
        const int n = std::max(1, static_cast<int>(std::ceil(std::max(std::abs(dth) / 0.25, (b1 - b0).head<2>().norm() / 0.1))));
        for (int i = k == 0 ? 1 : 0; i < n; ++i) {
          const double u = double(i) / n;
          Vector3d b;
          b.head<2>() = b0.head<2>() + u * (b1 - b0).head<2>();
          b.z() = b0.z() + u * dth;
          const double s = len.back() > 0 ? (len[k] + u * (len[k + 1] - len[k])) / len.back() : 1.0;
          if (!place(b, s)) return false;
        }
      }
      return segmentFree(out.empty() ? from.contact : out.back().contact, to.contact, to.q);
    };
    // the same move in two stages, where both at once is blocked: the tool to its new pose
    // over the standing base, then the base (or the base first). Beside a wall, with the head
    // to the left of the base, the torso twists toward it and a sideways step swings the left
    // arm into the wall; the head first brought in front of the base untwists the torso.
    auto staged = [&](bool tool_first, double lift) {
      out.clear();
      p0.z() = std::max(from.contact.z(), lift), p1.z() = std::max(to.contact.z(), lift);
      const Vector3d &b0 = from.base, &b1 = to.base;
      const double dth = std::remainder(b1.z() - b0.z(), 2 * M_PI);
      const int nb = std::max(1, static_cast<int>(std::ceil(std::max(std::abs(dth) / 0.25, (b1 - b0).head<2>().norm() / 0.1))));
      const int nt = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / 0.1)));
      auto baseAt = [&](double u) {
        Vector3d b;
        b.head<2>() = b0.head<2>() + u * (b1 - b0).head<2>();
        b.z() = b0.z() + u * dth;
        return b;
      };
      if (tool_first) {
        for (int i = 1; i <= nt; ++i)
          if (!place(b0, double(i) / nt)) return false;
        for (int i = 1; i < nb; ++i)
          if (!place(baseAt(double(i) / nb), 1.0)) return false;
      } else {
        for (int i = 1; i <= nb; ++i)
          if (!place(baseAt(double(i) / nb), 0.0)) return false;
        for (int i = 1; i < nt; ++i)
          if (!place(b1, double(i) / nt)) return false;
      }
      return segmentFree(out.empty() ? from.contact : out.back().contact, to.contact, to.q);
    };
    // round furniture at 10 cm: the head first sideways by d (perpendicular to its way), then
    // along with the base, then back, every pose with the head's ends clear
    auto detour = [&](double d) {
      out.clear();
      p0.z() = std::max(from.contact.z(), 0.1), p1.z() = std::max(to.contact.z(), 0.1);
      Vector3d way = to.contact - from.contact;
      way.z() = 0;
      if (way.norm() < 0.05) return false;
      const Vector3d side = d * Vector3d(-way.y(), way.x(), 0).normalized();
      const int ns = std::max(1, static_cast<int>(std::ceil(std::abs(d) / 0.05)));
      for (int i = 1; i <= ns; ++i)
        if (!place(from.base, 0.0, side * (double(i) / ns))) return false;
      const Vector3d &b0 = from.base, &b1 = to.base;
      const double dth = std::remainder(b1.z() - b0.z(), 2 * M_PI);
      const int n = std::max(1, static_cast<int>(std::ceil(std::max(std::abs(dth) / 0.25, std::max((b1 - b0).head<2>().norm(), way.norm()) / 0.1))));
      for (int i = 1; i <= n; ++i) {
        const double u = double(i) / n;
        Vector3d b;
        b.head<2>() = b0.head<2>() + u * (b1 - b0).head<2>();
        b.z() = b0.z() + u * dth;
        if (!place(b, u, side)) return false;
      }
      for (int i = ns - 1; i >= 1; --i)
        if (!place(to.base, 1.0, side * (double(i) / ns))) return false;
      return segmentFree(out.back().contact, to.contact, to.q);
    };
    for (double lift : {0.1, kHighLift})
      if (along({from.base, to.base}, lift)) return true;
    for (bool tool_first : {true, false})
      if (staged(tool_first, 0.1)) return true;
    for (double d : {0.15, -0.15, 0.3, -0.3})
      if (detour(d)) return true;
    // (up to three base paths: the platform's path does not know the broom ahead of it, and the
    // next one OMPL finds may leave it room; one alone left 85-94 % of one home's floor planned,
    // by the seed)
    BasePlanRequest req;
    req.start = from.base, req.goal = to.base;
    req.time_limit = 1.0;
    req.max_iterations = 20000;
    for (int attempt = 0; attempt < 3; ++attempt) {
      const BasePlan bp = planBase(platform, req, 1000 + static_cast<unsigned>(relocations));
      if (!bp.success) break;
      ++relocations;
      std::vector<Vector3d> bases = bp.path;
      bases.front() = from.base, bases.back() = to.base;
      for (double lift : {0.1, kHighLift})
        if (along(bases, lift)) return true;
    }
    out.clear();
    return false;
  };
  std::vector<ToolPose> via;
  // A stroke that ends where the head cannot be lifted and moved on (in a corner beside a tall
  // piece of furniture, its ends against it) would hold every later transfer, which all start
  // from its last pose (a first stroke ending beside the tool storage left the plan at 4 %
  // coverage): its end is given up, 10, 25 and 50 cm back along it, and the move starts from
  // there. The poses given up leave the coverage raster (the lane's cells are marked anew from
  // the poses it keeps).
  auto markPose = [&](const ToolPose& pz, int ln) {
    const Vector3d x = pz.q * Vector3d::UnitX();
    if (std::abs(x.x()) >= std::abs(x.y()))
      r.mark(pz.contact.x(), pz.contact.y(), l / 2, w / 2, ln);
    else
      r.mark(pz.contact.x(), pz.contact.y(), w / 2, l / 2, ln);
  };
  // after poses of lane ln left the path: its cells are marked anew from the poses it keeps
  // (all its strokes: a lane's run may hold several)
  auto remarkLane = [&](int ln) {
    for (auto& cell : r.lanes) cell.erase(ln);
    for (const auto& kept : tp.poses)
      if (kept.in_contact && kept.lane == ln) markPose(kept, ln);
  };
  // The path's first stroke, where no transfer leaves it at all (begun in a corner the base can
  // leave only the way a drive would, the head behind furniture), is given up whole: the path
  // then begins at the next stroke, which the drive takes the robot to.
  auto leaveEarlier = [&](const ToolPose& to) {
    if (tp.poses.empty() || !tp.poses.back().in_contact) return false;
    const int ln = tp.poses.back().lane;
    size_t first = tp.poses.size();  // the stroke's first pose in contact
    while (first > 0 && tp.poses[first - 1].in_contact && tp.poses[first - 1].lane == ln) --first;
    size_t last_tried = tp.poses.size() - 1;
    for (double back : {0.1, 0.25, 0.5, double(INFINITY)}) {
      size_t k = tp.poses.size() - 1;
      while (k > first && (tp.poses[k].contact - tp.poses.back().contact).norm() < back) --k;
      if (k < first + 2) k = first + 2;  // three poses at least (below: no shorter strokes)
      if (k >= last_tried) continue;
      last_tried = k;
      if (!transfer(tp.poses[k], to, via)) continue;
      tp.poses.resize(k + 1);
      remarkLane(ln);
      return true;
    }
    if (first > 1) return false;
    tp.poses.clear();
    remarkLane(ln);
    via.clear();
    return true;
  };
  // Passes of parallel lanes, back and forth (boustrophedon) with the base always on the same
  // side of the broom and facing the same way, so between lanes it only steps sideways: along x
  // with the base west of the broom (it cannot reach the floor within a base length of the west
  // wall), then with the base east of it, then lanes along y the same way, and lanes shifted by
  // half the spacing; every pass after the first keeps only the poses over floor that the earlier
  // ones missed (strokes along y reach between furniture and walls where strokes along x cannot).
  // A second round of the same passes with the lanes shifted by a quarter and three quarters of
  // the spacing reaches strips the first left between furniture and walls (the default plan
  // 92.3 -> 94.3 %, missions 90.6-93.0 -> 92.4-95.7 % for seeds 1-7, 25 % more simulated time;
  // then with the centre-only moves below 30 cm in the first round).
  for (int pass = 0; pass < 4; ++pass)  // round 0: x, y; round 1: x, y
    for (double shift : pass < 2 ? std::array<double, 2>{0.0, 0.5} : std::array<double, 2>{0.25, 0.75})
      for (double sd : {-1.0, 1.0}) {  // the base's side of the broom along the lanes
        const int round = pass / 2, axis = pass % 2;
        const int a = axis, b = 1 - axis;  // along, across
        const Vector2d ea = Vector2d::Unit(a), eb = Vector2d::Unit(b);
        const double span = hi[b] - lo[b];
        const int nlanes = std::max(1, static_cast<int>(std::ceil((span - w) / p.lane_spacing - 1e-9)) + 1);
        const double s = nlanes > 1 ? (span - w) / (nlanes - 1) : 0;
        const bool extra = round > 0 || axis > 0 || shift > 0 || sd > 0;
        auto bandFree = [&](double u, double v) {
          for (double dv = -w / 2; dv <= w / 2 + 1e-9; dv += 0.025) {
            const double vv = std::clamp(v + dv, lo[b] + 1e-6, hi[b] - 1e-6);
            if (!freeCell(u * ea + vv * eb)) return false;
          }
          return freeCell((u - l / 2) * ea + v * eb) && freeCell((u + l / 2) * ea + v * eb);
        };
        const Vector2d face = -sd * ea;  // the base faces the broom, the tool points that way
        const double heading = std::atan2(face.y(), face.x());
        // Table 7.1's frame: x along the stroke direction the base faces, z up (the tool's
        // tcp_offset takes the handle from the hand down to the head)
        const Quaterniond q = toolOrientation(Vector3d(face.x(), face.y(), 0.0), Vector3d::UnitZ());
        int stroke_dir = 1;
        for (int k = 0; k < nlanes; ++k) {
          if (k + shift > nlanes - 1) continue;
          const double v = lo[b] + w / 2 + (k + shift) * s;
          std::vector<std::pair<double, double>> runs;  // free stretches of the lane
          double start = NAN;
          for (double u = lo[a] + l / 2; u <= hi[a] - l / 2 + 1e-9; u += step) {
            const bool f = bandFree(u, v), last = u + step > hi[a] - l / 2 + 1e-9;
            if (f && std::isnan(start)) start = u;
            if ((!f || last) && !std::isnan(start)) {
              runs.emplace_back(start, f ? u : u - step);
              start = NAN;
            }
          }
          if (stroke_dir < 0) {
            std::reverse(runs.begin(), runs.end());
            for (auto& [ra, rb] : runs) std::swap(ra, rb);
          }
          const size_t before = tp.poses.size();
          for (const auto& [from, to] : runs) {
            const int n = std::max(1, static_cast<int>(std::ceil(std::abs(to - from) / step)));
            bool first = true;
            // A stroke of fewer than three poses on the floor (under 4 cm) is left out with the
            // move to it: it sweeps next to nothing, and lifting the broom again straight after
            // touching down while the base stepped on held the head back; in two homes the right
            // wrist then went down to the floor (self-collision). The cells it marked leave the
            // raster (its lane's kept poses mark them anew), so a later pass may take them.
            size_t stroke_begin = 0, stroke_first_contact = 0;
            auto endStroke = [&]() {
              if (!first && tp.poses.size() - stroke_first_contact < 3) {
                tp.poses.resize(stroke_begin);
                remarkLane(lane);
              }
              first = true;
            };
            for (int i = 0; i <= n; ++i) {
              const double u = from + (to - from) * i / n;
              const Vector2d head = u * ea + v * eb;
              if (extra && !r.anyUncovered(head.x(), head.y(), (a == 0 ? l : w) / 2, (a == 0 ? w : l) / 2)) {
                endStroke();
                continue;
              }
              ToolPose tpz;
              tpz.contact = Vector3d(head.x(), head.y(), 0.0);
              tpz.reference = tpz.contact - p.reference_offset * Vector3d::UnitZ();
              tpz.lane = lane;
              tpz.q = q;
              // near walls and furniture the base may stand beside the lane: the head then lies to
              // the robot's right (the right hand holds the broom) up to 0.45 m, to its left at
              // most 0.25 m (further, the right arm reaches across the body, the torso twists and
              // the end-stop and self-collision levels take over)
              bool found = false;
              const Vector2d left(-face.y(), face.x());
              for (double side : {0.0, -0.25, 0.25, -0.45}) {
                const double lat = -side / eb.dot(left);
                const Vector2d bxy = head + sd * reach * ea + lat * eb;
                const Vector3d base(bxy.x(), bxy.y(), heading);
                if (!platform.free(base)) continue;
                if (tp.poses.empty() && start_ok && !start_ok(base)) continue;
                tpz.base = base;
                if (accept && !accept(base, tpz)) continue;
                found = true;
                break;
              }
              if (!found) {
                endStroke();
                continue;
              }
              if (first) {  // lowered onto the floor at the start of a stroke
                ToolPose lifted = tpz;
                lifted.in_contact = false;
                lifted.contact.z() = lifted.reference.z() = 0.1;
                // no way there from the last pose: the rest of this stroke is left out (later
                // passes come from other sides)
                if (!tp.poses.empty() && !transfer(tp.poses.back(), lifted, via) && !leaveEarlier(lifted)) break;
                stroke_begin = tp.poses.size();
                tp.poses.insert(tp.poses.end(), via.begin(), via.end());
                tp.poses.push_back(lifted);
                stroke_first_contact = tp.poses.size();
                first = false;
              }
              tp.poses.push_back(tpz);
              markPose(tpz, lane);  // (its x axis runs along the pass: the head's length across it)
            }
            endStroke();
            ++lane;
          }
          if (tp.poses.size() > before) stroke_dir = -stroke_dir;
        }
      }
  r.result(tp);
  finish(tp, p.speed, p.acceleration);
  return tp;
}

// ---------------------------------------------------------------------------------------------
ArmIk::ArmIk(const Model& model, const Vector3d& tool_tip, const Quaterniond& tool_rot) : model_(model) {
  const int tcp = model_.frameId("right_tcp");
  if (tcp < 0) throw PlannerError(PlannerError::Input, "the robot model has no right_tcp frame");
  Frame f = model_.frames[tcp];
  f.name = "right_tool";
  f.placement.r += f.placement.E.transpose() * tool_tip;
  f.placement.E = tool_rot.normalized().toRotationMatrix().transpose() * f.placement.E;  // as the controller's tool frame
  model_.frames.push_back(f);
  frame_ = model_.frameId("right_tool");
  tcp_ = tcp;
  for (const char* n : {"torso_1", "torso_2", "torso_3"}) coords_.push_back(model_.coordId(n));
  for (int i = 1; i <= 7; ++i) coords_.push_back(model_.coordId("right_arm_" + std::to_string(i)));
  for (int c : coords_)
    if (c < 0) throw PlannerError(PlannerError::Input, "the robot model lacks the torso or right-arm joints");
  const VectorX h = home();
  for (int k = 0; k < 10; ++k) home_[k] = h[coords_[k]];
  data_ = std::make_shared<Data>(model_);
  path_ = kinematicPath(model_, model_.frames[frame_].body);
  t2_ = model_.coordId("torso_2");
  t3_ = model_.coordId("torso_3");
}

void ArmIk::setRest(const VectorX& q) {
  for (int k = 0; k < 10; ++k) home_[k] = q[coords_[k]];
}

ArmIk ArmIk::clone() const {
  ArmIk c = *this;
  c.data_ = std::make_shared<Data>(model_);
  return c;
}

Vector3d ArmIk::framePoint(int frame, const Vector3d& base, const VectorX& q0) const {
  Data& d = *data_;
  VectorX q = q0;
  q.head<3>() = base;
  forwardKinematics(model_, d, q);
  Matrix3d R;
  Vector3d x;
  framePose(model_, d, frame, R, x);
  return x;
}

Vector3d ArmIk::toolPoint(const Vector3d& base, const VectorX& q) const { return framePoint(frame_, base, q); }
Vector3d ArmIk::gripPoint(const Vector3d& base, const VectorX& q) const { return framePoint(tcp_, base, q); }

bool shaftFree(const Map& map, const Vector3d& a, const Vector3d& b, double radius, double end_free) {
  const double len = (b - a).norm();
  if (len <= end_free) return true;
  const Vector3d e = (b - a) / len;
  const double step = std::max(0.01, std::min(radius, 0.5 * map.resolution()));
  const int n = static_cast<int>(std::ceil((len - end_free) / step));
  for (int i = 0; i <= n; ++i) {
    const Vector3d c = a + std::min(len - end_free, i * step) * e;
    if (map.columnsOccupied(c.x() - radius, c.y() - radius, c.x() + radius, c.y() + radius, std::max(0.0, c.z() - radius), c.z() + radius))
      return false;
  }
  return true;
}

VectorX ArmIk::home() const {
  VectorX q = VectorX::Zero(model_.nq);
  const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
  q[model_.coordId("torso_2")] = 0.15;
  q[model_.coordId("torso_3")] = 0.30;
  const double mirror[7] = {-1, 1, -1, 1, -1, 1, -1};
  for (int i = 0; i < 7; ++i) {
    q[coords_[3 + i]] = arm[i];
    // the left arm in its home posture (mirrored), as the executive holds it: the volume checks see it
    const int c = model_.coordId("left_arm_" + std::to_string(i + 1));
    if (c >= 0 && left_home_) q[c] = mirror[i] * arm[i];
  }

  return q;
}

IkResult ArmIk::solve(const Vector3d& base, const Vector3d& p, const Quaterniond& qd, const VectorX& seed) const {
  Data& d = *data_;
  VectorX q = seed;
  q.head<3>() = base;
  const Matrix3d Rd = qd.toRotationMatrix();
  MatrixX J(6, model_.nq);
  Eigen::Matrix<double, 6, 10> Js;
  IkResult res;
  double err_25 = INFINITY;  // position error 25 iterations ago
  auto limits = [&](int c, double& lo, double& hi) {
    lo = model_.lower[c] + 0.01;
    hi = model_.upper[c] - 0.01;
    if (c == t3_) {  // Table 3.2: q_t3 in [max(0, -q_t2), min(135 deg, 135 deg - q_t2)]
      const double t2 = q[t2_];
      lo = std::max(lo, std::max(0.0, -t2));
      hi = std::min(hi, std::min(2.356, 2.356 - t2));
    }
  };
  for (int it = 0; it < 150; ++it) {
    forwardKinematicsPath(model_, d, q, path_);
    Matrix3d R;
    Vector3d x;
    framePose(model_, d, frame_, R, x);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = p - x;
    const Eigen::AngleAxisd aa(Rd * R.transpose());
    e.tail<3>() = aa.axis() * aa.angle();
    res.pos_err = e.head<3>().norm();
    res.rot_err = std::abs(aa.angle());
    if (res.pos_err < 1e-3 && res.rot_err < 5e-3 && it > 10) break;
    // stalled far from the target (out of reach, or held by the joint limits): no better in the
    // last 25 iterations by 1 % of the error
    if (it % 25 == 0) {
      if (it > 0 && res.pos_err > 0.02 && res.pos_err > 0.99 * err_25) break;
      err_25 = res.pos_err;
    }
    frameJacobian(model_, d, frame_, J);
    for (int k = 0; k < 10; ++k) Js.col(k) = J.col(coords_[k]);
    if (torso_fixed_) Js.leftCols<3>().setZero();
    const double lambda = 0.05;
    // (lazy: coefficient-wise products, these are too small for the blocked kernels)
    const Eigen::Matrix<double, 6, 6> A = Js.lazyProduct(Js.transpose()) + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
    Eigen::Matrix<double, 10, 1> dq = Js.transpose().lazyProduct(ldlt.solve(e));
    // in the null space of the task, drift toward the home posture: it keeps the joints away
    // from their limits, which is the reachability margin
    Eigen::Matrix<double, 10, 1> z;
    for (int k = 0; k < 10; ++k) z[k] = torso_fixed_ && k < 3 ? 0.0 : 0.2 * (home_[k] - q[coords_[k]]);
    const Eigen::Matrix<double, 6, 1> Jz = Js.lazyProduct(z);
    dq += z - Js.transpose().lazyProduct(ldlt.solve(Jz));
    const double mx = dq.cwiseAbs().maxCoeff();
    if (mx > 0.3) dq *= 0.3 / mx;
    for (int k = 0; k < 10; ++k) {
      const int c = coords_[k];
      double lo, hi;
      limits(c, lo, hi);
      q[c] = std::clamp(q[c] + dq[k], lo, hi);
    }
  }
  res.limit_margin = INFINITY;
  for (int c : coords_) {
    double lo, hi;
    limits(c, lo, hi);
    res.limit_margin = std::min(res.limit_margin, std::min(q[c] - lo, hi - q[c]) + 0.01);
  }
  res.ok = res.pos_err < 5e-3 && res.rot_err < 0.02;
  res.q = q;
  return res;
}

struct VolumeChecker::Impl {
  const Model& model;
  const Map& map;
  std::shared_ptr<fcl::OcTree<double>> tree;
  std::unique_ptr<fcl::CollisionObject<double>> tree_obj;
  struct Vol {
    const Volume* v;
    std::unique_ptr<fcl::CollisionObject<double>> obj;
    double pad = 0;  // extra radius [m]
  };
  std::vector<Vol> vols;
  mutable std::string last;
  std::unique_ptr<Data> data;  // workspace of free() (one thread)
  Impl(const Model& m, const Map& mp, const Options& o) : model(m), map(mp), data(std::make_unique<Data>(m)) {
    tree = std::make_shared<fcl::OcTree<double>>(mp.sharedOctree());
    tree->setOccupancyThres(mp.octree().getOccupancyThres());
    tree_obj = std::make_unique<fcl::CollisionObject<double>>(tree);
    for (const auto& v : m.volumes) {
      if (v.body < 0 || m.body_name[v.body] == "base_link") continue;
      if (!o.left_arm && m.body_name[v.body].rfind("left_", 0) == 0 && m.body_name[v.body] != "left_arm_mount") continue;
      if (!o.right_arm && m.body_name[v.body].rfind("right_", 0) == 0 && m.body_name[v.body] != "right_arm_mount") continue;
      std::shared_ptr<fcl::CollisionGeometry<double>> g;
      const double pad = o.body_pad + (v.name == "right_hand" || v.name == "right_wrist" ? o.hand_pad : 0.0);
      if (v.type == VolumeType::Sphere)
        g = std::make_shared<fcl::Sphere<double>>(v.radius + pad);
      else
        g = std::make_shared<fcl::Capsule<double>>(v.radius + pad, (v.b - v.a).norm());
      vols.push_back({&v, std::make_unique<fcl::CollisionObject<double>>(g), pad});
    }
  }
};

VolumeChecker::VolumeChecker(const Model& model, const Map& map, const Options& options)
    : impl_(std::make_unique<Impl>(model, map, options)) {}
VolumeChecker::~VolumeChecker() = default;
std::string VolumeChecker::lastHit() const { return impl_->last; }

bool VolumeChecker::free(const VectorX& q) const {
  const Impl& I = *impl_;
  Data& d = *I.data;
  forwardKinematics(I.model, d, q);
  for (const auto& vol : I.vols) {
    const Volume& v = *vol.v;
    const Vector3d a = d.op[v.body] + d.oR[v.body] * v.a, b = d.op[v.body] + d.oR[v.body] * v.b;
    const Vector3d c = 0.5 * (a + b);
    // broadphase: the columns under the volume's bounding box, a voxel's width around it (the
    // columns at its ends and centre alone let a capsule whose side reached into a wall pass)
    const Vector3d lo = a.cwiseMin(b).array() - (v.radius + vol.pad + I.map.resolution()), hi = a.cwiseMax(b).array() + (v.radius + vol.pad + I.map.resolution());
    if (!I.map.columnsOccupied(lo.x(), lo.y(), hi.x(), hi.y(), lo.z(), hi.z())) continue;
    fcl::Transform3d T = fcl::Transform3d::Identity();
    T.translation() = c;
    if ((b - a).norm() > 1e-9) T.linear() = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), (b - a).normalized()).toRotationMatrix();
    vol.obj->setTransform(T);
    vol.obj->computeAABB();
    fcl::CollisionRequest<double> req;
    fcl::CollisionResult<double> res;
    fcl::collide(vol.obj.get(), I.tree_obj.get(), req, res);
    if (res.isCollision()) {
      I.last = v.name;
      return false;
    }
  }
  return true;
}

double gravityShare(const Model& model, Data& data, const VectorX& q) {
  const VectorX& g = computeGravity(model, data, q);
  double share = 0;
  for (int k = model.n_base; k < model.nq; ++k)
    if (model.effort[k] > 0) share = std::max(share, std::abs(g[k]) / model.effort[k]);
  return share;
}

namespace {
// placeBase with the path's orientations turned about z by `turn` (a path that turns: facing)
// wide: the candidates farther out (to 1.35 m), farther aside (0.9 m) and turned further (0.8 rad)
Placement placeBaseTurned(const ToolPath& path, const Surface& surface, const ArmIk& ik, const CollisionChecker& platform,
                          double min_margin, const VolumeChecker* volumes, const std::vector<Eigen::Vector3d>& avoid, double turn,
                          bool wide) {
  Placement pl;
  std::vector<int> contact;
  for (int i = 0; i < static_cast<int>(path.poses.size()); ++i)
    if (path.poses[i].in_contact) contact.push_back(i);
  pl.poses = static_cast<int>(contact.size());
  if (contact.empty()) {
    pl.reason = "the tool path has no contact poses";
    return pl;
  }
  std::vector<Vector2d> dirs;
  const Vector2d nxy = surface.normal.head<2>();
  if (nxy.norm() > 0.5) {
    dirs.push_back(nxy.normalized());
  } else {
    for (int k = 0; k < 8; ++k) dirs.emplace_back(std::cos(k * M_PI / 4), std::sin(k * M_PI / 4));
  }
  const int stride = std::max(1, static_cast<int>(contact.size()) / 25);
  struct Cand {
    Vector3d base;
    double score, margin;
    double turn = 0;  // the path's orientations turned about z (ToolPath::facing)
  };
  auto turned = [&](const Quaterniond& q, double t) { return t != 0 ? Quaterniond(Eigen::AngleAxisd(t, Vector3d::UnitZ()) * q) : q; };
  std::vector<Cand> cands;
  // the fraction of the sampled contact poses the arm reaches from base; only a candidate that
  // reaches all of them is ever used, so the first miss ends the count (quick) unless the full
  // figure is wanted for the failure's reason
  auto score = [&](const ArmIk& ikw, const Vector3d& base, double turn, bool quick) {
    int ok = 0;
    double margin = INFINITY;
    VectorX seed = ikw.home();
    Data gd(ikw.model());
    const double n_sub = std::ceil(double(contact.size()) / stride);
    for (size_t k = 0; k < contact.size(); k += stride) {
      const ToolPose& tpz = path.poses[contact[k]];
      const IkResult r = ikw.solve(base, tpz.contact, turned(tpz.q, turn), seed);
      if (r.ok && r.limit_margin >= min_margin && gravityShare(ikw.model(), gd, r.q) <= kMaxGravityShare) {
        ++ok;
        seed = r.q;
        margin = std::min(margin, r.limit_margin);
      } else if (quick) {
        return Cand{base, -1.0, 0.0, turn};
      }
    }
    return Cand{base, ok / n_sub, std::isfinite(margin) ? margin : 0, turn};
  };
  for (const Vector2d& dir : dirs) {
    const Vector2d lat(-dir.y(), dir.x());
    const double d_max = wide ? 1.35 : 1.05, e_max = wide ? 0.9 : 0.6;
    const std::vector<double> turns = wide ? std::vector<double>{-0.8, -0.4, 0.0, 0.4, 0.8} : std::vector<double>{-0.4, 0.0, 0.4};
    for (double dstand = 0.35; dstand <= d_max + 1e-9; dstand += 0.1)
      for (double e = -e_max; e <= e_max + 1e-9; e += 0.1)
        for (double dh : turns) {
          // the wide search adds only what the narrow one did not try
          if (wide && dstand <= 1.05 + 1e-9 && std::abs(e) <= 0.6 + 1e-9 && std::abs(dh) < 0.5) continue;
          const Vector2d xy = surface.center.head<2>() + dstand * dir + e * lat;
          const Vector3d base(xy.x(), xy.y(), std::atan2(-dir.y(), -dir.x()) + dh);
          ++pl.candidates;
          if (!platform.free(base)) continue;
          bool avoided = false;
          for (const auto& a : avoid) avoided |= (a.head<2>() - base.head<2>()).norm() < 0.25;
          if (avoided) continue;
          cands.push_back({base, 0.0, 0.0, turn});
        }
  }
  // the candidates scored on two threads, each with an IK of its own (a candidate's score does
  // not depend on the others', so the result is the same as in one)
  {
    const ArmIk ik2 = ik.clone();
    std::thread other([&] {
      for (size_t c = 1; c < cands.size(); c += 2) cands[c] = score(ik2, cands[c].base, cands[c].turn, true);
    });
    for (size_t c = 0; c < cands.size(); c += 2) cands[c] = score(ik, cands[c].base, cands[c].turn, true);
    other.join();
  }
  const auto better = [](const Cand& a, const Cand& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.margin != b.margin) return a.margin > b.margin;
    return a.base.x() + 1e-3 * a.base.y() < b.base.x() + 1e-3 * b.base.y();
  };
  std::sort(cands.begin(), cands.end(), better);
  // the best 20 that reach every sampled pose, verified in turn: the living window's first with
  // the left arm clear of the east wall is the 7th (with the best 5 only, it had none: the
  // mission's left elbow met the wall with 86 N)
  for (size_t c = 0; c < std::min<size_t>(cands.size(), 20); ++c) {
    if (cands[c].score < 1.0) break;
    // verify every contact pose, warm-started along the path
    VectorX seed = ik.home();
    Data gd(ik.model());
    int ok = 0;
    double margin = INFINITY, err = 0, share = 0;
    for (int i : contact) {
      const IkResult r = ik.solve(cands[c].base, path.poses[i].contact, turned(path.poses[i].q, cands[c].turn), seed);
      if (!r.ok || r.limit_margin < min_margin) continue;
      const double gs = gravityShare(ik.model(), gd, r.q);
      if (gs <= kMaxGravityShare && (!volumes || volumes->free(r.q))) {
        ++ok;
        seed = r.q;
        margin = std::min(margin, r.limit_margin);
        err = std::max(err, r.pos_err);
        share = std::max(share, gs);
      }
    }
    if (ok == pl.poses) {
      if (volumes) pl.reason_prefix = "arm and torso volumes free; ";
      pl.success = true;
      pl.base = cands[c].base;
      pl.turn = cands[c].turn;
      pl.reachable = ok;
      pl.min_limit_margin = margin;
      pl.max_pos_err = err;
      pl.max_gravity_share = share;
      char buf[300];
      std::snprintf(buf, sizeof buf,
                    "reaches all %d tool poses with joint-limit margin %.3f rad (max IK error %.1f mm), gravity at most %.0f %% "
                    "of a joint's torque limit; best of %d candidates, %zu free",
                    ok, margin, 1000 * err, 100 * share, pl.candidates, cands.size());
      pl.reason = pl.reason_prefix + buf;
      return pl;
    }
  }
  // no candidate verified: the partial figures, for the reason and the best partial placement
  for (Cand& c : cands)
    if (c.score < 0) c = score(ik, c.base, c.turn, false);
  std::sort(cands.begin(), cands.end(), better);
  char buf[200];
  std::snprintf(buf, sizeof buf, "no base pose reaches every tool pose: best reaches %.0f %% of the sampled poses (%d candidates, %zu free)",
                cands.empty() ? 0.0 : 100 * cands.front().score, pl.candidates, cands.size());
  pl.reason = buf;
  if (!cands.empty()) pl.base = cands.front().base;
  return pl;
}

}  // namespace

// A path that turns (a mug): its orientations as planned first (the brush's axes fixed in the
// world), then turned by a quarter, three quarters and half a turn about z where no placement
// reaches it: the arm holds the brush differently seen from another side of the table. Where
// none of those reaches it either, the same again over a wider set of candidates (farther out,
// farther aside, turned further: a wide window, a mug far in on its table).
Placement placeBase(const ToolPath& path, const Surface& surface, const ArmIk& ik, const CollisionChecker& platform,
                    double min_margin, const VolumeChecker* volumes, const std::vector<Eigen::Vector3d>& avoid) {
  Placement first;
  for (bool wide : {false, true})
    for (double t : {0.0, M_PI / 2, -M_PI / 2, M_PI}) {
      if (t != 0 && !std::isfinite(path.facing)) break;
      Placement pl = placeBaseTurned(path, surface, ik, platform, min_margin, volumes, avoid, t, wide);
      if (pl.success) return pl;
      if (!wide && t == 0) first = pl;
    }
  return first;
}

bool carryHandPose(const Model& model, const VectorX& q_home, const Vector3d& tool_offset, const Vector3d& dir_in,
                   Matrix3d* R, Vector3d* p) {
  Vector3d dir = dir_in.norm() > 1e-9 ? Vector3d(dir_in.normalized()) : Vector3d::UnitX();
  VectorX q = q_home;
  q.head(model.n_base).setZero();
  Data d(model);
  forwardKinematics(model, d, q);
  Matrix3d Rh;
  framePose(model, d, model.frameId("right_tcp"), Rh, *p);
  // the tool's direction at home
  const Vector3d axis = tool_offset.norm() > 1e-9 ? Vector3d(Rh * tool_offset.normalized()) : Vector3d(Rh.col(0));
  *R = Rh;
  if (axis.dot(dir) > std::cos(0.05)) return false;
  *R = Eigen::Quaterniond::FromTwoVectors(axis, dir).toRotationMatrix() * Rh;
  return true;
}

bool carryPosture(const Model& model, const VectorX& q_home, const Vector3d& tool_offset, const Vector3d& dir, VectorX* q) {
  *q = q_home;
  q->head(model.n_base).setZero();
  Matrix3d R;
  Vector3d p;
  if (!carryHandPose(model, *q, tool_offset, dir, &R, &p)) return false;
  ArmIk ik(model, Vector3d::Zero());
  ik.setRest(*q);
  ik.setTorsoFixed(true);
  const IkResult r = ik.solve(Vector3d::Zero(), p, Quaterniond(R), *q);
  if (!r.ok) return false;
  *q = r.q;
  return true;
}

void addVolumeBoxes(Footprint& f, const Model& model, const VectorX& q_in, const std::string& part, double m) {
  VectorX q = q_in;
  q.head(model.n_base).setZero();
  Data d(model);
  forwardKinematics(model, d, q);
  for (const auto& v : model.volumes) {
    if (v.body < 0 || model.body_name[v.body].find(part) == std::string::npos) continue;
    const Vector3d a = d.op[v.body] + d.oR[v.body] * v.a, b = d.op[v.body] + d.oR[v.body] * v.b;
    const Vector3d lo = a.cwiseMin(b), hi = a.cwiseMax(b);
    f.boxes.push_back({0.5 * (lo + hi), (hi - lo) + Vector3d::Constant(2 * (v.radius + m))});
  }
}

}  // namespace chore::planner
