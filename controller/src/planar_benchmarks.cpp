#include "chore/planar_benchmarks.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <sstream>

#include "chore/multilevel.hpp"
#include "chore/plant.hpp"
#include "chore/tasks.hpp"

namespace chore {

Model planarArm(int n, bool gravity) {
  std::ostringstream u;
  u << "<robot name='planar" << n << "'><link name='world'/>";
  std::string parent = "world";
  for (int i = 1; i <= n; ++i) {
    u << "<link name='l" << i << "'><inertial><origin xyz='0 0.25 0'/><mass value='1'/>"
      << "<inertia ixx='1e-6' iyy='1e-6' izz='1e-6' ixy='0' ixz='0' iyz='0'/></inertial></link>";
    u << "<joint name='j" << i << "' type='revolute'><parent link='" << parent << "'/><child link='l" << i << "'/>"
      << "<origin xyz='0 " << (i == 1 ? 0.0 : 0.5) << " 0'/><axis xyz='0 0 1'/>"
      << "<limit lower='-10' upper='10' effort='1000' velocity='10'/></joint>";
    parent = "l" + std::to_string(i);
  }
  u << "<link name='tcp'/><joint name='tcp_joint' type='fixed'><parent link='" << parent << "'/><child link='tcp'/>"
    << "<origin xyz='0 0.5 0'/></joint></robot>";
  Model m = loadUrdfString(u.str(), "planar" + std::to_string(n));
  m.gravity = gravity ? Eigen::Vector3d(0, -9.81, 0) : Eigen::Vector3d::Zero();
  return m;
}

namespace {

PlantParams planarPlant(double dt) {
  PlantParams pp;
  pp.end_stops = false;
  pp.torque_limits = false;
  pp.dt = dt;
  return pp;
}

}  // namespace

ProjectorRun runPlanar4Projectors(ProjectorKind kind, double duration) {
  const Model m = planarArm(4);
  Data d(m);
  // the point-mass arm is light at its tip: with all levels' damping unprojected ("none") a
  // 1 kHz zero-order hold is beyond the explicit stability limit, so this runs at 5 kHz
  const double dt = 2e-4;
  Plant plant(m, planarPlant(dt));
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
  const double xd = p0.x() + 0.3, yd = p0.y() - 0.2, phid = q0.sum() + 0.4;
  const double K[4] = {800, 800, 150, 100}, D[4] = {60, 60, 4, 4};
  ProjectorRun res;
  const long steps = std::lround(duration / dt);
  MatrixX J6(6, 4);
  for (long k = 0; k <= steps; ++k) {
    const VectorX q = plant.q(), qd = plant.qd();
    forwardKinematics(m, d, q);
    frameJacobian(m, d, tcp, J6);
    framePose(m, d, tcp, R, p0);
    std::vector<MatrixX> J = {J6.row(0), J6.row(1), J6.row(5), MatrixX::Identity(4, 4)};
    const MatrixX M = crba(m, d, q);
    const auto N = nullSpaceProjectors(kind, J, M, 100 * MatrixX::Identity(4, 4));
    const double e1 = p0.x() - xd, e2 = p0.y() - yd, e3 = q.sum() - phid;
    res.err = {std::abs(e1), std::abs(e2), std::abs(e3), (q - q0).norm()};
    if (k % 50 == 0) {
      res.t.push_back(k * dt);
      res.e.push_back(res.err);
    }
    if (k == steps) break;
    VectorX tau = computeGravity(m, d, q);
    const double F1 = -K[0] * e1 - D[0] * J[0].row(0).dot(qd), F2 = -K[1] * e2 - D[1] * J[1].row(0).dot(qd),
                 F3 = -K[2] * e3 - D[2] * J[2].row(0).dot(qd);
    tau += N[0] * (J[0].transpose() * F1);
    tau += N[1] * (J[1].transpose() * F2);
    tau += N[2] * (J[2].transpose() * F3);
    tau += N[3] * (-K[3] * (q - q0) - D[3] * qd);
    plant.setCommand(tau, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    plant.step();
  }
  res.settling_time = 0;
  for (size_t i = 0; i < res.t.size(); ++i)
    for (int l = 0; l < 3; ++l)
      if (std::abs(res.e[i][l] - res.err[l]) > 1e-3) res.settling_time = res.t[i];
  return res;
}

namespace {

// Initial configuration of Table 5.4: q1 = 0.40, sum q = -1.37, TCP at (0.84, 0.96).
VectorX stabilityStart(const Model& m) {
  Data d(m);
  VectorX q(4);
  double best = INFINITY;
  for (double a = -3.0; a <= 3.0; a += 0.05)
    for (double b = -3.0; b <= 3.0; b += 0.05) {
      VectorX t(4);
      t << 0.4, a, b, -1.37 - 0.4 - a - b;
      forwardKinematics(m, d, t);
      Eigen::Matrix3d R;
      Eigen::Vector3d p;
      framePose(m, d, m.frameId("tcp"), R, p);
      const double e = std::hypot(0.84 - p.x(), 0.96 - p.y());
      if (e < best) best = e, q = t;
    }
  for (int it = 0; it < 100; ++it) {
    forwardKinematics(m, d, q);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, m.frameId("tcp"), R, p);
    const Eigen::Vector2d e(0.84 - p.x(), 0.96 - p.y());
    if (e.norm() < 1e-12) break;
    MatrixX J(6, 4);
    frameJacobian(m, d, m.frameId("tcp"), J);
    // move q2, q3 and keep q1 and the sum: q4 = -1.37 - q1 - q2 - q3
    Eigen::Matrix2d A;
    A.col(0) = J.block<2, 1>(0, 1) - J.block<2, 1>(0, 3);
    A.col(1) = J.block<2, 1>(0, 2) - J.block<2, 1>(0, 3);
    const Eigen::Vector2d dq = A.lu().solve(e);
    q[1] += dq[0];
    q[2] += dq[1];
    q[3] = -1.37 - q[0] - q[1] - q[2];
  }
  return q;
}

}  // namespace

StabilityRun runPlanar4Stability(int sim, bool with_mu, double duration) {
  const Model m = planarArm(4);  // the controller's model
  Model pm = m;
  if (sim == 3) {
    // Sec. 5.2.5, sim. #3: masses of links 1, 2 -10 %, links 3, 4 +10 %, each point mass 5 cm
    // closer to the TCP (along the link)
    for (int b = 0; b < pm.nu; ++b) {
      auto& I = pm.inertia[b];
      if (I.m <= 0) continue;
      const Eigen::Vector3d c = I.com() + Eigen::Vector3d(0, 0.05, 0);
      const double mass = I.m * (b < 2 ? 0.9 : 1.1);
      I = Inertia::fromCom(mass, c, 1e-6 * Eigen::Matrix3d::Identity());
    }
  }
  const double dt = 2e-4;
  Plant plant(pm, planarPlant(dt));
  const VectorX q0 = stabilityStart(m);
  plant.setState(q0, VectorX::Zero(4));
  Data d(m);
  const int tcp = m.frameId("tcp");
  // Table 5.5
  const bool s1 = sim == 1;
  const double K1 = s1 ? 1000 : 500, D1 = s1 ? 40 : 30, K2 = s1 ? 800 : 600, D2 = s1 ? 5 : 1.5, K3 = s1 ? 2400 : 600,
               D3 = s1 ? 15 : 1.5;
  const Eigen::Vector2d xd(0.90, 0.80);
  const double phid = -1.57, q1d = 0.35;
  auto jac = [&](const VectorX& q, std::vector<MatrixX>& J, MatrixX& M) {
    Data dd(m);
    forwardKinematics(m, dd, q);
    MatrixX J6(6, 4);
    frameJacobian(m, dd, tcp, J6);
    J = {J6.topRows(2), J6.row(5), MatrixX::Identity(4, 4).topRows(1)};
    M = crba(m, dd, q);
  };
  StabilityRun run;
  const long steps = std::lround(duration / dt);
  std::array<double, 3> S_prev{};
  for (long k = 0; k <= steps; ++k) {
    const VectorX q = plant.q(), qd = plant.qd();
    std::vector<MatrixX> J;
    MatrixX M;
    jac(q, J, M);
    MatrixX C;
    coriolisMatrix(m, d, q, qd, C);
    forwardKinematics(m, d, q);
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, tcp, R, p);
    const Eigen::Vector2d e1 = p.head<2>() - xd;
    const double e2 = q.sum() - phid, e3 = q[0] - q1d;
    std::vector<Level> L(3);
    L[0] = {J[0], K1 * e1, D1 * MatrixX::Identity(2, 2), 0.5 * K1 * e1.squaredNorm()};
    L[1] = {J[1], VectorX::Constant(1, K2 * e2), MatrixX::Constant(1, 1, D2), 0.5 * K2 * e2 * e2};
    L[2] = {J[2], VectorX::Constant(1, K3 * e3), MatrixX::Constant(1, 1, D3), 0.5 * K3 * e3 * e3};
    const MultiLevelOutput o = multiLevelCompliance(L, M, C, q, qd, jac, with_mu);
    const std::array<double, 3> S = {o.S[0], o.S[1], o.S[2]};
    run.t.push_back(k * dt);
    run.S.push_back(S);
    run.Sdot.push_back(k == 0 ? std::array<double, 3>{0, 0, 0}
                              : std::array<double, 3>{(S[0] - S_prev[0]) / dt, (S[1] - S_prev[1]) / dt, (S[2] - S_prev[2]) / dt});
    S_prev = S;
    run.err.push_back({e1.norm(), std::abs(e2), std::abs(e3)});
    std::array<double, 3> s565{}, s567{}, cpl{};
    for (int l = 0; l < 3; ++l) {
      const VectorX xd_l = L[l].J * qd, F = L[l].grad + L[l].D * xd_l, &w = o.w[l];
      s565[l] = -w.dot(F) + L[l].grad.dot(xd_l);  // (5.65), free motion
      s567[l] = -w.dot(L[l].D * w);                 // (5.67)
      cpl[l] = (L[l].grad - L[l].D * w).dot(xd_l - w);
    }
    run.Sdot_565.push_back(s565);
    run.Sdot_567.push_back(s567);
    run.coupling.push_back(cpl);
    run.final_err = run.err.back();
    if (k == steps) break;
    const VectorX tau = computeGravity(m, d, q) + o.tau;
    if (!tau.allFinite()) {
      run.finite = false;
      break;
    }
    plant.setCommand(tau, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    plant.step();
  }
  return run;
}

StorageTerms storageTerms(const StabilityRun& r) {
  StorageTerms e;
  if (r.S.size() < 2) return e;
  const double dt = r.t[1] - r.t[0];
  size_t g = 0;
  while (g < r.S.size() && r.S[g][0] >= 1e-5 * r.S[0][0]) ++g;
  std::array<double, 3> err{}, rise{};
  for (size_t k = 0; k + 1 < r.S.size(); ++k)
    for (int l = 0; l < 3; ++l) {
      const double fd = (r.S[k + 1][l] - r.S[k][l]) / dt, an = 0.5 * (r.Sdot_565[k][l] + r.Sdot_565[k + 1][l]);
      const double c = 0.5 * (r.coupling[k][l] + r.coupling[k + 1][l]);
      err[l] = std::max(err[l], std::abs(fd - an));
      e.sdot_max[l] = std::max(e.sdot_max[l], std::abs(an));
      if (fd > 0) rise[l] = std::max(rise[l], fd - c);  // the (5.67) part is <= 0
      e.coupling_max[l] = std::max(e.coupling_max[l], std::abs(r.coupling[k][l]));
      if (k >= g) e.coupling_max_converged[l] = std::max(e.coupling_max_converged[l], std::abs(r.coupling[k][l]));
    }
  for (int l = 0; l < 3; ++l) {
    e.fd_error[l] = err[l] / std::max(e.sdot_max[l], 1e-300);
    e.unexplained_rise[l] = rise[l] / std::max(e.sdot_max[l], 1e-300);
  }
  return e;
}

double totalIncreaseAfter(const StabilityRun& r, int level, int gate, double fraction) {
  size_t k0 = r.S.size();
  for (size_t k = 0; k < r.S.size(); ++k)
    if (r.S[k][gate] < fraction * r.S[0][gate]) {
      k0 = k + 1;
      break;
    }
  double sum = 0;
  for (size_t k = std::max<size_t>(k0, 1); k < r.S.size(); ++k) sum += std::max(0.0, r.S[k][level] - r.S[k - 1][level]);
  return sum;
}

double maxIncreaseAfter(const StabilityRun& r, int level, int gate, double fraction) {
  size_t k0 = 1;
  if (gate >= 0) {
    k0 = r.S.size();
    for (size_t k = 0; k < r.S.size(); ++k)
      if (r.S[k][gate] < fraction * r.S[0][gate]) {
        k0 = k + 1;
        break;
      }
  }
  double inc = -INFINITY;
  for (size_t k = std::max<size_t>(k0, 1); k < r.S.size(); ++k) inc = std::max(inc, r.S[k][level] - r.S[k - 1][level]);
  return inc;
}

UnilateralRun runPlanar3Unilateral(bool continuous, double n_prime_max, double m0, double duration) {
  const Model m = planarArm(3, false);
  Data d(m);
  const double dt = 1e-3, friction = 0.5;  // viscous joint friction of the plant [Nm s/rad]
  Plant plant(m, planarPlant(dt));
  VectorX q0(3);
  q0 << 0.5, -1.0, 1.2;
  plant.setState(q0, VectorX::Zero(3));
  const int tcp = m.frameId("tcp");
  auto manip = [&](const VectorX& q) {
    Data dd(m);
    forwardKinematics(m, dd, q);
    MatrixX J6(6, 3);
    frameJacobian(m, dd, tcp, J6);
    return manipulability(J6.topRows(2));
  };
  forwardKinematics(m, d, q0);
  Eigen::Matrix3d R;
  Eigen::Vector3d p0;
  framePose(m, d, tcp, R, p0);
  // toward the stretched arm: the reference runs in 3 s to a goal out of reach, so the TCP task
  // conflicts with the singularity avoidance
  const Eigen::Vector2d pstart = p0.head<2>();
  const double ang = std::atan2(pstart.y(), pstart.x()) - 0.6;
  const Eigen::Vector2d pgoal = 1.6 * Eigen::Vector2d(std::cos(ang), std::sin(ang));  // beyond the reach
  const double T = 3.0, K = 300, D = 25, ks = 100, ds = 2.0;
  const SmoothActivation act = SmoothActivation::fromSlope(m0 - 1.5 / n_prime_max, n_prime_max);  // theta in [m0 - 1.5/N', m0]
  UnilateralRun run;
  VectorX tau_prev = VectorX::Zero(3);
  double theta_prev = manip(q0), a_prev = 0;
  bool first = true;
  run.manip_min = INFINITY;
  const long steps = std::lround(duration / dt);
  MatrixX J6(6, 3);
  for (long k = 0; k <= steps; ++k) {
    const double t = k * dt;
    const VectorX q = plant.q(), qd = plant.qd();
    forwardKinematics(m, d, q);
    frameJacobian(m, d, tcp, J6);
    framePose(m, d, tcp, R, p0);
    const double s = std::min(1.0, t / T), sp = s * s * s * (10 - 15 * s + 6 * s * s);
    const Eigen::Vector2d xref = pstart + sp * (pgoal - pstart);
    const MatrixX J2 = J6.topRows(2);
    const Eigen::Vector2d F = -K * (p0.head<2>() - xref) - D * (J2 * qd);
    const VectorX tau2 = J2.transpose() * F;
    // singularity avoidance (3.56) with the gradient by central differences
    const double th = manip(q);
    VectorX g(3);
    for (int j = 0; j < 3; ++j) {
      VectorX a = q, b = q;
      a[j] += 1e-6, b[j] -= 1e-6;
      g[j] = (manip(a) - manip(b)) / 2e-6;
    }
    VectorX tau1 = VectorX::Zero(3);
    const Eigen::RowVectorXd J1 = g.transpose() / std::max(g.norm(), 1e-12);
    if (th < m0) tau1 = -2 * ks * (th - m0) * g - ds * J1.transpose() * J1.dot(qd);
    const double a = continuous ? 1.0 - act.N(th) : (th < m0 ? 1.0 : 0.0);
    auto command = [&](double av) { return VectorX(tau1 + rowProjector(J1, av) * tau2); };
    const VectorX tau = command(a);
    if (!first) {
      const double rate = (tau - tau_prev).cwiseAbs().maxCoeff() / dt;
      // (4.67) with |dN/dtheta| <= N'_max (4.69): the transition adds at most
      // N'_max |theta_dot| |J1^T J1 tau_2|; the rest is the rate with the activation held
      const VectorX held = command(a_prev);
      const double rest = (held - tau_prev).cwiseAbs().maxCoeff() / dt;
      const double trans = n_prime_max * std::abs(th - theta_prev) / dt * (J1.transpose() * J1.dot(tau2)).cwiseAbs().maxCoeff();
      const double bound = trans + rest;
      run.tau_rate_max = std::max(run.tau_rate_max, rate);
      run.bound_max = std::max(run.bound_max, bound);
      if (bound > 1e-9) run.bound_ratio_max = std::max(run.bound_ratio_max, rate / bound);
      if (std::abs(th - theta_prev) > 1e-12)
        run.activation_slope_max = std::max(run.activation_slope_max, std::abs(a - a_prev) / std::abs(th - theta_prev));
      if (k % 10 == 0) run.tau_rate.push_back(rate), run.bound.push_back(bound);
      if ((a >= 0.5) != (a_prev >= 0.5)) ++run.transitions;
    } else if (k % 10 == 0) {
      run.tau_rate.push_back(0), run.bound.push_back(0);
    }
    if (std::isnan(run.first_activation) && a > 0) run.first_activation = t;
    if (k % 10 == 0) run.t.push_back(t), run.manip.push_back(th), run.activation.push_back(a);
    run.manip_min = std::min(run.manip_min, th);
    run.final_manip = th;
    first = false;
    tau_prev = tau;
    theta_prev = th;
    a_prev = a;
    if (k == steps) break;
    plant.setCommand(tau - friction * qd, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    plant.step();
  }
  return run;
}

}  // namespace chore
