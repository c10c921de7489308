// Task-library pieces: the C^1 activation with its slope bound, the (1 x n) projector, the
// self-collision distances (the tasks themselves, as the controller runs them: test_wb_tasks.cpp).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "chore/projectors.hpp"
#include "chore/tasks.hpp"

using namespace chore;

TEST(Tasks, SmoothActivationIsC1WithTheSlopeBound) {
  const double npmax = 30;  // Sec. 4.4.3
  const SmoothActivation s = SmoothActivation::fromSlope(0.2, npmax);
  EXPECT_DOUBLE_EQ(s.N(s.theta1), 0);
  EXPECT_DOUBLE_EQ(s.N(s.theta2), 1);
  EXPECT_DOUBLE_EQ(s.dN(s.theta1), 0);
  EXPECT_DOUBLE_EQ(s.dN(s.theta2), 0);
  EXPECT_NEAR(s.dN(0.5 * (s.theta1 + s.theta2)), npmax, 1e-9);
  double prev = -1, maxslope = 0;
  for (double th = 0.1; th < s.theta2 + 0.1; th += 1e-4) {
    const double n = s.N(th);
    EXPECT_GE(n, prev);
    prev = n;
    maxslope = std::max(maxslope, s.dN(th));
    const double fd = (s.N(th + 1e-7) - s.N(th - 1e-7)) / 2e-7;
    EXPECT_NEAR(s.dN(th), fd, 1e-4 * (1 + fd));
  }
  EXPECT_LE(maxslope, npmax * (1 + 1e-9));
}

TEST(Tasks, RowProjectorInterpolatesBetweenFreeAndLocked) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::RowVectorXd J(7);
  for (int i = 0; i < 7; ++i) J[i] = u(rng);
  const MatrixX I = MatrixX::Identity(7, 7);
  EXPECT_LT((rowProjector(J, 0) - I).norm(), 1e-15);
  // fully active: the statically consistent projector of the constraint, I - J^+ J
  const MatrixX N1 = rowProjector(J, 1);
  EXPECT_LT((N1 - taskProjector(MatrixX(J), I)).norm(), 1e-12);
  EXPECT_LT((N1 * J.transpose()).norm(), 1e-12);
  for (double a : {0.25, 0.5, 0.9}) {
    const MatrixX N = rowProjector(J, a);
    EXPECT_LT((N - N.transpose()).norm(), 1e-15);
    EXPECT_LT((N * J.transpose() - (1 - a) * J.transpose()).norm(), 1e-12);  // the critical direction, scaled
    Eigen::SelfAdjointEigenSolver<MatrixX> es(N);
    EXPECT_GE(es.eigenvalues().minCoeff(), 1 - a - 1e-12);
    EXPECT_LE(es.eigenvalues().maxCoeff(), 1 + 1e-12);
  }
}

#include "chore/self_collision.hpp"

// Self-collision avoidance: enough pairs (Fig. 3.2 has 302) and distances that agree with the
// swept-sphere geometry (the task's force as the potential's gradient: test_wb_tasks.cpp).
TEST(SelfCollision, PairsAndDistances) {
  const Model m = loadUrdf(defaultUrdfPath());
  Data d(m);
  SelfCollision sc(m);
  EXPECT_GE(sc.pairCount(), 300u);  // Fig. 3.2: 302 pairs of 28 volumes (with the floor)
  // the home posture with the left forearm brought close to the right one
  VectorX q = VectorX::Zero(m.nq);
  const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
  const double mirror[7] = {-1, 1, -1, 1, -1, 1, -1};
  for (int i = 0; i < 7; ++i) {
    q[m.coordId("right_arm_" + std::to_string(i + 1))] = arm[i];
    q[m.coordId("left_arm_" + std::to_string(i + 1))] = arm[i] * mirror[i];
  }
  q[m.coordId("torso_2")] = 0.15;
  q[m.coordId("torso_3")] = 0.3;
  q[m.coordId("left_arm_1")] += 0.45;  // swing the left arm inward
  forwardKinematics(m, d, q);
  // sphere-sphere distances match the geometry exactly
  for (const auto& p : sc.distances(d)) {
    if (p.a < 0) {  // the floor
      EXPECT_GT(p.d, 0.0);
      continue;
    }
    const Volume& a = m.volumes[p.a];
    const Volume& b = m.volumes[p.b];
    if (a.type == VolumeType::Sphere && b.type == VolumeType::Sphere) {
      const Eigen::Vector3d ca = d.op[a.body] + d.oR[a.body] * a.a, cb = d.op[b.body] + d.oR[b.body] * b.a;
      EXPECT_NEAR(p.d, (ca - cb).norm() - a.radius - b.radius, 1e-6) << a.name << " " << b.name;
    }
  }
}

// nearDistances (the controller's cycle) against distances: the pairs within the cutoff the
// same, bit for bit and in order with their indices, and the far ones' smallest bound, at
// random postures and for cutoffs from none to all pairs; with a field (the task's d0), the
// pairs inside it the same and the smallest distance the same.
TEST(SelfCollision, NearDistancesAreTheExactOnesAndTheSmallestBound) {
  const Model m = loadUrdf(defaultUrdfPath());
  Data d(m);
  SelfCollision sc(m);
  std::mt19937 rng(5);
  int far_seen = 0, near_seen = 0, pruned_out = 0;
  for (int trial = 0; trial < 20; ++trial) {
    VectorX q = VectorX::Zero(m.nq);
    for (int k = m.n_base; k < m.nq; ++k) {
      const double lo = std::max(m.lower[k], -2.0), hi = std::min(m.upper[k], 2.0);
      q[k] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    forwardKinematics(m, d, q);
    for (double cutoff : {-1.0, 0.05, 0.3, double(INFINITY)}) {
      const std::vector<PairDistance> all = sc.distances(d, cutoff);  // a copy: the next call reuses it
      double far_min = 0;
      const std::vector<PairDistance>& near = sc.nearDistances(d, cutoff, &far_min);
      double expect_far = INFINITY;
      std::vector<const PairDistance*> exact;
      for (size_t k = 0; k < all.size(); ++k) {
        EXPECT_EQ(all[k].index, static_cast<int>(k));
        if (all[k].bound) expect_far = std::min(expect_far, all[k].d), ++far_seen;
        else exact.push_back(&all[k]);
      }
      EXPECT_EQ(far_min, expect_far);
      ASSERT_EQ(near.size(), exact.size()) << "cutoff " << cutoff;
      near_seen += static_cast<int>(near.size());
      for (size_t k = 0; k < near.size(); ++k) {
        const PairDistance &n = near[k], &e = *exact[k];
        EXPECT_EQ(n.index, e.index);
        EXPECT_EQ(n.a, e.a);
        EXPECT_EQ(n.b, e.b);
        EXPECT_EQ(n.d, e.d);  // bit for bit
        EXPECT_EQ(n.pa, e.pa);
        EXPECT_EQ(n.pb, e.pb);
        EXPECT_EQ(n.e, e.e);
        EXPECT_FALSE(n.bound);
      }
      // with a field below the cutoff (the task's d0): every pair nearer than the field listed
      // with the same bits and in order, the pairs beyond it only where they may be the closest,
      // the smallest distance the same
      for (double field : {0.0, 0.05, 0.15}) {
        if (!(field < cutoff)) continue;
        double far_f = 0;
        const std::vector<PairDistance>& pruned = sc.nearDistances(d, cutoff, &far_f, field);
        EXPECT_EQ(far_f, expect_far);
        double min_all = expect_far, min_pruned = far_f;
        std::vector<const PairDistance*> inside;
        for (const PairDistance* e : exact) {
          min_all = std::min(min_all, e->d);
          if (e->d < field) inside.push_back(e);
        }
        std::vector<const PairDistance*> listed_inside;
        for (const auto& n : pruned) {
          min_pruned = std::min(min_pruned, n.d);
          EXPECT_EQ(n.d, all[n.index].d) << "index " << n.index;
          if (n.d < field) listed_inside.push_back(&n);
        }
        EXPECT_EQ(min_pruned, min_all) << "cutoff " << cutoff << ", field " << field;
        ASSERT_EQ(listed_inside.size(), inside.size()) << "cutoff " << cutoff << ", field " << field;
        for (size_t k = 0; k < inside.size(); ++k) EXPECT_EQ(listed_inside[k]->index, inside[k]->index);
        pruned_out += static_cast<int>(exact.size() - pruned.size());
      }
    }
  }
  EXPECT_GT(far_seen, 0);
  EXPECT_GT(near_seen, 0);
  EXPECT_GT(pruned_out, 0);  // the field leaves pairs out
  std::printf("the field left %d exact distances out\n", pruned_out);
}
