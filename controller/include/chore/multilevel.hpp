// Multi-level compliance control (thesis Sec. 5.2): the dynamics in hierarchy coordinates
// v_i = Jbar_i qd with null-space bases Z_i (5.51), Jbar_i (5.44), block-diagonal inertia
// Lambda_i (5.56) and the Coriolis coupling mu (5.57); the control law (5.58)-(5.60) and the
// per-level storage functions S_i = 1/2 v_i^T Lambda_i v_i + V_i (5.64).
//
// The dense reference (allocating, Jbar-dot by central differences along qd) that the 1 kHz
// hierarchy's S_i and tau_mu (controller.cpp, preallocated) are tested against.
#pragma once

#include <functional>
#include <vector>

#include "chore/model.hpp"

namespace chore {

struct Level {
  MatrixX J;      // m_i x n task Jacobian
  VectorX grad;   // (dV_i/dx_i)^T, the spring's gradient (restoring force = -grad)
  MatrixX D;      // m_i x m_i task damping
  double V = 0;   // potential V_i
};

struct MultiLevelOutput {
  VectorX tau;                    // sum of tau_i^p (+ tau_mu), without gravity
  VectorX tau_mu;
  std::vector<VectorX> v;         // hierarchy velocities
  std::vector<MatrixX> Lambda;    // Lambda_i
  std::vector<double> S;          // storage function per level (5.64)
  std::vector<VectorX> tau_p;     // projected torque per level
  std::vector<VectorX> w;         // J_i Z_i^T v_i: the level's task velocity from its own v_i (5.66)
};

// jacobians(q) must return the levels' Jacobians at q (for Jbar-dot); C is C(q, qd).
MultiLevelOutput multiLevelCompliance(const std::vector<Level>& levels, const MatrixX& M, const MatrixX& C,
                                      const VectorX& q, const VectorX& qd,
                                      const std::function<void(const VectorX&, std::vector<MatrixX>&, MatrixX&)>& jacobians,
                                      bool with_mu = true);

}  // namespace chore
