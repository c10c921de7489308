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
  // at the 1 % gate of Fig. 5.18 the rises add up to less than 1 % of the level's start: on the
  // figure's scale (0 to the start value) S_2 and S_3 fall monotonically from there
  const double rise2 = totalIncreaseAfter(with, 1, 0, 0.01), rise3 = totalIncreaseAfter(with, 2, 1, 0.01);
  std::printf("after the 1 %% gates: S_2 rises by %.3g J in all (%.2g of its start), S_3 by %.3g J (%.2g)\n", rise2,
              rise2 / with.S[0][1], rise3, rise3 / with.S[0][2]);
  EXPECT_LT(rise2, 0.01 * with.S[0][1]);
  EXPECT_LT(rise3, 0.01 * with.S[0][2]);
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

// (5.65)-(5.67) along the run: the finite-difference dS_i/dt is the state's (5.65); level 1 has
// no coupling term, so S_1 obeys (5.67) and cannot rise; every rise of S_2 and S_3 is the
// coupling through the higher levels' velocities, which vanishes as they converge. Without
// tau_mu (5.60) none of this holds (the test's own negative case).
TEST(MultiLevelCompliance, StorageDerivativeIsTheThesisTerms) {
  for (bool mu : {true, false}) {
    const Trace r = simulate(false, mu);
    const StorageTerms e = storageTerms(r);
    for (int l = 0; l < 3; ++l) {
      std::printf("tau_mu %d level %d: |dS/dt - (5.65)| <= %.2g of max |dS/dt| (%.3g W); rise beyond the coupling %.2g of it; "
                  "coupling %.3g W, %.3g W once S_1 < 1e-5\n",
                  mu, l + 1, e.fd_error[l], e.sdot_max[l], e.unexplained_rise[l], e.coupling_max[l], e.coupling_max_converged[l]);
      if (mu) {
        // what differs is the plant's zero-order hold of the torque over each 0.2 ms step
        EXPECT_LT(e.fd_error[l], 0.05) << l;
        EXPECT_LT(e.unexplained_rise[l], 1e-4) << l;
      }
    }
    if (mu) {
      EXPECT_LT(e.coupling_max[0], 1e-9 * e.sdot_max[0]);            // S_1: (5.67) everywhere
      EXPECT_GT(e.coupling_max[1], 0.1 * e.sdot_max[1]);             // S_2 coupled while level 1 moves
      EXPECT_LT(e.coupling_max_converged[1], 1e-3 * e.coupling_max[1]);  // and no longer once it stopped
    } else {
      EXPECT_GT(std::max({e.fd_error[0], e.fd_error[1], e.fd_error[2]}), 0.1);
      EXPECT_GT(e.unexplained_rise[0], 1e-2);
    }
  }
}
