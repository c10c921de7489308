// Featherstone's recursive algorithms in body coordinates, spatial vectors [angular; linear].
#include <algorithm>
#include <cmath>
#include <random>

#include "chore/model.hpp"
#include "spatial.hpp"

namespace chore {
namespace {

using namespace spatial;

inline Vector6d motionSubspace(const Model& model, int i) {
  Vector6d S = Vector6d::Zero();
  if (model.joint_type[i] == JointType::Revolute)
    S.head<3>() = model.axis[i];
  else
    S.tail<3>() = model.axis[i];
  return S;
}

inline void toUrdf(const Model& model, const VectorX& x, VectorX& xu) {
  for (int i = 0; i < model.nu; ++i) {
    double s = 0.0;
    for (const auto& t : model.terms[i]) s += t.coeff * x[t.coord];
    xu[i] = s;
  }
}

inline void fromUrdfForces(const Model& model, const VectorX& tu, Eigen::Ref<VectorX> t) {
  t.setZero();
  for (int i = 0; i < model.nu; ++i)
    for (const auto& tm : model.terms[i]) t[tm.coord] += tm.coeff * tu[i];
}

void jointTransform(const Model& model, Data& data, int i);

// a's chain within the block from off: its runs, clipped to [off, ...) and shifted by -off
using Runs = Data::Runs;
inline void clipChain(const Data& data, int a, int off, Runs& out) {
  out.n = 0;
  for (int k = data.run_begin[a]; k < data.run_begin[a + 1]; ++k) {
    const int lo = std::max(data.runs[k][0], off) - off, hi = data.runs[k][1] - off;
    if (lo < hi) out.r[out.n++] = {lo, hi};
  }
}

void jointTransforms(const Model& model, Data& data) {
  for (int i = 0; i < model.nu; ++i) jointTransform(model, data, i);
}

void jointTransform(const Model& model, Data& data, int i) {
  {
    const Transform& T = model.X_tree[i];
    Transform& X = data.X_up[i];
    const double qi = data.qu[i];
    if (model.joint_type[i] == JointType::Revolute) {
      const double c = std::cos(qi), sn = std::sin(qi);
      const int ax = model.axis_index[i];
      if (ax >= 0) {
        // rotation about +e_ax: rows of R_j^T T.E mix the two rows orthogonal to the axis
        const int a1 = (ax + 1) % 3, a2 = (ax + 2) % 3;
        X.E.row(ax) = T.E.row(ax);
        X.E.row(a1) = c * T.E.row(a1) + sn * T.E.row(a2);
        X.E.row(a2) = -sn * T.E.row(a1) + c * T.E.row(a2);
      } else {
        const Matrix3d Rj = Eigen::AngleAxisd(qi, model.axis[i]).toRotationMatrix();
        X.E.noalias() = Rj.transpose() * T.E;
      }
      X.r = T.r;
    } else {
      X.E = T.E;
      X.r = T.r + T.E.transpose() * (qi * model.axis[i]);
    }
    const int p = model.parent[i];
    if (p < 0) {
      data.oR[i] = X.E.transpose();
      data.op[i] = X.r;
    } else {
      data.oR[i].noalias() = data.oR[p] * X.E.transpose();
      data.op[i] = data.op[p] + data.oR[p] * X.r;
    }
  }
}

}  // namespace

Inertia Inertia::fromCom(double mass, const Eigen::Vector3d& c, const Eigen::Matrix3d& I_com) {
  Inertia I;
  I.m = mass;
  I.h = mass * c;
  const Matrix3d S = skew(c);
  I.Io = I_com - mass * S * S;
  return I;
}

int Model::frameId(const std::string& name) const {
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].name == name) return static_cast<int>(i);
  return -1;
}

int Model::coordId(const std::string& name) const {
  for (size_t i = 0; i < coord_name.size(); ++i)
    if (coord_name[i] == name) return static_cast<int>(i);
  return -1;
}

double Model::totalMass() const {
  double m = 0;
  for (const auto& I : inertia) m += I.m;
  return m;
}

Data::Data(const Model& model)
    : X_up(model.nu), oR(model.nu), op(model.nu), v(model.nu), a(model.nu), f(model.nu),
      Ic(model.nu), Iw(model.nu), Ig(model.nu), Sw(model.nu), qu(model.nu), vu(model.nu), au(model.nu), tau_u(model.nu), tau(model.nq),
      Mu(model.nu, model.nu), M(model.nq, model.nq), J6(6, model.nq),
      g(model.nq), c(model.nq), h(model.nq), qdd(model.nq), tmp1(model.nq), tmp2(model.nq),
      tmp3(model.nq), llt(model.nq), llt_sub(model.nq), M_sub(model.nq, model.nq),
      rhs_sub(model.nq) {
  qu.setZero();
  // Eigen 3.4's LLT leaves its ComputationInfo unset until a compute(): a copy of a Data read it
  // (UndefinedBehaviorSanitizer: not a valid value of the enum)
  llt.compute(MatrixX::Identity(model.nq, model.nq));
  llt_sub.compute(MatrixX::Identity(model.nq, model.nq));
  std::vector<char> anc(static_cast<size_t>(model.nu) * model.nu, 0);  // anc[i * nu + j]: j is i or an ancestor of i
  for (int i = 0; i < model.nu; ++i)
    for (int k = i; k >= 0; k = model.parent[k]) anc[static_cast<size_t>(i) * model.nu + k] = 1;
  auto related = [&](int i, int j) { return anc[static_cast<size_t>(i) * model.nu + j] || anc[static_cast<size_t>(j) * model.nu + i]; };
  const int nq = model.nq, nu = model.nu;
  // crbaWorld writes Mu's lower triangle only: every joint's parent comes before it (the URDF
  // loader numbers the joints depth first)
  for (int i = 0; i < nu; ++i)
    if (model.parent[i] >= i) throw ModelError("joint " + std::to_string(i) + " comes before its parent");
  std::vector<MTerm> terms;
  std::vector<char> nz(static_cast<size_t>(nq) * nq, 0);  // nz[a * nq + b], b <= a: M(a, b) structurally nonzero
  for (int b = 0; b < nq; ++b)
    for (int a = b; a < nq; ++a) {
      const int dst = b * nq + a, dst_t = a * nq + b;
      terms.clear();
      for (const auto& ta : model.urdf_of_coord[a])
        for (const auto& tb : model.urdf_of_coord[b])
          if (related(ta.coord, tb.coord)) {
            // Mu is symmetric, crbaWorld writes its lower triangle: the entry there
            const int r = std::max(ta.coord, tb.coord), c = std::min(ta.coord, tb.coord);
            terms.push_back({c * nu + r, ta.coeff * tb.coeff});
          }
      nz[static_cast<size_t>(a) * nq + b] = !terms.empty();
      if (terms.empty()) {
        // unrelated coordinates: M stays 0 there (set below; crbaWorld writes only the others)
      } else if (terms.size() == 1 && terms[0].c == 1.0) {
        m_copy.push_back({dst, dst_t, terms[0].src});
      } else {
        m_sum.push_back({dst, dst_t, static_cast<int>(m_terms.size())});
        m_terms.insert(m_terms.end(), terms.begin(), terms.end());
      }
    }
  m_sum.push_back({-1, -1, static_cast<int>(m_terms.size())});  // the end of the last entry's terms
  // the coordinates' tree: each one's parent is its largest coupled predecessor, and the tree
  // holds if the coupled predecessors are exactly the chain of parents
  lambda.assign(nq, -1);
  tree = true;
  std::vector<char> chain(nq);
  for (int a = 0; a < nq; ++a) {
    for (int b = a - 1; b >= 0 && lambda[a] < 0; --b)
      if (nz[static_cast<size_t>(a) * nq + b]) lambda[a] = b;
    std::fill(chain.begin(), chain.end(), 0);
    for (int b = lambda[a]; b >= 0; b = lambda[b]) chain[b] = 1;
    for (int b = 0; b < a; ++b)
      if (chain[b] != nz[static_cast<size_t>(a) * nq + b]) tree = false;
  }
  run_begin.assign(nq + 1, 0);
  runs.clear();
  std::vector<int> ch;
  for (int a = 0; a < nq; ++a) {
    run_begin[a] = static_cast<int>(runs.size());
    ch.clear();
    for (int b = lambda[a]; b >= 0; b = lambda[b]) ch.push_back(b);
    std::reverse(ch.begin(), ch.end());
    for (size_t k = 0; k < ch.size(); ++k)
      if (k > 0 && ch[k] == runs.back()[1]) ++runs.back()[1];
      else runs.push_back({ch[k], ch[k] + 1});
  }
  run_begin[nq] = static_cast<int>(runs.size());
  for (int a = 0; a < nq; ++a)
    if (run_begin[a + 1] - run_begin[a] > kMaxRuns) tree = false;
  if (tree) {
    int slot = 0;
    for (int off : {0, model.n_base}) {
      if (slot == 1 && off == 0) break;
      chain_off[slot] = off;
      chains[slot].resize(nq);
      for (int a = 0; a < nq; ++a) clipChain(*this, a, off, chains[slot][a]);
      ++slot;
    }
  }
  std::vector<int> depth(nq, 0);
  for (int a = 0; a < nq; ++a) depth[a] = lambda[a] < 0 ? 0 : depth[lambda[a]] + 1;
  leaves_first.resize(nq);
  for (int a = 0; a < nq; ++a) leaves_first[a] = a;
  std::sort(leaves_first.begin(), leaves_first.end(), [&](int x, int y) { return depth[x] != depth[y] ? depth[x] > depth[y] : x > y; });
  // factor once so the LLT objects own storage of the right size; M's entries of unrelated
  // coordinate pairs keep these zeros (off the diagonal: a coordinate is related to itself)
  M.setIdentity();
  llt.compute(M);
}

void forwardKinematics(const Model& model, Data& data, const VectorX& q) {
  toUrdf(model, q, data.qu);
  jointTransforms(model, data);
}

std::vector<int> kinematicPath(const Model& model, int body) {
  std::vector<int> path;
  for (int b = body; b >= 0; b = model.parent[b]) path.push_back(b);
  std::reverse(path.begin(), path.end());
  return path;
}

void forwardKinematicsPath(const Model& model, Data& data, const VectorX& q, const std::vector<int>& path) {
  for (int b : path) {
    double s = 0.0;
    for (const auto& t : model.terms[b]) s += t.coeff * q[t.coord];
    data.qu[b] = s;
    jointTransform(model, data, b);
  }
}

namespace {

// RNEA passes on data.qu (transforms current), data.vu, data.au.
void rneaCore(const Model& model, Data& data, const VectorX& qdd, bool with_gravity) {
  Vector6d a0 = Vector6d::Zero();
  if (with_gravity) a0.tail<3>() = -model.gravity;
  for (int i = 0; i < model.nu; ++i) {
    const int p = model.parent[i];
    const Transform& X = data.X_up[i];
    const Vector6d S = motionSubspace(model, i);
    const Vector6d vJ = S * data.vu[i];
    if (p < 0) {
      data.v[i] = vJ;
      data.a[i] = motionToChild(X, a0) + S * data.au[i];
    } else {
      data.v[i] = motionToChild(X, data.v[p]) + vJ;
      data.a[i] = motionToChild(X, data.a[p]) + S * data.au[i] + crossMotion(data.v[i], vJ);
    }
    data.f[i] = inertiaTimes(model.inertia[i], data.a[i]) +
                crossForce(data.v[i], inertiaTimes(model.inertia[i], data.v[i]));
  }
  for (int i = model.nu - 1; i >= 0; --i) {
    data.tau_u[i] = motionSubspace(model, i).dot(data.f[i]);
    const int p = model.parent[i];
    if (p >= 0) data.f[p] += forceToParent(data.X_up[i], data.f[i]);
  }
  fromUrdfForces(model, data.tau_u, data.tau);
  data.tau += model.armature.cwiseProduct(qdd);
}

void worldQuantities(const Model& model, Data& data);
void crbaWorld(const Model& model, Data& data);
void rneaBiasWorld(const Model& model, Data& data, bool with_gravity);

}  // namespace

const VectorX& rnea(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                    const VectorX& qdd, bool with_gravity) {
  toUrdf(model, q, data.qu);
  toUrdf(model, qd, data.vu);
  toUrdf(model, qdd, data.au);
  jointTransforms(model, data);
  rneaCore(model, data, qdd, with_gravity);
  return data.tau;
}

const MatrixX& crba(const Model& model, Data& data, const VectorX& q) {
  toUrdf(model, q, data.qu);
  jointTransforms(model, data);
  worldQuantities(model, data);
  crbaWorld(model, data);
  return data.M;
}

namespace {
// Body inertias and joint motion subspaces in world coordinates (transforms current).
void worldQuantities(const Model& model, Data& data) {
  for (int i = 0; i < model.nu; ++i) {
    setInertiaToWorld(data.oR[i], data.op[i], model.inertia[i], data.Iw[i]);
    const Vector3d a = data.oR[i] * model.axis[i];
    Vector6d& S = data.Sw[i];
    if (model.joint_type[i] == JointType::Revolute) {
      S.head<3>() = a;
      S.tail<3>() = data.op[i].cross(a);
    } else {
      S.head<3>().setZero();
      S.tail<3>() = a;
    }
  }
}

// RNEA in world coordinates (Featherstone 2008, Sec. 5.3 in base coordinates) on worldQuantities,
// with qdd = 0 (its only use: the bias): no transforms in the passes, the backward pass is a plain
// sum. Gives data.tau = C(q, qd) qd (+ g(q) with gravity).
void rneaBiasWorld(const Model& model, Data& data, bool with_gravity) {
  const Vector3d g0 = with_gravity ? Vector3d(-model.gravity) : Vector3d::Zero();
  // in 3-vectors (angular, linear): Eigen computes those without packets, and a packet load of
  // a 6-vector temporary just written in scalar halves (the cross products) stalls on the store
  // forwarding; the operations and their order are those of crossMotion, inertiaTimes and
  // crossForce, so the bits are too
  for (int i = 0; i < model.nu; ++i) {
    const int p = model.parent[i];
    const double qd = data.vu[i];
    const Vector3d Sa = data.Sw[i].head<3>(), Sl = data.Sw[i].tail<3>();
    const Vector3d vJa = Sa * qd, vJl = Sl * qd;
    Vector3d va, vl, aa, al;
    if (p < 0) {
      va = vJa;
      vl = vJl;
      aa.setZero();
      al = g0;
    } else {
      va = data.v[p].head<3>() + vJa;
      vl = data.v[p].tail<3>() + vJl;
      aa = data.a[p].head<3>() + va.cross(vJa);
      al = data.a[p].tail<3>() + (va.cross(vJl) + vl.cross(vJa));
    }
    const Inertia& I = data.Iw[i];
    Vector3d Iva = I.Io * va;
    Iva += I.h.cross(vl);
    const Vector3d Ivl = I.m * vl - I.h.cross(va);
    Vector3d Iaa = I.Io * aa;
    Iaa += I.h.cross(al);
    const Vector3d Ial = I.m * al - I.h.cross(aa);
    const Vector3d cfa = va.cross(Iva) + vl.cross(Ivl), cfl = va.cross(Ivl);
    data.v[i].head<3>() = va;
    data.v[i].tail<3>() = vl;
    data.a[i].head<3>() = aa;
    data.a[i].tail<3>() = al;
    data.f[i].head<3>() = Iaa + cfa;
    data.f[i].tail<3>() = Ial + cfl;
  }
  for (int i = model.nu - 1; i >= 0; --i) {
    data.tau_u[i] = data.Sw[i].dot(data.f[i]);
    const int p = model.parent[i];
    if (p >= 0) data.f[p] += data.f[i];
  }
  fromUrdfForces(model, data.tau_u, data.tau);
}

// CRBA in world coordinates (as Pinocchio does) on worldQuantities: composite inertias add
// without transforms, and F = Ic_i S_i stays valid for every ancestor j, M_ij = S_j . F.
void crbaWorld(const Model& model, Data& data) {
  for (int i = 0; i < model.nu; ++i) data.Ic[i] = data.Iw[i];
  // only ancestor-descendant pairs of Mu's lower triangle are written, and only those are read below
  for (int i = model.nu - 1; i >= 0; --i) {
    // F = Ic_i S_i in 3-vectors (angular, linear), as inertiaTimes computes it: as a 6-vector,
    // its halves written as 3-vectors were read back in packets straddling them, which stalls on
    // the store forwarding. The dot products S_j . F then in the order of Eigen's 6-vector packet
    // dot, (p0 + (p2 + p4)) + (p1 + (p3 + p5)) (checked bit for bit), so the bits stay those
    const Inertia& Ic = data.Ic[i];
    const Vector3d Sa = data.Sw[i].head<3>(), Sl = data.Sw[i].tail<3>();
    Vector3d Fa = Ic.Io * Sa;
    Fa += Ic.h.cross(Sl);
    const Vector3d Fl = Ic.m * Sl - Ic.h.cross(Sa);
    double* row = data.Mu.data() + i;  // Mu(i, j) for i and its ancestors j < i: the lower triangle
    const Eigen::Index ld = data.Mu.outerStride();
    for (int j = i; j >= 0; j = model.parent[j]) {
      const double* S = data.Sw[j].data();
      row[j * ld] = (S[0] * Fa[0] + (S[2] * Fa[2] + S[4] * Fl[1])) + (S[1] * Fa[1] + (S[3] * Fl[0] + S[5] * Fl[2]));
    }
    const int p = model.parent[i];
    if (p >= 0) {
      Inertia& P = data.Ic[p];
      P.m += data.Ic[i].m;
      P.h += data.Ic[i].h;
      P.Io += data.Ic[i].Io;
    }
  }
  // M = A^T Mu A with A sparse: M(a, b) = sum over the URDF joints of a and b
  const double* mu = data.Mu.data();
  double* M = data.M.data();
  for (const Data::MCopy& e : data.m_copy) M[e.dst] = M[e.dst_t] = mu[e.src];
  const Data::MTerm* tm = data.m_terms.data();
  for (size_t k = 0; k + 1 < data.m_sum.size(); ++k) {
    double v = 0.0;
    for (int t = data.m_sum[k].src; t < data.m_sum[k + 1].src; ++t) v += tm[t].c * mu[tm[t].src];
    M[data.m_sum[k].dst] = M[data.m_sum[k].dst_t] = v;
  }
  data.M.diagonal() += model.armature;
}
}  // namespace

const VectorX& computeGravity(const Model& model, Data& data, const VectorX& q) {
  data.tmp1.setZero();
  data.g = rnea(model, data, q, data.tmp1, data.tmp1, true);
  return data.g;
}

const VectorX& computeCoriolis(const Model& model, Data& data, const VectorX& q, const VectorX& qd) {
  data.tmp1.setZero();
  data.c = rnea(model, data, q, qd, data.tmp1, false);
  return data.c;
}

void coriolisTimes(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                   const VectorX& b, Eigen::Ref<VectorX> out) {
  data.tmp1.setZero();
  data.tmp2 = qd + b;
  out = rnea(model, data, q, data.tmp2, data.tmp1, false);
  data.tmp2 = qd - b;
  out -= rnea(model, data, q, data.tmp2, data.tmp1, false);
  out *= 0.25;
}

const VectorX& computeGravityAfterCrba(const Model& model, Data& data) {
  // RNEA with qd = qdd = 0 in world coordinates: every body accelerates by a0, the backward sum
  // of I_k a0 over a subtree is its composite inertia times a0
  Vector6d a0 = Vector6d::Zero();
  a0.tail<3>() = -model.gravity;
  for (int i = 0; i < model.nu; ++i) data.tau_u[i] = data.Sw[i].dot(inertiaTimes(data.Ic[i], a0));
  fromUrdfForces(model, data.tau_u, data.g);
  return data.g;
}

void gravityRegressorAfterCrba(const Model& model, Data& data, Eigen::Ref<MatrixX> Y) {
  // body i's parameters act on every joint j from i to the root: the spatial force of a first
  // moment c (world) and a mass m under a0 = -gravity is [c x a0; m a0], tau_u[j] = S_j . that,
  // with c = m op_i + oR_i h_i
  const Vector3d a0 = -model.gravity;
  Y.setZero();
  for (int i = 0; i < model.nu; ++i) {
    for (int k = 0; k < 4; ++k) {
      Vector6d f;
      if (k == 0) {
        f.head<3>() = data.op[i].cross(a0);
        f.tail<3>() = a0;
      } else {
        f.head<3>() = data.oR[i].col(k - 1).cross(a0);
        f.tail<3>().setZero();
      }
      for (int j = i; j >= 0; j = model.parent[j]) {
        const double t = data.Sw[j].dot(f);
        for (const auto& tm : model.terms[j]) Y(tm.coord, 4 * i + k) += tm.coeff * t;
      }
    }
  }
}

void gravityOfParamsAfterCrba(const Model& model, Data& data, const VectorX& dpi, Eigen::Ref<VectorX> out) {
  // each body's parameters as a world first moment and a mass, summed over subtrees from the
  // leaves (parent < child), in data.Ig (crba's composites and body inertias stay)
  for (int i = 0; i < model.nu; ++i) {
    data.Ig[i].m = dpi[4 * i];
    data.Ig[i].h = dpi[4 * i] * data.op[i] + data.oR[i] * dpi.segment<3>(4 * i + 1);
  }
  const Vector3d a0 = -model.gravity;
  for (int i = model.nu - 1; i >= 0; --i) {
    Vector6d f;
    f.head<3>() = data.Ig[i].h.cross(a0);
    f.tail<3>() = data.Ig[i].m * a0;
    data.tau_u[i] = data.Sw[i].dot(f);
    const int p = model.parent[i];
    if (p >= 0) data.Ig[p].m += data.Ig[i].m, data.Ig[p].h += data.Ig[i].h;
  }
  fromUrdfForces(model, data.tau_u, out);
}

void coriolisTimesAfterCrba(const Model& model, Data& data, const VectorX& qd, const VectorX& b, Eigen::Ref<VectorX> out) {
  data.tmp2 = qd + b;
  toUrdf(model, data.tmp2, data.vu);
  rneaBiasWorld(model, data, false);
  out = data.tau;
  data.tmp2 = qd - b;
  toUrdf(model, data.tmp2, data.vu);
  rneaBiasWorld(model, data, false);
  out -= data.tau;
  out *= 0.25;
}

void coriolisMatrix(const Model& model, Data& data, const VectorX& q, const VectorX& qd, MatrixX& C) {
  C.resize(model.nq, model.nq);
  for (int j = 0; j < model.nq; ++j) {
    data.tmp3.setZero();
    data.tmp3[j] = 1.0;
    coriolisTimes(model, data, q, qd, data.tmp3, C.col(j));
  }
}

void framePose(const Model& model, const Data& data, int frame, Eigen::Matrix3d& R, Eigen::Vector3d& p) {
  const Frame& f = model.frames[frame];
  if (f.body < 0) {
    R = f.placement.E.transpose();
    p = f.placement.r;
    return;
  }
  R.noalias() = data.oR[f.body] * f.placement.E.transpose();
  p = data.op[f.body] + data.oR[f.body] * f.placement.r;
}

void pointJacobian(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_body,
                   Eigen::Ref<MatrixX> J) {
  J.setZero();
  if (body < 0) return;
  const Vector3d p = data.op[body] + data.oR[body] * p_body;
  for (int j = body; j >= 0; j = model.parent[j]) {
    const Vector3d a = data.oR[j] * model.axis[j];
    Vector3d col;
    if (model.joint_type[j] == JointType::Revolute)
      col = a.cross(p - data.op[j]);
    else
      col = a;
    for (const auto& t : model.terms[j]) J.col(t.coord) += t.coeff * col;
  }
}

void addPointForce(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_w,
                   const Eigen::Vector3d& f_w, Eigen::Ref<VectorX> tau) {
  for (int j = body; j >= 0; j = model.parent[j]) {
    const Vector3d a = data.oR[j] * model.axis[j];
    const double tj = model.joint_type[j] == JointType::Revolute ? a.cross(p_w - data.op[j]).dot(f_w) : a.dot(f_w);
    for (const auto& t : model.terms[j]) tau[t.coord] += t.coeff * tj;
  }
}

Eigen::Vector3d pointVelocity(const Model& model, const Data& data, int body, const Eigen::Vector3d& p_w,
                              const VectorX& qd) {
  Vector3d v = Vector3d::Zero();
  for (int j = body; j >= 0; j = model.parent[j]) {
    double qdj = 0;
    for (const auto& t : model.terms[j]) qdj += t.coeff * qd[t.coord];
    const Vector3d a = data.oR[j] * model.axis[j];
    v += (model.joint_type[j] == JointType::Revolute ? Vector3d(a.cross(p_w - data.op[j])) : a) * qdj;
  }
  return v;
}

void frameJacobian(const Model& model, const Data& data, int frame, Eigen::Ref<MatrixX> J) {
  J.setZero();
  const Frame& f = model.frames[frame];
  if (f.body < 0) return;
  const Vector3d p = data.op[f.body] + data.oR[f.body] * f.placement.r;
  for (int j = f.body; j >= 0; j = model.parent[j]) {
    const Vector3d a = data.oR[j] * model.axis[j];
    Vector3d lin, ang;
    if (model.joint_type[j] == JointType::Revolute) {
      lin = a.cross(p - data.op[j]);
      ang = a;
    } else {
      lin = a;
      ang.setZero();
    }
    for (const auto& t : model.terms[j]) {
      J.col(t.coord).head<3>() += t.coeff * lin;
      J.col(t.coord).tail<3>() += t.coeff * ang;
    }
  }
}

Vector6d frameJdotQdot(const Model& model, Data& data, int frame, const VectorX& q, const VectorX& qd) {
  data.tmp1.setZero();
  rnea(model, data, q, qd, data.tmp1, false);  // leaves v, a with qdd = 0, no gravity
  const Frame& f = model.frames[frame];
  Vector6d out = Vector6d::Zero();
  if (f.body < 0) return out;
  const Vector6d& v = data.v[f.body];
  const Vector6d& a = data.a[f.body];
  const Vector3d pf = f.placement.r;
  const Vector3d w = v.head<3>();
  const Vector3d vp = v.tail<3>() + w.cross(pf);
  const Vector3d ap = a.tail<3>() + a.head<3>().cross(pf) + w.cross(vp);
  out.head<3>() = data.oR[f.body] * ap;
  out.tail<3>() = data.oR[f.body] * a.head<3>();
  return out;
}

namespace {
// data.h = C(q, qd) qd + g(q) and data.M = M(q), from one set of world-frame quantities.
void biasAndInertia(const Model& model, Data& data, const VectorX& q, const VectorX& qd, bool kinematics_current) {
  if (!kinematics_current) {
    toUrdf(model, q, data.qu);
    jointTransforms(model, data);
  }
  toUrdf(model, qd, data.vu);
  worldQuantities(model, data);
  rneaBiasWorld(model, data, true);
  data.h = data.tau;
  crbaWorld(model, data);
}
}  // namespace

namespace {
// a's chain within the block from off, precomputed for off = 0 and n_base (else computed into scratch)
inline const Runs& chainFrom(const Data& data, int a, int off, Runs& scratch) {
  for (int s = 0; s < 2; ++s)
    if (data.chain_off[s] == off) return data.chains[s][a];
  clipChain(data, a, off, scratch);
  return scratch;
}
}  // namespace

bool treeFactor(const Data& data, int off, int m, double* A, Eigen::Index ld) {
  bool ok = true;
  Runs scratch;
  // H = L^T D L, L unit lower triangular (Featherstone 2005, the L^T D L variant: no square
  // roots). k from the leaves: every pair j <= i on k's chain loses H_ki H_kj / D_k (i's own
  // chain is k's below i), then H_ki becomes L_ki = H_ki / D_k
  for (const int kc : data.leaves_first) {
    if (kc < off) continue;
    const int k = kc - off;
    const Runs& ch = chainFrom(data, kc, off, scratch);
    double* rk = A + k * ld;
    if (!(rk[k] > 0.0)) ok = false;  // then NaNs or infinities follow (no silent result)
    const double inv = 1.0 / rk[k];
    for (int p = 0; p < ch.n; ++p)
      for (int i = ch.r[p][0]; i < ch.r[p][1]; ++i) {
        const double a = rk[i] * inv;
        double* ri = A + i * ld;
        for (int q = 0; q < p; ++q)
          for (int j = ch.r[q][0]; j < ch.r[q][1]; ++j) ri[j] -= a * rk[j];
        for (int j = ch.r[p][0]; j <= i; ++j) ri[j] -= a * rk[j];
      }
    for (int p = 0; p < ch.n; ++p)
      for (int c = ch.r[p][0]; c < ch.r[p][1]; ++c) rk[c] *= inv;
    rk[k] = inv;  // 1 / D_k: the solves multiply by it
  }
  return ok;
}

void treeSolve(const Data& data, int off, int m, const double* A, Eigen::Index ld, double* b) {
  Runs scratch;
  // L^T y = b from the leaves, then x = D^-1 y - (L - I) x from the root
  for (const int ic : data.leaves_first) {
    if (ic < off) continue;
    const int i = ic - off;
    const Runs& ch = chainFrom(data, ic, off, scratch);
    const double* ri = A + i * ld;
    const double bi = b[i];
    for (int p = 0; p < ch.n; ++p)
      for (int j = ch.r[p][0]; j < ch.r[p][1]; ++j) b[j] -= ri[j] * bi;
  }
  for (auto it = data.leaves_first.rbegin(); it != data.leaves_first.rend(); ++it) {
    if (*it < off) continue;
    const int i = *it - off;
    const Runs& ch = chainFrom(data, *it, off, scratch);
    const double* ri = A + i * ld;
    double s = b[i] * ri[i];
    for (int p = 0; p < ch.n; ++p)
      for (int j = ch.r[p][0]; j < ch.r[p][1]; ++j) s -= ri[j] * b[j];
    b[i] = s;
  }
}

void solveTrailingBlock(Data& data, int np, Eigen::Ref<VectorX> x) {
  const int nf = static_cast<int>(data.M.rows()) - np;
  // a copy of the block in preallocated storage (no allocation), factored in place
  auto Mff = data.M_sub.topLeftCorner(nf, nf);
  Mff = data.M.bottomRightCorner(nf, nf);
  if (data.tree) {
    // the tree's factorization: the two arms and the neck do not couple
    treeFactor(data, np, nf, Mff.data(), Mff.outerStride());
    treeSolve(data, np, nf, Mff.data(), Mff.outerStride(), x.data());
  } else {
    // Eigen's LLT<Ref> avoids another copy; at n = 23 it beats a plain-loop one built for
    // AVX-512, measured: 1.37 vs 1.59 us
    Eigen::LLT<Eigen::Ref<MatrixX>> llt(Mff);
    llt.solveInPlace(x);
  }
}

const VectorX& forwardDynamics(const Model& model, Data& data, const VectorX& q, const VectorX& qd,
                               const VectorX& tau, bool kinematics_current) {
  biasAndInertia(model, data, q, qd, kinematics_current);
  data.qdd = tau - data.h;
  if (data.tree) {
    data.M_sub = data.M;
    treeFactor(data, 0, model.nq, data.M_sub.data(), data.M_sub.outerStride());
    treeSolve(data, 0, model.nq, data.M_sub.data(), data.M_sub.outerStride(), data.qdd.data());
  } else {
    data.llt.compute(data.M);
    data.llt.solveInPlace(data.qdd);
  }
  return data.qdd;
}

const VectorX& forwardDynamicsPrescribed(const Model& model, Data& data, const VectorX& q,
                                         const VectorX& qd, const VectorX& tau, int np,
                                         const Eigen::Ref<const VectorX>& qdd_p, bool kinematics_current) {
  const int n = model.nq, nf = n - np;
  biasAndInertia(model, data, q, qd, kinematics_current);
  // Fixed-size views into preallocated storage: no allocation.
  auto rhs = data.rhs_sub.head(nf);
  rhs = tau.tail(nf) - data.h.tail(nf);
  rhs.noalias() -= data.M.bottomLeftCorner(nf, np) * qdd_p;
  solveTrailingBlock(data, np, rhs);
  data.qdd.head(np) = qdd_p;
  data.qdd.tail(nf) = rhs;
  return data.qdd;
}

double kineticEnergy(const Model& model, Data& data, const VectorX& q, const VectorX& qd) {
  crba(model, data, q);
  return 0.5 * qd.dot(data.M * qd);
}

double potentialEnergy(const Model& model, Data& data, const VectorX& q) {
  forwardKinematics(model, data, q);
  double U = 0.0;
  for (int i = 0; i < model.nu; ++i) {
    const Vector3d com_w = data.op[i] * model.inertia[i].m + data.oR[i] * model.inertia[i].h;
    U -= model.gravity.dot(com_w);
  }
  return U;
}

void attachPayload(Model& model, int frame, double mass, const Eigen::Vector3d& com,
                   const Eigen::Matrix3d& inertia_com) {
  if (frame < 0 || frame >= static_cast<int>(model.frames.size()))
    throw ModelError("attachPayload: unknown frame");
  if (!(mass >= 0.0) || !std::isfinite(mass) || !com.allFinite())
    throw ModelError("attachPayload: mass must be finite and >= 0, centre of mass finite");
  const Frame& f = model.frames[frame];
  if (f.body < 0) throw ModelError("attachPayload: frame is fixed to the world");
  // payload inertia in the frame, moved to the body frame
  Inertia P = Inertia::fromCom(mass, com, inertia_com);
  Transform bodyToFrame = f.placement;
  Inertia& B = model.inertia[f.body];
  addInertiaToParent(bodyToFrame, P, B);
}

void perturbModel(Model& model, unsigned seed, double mass_frac, double com_shift) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> um(1.0 - mass_frac, 1.0 + mass_frac), uc(-com_shift, com_shift);
  for (auto& I : model.inertia) {
    if (I.m <= 0) continue;
    const Vector3d c = I.com();
    const Matrix3d Sc = skew(c);
    const Matrix3d Icom = I.Io + I.m * Sc * Sc;
    const double s = um(rng);
    const Vector3d c2 = c + Vector3d(uc(rng), uc(rng), uc(rng));
    I = Inertia::fromCom(I.m * s, c2, s * Icom);
  }
}

}  // namespace chore
