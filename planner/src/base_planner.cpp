#include <algorithm>
#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <fcl/geometry/shape/sphere.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>
#include <ompl/tools/benchmark/Benchmark.h>

#include <chrono>
#include <cmath>

#include "chore/planner.hpp"
#include "chore/tool_paths.hpp"

namespace chore::planner {

using Eigen::Vector3d;
namespace ob = ompl::base;
namespace og = ompl::geometric;

Footprint Footprint::justinDriving(double m) {
  Footprint f;
  // Driving: the platform with its legs retracted (0.8 m square up to 0.6 m, Sec. 2.3.1), the
  // torso, chest and head (0.52 m deep, 0.54 m wide from 0.6 m to 1.9 m) and the arms.
  f.boxes.push_back({Vector3d(0, 0, 0.3), Vector3d(0.8 + 2 * m, 0.8 + 2 * m, 0.6)});
  f.boxes.push_back({Vector3d(0.14, 0, 1.25), Vector3d(0.52 + 2 * m, 0.54 + 2 * m, 1.3)});
  // The arms in the carrying posture (the home posture: hands 0.65 m ahead at 1.25 m, elbows
  // 0.67 m to the side), a box per segment and side: upper arm, forearm, hand with 0.2 m of tool.
  for (double sy : {-1.0, 1.0}) {
    f.boxes.push_back({Vector3d(0.40, sy * 0.56, 1.665), Vector3d(0.52 + 2 * m, 0.24 + 2 * m, 0.38 + 2 * m)});
    f.boxes.push_back({Vector3d(0.58, sy * 0.485, 1.415), Vector3d(0.16 + 2 * m, 0.39 + 2 * m, 0.45 + 2 * m)});
    f.boxes.push_back({Vector3d(0.69, sy * 0.35, 1.25), Vector3d(0.36 + 2 * m, 0.14 + 2 * m, 0.14 + 2 * m)});
  }
  return f;
}

Footprint& Footprint::carrying(const Vector3d& dir_in, double length, double head, double m) {
  if (!(length > 0) || !dir_in.allFinite() || dir_in.norm() < 1e-9) return *this;
  const Vector3d dir = dir_in.normalized(), hand(0.65, -0.35, 1.25), tip = hand + length * dir;
  // a tool held forward whose working point lies in the right hand's box (the wiper, the mug
  // brush: 0.2 m) is covered by it already
  const Box& hand_box = boxes.size() > 4 ? boxes[4] : boxes.back();  // justinDriving's right hand
  if (((tip - hand_box.center).cwiseAbs() - 0.5 * hand_box.size).maxCoeff() <= 0) return *this;
  const Vector3d lo = hand.cwiseMin(tip), hi = hand.cwiseMax(tip);
  boxes.push_back({0.5 * (lo + hi), (hi - lo) + Vector3d::Constant(0.06 + 2 * m)});  // the handle
  // its head, across the robot (the broom's 40 cm head held square to the direction of travel)
  boxes.push_back({tip, Vector3d(0.1 + 2 * m, std::max(head, 0.06) + 2 * m, 0.2 + 2 * m)});
  return *this;
}

double footprintRadius(const Footprint& f) {
  double r = 0;
  for (const auto& b : f.boxes)
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) r = std::max(r, std::hypot(b.center.x() + sx * b.size.x() / 2, b.center.y() + sy * b.size.y() / 2));
  return r;
}

struct CollisionChecker::Impl {
  const Map& map;
  Footprint fp;
  std::shared_ptr<fcl::OcTree<double>> tree;
  std::unique_ptr<fcl::CollisionObject<double>> tree_obj;
  std::vector<std::unique_ptr<fcl::CollisionObject<double>>> boxes;
  std::vector<Map::ColumnTable> columns;  // per footprint box: the columns reaching its heights
  mutable long fcl_calls = 0;
  Impl(const Map& m, const Footprint& f) : map(m), fp(f) {
    for (const auto& b : fp.boxes) columns.push_back(m.columnTable(b.center.z() - b.size.z() / 2, b.center.z() + b.size.z() / 2));
    tree = std::make_shared<fcl::OcTree<double>>(m.sharedOctree());
    tree->setOccupancyThres(m.octree().getOccupancyThres());  // one threshold for both
    tree_obj = std::make_unique<fcl::CollisionObject<double>>(tree);
    for (const auto& b : fp.boxes) boxes.push_back(std::make_unique<fcl::CollisionObject<double>>(
                                        std::make_shared<fcl::Box<double>>(b.size.x(), b.size.y(), b.size.z())));
  }
};

CollisionChecker::CollisionChecker(const Map& map, const Footprint& fp) : impl_(std::make_unique<Impl>(map, fp)) {}
CollisionChecker::~CollisionChecker() = default;
long CollisionChecker::fclCalls() const { return impl_->fcl_calls; }

const Map& CollisionChecker::map() const { return impl_->map; }
const Footprint& CollisionChecker::footprint() const { return impl_->fp; }

bool CollisionChecker::inBounds(const Vector3d& pose) const {
  const Vector3d lo = impl_->map.min(), hi = impl_->map.max();
  return pose.allFinite() && pose.x() >= lo.x() && pose.x() <= hi.x() && pose.y() >= lo.y() && pose.y() <= hi.y();
}

bool CollisionChecker::free(const Vector3d& pose) const {
  if (!inBounds(pose)) return false;
  const Impl& I = *impl_;
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  for (size_t k = 0; k < I.fp.boxes.size(); ++k) {
    const auto& b = I.fp.boxes[k];
    const Vector3d cw(pose.x() + c * b.center.x() - s * b.center.y(), pose.y() + s * b.center.x() + c * b.center.y(), b.center.z());
    const double ex = 0.5 * (std::abs(c) * b.size.x() + std::abs(s) * b.size.y());
    const double ey = 0.5 * (std::abs(s) * b.size.x() + std::abs(c) * b.size.y());
    // broadphase: the columns under the box's x-y bounding rectangle (a summed-area table of
    // the columns reaching the box's heights; it was a walk over them at the map's resolution)
    if (!I.columns[k].any(cw.x() - ex, cw.y() - ey, cw.x() + ex, cw.y() + ey)) continue;
    // narrow phase: FCL box against the octree
    ++I.fcl_calls;
    fcl::Transform3d T = fcl::Transform3d::Identity();
    T.translation() = cw;
    T.linear() = Eigen::AngleAxisd(pose.z(), Vector3d::UnitZ()).toRotationMatrix();
    I.boxes[k]->setTransform(T);
    I.boxes[k]->computeAABB();
    fcl::CollisionRequest<double> req;
    fcl::CollisionResult<double> result;
    fcl::collide(I.boxes[k].get(), I.tree_obj.get(), req, result);
    if (result.isCollision()) return false;
  }
  return true;
}

double CollisionChecker::clearance(const Vector3d& pose, double max_distance) const {
  const Impl& I = *impl_;
  double best = max_distance;
  for (size_t k = 0; k < I.fp.boxes.size(); ++k) {
    const auto& b = I.fp.boxes[k];
    const double c = std::cos(pose.z()), s = std::sin(pose.z());
    fcl::Transform3d T = fcl::Transform3d::Identity();
    T.translation() = Vector3d(pose.x() + c * b.center.x() - s * b.center.y(), pose.y() + s * b.center.x() + c * b.center.y(), b.center.z());
    T.linear() = Eigen::AngleAxisd(pose.z(), Vector3d::UnitZ()).toRotationMatrix();
    I.boxes[k]->setTransform(T);
    I.boxes[k]->computeAABB();
    fcl::DistanceRequest<double> req;
    req.enable_signed_distance = false;
    fcl::DistanceResult<double> res;
    res.min_distance = max_distance;
    fcl::distance(I.boxes[k].get(), I.tree_obj.get(), req, res);
    best = std::min(best, std::max(0.0, res.min_distance));
  }
  return best;
}

std::vector<Vector3d> densify(const std::vector<Vector3d>& path, double step, double radius) {
  std::vector<Vector3d> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (size_t i = 1; i < path.size(); ++i) {
    const Vector3d a = path[i - 1], b = path[i];
    double dth = std::remainder(b.z() - a.z(), 2 * M_PI);
    const double move = (b - a).head<2>().norm() + radius * std::abs(dth);
    const int n = std::max(1, static_cast<int>(std::ceil(move / step)));
    for (int k = 1; k <= n; ++k) {
      const double f = double(k) / n;
      out.push_back(Vector3d(a.x() + f * (b.x() - a.x()), a.y() + f * (b.y() - a.y()), a.z() + f * dth));
    }
  }
  return out;
}

namespace {

// Trapezoidal profile over distance d with limits v, a: duration and s(t) in [0, 1].
struct Trapezoid {
  double d, v, a, T, ta;
  Trapezoid(double dist, double vmax, double amax) : d(dist), v(vmax), a(amax) {
    if (d <= 0) {
      T = ta = 0;
      return;
    }
    ta = v / a;
    if (a * ta * ta > d) {  // triangular
      ta = std::sqrt(d / a);
      v = a * ta;
      T = 2 * ta;
    } else {
      T = 2 * ta + (d - a * ta * ta) / v;
    }
  }
  // progress (fraction of d) and its rate, for a profile stretched to duration Tn >= T
  void at(double t, double Tn, double& s, double& sd) const {
    if (d <= 0 || Tn <= 0) {
      s = 1, sd = 0;
      return;
    }
    const double k = T / Tn, tt = t * k;  // time scaling keeps the shape, lowers the peaks
    double x, xd;
    if (tt < ta) {
      x = 0.5 * a * tt * tt, xd = a * tt;
    } else if (tt < T - ta) {
      x = 0.5 * a * ta * ta + v * (tt - ta), xd = v;
    } else {
      const double r = std::max(0.0, T - tt);
      x = d - 0.5 * a * r * r, xd = a * r;
    }
    s = std::clamp(x / d, 0.0, 1.0);
    sd = xd * k / d;
  }
};

bool g_seeded = false;

}  // namespace

// OMPL 1.5 re-seeds its seed generator on every RNG::setSeed, also after RNGs exist (it logs an
// error about it, silenced here): the sequence of seeds the next RNGs get starts over.
void restartRandomSequence(unsigned seed) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  ompl::RNG::setSeed(seed == 0 ? 1u : seed);
  g_seeded = true;
}

namespace {

ob::PlannerPtr makePlanner(const std::string& name, const ob::SpaceInformationPtr& si) {
  if (name == "rrtconnect") return std::make_shared<og::RRTConnect>(si);
  if (name == "prmstar") return std::make_shared<og::PRMstar>(si);
  if (name == "bitstar") return std::make_shared<og::BITstar>(si);
  if (name == "informedrrtstar") return std::make_shared<og::InformedRRTstar>(si);
  throw PlannerError(PlannerError::Input, "unknown planner '" + name + "' (rrtconnect, prmstar, bitstar, informedrrtstar)");
}

// OMPL 1.5's Benchmark reads each planner's progress properties from a thread of its own while
// the planner runs. BIT*'s read its graph unguarded: bench planner --log crashed now and then on
// a loaded machine (SIGSEGV in BITstar::ImplicitGraph::numSamples from
// RunPlanner::collectProgressProperties, 1 run in 4 to 5 niced beside a campaign; OMPL issue
// 779). The benchmark's planners carry no progress properties (its log has no progress series).
template <class P>
struct WithoutProgressProperties : P {
  explicit WithoutProgressProperties(const ob::SpaceInformationPtr& si) : P(si) { this->plannerProgressProperties_.clear(); }
};

ob::PlannerPtr makeBenchmarkPlanner(const std::string& name, const ob::SpaceInformationPtr& si) {
  if (name == "rrtconnect") return std::make_shared<WithoutProgressProperties<og::RRTConnect>>(si);
  if (name == "prmstar") return std::make_shared<WithoutProgressProperties<og::PRMstar>>(si);
  if (name == "bitstar") return std::make_shared<WithoutProgressProperties<og::BITstar>>(si);
  if (name == "informedrrtstar") return std::make_shared<WithoutProgressProperties<og::InformedRRTstar>>(si);
  return makePlanner(name, si);  // (its error)
}

// A heading in OMPL's SO(2) range [-pi, pi): a heading of exactly +pi (a base facing west) lay
// outside it, and no sampled state ever met such a goal ("no path within the time limit")
double so2(double th) {
  const double t = std::remainder(th, 2 * M_PI);
  return t >= M_PI ? t - 2 * M_PI : t;
}

// The map's extent in x and y
ob::RealVectorBounds planarBounds(const CollisionChecker& checker) {
  ob::RealVectorBounds bounds(2);
  const Vector3d lo = checker.map().min(), hi = checker.map().max();
  bounds.setLow(0, lo.x());
  bounds.setHigh(0, hi.x());
  bounds.setLow(1, lo.y());
  bounds.setHigh(1, hi.y());
  return bounds;
}

// The OMPL problem: SE(2) over the map, the checker as validity checker, start and goal.
std::shared_ptr<og::SimpleSetup> makeSetup(const CollisionChecker& checker, const BasePlanRequest& req) {
  auto space = std::make_shared<ob::SE2StateSpace>();
  space->setBounds(planarBounds(checker));
  // distance = |dp| + r |dtheta|: an upper bound on how far any footprint point moves
  space->setSubspaceWeight(1, footprintRadius(checker.footprint()));
  auto ss = std::make_shared<og::SimpleSetup>(space);
  const ob::SpaceInformationPtr si = ss->getSpaceInformation();
  ss->setStateValidityChecker([&checker](const ob::State* st) {
    const auto* s = st->as<ob::SE2StateSpace::StateType>();
    return checker.free(Vector3d(s->getX(), s->getY(), s->getYaw()));
  });
  si->setStateValidityCheckingResolution(req.check_resolution / space->getMaximumExtent());
  ob::ScopedState<ob::SE2StateSpace> start(space), goal(space);
  start->setXY(req.start.x(), req.start.y());
  start->setYaw(so2(req.start.z()));
  goal->setXY(req.goal.x(), req.goal.y());
  goal->setYaw(so2(req.goal.z()));
  ss->setStartAndGoalStates(start, goal);
  ss->getProblemDefinition()->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
  return ss;
}

// The same problem with the heading a real number kept within [lo, hi] (hi - lo < 2 pi), the
// goal's heading the start's plus the short way's turn: no path of this space turns the long way.
// Its metric is SE(2)'s, |dp| + r |dtheta|.
std::shared_ptr<og::SimpleSetup> makeShortWaySetup(const CollisionChecker& checker, const BasePlanRequest& req,
                                                   double goal_heading, double lo, double hi) {
  auto space = std::make_shared<ob::CompoundStateSpace>();
  auto xy = std::make_shared<ob::RealVectorStateSpace>(2);
  xy->setBounds(planarBounds(checker));
  auto heading = std::make_shared<ob::RealVectorStateSpace>(1);
  heading->setBounds(lo, hi);
  space->addSubspace(xy, 1.0);
  space->addSubspace(heading, footprintRadius(checker.footprint()));
  space->lock();
  auto ss = std::make_shared<og::SimpleSetup>(space);
  const ob::SpaceInformationPtr si = ss->getSpaceInformation();
  ss->setStateValidityChecker([&checker](const ob::State* st) {
    const auto* c = st->as<ob::CompoundStateSpace::StateType>();
    const double* p = c->as<ob::RealVectorStateSpace::StateType>(0)->values;
    return checker.free(Vector3d(p[0], p[1], c->as<ob::RealVectorStateSpace::StateType>(1)->values[0]));
  });
  si->setStateValidityCheckingResolution(req.check_resolution / space->getMaximumExtent());
  ob::ScopedState<> start(space), goal(space);
  start[0] = req.start.x(), start[1] = req.start.y(), start[2] = req.start.z();
  goal[0] = req.goal.x(), goal[1] = req.goal.y(), goal[2] = goal_heading;
  ss->setStartAndGoalStates(start, goal);
  ss->getProblemDefinition()->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
  return ss;
}

// A path of the short-way space as waypoints, its headings as they are (not wrapped)
std::vector<Vector3d> waypoints(const og::PathGeometric& path) {
  std::vector<Vector3d> out;
  for (size_t i = 0; i < path.getStateCount(); ++i) {
    const auto* c = path.getState(i)->as<ob::CompoundStateSpace::StateType>();
    const double* p = c->as<ob::RealVectorStateSpace::StateType>(0)->values;
    out.emplace_back(p[0], p[1], c->as<ob::RealVectorStateSpace::StateType>(1)->values[0]);
  }
  return out;
}

double pathCost(const std::vector<Vector3d>& w, double r) {
  double c = 0;
  for (size_t i = 1; i < w.size(); ++i) c += (w[i] - w[i - 1]).head<2>().norm() + r * std::abs(w[i].z() - w[i - 1].z());
  return c;
}

}  // namespace

BasePlan planBase(const CollisionChecker& checker, const BasePlanRequest& req, unsigned seed) {
  BasePlan out;
  if (!checker.inBounds(req.start)) throw PlannerError(PlannerError::Input, "start is outside the map");
  if (!checker.inBounds(req.goal)) throw PlannerError(PlannerError::Input, "goal is outside the map");
  if (!checker.free(req.start)) throw PlannerError(PlannerError::Input, "start is in collision");
  if (!checker.free(req.goal)) throw PlannerError(PlannerError::Input, "goal is in collision");
  if (!(req.time_limit > 0 && req.time_limit <= 600)) throw PlannerError(PlannerError::Input, "time limit must be in (0, 600] s");
  if (!(req.check_resolution > 0 && req.check_resolution <= 0.2)) throw PlannerError(PlannerError::Input, "check resolution must be in (0, 0.2] m");
  if (req.short_way_iterations < 0 || req.short_way_solves < 1 || req.short_way_solves > 16)
    throw PlannerError(PlannerError::Input, "short-way search: iterations must be >= 0, solves in [1, 16]");
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  if (!g_seeded) {  // OMPL seeds every RNG from this one, before any planner exists
    ompl::RNG::setSeed(seed);
    g_seeded = true;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::shared_ptr<og::SimpleSetup> setup = makeSetup(checker, req);
  og::SimpleSetup& ss = *setup;
  const ob::SpaceInformationPtr si = ss.getSpaceInformation();
  ss.setPlanner(makePlanner(req.planner, si));
  ss.setup();
  // Deterministic termination by iteration count; the wall-clock cap only ends runaway solves.
  long calls = 0;
  const auto deadline = t0 + std::chrono::duration<double>(req.time_limit);
  const ob::PlannerTerminationCondition ptc([&] {
    return ++calls > req.max_iterations || std::chrono::steady_clock::now() > deadline;
  });
  const double r = footprintRadius(checker.footprint());
  std::vector<Vector3d> best;
  // First in the short-way space: the start's heading plus the turn of at most pi to the goal's,
  // headings kept within that range widened by a quarter turn each side. RRT-Connect's paths are
  // feasible, not short: of its solves the cheapest is kept.
  if (req.short_way_iterations > 0) {
    const double th0 = req.start.z(), turn = std::remainder(req.goal.z() - req.start.z(), 2 * M_PI);
    const std::shared_ptr<og::SimpleSetup> sw =
        makeShortWaySetup(checker, req, th0 + turn, th0 + std::min(0.0, turn) - M_PI / 2, th0 + std::max(0.0, turn) + M_PI / 2);
    sw->setPlanner(makePlanner(req.planner, sw->getSpaceInformation()));
    sw->setup();
    const ob::PlannerTerminationCondition sw_ptc([&] {
      return ++calls > req.short_way_iterations || std::chrono::steady_clock::now() > deadline;
    });
    const int solves = req.planner == "rrtconnect" ? req.short_way_solves : 1;  // the others optimize
    for (int k = 0; k < solves; ++k) {
      if (k > 0) sw->clear();  // the tree and the solution; the planner's random generator draws on
      calls = 0;
      if (sw->solve(sw_ptc) != ob::PlannerStatus::EXACT_SOLUTION) break;  // none within the budget
      og::PathGeometric p = sw->getSolutionPath();
      og::PathSimplifier(sw->getSpaceInformation()).simplifyMax(p);
      std::vector<Vector3d> w = waypoints(p);
      if (best.empty() || pathCost(w, r) < pathCost(best, r)) best = std::move(w);
    }
  }
  // Else any way round (a way through that needs the robot turned farther, or the long way).
  if (best.empty()) {
    calls = 0;
    if (ss.solve(ptc) != ob::PlannerStatus::EXACT_SOLUTION) {
      out.reason = std::chrono::steady_clock::now() > deadline ? "no path within the time limit" : "no path found";
      out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      return out;
    }
    og::PathGeometric path = ss.getSolutionPath();
    og::PathSimplifier(si).simplifyMax(path);  // no wall clock: the same seed gives the same path
    for (size_t i = 0; i < path.getStateCount(); ++i) {
      const auto* s = path.getState(i)->as<ob::SE2StateSpace::StateType>();
      out.path.emplace_back(s->getX(), s->getY(), s->getYaw());
    }
  } else {
    // headings in [-pi, pi), as SE(2)'s; a segment that turns pi or more split in quarter turns,
    // so that every segment's short turn (what densify and the executive take) is the one that
    // was checked
    out.path.push_back(best.front());
    for (size_t i = 1; i < best.size(); ++i) {
      const Vector3d a = best[i - 1], b = best[i];
      const double dth = std::abs(b.z() - a.z());
      const int n = dth < M_PI - 1e-9 ? 1 : static_cast<int>(std::ceil(dth / (M_PI / 2)));
      for (int k = 1; k <= n; ++k) out.path.push_back(a + (double(k) / n) * (b - a));
    }
    for (auto& p : out.path) p.z() = so2(p.z());
  }
  out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  out.success = true;
  // time parameterization: stop at each waypoint, trapezoidal in the slower of translation and
  // rotation, the other axis scaled to the same duration (so both stay within their limits)
  double t = 0;
  out.trajectory.push_back({0, out.path.front(), Vector3d::Zero()});
  for (size_t i = 1; i < out.path.size(); ++i) {
    const Vector3d a = out.path[i - 1], b = out.path[i];
    const double L = (b - a).head<2>().norm(), dth = std::remainder(b.z() - a.z(), 2 * M_PI);
    out.length += L;
    out.rotation += std::abs(dth);
    const Trapezoid tr(L, req.v_max, req.a_max), rr(std::abs(dth), req.w_max, req.alpha_max);
    const Trapezoid& lead = tr.T >= rr.T ? tr : rr;
    const double T = lead.T;
    for (double tau = 0.1; tau < T + 0.1 - 1e-9; tau += 0.1) {
      const double tc = std::min(tau, T);
      double sp, sd;
      lead.at(tc, T, sp, sd);
      const Vector3d delta(b.x() - a.x(), b.y() - a.y(), dth);
      out.trajectory.push_back({t + tc, a + sp * delta, sd * delta});
    }
    t += T;
  }
  out.duration = t;
  return out;
}

ToolMotion planToolMotion(const Map& map, const Vector3d& from, const Vector3d& to, double radius,
                          const std::function<bool(const Vector3d&)>& reachable, unsigned seed, double time_limit) {
  ToolMotion out;
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  if (!g_seeded) {
    ompl::RNG::setSeed(seed);
    g_seeded = true;
  }
  auto tree = std::make_shared<fcl::OcTree<double>>(map.sharedOctree());
  fcl::CollisionObject<double> tree_obj(tree);
  fcl::CollisionObject<double> ball(std::make_shared<fcl::Sphere<double>>(radius));
  auto freePoint = [&](const Vector3d& x) {
    if (map.columnOccupied(x.x(), x.y(), x.z() - radius - map.resolution(), x.z() + radius + map.resolution())) {
      fcl::Transform3d T = fcl::Transform3d::Identity();
      T.translation() = x;
      ball.setTransform(T);
      ball.computeAABB();
      fcl::CollisionRequest<double> req;
      fcl::CollisionResult<double> res;
      fcl::collide(&ball, &tree_obj, req, res);
      if (res.isCollision()) return false;
    }
    return reachable(x);
  };
  if (!freePoint(from)) {
    out.reason = "the start of the tool motion is blocked or unreachable";
    return out;
  }
  if (!freePoint(to)) {
    out.reason = "the end of the tool motion is blocked or unreachable";
    return out;
  }
  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  // the search box: the motion's bounding box grown by twice its length, 0.1 to 0.6 m. Where the
  // arm works near its limits (the mug's retreat) most of a wider box is out of reach, and each
  // such sample costs failed inverse kinematics (0.6 m around a 4 cm retreat: 0.35 s)
  const double grow = std::clamp(2.0 * (to - from).norm(), 0.1, 0.6);
  ob::RealVectorBounds b(3);
  for (int i = 0; i < 3; ++i) {
    b.setLow(i, std::max(map.min()[i], std::min(from[i], to[i]) - grow));
    b.setHigh(i, std::min(map.max()[i], std::max(from[i], to[i]) + grow));
  }
  space->setBounds(b);
  og::SimpleSetup ss(space);
  ss.setStateValidityChecker([&](const ob::State* st) {
    const auto* v = st->as<ob::RealVectorStateSpace::StateType>();
    return freePoint(Vector3d(v->values[0], v->values[1], v->values[2]));
  });
  ss.getSpaceInformation()->setStateValidityCheckingResolution(0.01 / space->getMaximumExtent());
  ob::ScopedState<> s0(space), s1(space);
  for (int i = 0; i < 3; ++i) {
    s0[i] = from[i];
    s1[i] = to[i];
  }
  ss.setStartAndGoalStates(s0, s1);
  ss.setPlanner(std::make_shared<og::RRTConnect>(ss.getSpaceInformation()));
  ss.setup();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(time_limit);
  long calls = 0;
  const ob::PlannerTerminationCondition ptc([&] { return ++calls > 100000 || std::chrono::steady_clock::now() > deadline; });
  if (ss.solve(ptc) != ob::PlannerStatus::EXACT_SOLUTION) {
    out.reason = std::chrono::steady_clock::now() > deadline ? "no tool motion within the time limit" : "no tool motion found";
    return out;
  }
  og::PathGeometric path = ss.getSolutionPath();
  og::PathSimplifier(ss.getSpaceInformation()).simplifyMax(path);
  for (size_t i = 0; i < path.getStateCount(); ++i) {
    const auto* v = path.getState(i)->as<ob::RealVectorStateSpace::StateType>();
    out.points.emplace_back(v->values[0], v->values[1], v->values[2]);
    if (i > 0) out.length += (out.points[i] - out.points[i - 1]).norm();
  }
  out.success = true;
  return out;
}

void writeOmplBenchmark(const CollisionChecker& checker, const BasePlanRequest& req,
                        const std::vector<std::string>& planners, unsigned runs, double max_time, unsigned seed,
                        const std::string& path) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  if (!g_seeded) {
    ompl::RNG::setSeed(seed);
    g_seeded = true;
  }
  const std::shared_ptr<og::SimpleSetup> ss = makeSetup(checker, req);
  ompl::tools::Benchmark b(*ss, "chore base planning");
  for (const auto& p : planners) b.addPlanner(makeBenchmarkPlanner(p, ss->getSpaceInformation()));
  ompl::tools::Benchmark::Request r(max_time, 4096.0, runs, 0.05, false, false, false);
  b.benchmark(r);
  if (!b.saveResultsToFile(path.c_str())) throw PlannerError(PlannerError::Input, "cannot write benchmark log '" + path + "'");
}

}  // namespace chore::planner
