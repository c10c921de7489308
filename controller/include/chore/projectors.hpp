// Null-space projectors for torque-controlled task hierarchies (thesis Ch. 4). For levels
// 1..r with Jacobians J_i, N_i maps a level-i torque into the null space of the levels above:
// tau = tau_1 + sum_i N_i tau_i (4.7).
//
// Structures: successive (4.4)-(4.6), augmented (4.9)-(4.13). Weightings of the generalized
// inverse J^{W+} = W^-1 J^T (J W^-1 J^T)^-1: static W = I (4.22), dynamic W = M (4.29), the
// general form W = X^T X B_X + B_Y Y^T Y M (4.33), stiffness-consistent W = K(q0) (4.51);
// and the acceleration-based dynamically consistent projector (4.38)-(4.42).
//
// This is the reference implementation: clear, allocating, checked against Table 4.3 in
// tests/test_projectors.cpp. The 1 kHz hierarchy will use a preallocated workspace.
#pragma once

#include <string>
#include <vector>

#include "chore/model.hpp"

namespace chore {

enum class ProjectorKind {
  None,                  // no projection: every level acts directly
  SuccessiveStatic,      // (4.6), W = I
  SuccessiveDynamic,     // (4.6), W = M
  AugmentedStatic,       // (4.9), W = I
  AugmentedDynamic,      // (4.9), W = M
  AugmentedGeneral,      // (4.9), W = (4.33) with B_X = I, B_Y = I
  AugmentedAcceleration, // (4.38)-(4.42), W = I on acceleration level
  AugmentedStiffness,    // (4.9), W = K(q0) (4.51)
};

const char* projectorName(ProjectorKind k);
// "none", "successive-static", ... ; false for an unknown name
bool projectorFromName(const std::string& name, ProjectorKind* k);
const std::vector<ProjectorKind>& allProjectorKinds();

// The first `upto` Jacobians stacked (4.10).
MatrixX stackJacobians(const std::vector<MatrixX>& J, size_t upto);

// Torque projector of one task for weighting W (n x n, invertible): I - J^T (J^{W+})^T.
MatrixX taskProjector(const MatrixX& J, const MatrixX& W);

// N_1 .. N_r (N_1 = I) for the levels' Jacobians. M is the joint-space inertia; K the joint
// stiffness for AugmentedStiffness (ignored otherwise).
std::vector<MatrixX> nullSpaceProjectors(ProjectorKind kind, const std::vector<MatrixX>& J, const MatrixX& M,
                                         const MatrixX& K = MatrixX());

}  // namespace chore
