// Table 4.3 on the full robot: each projector has the properties the thesis claims, and the
// properties it is claimed not to have really fail somewhere.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <map>
#include <random>

#include "chore/projectors.hpp"

using namespace chore;

namespace {

const Model& robot() {
  static Model m = loadUrdf(defaultUrdfPath());
  return m;
}

struct Sample {
  std::vector<MatrixX> J;
  MatrixX M, Mload, K;
};

// Three levels on the whole body: right TCP (6), left TCP (6), head position (3); they share the
// base and torso, so they are not orthogonal.
Sample sample(std::mt19937& rng) {
  const Model& m = robot();
  Data d(m);
  VectorX q(m.nq);
  for (int i = 0; i < m.nq; ++i) {
    const double lo = std::max(m.lower[i], -2.0), hi = std::min(m.upper[i], 2.0);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  Sample s;
  s.M = crba(m, d, q);
  forwardKinematics(m, d, q);
  MatrixX J(6, m.nq);
  frameJacobian(m, d, m.frameId("right_tcp"), J);
  s.J.push_back(J);
  frameJacobian(m, d, m.frameId("left_tcp"), J);
  s.J.push_back(J);
  frameJacobian(m, d, m.frameId("head_link"), J);
  s.J.push_back(J.topRows(3));
  s.J.push_back(MatrixX::Identity(m.nq, m.nq).topRows(2));  // a 4th level: two base coordinates
  // a load of 5 kg at the right TCP (4.36): M + J_1^T L J_1
  MatrixX L = MatrixX::Zero(6, 6);
  L.topLeftCorner(3, 3) = 5.0 * Eigen::Matrix3d::Identity();
  L.bottomRightCorner(3, 3) = 0.02 * Eigen::Matrix3d::Identity();
  s.Mload = s.M + s.J[0].transpose() * L * s.J[0];
  // joint stiffness K(q0): diagonal, SPD
  s.K = MatrixX::Zero(m.nq, m.nq);
  for (int i = 0; i < m.nq; ++i) s.K(i, i) = std::uniform_real_distribution<double>(50, 500)(rng);
  return s;
}

double rel(const MatrixX& A, double scale) { return A.norm() / std::max(1.0, scale); }

// Property values over levels: for each (higher i, lower j) pair the largest violation.
struct Props {
  double static_l1 = 0, static_all = 0, dyn_l1 = 0, dyn_all = 0, idem = 0, load_l1 = 0, load_all = 0;
};

Props measure(ProjectorKind k, const Sample& s) {
  Props p;
  const auto N = nullSpaceProjectors(k, s.J, s.M, s.K);
  const auto NL = nullSpaceProjectors(k, s.J, s.Mload, s.K);
  const MatrixX Minv = s.M.inverse();
  for (size_t j = 1; j < N.size(); ++j) {
    for (size_t i = 0; i < j; ++i) {
      const double st = rel(N[j] * s.J[i].transpose(), s.J[i].norm());
      const double dy = rel(s.J[i] * Minv * N[j], (s.J[i] * Minv).norm());
      // "level 1" in Table 4.3: the first null-space level, N_2 with respect to level 1
      if (i == 0 && j == 1) p.static_l1 = st, p.dyn_l1 = dy;
      p.static_all = std::max(p.static_all, st);
      p.dyn_all = std::max(p.dyn_all, dy);
    }
    p.idem = std::max(p.idem, rel(N[j] * N[j] - N[j], N[j].norm()));
    const double ld = rel(NL[j] - N[j], N[j].norm());
    if (j == 1) p.load_l1 = ld;
    p.load_all = std::max(p.load_all, ld);
  }
  return p;
}

}  // namespace

TEST(Projectors, Table43PropertiesHoldWhereClaimedAndFailWhereNot) {
  std::mt19937 rng(43);
  const double yes = 1e-8, no = 1e-3;  // holds: below yes everywhere; fails: above no somewhere
  std::map<ProjectorKind, Props> worst, best;
  for (int k = 0; k < 20; ++k) {
    const Sample s = sample(rng);
    for (ProjectorKind kind : allProjectorKinds()) {
      const Props p = measure(kind, s);
      Props& w = worst[kind];
      w.static_l1 = std::max(w.static_l1, p.static_l1), w.static_all = std::max(w.static_all, p.static_all);
      w.dyn_l1 = std::max(w.dyn_l1, p.dyn_l1), w.dyn_all = std::max(w.dyn_all, p.dyn_all);
      w.idem = std::max(w.idem, p.idem), w.load_l1 = std::max(w.load_l1, p.load_l1), w.load_all = std::max(w.load_all, p.load_all);
    }
  }
  using K = ProjectorKind;
  auto check = [&](K kind, const char* prop, double v, bool claimed) {
    if (claimed)
      EXPECT_LT(v, yes) << projectorName(kind) << ": " << prop << " is claimed but violated by " << v;
    else
      EXPECT_GT(v, no) << projectorName(kind) << ": " << prop << " is claimed false but never fails (" << v << ")";
  };
  // Table 4.3 columns: strict static, strict dynamic, idempotent, load independence
  const auto& W = worst;
  check(K::SuccessiveStatic, "static strictness, level 1", W.at(K::SuccessiveStatic).static_l1, true);
  check(K::SuccessiveStatic, "static strictness, all levels", W.at(K::SuccessiveStatic).static_all, false);
  check(K::SuccessiveStatic, "dynamic strictness", W.at(K::SuccessiveStatic).dyn_l1, false);
  check(K::SuccessiveStatic, "idempotence", W.at(K::SuccessiveStatic).idem, false);
  check(K::SuccessiveDynamic, "static strictness, level 1", W.at(K::SuccessiveDynamic).static_l1, true);
  check(K::SuccessiveDynamic, "static strictness, all levels", W.at(K::SuccessiveDynamic).static_all, false);
  check(K::SuccessiveDynamic, "dynamic strictness, level 1", W.at(K::SuccessiveDynamic).dyn_l1, true);
  check(K::SuccessiveDynamic, "dynamic strictness, all levels", W.at(K::SuccessiveDynamic).dyn_all, false);
  check(K::SuccessiveDynamic, "idempotence", W.at(K::SuccessiveDynamic).idem, false);
  check(K::SuccessiveDynamic, "load independence, level 1", W.at(K::SuccessiveDynamic).load_l1, true);
  check(K::SuccessiveDynamic, "load independence, all levels", W.at(K::SuccessiveDynamic).load_all, false);
  check(K::AugmentedStatic, "static strictness", W.at(K::AugmentedStatic).static_all, true);
  check(K::AugmentedStatic, "dynamic strictness", W.at(K::AugmentedStatic).dyn_l1, false);
  check(K::AugmentedStatic, "idempotence", W.at(K::AugmentedStatic).idem, true);
  for (K kind : {K::AugmentedDynamic, K::AugmentedGeneral}) {
    check(kind, "static strictness", W.at(kind).static_all, true);
    check(kind, "dynamic strictness", W.at(kind).dyn_all, true);
    check(kind, "idempotence", W.at(kind).idem, true);
    check(kind, "load independence", W.at(kind).load_all, true);
  }
  check(K::AugmentedAcceleration, "dynamic strictness", W.at(K::AugmentedAcceleration).dyn_all, true);
  check(K::AugmentedAcceleration, "idempotence", W.at(K::AugmentedAcceleration).idem, true);
  check(K::AugmentedAcceleration, "load independence", W.at(K::AugmentedAcceleration).load_all, false);
  // Table 4.3 lists the static hierarchy of (4.42) as strict, but M (I - J^+ J) M^-1 J^T is not
  // zero for W = I (it is for W = M inside): measured, it fails, and the test says so.
  check(K::AugmentedAcceleration, "static strictness (measured: not strict for W = I)", W.at(K::AugmentedAcceleration).static_all, false);
  check(K::None, "static strictness", W.at(K::None).static_l1, false);
  check(K::None, "dynamic strictness", W.at(K::None).dyn_l1, false);
  // the stiffness-consistent projector (4.51) keeps the strict static hierarchy and idempotence
  check(K::AugmentedStiffness, "static strictness", W.at(K::AugmentedStiffness).static_all, true);
  check(K::AugmentedStiffness, "idempotence", W.at(K::AugmentedStiffness).idem, true);
}

// Any weighting of the general form (4.33) gives Khatib's projector (Sec. 4.2.2).
TEST(Projectors, GeneralWeightingEqualsKhatib) {
  std::mt19937 rng(7);
  for (int k = 0; k < 5; ++k) {
    const Sample s = sample(rng);
    const auto A = nullSpaceProjectors(ProjectorKind::AugmentedDynamic, s.J, s.M);
    const auto B = nullSpaceProjectors(ProjectorKind::AugmentedGeneral, s.J, s.M);
    for (size_t i = 0; i < A.size(); ++i) EXPECT_LT((A[i] - B[i]).norm(), 1e-8 * A[i].norm()) << "level " << i + 1;
  }
}

TEST(Projectors, NamesRoundTrip) {
  for (ProjectorKind k : allProjectorKinds()) {
    ProjectorKind back;
    ASSERT_TRUE(projectorFromName(projectorName(k), &back));
    EXPECT_EQ(back, k);
  }
  ProjectorKind x;
  EXPECT_FALSE(projectorFromName("sideways", &x));
}
