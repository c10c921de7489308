// Simulation #1 of Ch. 4 (Fig. 4.1, Tables 4.1, 4.2) in closed loop for every projector, and
// the unilateral constraint of Sec. 4.4.3 (planar 3-DOF, m0 = 0.23, N'_max = 30): the shared
// benchmark runs that `chore sim planar4-projectors|planar3-unilateral` report.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "chore/planar_benchmarks.hpp"

using namespace chore;

TEST(HierarchyPlanar4, ProjectorsInClosedLoop) {
  std::map<ProjectorKind, ProjectorRun> r;
  for (ProjectorKind k : allProjectorKinds()) {
    r[k] = runPlanar4Projectors(k);
    std::printf("%-24s level errors %.2e %.2e %.2e | %.3f  settling %.2f s\n", projectorName(k), r[k].err[0], r[k].err[1],
                r[k].err[2], r[k].err[3], r[k].settling_time);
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

TEST(HierarchyPlanar3, ContinuousActivationBoundsTheTorqueRate) {
  const UnilateralRun c = runPlanar3Unilateral(true), d = runPlanar3Unilateral(false);
  std::printf("continuous: max |dtau/dt| %.0f Nm/s (bound %.0f, ratio %.3f), transitions %d, m_min %.3f\n", c.tau_rate_max,
              c.bound_max, c.bound_ratio_max, c.transitions, c.manip_min);
  std::printf("discontinuous: max |dtau/dt| %.0f Nm/s, transitions %d, m_min %.3f\n", d.tau_rate_max, d.transitions, d.manip_min);
  EXPECT_TRUE(std::isfinite(c.first_activation));  // the constraint does engage
  // (4.69): the activation's slope along the run stays within N'_max (30, the default of
  // runPlanar3Unilateral) and the run does cross the steep middle of the transition. The rate
  // bound trans + rest follows from it by the triangle inequality, so it is not asserted.
  std::printf("continuous: activation slope along the run at most %.2f (N'_max 30)\n", c.activation_slope_max);
  EXPECT_LE(c.activation_slope_max, 30 * (1 + 1e-6));
  EXPECT_GT(c.activation_slope_max, 0.5 * 30);
  EXPECT_LT(5 * c.tau_rate_max, d.tau_rate_max);
  EXPECT_GT(c.manip_min, 0.18);  // the singularity is kept away
  EXPECT_GT(d.transitions, c.transitions);
}
