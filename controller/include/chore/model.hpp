// Rigid-body model of the robot and the algorithms on it (Featherstone, "Rigid Body Dynamics
// Algorithms", 2008). Same split as Pinocchio: an immutable Model built once from the URDF, a
// Data workspace preallocated from it, and free functions that write into Data and never
// allocate.
//
// Coordinates. The URDF tree has one joint per moving body ("URDF joints", nu of them). The
// tendon-coupled torso joint q_t4 = -(q_t2 + q_t3) (thesis 3.41) is not a degree of freedom,
// so chore's generalized coordinates q (nq of them) map to URDF joints by a constant matrix:
// q_urdf = A q. All reduced quantities follow from that: M = A^T M_u A, tau = A^T tau_u.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace chore {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using MatrixX = Eigen::MatrixXd;
using VectorX = Eigen::VectorXd;

// Rigid transform from frame A (parent) to frame B (child) in Featherstone's form:
// E maps A coordinates to B coordinates, r is B's origin in A coordinates.
struct Transform {
  Eigen::Matrix3d E = Eigen::Matrix3d::Identity();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
};

// Spatial inertia about a frame's origin: mass, first moment h = m c, rotational inertia Io.
struct Inertia {
  double m = 0.0;
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  Eigen::Matrix3d Io = Eigen::Matrix3d::Zero();
  static Inertia fromCom(double mass, const Eigen::Vector3d& com, const Eigen::Matrix3d& I_com);
  Eigen::Vector3d com() const { return m > 0 ? Eigen::Vector3d(h / m) : Eigen::Vector3d::Zero(); }
};

enum class JointType { Revolute, Prismatic };
enum class VolumeType { Sphere, Capsule };

// A swept-sphere collision volume (Fig. 3.2): a sphere (a == b) or a capsule from a to b.
struct Volume {
  std::string name;
  int body = -1;  // moving body it is attached to (-1: world)
  VolumeType type = VolumeType::Sphere;
  double radius = 0.0;
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();  // body frame
};

// A named frame rigidly attached to a body (every URDF link has one; TCPs are frames too).
struct Frame {
  std::string name;
  int body = -1;  // -1: world
  Transform placement;  // body frame -> this frame
};

struct CouplingTerm {
  int coord;
  double coeff;
};

struct Model {
  std::string urdf_path;
  std::string robot_name;
  int nu = 0;  // URDF moving joints = bodies
  int nq = 0;  // generalized coordinates
  // per body (topologically ordered: parent < child)
  std::vector<int> parent;
  std::vector<Transform> X_tree;  // parent body frame -> joint frame at q = 0
  std::vector<JointType> joint_type;
  std::vector<Eigen::Vector3d> axis;  // unit axis in the joint (= body) frame
  std::vector<int> axis_index;        // 0/1/2 if axis is +x/+y/+z exactly, else -1
  std::vector<Inertia> inertia;       // in the body frame, fixed children merged
  std::vector<std::string> joint_name, body_name;
  std::vector<double> urdf_lower, urdf_upper;  // URDF joint ranges
  // q_urdf[i] = sum over terms[i] of coeff * q[coord]
  std::vector<std::vector<CouplingTerm>> terms;
  MatrixX A;  // nu x nq, the same map as a matrix
  // per coordinate: the URDF joints it drives, as (urdf joint in .coord, coeff)
  std::vector<std::vector<CouplingTerm>> urdf_of_coord;
  // per generalized coordinate
  std::vector<std::string> coord_name;
  VectorX lower, upper, effort, velocity;
  VectorX armature;  // reflected rotor inertia added to diag(M) [kg m^2 or kg]
  int n_base = 0;  // leading coordinates that are the planar base (x, y, theta)
  std::vector<Frame> frames;
  std::vector<Volume> volumes;
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};

  int frameId(const std::string& name) const;   // -1 if absent
  int coordId(const std::string& name) const;   // -1 if absent
  double totalMass() const;
};

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parse a URDF file with urdfdom. Fixed joints are merged into their parent body; a
// <chore_coupling joint="J" terms="A:c B:d"/> element makes joint J = c*A + d*B a coupled joint;
// <chore_armature joint="J" value="B"/> adds the drive's reflected rotor inertia B to diag(M).
// Throws ModelError with a one-line reason on a missing file or an invalid model.
Model loadUrdf(const std::string& path);
Model loadUrdfString(const std::string& xml, const std::string& label = "<string>");
// Absolute path of the robot model shipped with chore.
std::string defaultUrdfPath();

// Attach a rigid payload (a tool) at a frame: mass and centre of mass in that frame.
void attachPayload(Model& model, int frame, double mass, const Eigen::Vector3d& com,
                   const Eigen::Matrix3d& inertia_com = Eigen::Matrix3d::Zero());
// Perturb link masses by a factor in [1 - mass_frac, 1 + mass_frac] and shift centres of mass
// by up to com_shift [m] per axis, deterministically from seed (robustness runs).
void perturbModel(Model& model, unsigned seed, double mass_frac = 0.1, double com_shift = 0.05);

// Workspace for the algorithms, sized once from a Model.
struct Data {
  explicit Data(const Model& model);
  // per body
  std::vector<Transform> X_up;     // parent -> body at the current q
  std::vector<Eigen::Matrix3d> oR; // body orientation in world
  std::vector<Eigen::Vector3d> op; // body origin in world
  // spatial velocity, acceleration, force: body coordinates after rnea(), world coordinates
  // inside the forward-dynamics routines
  std::vector<Vector6d> v, a, f;
  std::vector<Inertia> Ic;         // composite inertia (world coordinates in crba)
  std::vector<Inertia> Iw;         // body inertias in world coordinates
  std::vector<Inertia> Ig;         // scratch of gravityOfParamsAfterCrba (mass, first moment)
  std::vector<Vector6d> Sw;        // joint motion subspaces in world coordinates
  VectorX qu, vu, au, tau_u;       // URDF joint space
  VectorX tau;                     // reduced, output of rnea()
  MatrixX Mu;                      // URDF-space inertia (crba: its lower triangle)
  MatrixX M;                       // reduced joint-space inertia, output of crba()
  MatrixX J6;                      // 6 x nq scratch
  VectorX g, c, h, qdd, tmp1, tmp2, tmp3;
  Eigen::LLT<MatrixX> llt;
  Eigen::LLT<MatrixX> llt_sub;     // for forwardDynamicsPrescribed
  MatrixX M_sub;
  VectorX rhs_sub;
  // M = A^T Mu A, precomputed per entry of M's lower triangle (only ancestor-descendant pairs
  // of Mu are nonzero): a copy of one Mu entry where the two coordinates are plain joints
  // (src < 0: a structural zero), else a sum of weighted Mu entries (the coupled torso)
  struct MCopy {
    int dst, dst_t, src;  // offsets into M.data() (the entry, its mirror) and Mu.data()
  };
  struct MTerm {
    int src;
    double c;
  };
  std::vector<MCopy> m_copy;
  std::vector<MCopy> m_sum;    // src: the first term of the entry in m_terms
  std::vector<MTerm> m_terms;  // m_sum[k]'s terms: [m_sum[k].src, m_sum[k + 1].src)
  // M's sparsity as a tree of coordinates: lambda[a] is the largest coordinate b < a with
  // M(a, b) structurally nonzero (-1: none). tree: the coordinates b < a with M(a, b) nonzero are
  // exactly a's chain lambda[a], lambda[lambda[a]], ... for every a (branches do not couple),
  // and then M = L^T L factors without fill-in (Featherstone 2005), see treeFactor().
  std::vector<int> lambda;
  bool tree = false;
  // every coordinate's chain as ascending runs of consecutive coordinates [lo, hi) (the torso,
  // then the arm's joints before it): runs[run_begin[a] .. run_begin[a + 1])
  // (tree needs at most kMaxRuns runs a coordinate)
  static constexpr int kMaxRuns = 8;
  std::vector<std::array<int, 2>> runs;
  std::vector<int> run_begin;
  // every coordinate's chain within M[off:, off:] (clipped to [off, ...), shifted by -off), for
  // off = 0 and off = n_base, as the factorization's loops read them
  struct Runs {
    int n = 0;
    std::array<int, 2> r[kMaxRuns];
  };
  std::array<int, 2> chain_off = {-1, -1};
  std::array<std::vector<Runs>, 2> chains;
  // the coordinates by their chain's length, longest first (ties: the larger first): a valid
  // order to eliminate them from the leaves, in which the branches take turns (their pivots'
  // square roots do not wait on each other)
  std::vector<int> leaves_first;
};

// In-place L^T D L factorization (L unit lower triangular, D diagonal) of the SPD matrix
// H = M[off:, off:] (m x m) and solves with it, on M's tree of coordinates (data.tree must hold;
// rows and columns before off are dropped). A holds H column-major with leading dimension ld,
// both triangles (H is symmetric); the factor works on the upper one, read as row-major lower
// (H(r, c), c <= r, at A[r * ld + c]: a row's entries lie together), and leaves L(r, c) there and
// 1 / D(r) on the diagonal. Only the entries on a coordinate's chain are read or written: about
// the sum over coordinates of their chain length squared over two multiply-adds, instead of
// m^3 / 3 for a dense Cholesky, and no square roots.
// False if H is not positive definite (the factor and what it solves then hold NaNs or infinities).
bool treeFactor(const Data& data, int off, int m, double* A, Eigen::Index ld);
// b = H^-1 b with the factor of treeFactor().
void treeSolve(const Data& data, int off, int m, const double* A, Eigen::Index ld, double* b);
// x = M[np:, np:]^-1 x for data.M as the last crba() or forward dynamics left it (x of size
// nq - np; not data.M_sub, which it uses): by the tree's factor, else a dense Cholesky.
void solveTrailingBlock(Data& data, int np, Eigen::Ref<VectorX> x);

// The robot's home posture: torso leaning slightly forward, both hands 0.65 m in front at 1.25 m
// height with the tool axis (TCP x) pointing forward (found by damped least-squares IK on the
// model). Coordinates the model lacks stay 0.
VectorX homePosture(const Model& model);

// ---- algorithms: none allocates -------------------------------------------------------
// Joint transforms and world poses of all bodies.
void forwardKinematics(const Model& model, Data& data, const VectorX& q);
// The bodies from the root to body (root first), and forward kinematics of only those: the
// poses of the other bodies in data stay as they were (an IK along one chain).
std::vector<int> kinematicPath(const Model& model, int body);
void forwardKinematicsPath(const Model& model, Data& data, const VectorX& q, const std::vector<int>& path);
// Recursive Newton-Euler: data.tau = M(q) qdd + C(q, qd) qd + (with_gravity ? g(q) : 0).
// Also leaves body velocities/accelerations in data.v, data.a (gravity excluded from a if off).
const VectorX& rnea(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                    const VectorX& qdd, bool with_gravity = true);
// Composite Rigid Body Algorithm: data.M = M(q).
const MatrixX& crba(const Model& model, Data& data, const VectorX& q);
// data.g = g(q).
const VectorX& computeGravity(const Model& model, Data& data, const VectorX& q);
// data.c = C(q, qd) qd.
const VectorX& computeCoriolis(const Model& model, Data& data, const VectorX& q, const VectorX& qd);
// out = C(q, qd) b with C from Christoffel symbols, by polarization of the Coriolis vector:
// C(q, a) b = (c(q, a + b) - c(q, a - b)) / 4. Two RNEA passes; out must not alias qd or b.
void coriolisTimes(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                   const VectorX& b, Eigen::Ref<VectorX> out);
// The same two, at the configuration of the last crba() (its world-frame quantities and
// composite inertias reused: no kinematics, gravity without a pass): crba(q) must be the last
// algorithm run on data at this q.
const VectorX& computeGravityAfterCrba(const Model& model, Data& data);
void coriolisTimesAfterCrba(const Model& model, Data& data, const VectorX& qd, const VectorX& b, Eigen::Ref<VectorX> out);
// Gravity is linear in the bodies' inertial parameters: g(q) = Y(q) pi, with pi per body i the
// four [m_i, h_i] (mass, first moment in the body frame: Model::inertia[i].m and .h) at
// pi[4 i .. 4 i + 3] (the gravity regressor; the rotational inertias do not enter). Both read the
// world quantities of the last crba(q), as computeGravityAfterCrba does. Y must be nq x 4 nu.
void gravityRegressorAfterCrba(const Model& model, Data& data, Eigen::Ref<MatrixX> Y);
// out = Y(q) dpi without forming Y, in O(nu): the gravity torque of parameters dpi (4 nu, the
// layout above; an estimate's correction of the model). out has size nq.
void gravityOfParamsAfterCrba(const Model& model, Data& data, const VectorX& dpi, Eigen::Ref<VectorX> out);
// C(q, qd) as a matrix (nq x nq), n polarizations. For tests and analysis, not the hot loop.
void coriolisMatrix(const Model& model, Data& data, const VectorX& q, const VectorX& qd, MatrixX& C);
// World pose of a frame; forwardKinematics must have run.
void framePose(const Model& model, const Data& data, int frame, Eigen::Matrix3d& R, Eigen::Vector3d& p);
// Frame Jacobian in world coordinates at the frame origin, linear rows first (6 x nq).
// forwardKinematics must have run. J must be 6 x nq.
void frameJacobian(const Model& model, const Data& data, int frame, Eigen::Ref<MatrixX> J);
// Jacobian of a body-fixed point given in the body frame (3 x nq, world), for contacts.
void pointJacobian(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_body,
                   Eigen::Ref<MatrixX> J);
// Generalized force of a world force f_w acting at world point p_w on a body (tau += J_p^T f_w),
// and the world velocity of that body point (J_p qd); forwardKinematics must have run.
void addPointForce(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_w,
                   const Eigen::Vector3d& f_w, Eigen::Ref<VectorX> tau);
Eigen::Vector3d pointVelocity(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_w,
                              const VectorX& qd);
// Jdot * qd of a frame (world, linear first): its classical acceleration when qdd = 0.
Vector6d frameJdotQdot(const Model& model, Data& data, int frame, const VectorX& q, const VectorX& qd);
// qdd = M^-1 (tau - C qd - g). Returns data.qdd. kinematics_current: forwardKinematics(q)
// already ran on data (skips it).
const VectorX& forwardDynamics(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                               const VectorX& tau, bool kinematics_current = false);
// The first np coordinates have prescribed accelerations qdd_p (a kinematically controlled
// base); solve the rest: M_uu qdd_u = tau_u - h_u - M_up qdd_p. Returns data.qdd (all nq).
const VectorX& forwardDynamicsPrescribed(const Model& model, Data& data, const VectorX& q,
                                         const VectorX& qd, const VectorX& tau, int np,
                                         const Eigen::Ref<const VectorX>& qdd_p,
                                         bool kinematics_current = false);
double kineticEnergy(const Model& model, Data& data, const VectorX& q, const VectorX& qd);
double potentialEnergy(const Model& model, Data& data, const VectorX& q);

}  // namespace chore
