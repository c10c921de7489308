// Cartesian impedance pieces (thesis 3.54, 5.9-5.10; Double Diagonalization [ASOFH03]).
// Internal to the controller library; tested directly in tests/test_impedance.cpp.
#pragma once

#include "chore/controller.hpp"

namespace chore {

// s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1]: zero velocity and acceleration at both ends.
double quinticProgress(double tau);

struct SpringWrench {
  Eigen::Vector3d force_ref;    // force on the TCP in the reference frame [N]
  Eigen::Vector3d torque_tool;  // torque on the TCP in the current tool frame [Nm]
  double potential = 0;         // V_imp, of which the wrench is the exact negative gradient [J]
  double angle = 0;             // orientation error [rad]
};

// The saturated 6-D spring. Translation: per reference-frame axis
//   f_i = clamp(-k_i e_i, lower_i, upper_i),  e = Rd^T (p - pd),
// whose potential is quadratic inside the limits and linear outside. Rotation: with the error
// quaternion (eta, eps) of Rd^T R (eta >= 0), V_rot = sum_i phi_i(eps_i), phi_i = 2 k_i eps_i^2
// inside the limits (= k_i theta^2 / 2 for small angles) and linear outside; the tool-frame
// torque is m = -1/2 (eta I - [eps]x) dV/deps.
SpringWrench cartesianSpring(const Eigen::Matrix3d& Rd, const Eigen::Vector3d& pd, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& p, const CartesianTaskConfig& cfg);

// D = 2 Q diag(xi sqrt(k0_i)) Q^T with Lambda = Q Q^T, K = Q diag(k0) Q^T, Lambda = Linv^-1.
// Modal stiffnesses below k0_floor are raised to it so that no direction is left undamped.
// basis (optional, in and out): the eigenvectors of L^-1 K L^-T (L L^T = Lambda) of the last
// call, the start of this one's Jacobi sweeps (a sweep or two where the matrices moved little).
struct DdBasis {
  Matrix6d V = Matrix6d::Identity();  // orthogonal
  long calls = 0;
};
Matrix6d doubleDiagonalizationDamping(const Matrix6d& Lambda_inv, const Matrix6d& K, double xi, double k0_floor,
                                      DdBasis* basis = nullptr);

}  // namespace chore
