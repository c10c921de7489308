// Simulation #1 of Ch. 4 (Fig. 4.1, Tables 4.1, 4.2) in closed loop: the planar 4-DOF arm with
// four priority levels under each projector. This checks the projectors where they matter, in
// the dynamics; the `chore sim planar4-projectors` scenario comes with the hierarchy controller.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "chore/plant.hpp"
#include "chore/projectors.hpp"
#include "planar4.hpp"

using namespace chore;

namespace {

struct Result {
  double err[4];  // steady-state error per level (levels 1-3: task error, 4: |q - q_d|)
};

Result simulate(ProjectorKind kind) {
  const Model m = planar4();
  Data d(m);
  PlantParams pp;
  pp.end_stops = false;
  pp.torque_limits = false;
  // the point-mass arm is light at its tip: with all levels' damping unprojected ("none") a
  // 1 kHz zero-order hold is beyond the explicit stability limit, so this runs at 5 kHz
  pp.dt = 2e-4;
  Plant plant(m, pp);
  VectorX q0(4);
  q0 << 0.6, 0.5, 0.4, 0.3;
  plant.setState(q0, VectorX::Zero(4));
  const int tcp = m.frameId("tcp");
  forwardKinematics(m, d, q0);
  Eigen::Matrix3d R;
  Eigen::Vector3d p0;
  framePose(m, d, tcp, R, p0);
  // Table 4.1 levels and Table 4.2 (sim. #1) gains; the goals of levels 1-3 are compatible, the
  // joint impedance on level 4 keeps the start configuration and so conflicts
  const double xd = p0.x() + 0.3, yd = p0.y() - 0.2, phid = q0.sum() + 0.4;  // well inside the reach
  const double K[4] = {800, 800, 150, 100}, D[4] = {60, 60, 4, 4};
  const VectorX tau0 = VectorX::Zero(4);
  plant.setCommand(tau0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  Result res{};
  for (int k = 0; k < 20000; ++k) {
    const VectorX q = plant.q(), qd = plant.qd();
    forwardKinematics(m, d, q);
    MatrixX J6(6, 4);
    frameJacobian(m, d, tcp, J6);
    framePose(m, d, tcp, R, p0);
    std::vector<MatrixX> J = {J6.row(0), J6.row(1), J6.row(5), MatrixX::Identity(4, 4)};
    const MatrixX M = crba(m, d, q);
    const auto N = nullSpaceProjectors(kind, J, M, 100 * MatrixX::Identity(4, 4));
    const double e1 = p0.x() - xd, e2 = p0.y() - yd, e3 = q.sum() - phid;
    VectorX tau = computeGravity(m, d, q);
    const double F1 = -K[0] * e1 - D[0] * J[0].row(0).dot(qd), F2 = -K[1] * e2 - D[1] * J[1].row(0).dot(qd),
                 F3 = -K[2] * e3 - D[2] * J[2].row(0).dot(qd);
    tau += N[0] * (J[0].transpose() * F1);
    tau += N[1] * (J[1].transpose() * F2);
    tau += N[2] * (J[2].transpose() * F3);
    tau += N[3] * (-K[3] * (q - q0) - D[3] * qd);
    plant.setCommand(tau, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    plant.step();
    res.err[0] = std::abs(e1), res.err[1] = std::abs(e2), res.err[2] = std::abs(e3), res.err[3] = (q - q0).norm();
  }
  return res;
}

}  // namespace

TEST(HierarchyPlanar4, ProjectorsInClosedLoop) {
  std::map<ProjectorKind, Result> r;
  for (ProjectorKind k : allProjectorKinds()) {
    r[k] = simulate(k);
    std::printf("%-24s level errors %.2e %.2e %.2e | %.3f\n", projectorName(k), r[k].err[0], r[k].err[1], r[k].err[2], r[k].err[3]);
  }
  using K = ProjectorKind;
  // augmented dynamically consistent variants keep levels 1-3 (< 1e-3 in steady state)
  for (K k : {K::AugmentedDynamic, K::AugmentedGeneral, K::AugmentedAcceleration})
    for (int l = 0; l < 3; ++l) EXPECT_LT(r[k].err[l], 1e-3) << projectorName(k) << " level " << l + 1;
  // without projection the tasks compete: level 1 is worst there
  for (K k : allProjectorKinds())
    if (k != K::None) {
      EXPECT_GT(r[K::None].err[0], r[k].err[0]) << projectorName(k);
    }
  // successive projections do not keep level 3 strictly
  for (K k : {K::SuccessiveStatic, K::SuccessiveDynamic}) EXPECT_GT(r[k].err[2], 1e-3) << projectorName(k);
}
