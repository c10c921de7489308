// The thesis's planar benchmark systems, simulated in closed loop with the reference
// implementations of the projectors (Ch. 4) and of multi-level compliance control (Sec. 5.2).
// Shared by the ctest suites and by `chore sim planar4-projectors|planar4-stability|
// planar3-unilateral`.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "chore/model.hpp"
#include "chore/projectors.hpp"

namespace chore {

// n links of 0.5 m in the x-y plane, revolute about z, pointing up (+y) at q = 0, 1 kg point
// masses at mid-link (tiny rotational inertia), gravity along -y (Fig. 4.1; Fig. 4.11 for n = 3).
Model planarArm(int n, bool gravity = true);

// Simulation #1 of Ch. 4 (Tables 4.1, 4.2): TCP x, TCP y, TCP orientation, joint impedance on
// four levels under one projector variant, 4 s at 5 kHz.
struct ProjectorRun {
  std::array<double, 4> err{};       // steady-state error per level (levels 1-3 task, 4: |q - q0|)
  double settling_time = NAN;        // last time any of levels 1-3 was off its final value by > 1 mm
  std::vector<double> t;
  std::vector<std::array<double, 4>> e;  // error per level, every 10 ms
};
ProjectorRun runPlanar4Projectors(ProjectorKind kind, double duration = 4.0);

// Simulations #1-#3 of Sec. 5.2.5 (Tables 5.4, 5.5): multi-level compliance control with or
// without tau_mu; #3 runs the plant with the thesis's model error (first two link masses -10 %,
// last two +10 %, every point mass 5 cm closer to the TCP).
struct StabilityRun {
  std::vector<double> t;
  std::vector<std::array<double, 3>> S, Sdot, err;
  // per sample, from the state: dS_i/dt by (5.65); its part (5.67), -w_i^T D_i w_i with
  // w_i = J_i Z_i^T v_i, which is all of it within A_{i-1}; and the rest, the coupling
  // (grad_i - D_i w_i)^T (J_i qdot - w_i) through the higher levels' velocities
  std::vector<std::array<double, 3>> Sdot_565, Sdot_567, coupling;
  std::array<double, 3> final_err{};
  bool finite = true;
};
StabilityRun runPlanar4Stability(int sim, bool with_mu = true, double duration = 5.0);
// How the run's storage functions follow (5.65)-(5.67), per level: fd_error, the largest
// |(S(k+1) - S(k))/dt - mean (5.65)| over max |dS/dt|; unexplained_rise, the largest rise rate
// beyond the coupling term over max |dS/dt|; the coupling's largest |value| over the run and
// after S_1 fell below 1e-5 of its start.
struct StorageTerms {
  std::array<double, 3> fd_error{}, sdot_max{}, unexplained_rise{}, coupling_max{}, coupling_max_converged{};
};
StorageTerms storageTerms(const StabilityRun& r);
// the sum of all one-step increases of S_level after S_gate fell below fraction of its start
double totalIncreaseAfter(const StabilityRun& r, int level, int gate, double fraction);
// largest one-step increase of S_level after the first sample where S_gate fell below
// fraction * S_gate(0); gate < 0: from the start
double maxIncreaseAfter(const StabilityRun& r, int level, int gate, double fraction = 0.01);

// Sec. 4.4.3: planar 3-DOF arm (no gravity, viscous joint friction), a Cartesian impedance on a
// trajectory toward the stretched singularity below a singularity avoidance (m0 = 0.23) as
// unilateral primary task, with the (1 x n) projector (4.72) and a C1 transition (4.68) of slope
// N'_max, or discontinuously (4.62).
struct UnilateralRun {
  std::vector<double> t, manip, activation, tau_rate, bound;
  double tau_rate_max = 0;      // max over time and joints of |d tau / dt| [Nm/s]
  double bound_max = 0;         // max over time of the (4.69) design bound [Nm/s]
  double bound_ratio_max = 0;   // max over time of |d tau/dt| / bound(t) (where bound > 0)
  // max over the steps of |a - a_prev| / |theta - theta_prev|: the activation's slope along the
  // run, which (4.69) bounds by N'_max (the torque-rate bound then follows by the triangle
  // inequality, so the ratio above is a consistency check, not a test of the design)
  double activation_slope_max = 0;
  double first_activation = NAN;  // time the constraint first becomes active [s]
  double final_manip = 0, manip_min = 0;
  int transitions = 0;          // full 0 -> 1 or 1 -> 0 switches of the activation
};
UnilateralRun runPlanar3Unilateral(bool continuous, double n_prime_max = 30, double m0 = 0.23, double duration = 6.0);

}  // namespace chore
