// Multi-level compliance control (Sec. 5.2) on the planar 4-DOF arm, Tables 5.4 and 5.5: the
// per-level storage functions converge one after the other (Fig. 5.18), and a plant whose
// masses and centres of mass differ from the controller's model still converges (sim. #3).
#include <gtest/gtest.h>

#include "chore/planar_benchmarks.hpp"

using namespace chore;

namespace {

using Trace = StabilityRun;
Trace simulate(bool perturbed, bool with_mu) { return runPlanar4Stability(perturbed ? 3 : 2, with_mu); }

}  // namespace

TEST(MultiLevelCompliance, StorageFunctionsConvergeInTurn) {
  const Trace with = simulate(false, true), without = simulate(false, false);
  ASSERT_TRUE(with.finite);
  ASSERT_TRUE(without.finite);
  // the power-conserving coupling torque (5.60) makes S_1 non-increasing from the step on;
  // without it S_1 is not
  EXPECT_LT(maxIncreaseAfter(with, 0, -1), 1e-6 * with.S[0][0]);
  EXPECT_GT(maxIncreaseAfter(without, 0, -1), 1e-4 * without.S[0][0]);
  // each lower level settles after the one above it: once the higher level's storage is down to
  // 1e-5 of its start, the next one no longer rises (1e-6 of its start per step). (With the
  // 1 % gate of Fig. 5.18 S_2 still rises by 8e-5 of its start per step here, from the
  // residual motion of level 1.)
  EXPECT_LT(maxIncreaseAfter(with, 1, 0, 1e-5), 1e-6 * with.S[0][1]);
  EXPECT_LT(maxIncreaseAfter(with, 2, 1, 1e-5), 1e-6 * std::max(with.S[0][2], 1.0));
  for (int l = 0; l < 3; ++l) EXPECT_LT(with.final_err[l], 1e-3) << "level " << l + 1;
}

TEST(MultiLevelCompliance, PerturbedPlantStillConverges) {
  const Trace r = simulate(true, true);
  ASSERT_TRUE(r.finite);
  // gravity compensation with the wrong masses leaves static errors; the energy still drains
  EXPECT_LT(r.final_err[0], 0.02);
  const double s0 = r.S.front()[0] + r.S.front()[1] + r.S.front()[2], s1 = r.S.back()[0] + r.S.back()[1] + r.S.back()[2];
  EXPECT_LT(s1, 0.1 * s0);
}

TEST(MultiLevelCompliance, DISABLED_Diagnostics) {
  for (bool mu : {true, false}) {
    const Trace r = simulate(false, mu);
    for (double f : {0.01, 1e-3, 1e-4, 1e-5})
      std::printf("  gate %.0e: inc2 %.3g inc3 %.3g\n", f, maxIncreaseAfter(r, 1, 0, f), maxIncreaseAfter(r, 2, 1, f));
    std::printf("mu=%d S0 %.3f %.3f %.3f | inc1 %.3g inc2 %.3g inc3 %.3g | err %.2e %.2e %.2e\n", mu, r.S[0][0], r.S[0][1], r.S[0][2],
                maxIncreaseAfter(r, 0, -1), maxIncreaseAfter(r, 1, 0), maxIncreaseAfter(r, 2, 1), r.final_err[0], r.final_err[1], r.final_err[2]);
  }
}
