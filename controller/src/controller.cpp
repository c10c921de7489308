#include "chore/controller.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "chore/projectors.hpp"
#include "chore/tasks.hpp"
#include "impedance.hpp"
#include "wb_tasks.hpp"

namespace chore {

const char* sideName(int side) { return side == kLeft ? "left" : "right"; }

namespace {

bool finiteVec(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.allFinite(); }

}  // namespace

std::string validateConfig(const ControllerConfig& c, const Model& model) {
  std::vector<std::string> names;
  int per_side[2] = {0, 0};
  std::vector<int> used_levels;
  for (size_t i = 0; i < c.cartesian.size(); ++i) {
    const auto& t = c.cartesian[i];
    const std::string tag = "cartesian[" + std::to_string(i) + "] '" + t.name + "': ";
    if (t.name.empty()) return tag + "name must not be empty";
    for (const auto& n : names)
      if (n == t.name) return tag + "duplicate task name";
    names.push_back(t.name);
    if (t.side != kRight && t.side != kLeft) return tag + "frame must be right or left";
    if (model.frameId(std::string(sideName(t.side)) + "_tcp") < 0) return tag + "the model has no TCP frame for this side";
    if (++per_side[t.side] > 1) return tag + "only one Cartesian impedance per TCP";
    if (t.level < 1 || t.level > kMaxLevels) return tag + "level must be in 1.." + std::to_string(kMaxLevels);
    used_levels.push_back(t.level);
    if (!finiteVec(t.k_tra) || (t.k_tra.array() < 0).any()) return tag + "k_tra must be finite and >= 0 [N/m]";
    if (!finiteVec(t.k_rot) || (t.k_rot.array() < 0).any()) return tag + "k_rot must be finite and >= 0 [Nm/rad]";
    if (!std::isfinite(t.damping_ratio) || t.damping_ratio < 0 || t.damping_ratio > 2)
      return tag + "damping_ratio must be in [0, 2]";
    for (int k = 0; k < 6; ++k) {
      if (std::isnan(t.wrench_lower[k]) || std::isnan(t.wrench_upper[k])) return tag + "wrench limits must not be NaN";
      if (t.wrench_lower[k] > 0 || t.wrench_upper[k] < 0)
        return tag + "wrench limits must satisfy lower <= 0 <= upper on every axis";
    }
    if (!finiteVec(t.ref_pos)) return tag + "ref_pos must be finite";
    if (!t.ref_quat.coeffs().allFinite() || std::abs(t.ref_quat.norm() - 1.0) > 1e-3)
      return tag + "ref_quat must be a unit quaternion";
    if (!std::isfinite(t.traj_duration) || t.traj_duration < 0) return tag + "traj_duration must be finite and >= 0 [s]";
    if (!std::isfinite(t.force_feedback) || t.force_feedback < 0 || t.force_feedback > 20)
      return tag + "force_feedback must be in [0, 20]";
    if (!std::isfinite(t.force_feedback_i) || t.force_feedback_i < 0 || t.force_feedback_i > 1000)
      return tag + "force_feedback_i must be in [0, 1000] [1/s]";
    if (!std::isfinite(t.force_feedback_tank) || t.force_feedback_tank < 0)
      return tag + "force_feedback_tank must be finite and >= 0 [J]";
  }
  bool have_sap = false;
  for (size_t i = 0; i < c.tasks.size(); ++i) {
    const TaskSpec& t = c.tasks[i];
    const std::string tag = "tasks[" + std::to_string(i) + "] '" + t.name + "': ";
    if (t.name.empty()) return tag + "name must not be empty";
    for (const auto& n : names)
      if (n == t.name) return tag + "duplicate task name";
    names.push_back(t.name);
    const auto& known = knownTaskTypes();
    if (t.type == "cartesian") return tag + "Cartesian impedances go in the cartesian list";
    if (std::find(known.begin(), known.end(), t.type) == known.end()) {
      std::string k;
      for (size_t j = 1; j < known.size(); ++j) k += (j > 1 ? ", " : "") + known[j];
      return tag + "unknown task type '" + t.type + "' (known: " + k + ")";
    }
    if (t.level < 1 || t.level > kMaxLevels) return tag + "level must be in 1.." + std::to_string(kMaxLevels);
    if (t.type != "platform_singularity") used_levels.push_back(t.level);
    const auto defaults = taskParamDefaults(t.type);
    for (const auto& [key, v] : t.params) {
      if (!defaults.count(key)) {
        std::string k;
        for (const auto& [dk, dv] : defaults) k += (k.empty() ? "" : ", ") + dk;
        return tag + "unknown parameter '" + key + "' for " + t.type + " (known: " + k + ")";
      }
      if (!std::isfinite(v)) return tag + key + " must be finite";
      if (v < 0) return tag + key + " must be >= 0";
    }
    auto P = [&](const std::string& k) { return t.params.count(k) ? t.params.at(k) : defaults.at(k); };
    if (defaults.count("damping_ratio") && P("damping_ratio") > 2) return tag + "damping_ratio must be in [0, 2]";
    if (defaults.count("discontinuous") && P("discontinuous") != 0 && P("discontinuous") != 1)
      return tag + "discontinuous must be 0 or 1";
    if (defaults.count("d0") && !(P("d0") > 0)) return tag + "d0 must be > 0 [m]";
    if (defaults.count("d1") && !(P("d1") < P("d0"))) return tag + "d1 must be < d0 [m]";
    if (defaults.count("max_rows") && (P("max_rows") < 1 || P("max_rows") > 32 || P("max_rows") != std::floor(P("max_rows"))))
      return tag + "max_rows must be an integer in 1..32";
    if (defaults.count("m0") && !(P("m0") > 0)) return tag + "m0 must be > 0";
    if (defaults.count("n_prime_max") && !(P("n_prime_max") > 0)) return tag + "n_prime_max must be > 0";
    if (defaults.count("f_load") && !(P("f_load") >= 0)) return tag + "f_load must be >= 0 [N] (0: the model's)";
    if (defaults.count("margin") && !(P("margin") > 0)) return tag + "margin must be > 0 [rad]";
    const bool joint_task = t.type == "joint_impedance" || t.type == "torso_impedance" || t.type == "joint_damping" ||
                            t.type == "end_stops";
    if (joint_task) {
      const std::string g =
          t.group.empty() ? (t.type == "torso_impedance" ? "torso" : "upper") : t.group;
      const auto coords = groupCoords(model, g);
      if (coords.empty())
        return tag + "unknown or empty joint group '" + g + "' (known: base, torso, right_arm, left_arm, arms, neck, upper, all)";
      if (!t.target.empty()) {
        if (t.type == "joint_damping" || t.type == "end_stops") return tag + "target is only for joint impedances";
        if (t.target.size() != coords.size() && t.target.size() != 2 * coords.size())
          return tag + "target has " + std::to_string(t.target.size()) + " values, group '" + g + "' has " +
                 std::to_string(coords.size()) + " joints (a target is one value per joint, then optionally one end velocity per joint)";
        for (double v : t.target)
          if (!std::isfinite(v)) return tag + "target must be finite";
      }
      if (g == "base" || g == "all") {
        if (t.type == "end_stops") return tag + "the base has no end stops";
      }
    } else if (!t.group.empty()) {
      return tag + "group applies to joint tasks only";
    }
    if (!t.target.empty() && !joint_task) return tag + "target applies to joint impedances only";
    if (t.type == "singularity") {
      if (t.side != kRight && t.side != kLeft) return tag + "side must be right or left";
      if (groupCoords(model, std::string(sideName(t.side)) + "_arm").size() != 7 ||
          model.frameId(std::string(sideName(t.side)) + "_tcp") < 0)
        return tag + "singularity avoidance needs a 7-joint arm with a TCP frame";
    }
    if (t.type == "self_collision" && model.volumes.empty()) return tag + "the model has no collision volumes";
    if (t.type == "torso_workspace" && (model.coordId("torso_2") < 0 || model.coordId("torso_3") < 0))
      return tag + "the model has no torso_2/torso_3";
    if (t.type == "platform_singularity") {
      if (have_sap) return tag + "only one platform_singularity task";
      have_sap = true;
      if (model.n_base != 3 || wheelPositions(model).empty()) return tag + "needs a planar base with wheel frames";
    }
  }
  // levels: 1..r without gaps
  if (!used_levels.empty()) {
    const int r = *std::max_element(used_levels.begin(), used_levels.end());
    for (int l = 1; l <= r; ++l)
      if (std::find(used_levels.begin(), used_levels.end(), l) == used_levels.end())
        return "level " + std::to_string(l) + " is empty: levels must be 1.." + std::to_string(r) + " without gaps";
  }
  ProjectorKind pk;
  if (!projectorFromName(c.projector, &pk)) {
    std::string k;
    for (ProjectorKind x : allProjectorKinds()) k += (k.empty() ? "" : ", ") + std::string(projectorName(x));
    return "unknown projector '" + c.projector + "' (known: " + k + ")";
  }
  if (pk != ProjectorKind::None && pk != ProjectorKind::SuccessiveStatic && pk != ProjectorKind::SuccessiveDynamic &&
      pk != ProjectorKind::AugmentedStatic && pk != ProjectorKind::AugmentedDynamic)
    return "projector '" + c.projector +
           "' is analysed in the planar scenarios only; the whole-body cycle runs none, successive-static, "
           "successive-dynamic, augmented-static, augmented-dynamic";
  if (!std::isfinite(c.transition_time) || c.transition_time < 0 || c.transition_time > 10)
    return "transition_time must be in [0, 10] s";
  for (size_t i = 0; i < c.obstacles.size(); ++i) {
    const auto& o = c.obstacles[i];
    if (!finiteVec(o.center) || !finiteVec(o.half) || (o.half.array() <= 0).any() || !std::isfinite(o.yaw))
      return "obstacles[" + std::to_string(i) + "] '" + o.name + "': centre, yaw must be finite and half extents > 0";
  }
  if (!std::isfinite(c.joint_damping) || c.joint_damping < 0) return "joint_damping must be finite and >= 0 [Nm s/rad]";
  if (!(c.tau_mu_max >= 0) || !std::isfinite(c.tau_mu_max)) return "tau_mu_max must be finite and >= 0 [Nm]";
  if (!std::isfinite(c.damping_floor) || c.damping_floor < 0) return "damping_floor must be finite and >= 0 [1/s^2]";
  if (!finiteVec(c.adm_mass) || (c.adm_mass.array() <= 0).any()) return "adm_mass must be finite and > 0 [kg, kg m^2]";
  if (!finiteVec(c.adm_damping) || (c.adm_damping.array() < 0).any()) return "adm_damping must be finite and >= 0 [kg/s]";
  if (!std::isfinite(c.status_rate_hz) || c.status_rate_hz < 1 || c.status_rate_hz > 1000)
    return "status_rate_hz must be in [1, 1000]";
  for (int s = 0; s < 2; ++s) {
    if (!std::isfinite(c.tool_mass[s]) || c.tool_mass[s] < 0) return "tool_mass must be finite and >= 0 [kg]";
    if (!finiteVec(c.tool_com[s])) return "tool_com must be finite [m]";
    if (!finiteVec(c.tool_tip[s]) || c.tool_tip[s].norm() > 2.0) return "tool_tip must be finite and within 2 m of the TCP";
    if (!c.tool_rot[s].coeffs().allFinite() || std::abs(c.tool_rot[s].norm() - 1) > 1e-3) return "tool_rot must be a unit quaternion";
  }
  if (model.n_base != 3 && c.base_active) return "base_active needs a model with a planar base";
  return "";
}

ControllerConfig defaultHierarchy(const Model& model, std::vector<CartesianTaskConfig> cartesian) {
  ControllerConfig c;
  for (auto& t : cartesian) t.level = 1;
  c.cartesian = std::move(cartesian);
  auto add = [&](const std::string& name, const std::string& type, int level, std::map<std::string, double> p = {},
                 const std::string& group = "", int side = kRight) {
    TaskSpec s;
    s.name = name, s.type = type, s.level = level, s.params = std::move(p), s.group = group, s.side = side;
    c.tasks.push_back(s);
  };
  // Fig. 6.3: strong, tight fields with the task; weak, wide fields and the optimization below
  add("sca_strong", "self_collision", 1, {{"f_max", 60}, {"d0", 0.05}, {"d1", 0.025}, {"max_rows", 4}});
  add("eca_strong", "env_collision", 1, {{"f_max", 60}, {"d0", 0.05}, {"d1", 0.025}, {"max_rows", 4}});
  add("sca_weak", "self_collision", 2, {{"f_max", 25}, {"d0", 0.15}, {"d1", 0.075}, {"max_rows", 6}});
  add("eca_weak", "env_collision", 2, {{"f_max", 25}, {"d0", 0.15}, {"d1", 0.075}, {"max_rows", 4}});
  add("torso_workspace", "torso_workspace", 3);
  add("singularity_right", "singularity", 4, {}, "", kRight);
  add("singularity_left", "singularity", 4, {}, "", kLeft);
  add("end_stops", "end_stops", 5);
  add("torso_impedance", "torso_impedance", 6);
  add("joint_damping", "joint_damping", 7, {{"damping", 2.0}});
  c.joint_damping = 0.0;  // the joint damping is a task on the lowest level
  return c;
}

namespace {

// The modified Gram-Schmidt sweep of RowBasis::append: for each row k in [from, count),
// c = act_k (u . Y_k), then u -= c U_k and y -= c Y_k. Plain loops over contiguous rows, built
// for AVX2 as well (picked at load time): the same operations in the same order, and AVX2 has no
// fused multiply-adds, so both versions give the same bits. Measured on this machine's AMD EPYC
// (n = 26, 20 rows): 17.1 ns a row with AVX2, 17.8 with SSE2, 17.8 with AVX-512 (and eight
// partial sums instead of four were slower in all three): the sweep is bound by its chain.
__attribute__((target_clones("avx2", "default")))
void gramSchmidtKernel(const double* U, const double* Y, const double* act, int from, int count, Eigen::Index n,
                       double* up, double* yp) {
  for (int k = from; k < count; ++k) {
    const double* Uk = U + k * n;
    const double* Yk = Y + k * n;
    double d0 = 0.0, d1 = 0.0, d2 = 0.0, d3 = 0.0;  // four chains: the sum is not latency-bound
    Eigen::Index i = 0;
    for (; i + 4 <= n; i += 4) {
      d0 += up[i] * Yk[i];
      d1 += up[i + 1] * Yk[i + 1];
      d2 += up[i + 2] * Yk[i + 2];
      d3 += up[i + 3] * Yk[i + 3];
    }
    for (; i < n; ++i) d0 += up[i] * Yk[i];
    const double ck = act[k] * ((d0 + d1) + (d2 + d3));
    for (i = 0; i < n; ++i) {
      up[i] -= ck * Uk[i];
      yp[i] -= ck * Yk[i];
    }
  }
}

// a hierarchy row's identity from cycle to cycle: its task (name, level) and the task's row key
uint64_t rowKey(const wb::Task& tk, int row) {
  uint64_t h = tk.name_key;
  h ^= static_cast<uint64_t>(tk.level) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  h ^= static_cast<uint64_t>(static_cast<uint32_t>(tk.row_key[row])) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

// Orthonormal rows of the stacked task Jacobians in the W^-1 metric (modified Gram-Schmidt in
// priority order): U W^-1 U^T = I, Y = U W^-1. With activations a_k in {0, 1} the projector
// N = I - U^T diag(a) Y is exactly (4.9) (augmented) of the active rows; in between, rows are
// orthogonalized only by the activated fraction of the rows before them, so that N is
// continuous in every activation (4.71)/(4.72). A row (nearly) dependent on the rows before it
// fades out with its residual (an algorithmic singularity is not passed on).
struct RowBasis {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor U, Y;  // rows, stored contiguously: the projections run along them
  RowMajor Uraw, Yraw;  // each row as it came (J row, Mbar^-1 J row^T), before Gram-Schmidt
  VectorX act;
  std::vector<uint64_t> key;  // what each row is (its task's and the task's row key)
  int count = 0;
  // while every row has activation 1: the coordinates the rows touch (n <= 64); once there are
  // as many rows as coordinates they span every vector on those, and a further row on them
  // would leave a residual at round-off, which is dropped (rho <= rho0): it is dropped unseen
  bool all_full = true;
  uint64_t support = 0;
  VectorX u, y;
  void clear() {
    count = 0;
    all_full = true;
    support = 0;
  }
  void resize(int rows, int n) {
    U = RowMajor::Zero(std::max(rows, 1), n);
    Y = RowMajor::Zero(std::max(rows, 1), n);
    Uraw = Y;
    Yraw = Y;
    act = VectorX::Zero(std::max(rows, 1));
    key.assign(std::max(rows, 1), 0);
    u = VectorX::Zero(n);
    y = VectorX::Zero(n);
    clear();
  }
  // y_row: Mbar^-1 row^T where the task has it (a Cartesian task's rows), else null
  void append(const Eigen::Ref<const Eigen::RowVectorXd, 0, Eigen::InnerStride<>>& row, double a, int from, bool dynamic, const wb::Ctx& c,
              const double* y_row = nullptr, uint64_t row_key = 0) {
    if (a <= 0 || count >= U.rows()) return;
    const bool track = U.cols() <= 64;
    uint64_t rs = 0;
    if (track)
      for (Eigen::Index i = 0; i < row.size(); ++i)
        if (row[i] != 0.0) rs |= uint64_t(1) << i;
    if (track && from == 0 && all_full && count > 0 && count == __builtin_popcountll(support) && (rs & ~support) == 0) return;
    u = row.transpose();
    if (dynamic && y_row) {
      y = Eigen::Map<const VectorX>(y_row, u.size());
    } else if (dynamic) {
      // a joint task's row is a unit vector e_i: Mbar^-1 e_i is a column of Mbar^-1, the same
      // numbers the product gives (the other terms are exact zeros), without its n^2 work
      Eigen::Index one = -1;
      bool unit = true;
      for (Eigen::Index i = 0; i < u.size() && unit; ++i)
        if (u[i] != 0.0) {
          if (u[i] == 1.0 && one < 0) one = i;
          else unit = false;
        }
      if (unit && one >= 0 && (one < c.nb || c.minv_qq)) {
        y.setZero();
        if (one < c.nb) y[one] = 1.0 / c.adm_mass[one];
        else y.tail(c.nu) = c.minv_qq->col(one - c.nb);
      } else {
        c.minv(u, y);
      }
    } else {
      y = u;
    }
    const double orig = u.dot(y);
    if (!(orig > 1e-18)) return;
    Uraw.row(count) = u.transpose();
    Yraw.row(count) = y.transpose();
    // modified Gram-Schmidt, in priority order: with fractional activations the rows before are
    // not orthonormal to each other, so the order matters (a classical one would differ)
    gramSchmidtKernel(U.data(), Y.data(), act.data(), from, count, u.size(), u.data(), y.data());
    const double n2 = u.dot(y);
    // the residual's share rho = sqrt(n2 / orig), compared squared: the division and the root
    // only where the row fades (rho0 < rho < 2 rho0), not on the chain of every row
    const double rho0 = 1e-2;
    if (!(n2 > rho0 * rho0 * orig)) return;
    const double s = n2 >= 4 * rho0 * rho0 * orig ? 1.0 : [&] {
      const double x = (std::sqrt(n2 / orig) - rho0) / rho0;
      return x * x * (3 - 2 * x);
    }();
    const double inv = 1.0 / std::sqrt(n2);
    U.row(count) = inv * u.transpose();
    Y.row(count) = inv * y.transpose();
    act[count] = a * s;
    key[count] = row_key;
    all_full = all_full && act[count] == 1.0;
    support |= rs;
    ++count;
  }
  // Whether rows (all with activation 1, each a unit row e_i on a coordinate no row so far
  // touches, none twice) complete the span: the rows so far span exactly their coordinates
  // (every activation 1, as many rows as coordinates), and these add the rest. Then the rows of
  // this level and the ones before span every vector: nothing is left for the levels below.
  bool unitRowsComplete(const std::vector<std::unique_ptr<wb::Task>>& tasks, int first, int last) const {
    const Eigen::Index n = U.cols();
    if (n > 64 || !all_full || count != __builtin_popcountll(support)) return false;
    uint64_t s = support;
    int added = 0;
    for (int k = first; k < last; ++k) {
      const wb::Task& tk = *tasks[k];
      for (int row = 0; row < tk.rows; ++row) {
        if (tk.a * tk.row_act[row] != 1.0) return false;
        Eigen::Index one = -1;
        for (Eigen::Index i = 0; i < n; ++i) {
          const double v = tk.J(row, i);
          if (v == 0.0) continue;
          if (v != 1.0 || one >= 0) return false;
          one = i;
        }
        if (one < 0 || (s >> one) & 1) return false;
        s |= uint64_t(1) << one;
        ++added;
      }
    }
    return count + added == n;
  }
  // tau -= sum_{k in [b, e)} act_k U_k (Y_k . tau)
  void project(Eigen::Ref<VectorX> tau, int b, int e) const {
    for (int k = b; k < e; ++k) tau.noalias() -= (act[k] * Y.row(k).dot(tau)) * U.row(k).transpose();
  }
};

// M^-1 from M's Cholesky factor (lower, M = L L^T): the columns of L^-1 by column-oriented
// forward substitution, then M^-1 = L^-T L^-1 (lower half, mirrored). About n^3 / 3
// multiply-adds, a third of two triangular solves on the identity; no allocation.
void inverseFromCholesky(const MatrixX& L, MatrixX& Linv, MatrixX& Minv) {
  const Eigen::Index n = L.rows();
  const double* l = L.data();
  double* w = Linv.data();
  // four columns at a time: a column's substitution is a chain of divisions (each step divides
  // by a pivot, then updates the entries below), four independent chains pipeline; each
  // column's operations stay in their order, so the bits are the same (2.4 -> 1.05 us at n = 23)
  Eigen::Index j0 = 0;
  for (; j0 + 4 <= n; j0 += 4) {
    double* x[4];
    for (int c = 0; c < 4; ++c) {
      x[c] = w + (j0 + c) * n;
      for (Eigen::Index i = 0; i < n; ++i) x[c][i] = 0.0;
      x[c][j0 + c] = 1.0;
    }
    for (Eigen::Index k = j0; k < n; ++k) {
      const double* lk = l + k * n;
      const int c_end = static_cast<int>(std::min<Eigen::Index>(4, k - j0 + 1));  // columns started
      double xk[4];
      for (int c = 0; c < c_end; ++c) {
        xk[c] = x[c][k] / lk[k];
        x[c][k] = xk[c];
      }
      for (Eigen::Index i = k + 1; i < n; ++i) {
        const double li = lk[i];
        for (int c = 0; c < c_end; ++c) x[c][i] -= xk[c] * li;
      }
    }
  }
  for (Eigen::Index j = j0; j < n; ++j) {
    double* x = w + j * n;
    for (Eigen::Index i = 0; i < n; ++i) x[i] = 0.0;
    x[j] = 1.0;
    for (Eigen::Index k = j; k < n; ++k) {
      const double* lk = l + k * n;
      const double xk = x[k] / lk[k];
      x[k] = xk;
      for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= xk * lk[i];
    }
  }
  // M^-1(i, j) = sum over k >= i of L^-1(k, i) L^-1(k, j), i >= j: four rows i at a time, each
  // sum in its own order (the same bits as one at a time), the four chains pipelined
  for (Eigen::Index j = 0; j < n; ++j) {
    const double* cj = w + j * n;
    Eigen::Index i = j;
    for (; i + 4 <= n; i += 4) {
      const double* c0 = w + i * n;
      const double *c1 = c0 + n, *c2 = c1 + n, *c3 = c2 + n;
      double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
      s0 += c0[i] * cj[i];
      s0 += c0[i + 1] * cj[i + 1];
      s1 += c1[i + 1] * cj[i + 1];
      s0 += c0[i + 2] * cj[i + 2];
      s1 += c1[i + 2] * cj[i + 2];
      s2 += c2[i + 2] * cj[i + 2];
      for (Eigen::Index k = i + 3; k < n; ++k) {
        const double x = cj[k];
        s0 += c0[k] * x;
        s1 += c1[k] * x;
        s2 += c2[k] * x;
        s3 += c3[k] * x;
      }
      Minv(i, j) = Minv(j, i) = s0;
      Minv(i + 1, j) = Minv(j, i + 1) = s1;
      Minv(i + 2, j) = Minv(j, i + 2) = s2;
      Minv(i + 3, j) = Minv(j, i + 3) = s3;
    }
    for (; i < n; ++i) {
      const double* ci = w + i * n;
      double sum = 0.0;
      for (Eigen::Index k = i; k < n; ++k) sum += ci[k] * cj[k];
      Minv(i, j) = sum;
      Minv(j, i) = sum;
    }
  }
}

}  // namespace

struct WholeBodyController::Impl {
  Model base_model, model;
  Data data;
  ControllerConfig cfg;
  bool configured = false;
  std::vector<std::unique_ptr<wb::Task>> tasks;  // sorted by level, bilateral before unilateral
  std::vector<wb::CartesianTask*> cart;
  std::unique_ptr<SelfCollision> sca;
  ProjectorKind proj = ProjectorKind::AugmentedDynamic;
  int n_levels = 0;
  std::vector<int> level_first;  // first task index of each level, size n_levels + 1
  int sap_task = -1;
  std::map<std::string, double> sap_params;
  std::vector<Eigen::Vector2d> wheels;
  RowBasis basis, ebasis;  // projector basis; energy basis (W = Mbar) when the projector is another
  std::vector<int> row_end, erow_end;  // basis rows after each level
  // tau_mu (5.60): the previous cycle's rows as they came (matched by key), the basis they give
  // with this cycle's activations, the rows' rates, work vectors; sized at configuration
  RowBasis::RowMajor U_prev, Y_prev, U_b, Y_b, U_dot, Y_dot;
  std::vector<uint64_t> key_prev;
  int count_prev = 0;
  double t_basis_prev = -1;
  VectorX tau_mu, mu_yi, mu_x, mu_cx, mu_b, mu_w, mu_yE, mu_t;
  int nb = 0, nu = 0;
  MatrixX Mqq, Minv_qq, Linv_qq;  // M_qq and its inverse, once per cycle (every Mbar^-1 x is then a product)
  Eigen::LLT<MatrixX> llt_qq;
  VectorX tau, yb, cvec, g_cur, tmp_u, yd, yrem, tau_lvl, tmp_n;
  int tcp_frame[2] = {-1, -1};
  Eigen::Vector3d rdot_des = Eigen::Vector3d::Zero(), rddot_prev = Eigen::Vector3d::Zero();
  double t_prev = 0, V_prev = 0;
  std::array<double, kMaxLevels> S_prev{};
  bool have_prev = false, have_S_prev = false;
  std::array<Vector6d, 2> wrench = {Vector6d::Zero(), Vector6d::Zero()};  // wrist F/T sensors
  bool have_wrench = false;
  bool profiling = false;
  ControllerOutput out;
  // the gravity identification (ControllerConfig::gravity_identification): the robot's, kept over
  // configurations and tools (a tool's payload is the knowledge base's, the fit the robot's own
  // bodies' errors), allocated at construction
  struct GravityId {
    MatrixX Y, H, Hreg;  // a sample's regressor (nq x P); the fit's normal equations (P x P)
    VectorX b, prior, dpi, dpi_used, dpi_from, corr, r, qs, tau_last, qd_f, acc, Ma;
    Eigen::LDLT<MatrixX> ldlt;
    int samples = 0;
    double rest = 0, blend = 1;  // time at rest [s]; the blend to the last fit, 0 .. 1 over 1 s
    bool have_qs = false, have_tau = false;
  } gid;

  explicit Impl(const Model& m) : base_model(m), model(m), data(m) {
    resize();
    const int P = 4 * m.nu;
    gid.Y = MatrixX::Zero(m.nq, P);
    gid.H = MatrixX::Zero(P, P);
    gid.Hreg = MatrixX::Zero(P, P);
    gid.ldlt.compute(MatrixX::Identity(P, P));  // sized, and its ComputationInfo set (Eigen leaves it unset)
    gid.b = gid.dpi = gid.dpi_used = gid.dpi_from = VectorX::Zero(P);
    gid.corr = VectorX::Zero(m.nq);
    gid.r = VectorX::Zero(m.nq - m.n_base);
    gid.qs = VectorX::Zero(m.nq);
    gid.tau_last = VectorX::Zero(m.nq);
    gid.qd_f = gid.acc = gid.Ma = VectorX::Zero(m.nq);
    // the prior, as 1 / sigma^2 per parameter against a torque noise of 0.5 Nm: a CAD model's mass
    // within 20 %, its centre of mass within 2 cm (first moment 0.2 |h| + 0.02 m per axis); a
    // massless body's none
    gid.prior.resize(P);
    const double sig_tau = 0.5;
    for (int i = 0; i < m.nu; ++i) {
      const Inertia& in = m.inertia[i];
      const double sm = in.m > 0 ? 0.2 * in.m : 1e-6;
      gid.prior[4 * i] = sig_tau * sig_tau / (sm * sm);
      for (int k = 0; k < 3; ++k) {
        const double sh = in.m > 0 ? 0.2 * std::abs(in.h[k]) + 0.02 * in.m : 1e-6;
        gid.prior[4 * i + 1 + k] = sig_tau * sig_tau / (sh * sh);
      }
    }
  }

  // One cycle of the identification, right after computeGravityAfterCrba (data's world quantities
  // and g_cur, the model's gravity, are this q's): a sample where the robot rests at a new posture,
  // a new fit from it, and g_cur corrected by the fit reached so far. No allocation.
  void gravityIdentification(double dt, const VectorX& q, const VectorX& qd) {
    GravityId& G = gid;
    // the acceleration, a dirty derivative of the velocity (20 ms): a robot slower than 0.01 rad/s
    // may still swing slowly, and a torso's M qdd of 0.5 Nm is a sample's error
    const double tf = 0.02;
    if (!have_prev) G.qd_f = qd;
    G.qd_f += std::min(1.0, dt / tf) * (qd - G.qd_f);
    G.acc = (qd - G.qd_f) / tf;
    const bool still = qd.tail(nu).cwiseAbs().maxCoeff() < 0.01 && qd.head(nb).norm() < 0.01 && rdot_des.norm() < 0.01;
    G.rest = still && have_prev ? G.rest + dt : 0.0;
    // (the other conditions only where the robot has rested long enough)
    auto unloaded = [&] { return !have_wrench || (wrench[0].head<3>().norm() < 1.0 && wrench[1].head<3>().norm() < 1.0); };
    auto free = [&] {  // no joint at an end stop (it holds the robot there)
      for (int k = nb; k < model.nq; ++k)
        if (!(q[k] > model.lower[k] + 0.02 && q[k] < model.upper[k] - 0.02)) return false;
      return true;
    };
    auto moved = [&] { return !G.have_qs || (q.tail(nu) - G.qs.tail(nu)).cwiseAbs().maxCoeff() > 0.05; };
    if (G.rest >= 0.3 && G.have_tau && unloaded() && free() && moved()) {
      G.qs = q;
      G.have_qs = true;
      G.Ma.noalias() = data.M * G.acc;  // (crba's, this q's)
      G.r = G.tau_last.tail(nu) - g_cur.tail(nu) - G.Ma.tail(nu);
      bool plausible = G.r.allFinite();
      for (int k = 0; k < nu; ++k) plausible &= std::abs(G.r[k]) <= std::max(5.0, 0.3 * std::abs(g_cur[nb + k]));
      if (plausible) {
        gravityRegressorAfterCrba(model, data, G.Y);
        const auto Ya = G.Y.bottomRows(nu);
        G.H.noalias() += Ya.transpose() * Ya;
        G.b.noalias() += Ya.transpose() * G.r;
        G.Hreg = G.H;
        G.Hreg.diagonal() += G.prior;
        G.ldlt.compute(G.Hreg);
        if (G.ldlt.info() == Eigen::Success) {
          G.dpi_from = G.dpi_used;
          G.dpi = G.ldlt.solve(G.b);
          G.blend = 0;
          ++G.samples;
        }
      }
    }
    if (G.samples == 0) return;
    if (G.blend < 1) {
      G.blend = std::min(1.0, G.blend + dt);
      G.dpi_used = G.dpi_from + G.blend * (G.dpi - G.dpi_from);
    }
    gravityOfParamsAfterCrba(model, data, G.dpi_used, G.corr);
    g_cur += G.corr;
  }

  void resize() {
    nb = model.n_base;
    nu = model.nq - nb;
    Mqq.resize(nu, nu);
    Mqq.setIdentity();
    llt_qq.compute(Mqq);
    Minv_qq = MatrixX::Identity(nu, nu);
    Linv_qq = MatrixX::Identity(nu, nu);
    tau = VectorX::Zero(model.nq);
    yb = VectorX::Zero(model.nq);
    cvec = VectorX::Zero(model.nq);
    g_cur = VectorX::Zero(model.nq);
    tmp_u = VectorX::Zero(nu);
    yd = VectorX::Zero(model.nq);
    yrem = VectorX::Zero(model.nq);
    tau_lvl = VectorX::Zero(model.nq);
    tmp_n = VectorX::Zero(model.nq);
    tau_mu = mu_yi = mu_x = mu_cx = mu_b = mu_w = mu_yE = mu_t = VectorX::Zero(model.nq);
    for (int s = 0; s < 2; ++s) {
      tcp_frame[s] = model.frameId(std::string(sideName(s)) + "_tool");
      if (tcp_frame[s] < 0) tcp_frame[s] = model.frameId(std::string(sideName(s)) + "_tcp");
    }
    out.tau = VectorX::Zero(model.nq);
    for (auto& p : out.tcp_pose) p.setZero();
    for (auto& p : out.tcp_ref) p.setZero();
    for (auto& w : out.wrench_spring) w.setZero();
    sca = model.volumes.empty() ? nullptr : std::make_unique<SelfCollision>(model);
    wheels = wheelPositions(model);
  }

  // tau_mu (5.60) in the hierarchy's coordinates: rows U_k (U Mbar^-1 U^T = I, Y = U Mbar^-1)
  // give v = U ydot, Lambda = I, and the closed loop Mbar yddot + Cbar ydot = tau (5.16), with
  // Cbar = blkdiag(0, C_qq) (5.18), reads vdot = Y tau - mu v with mu = (Y Cbar - Udot) Y^T
  // (5.57). A level i's coupling to the others is then mu_i,. (v - v_i) = (Y_i Cbar - Udot_i) x_i
  // with x_i = ydot - ydot_i, its own velocity ydot_i = sum_k a_k v_k Y_k^T; tau_mu adds
  // U_i^T of it. The level `lc` that takes the remaining null space has no rows; with
  // U_c^T Y_c = N (the projector of the rows above) and U_c Y_k^T = 0 (so Udot_c Y_k^T =
  // -U_c Ydot_k^T and U_c^T U_c = Mbar - sum U_k^T U_k) its share is
  // N Cbar x_c + (Mbar - sum_k a_k U_k^T U_k) w, x_c = sum_k a_k v_k Y_k^T, w = sum_k a_k v_k Ydot_k^T.
  // Udot, Ydot: the rows' rates at this cycle's activations, by a backward difference against
  // the basis the previous cycle's rows (each matched by key; a row that was not there counts
  // as it is now) give with this cycle's activations: the rate of the decomposition as the
  // robot moves (5.57), not of the activations (a unilateral row fading in at N'_max turned
  // the rows below it by up to 92 /s and tau_mu to 355 Nm). The activations weigh each row;
  // with all of them 1 the coupling is cancelled exactly and tau_mu^T ydot = 0
  // (mu is skew, Mbar-dot = Cbar + Cbar^T). Only for the augmented dynamically consistent
  // projector (the thesis's); else zero. No allocation: everything is sized at configuration.
  void levelCoupling(const ControllerConfig& c, double dt, double t, int lc, bool applies, double fade) {
    tau_mu.setZero();
    out.tau_mu_norm = 0, out.P_mu = 0;
    const int ne = lc >= 2 && lc - 1 < static_cast<int>(row_end.size()) ? row_end[lc - 1] : 0;
    const bool on = c.tau_mu && applies && ne > 0;
    const Eigen::Index n = model.nq;
    const bool rates = on && t_basis_prev >= 0 && t > t_basis_prev && t - t_basis_prev <= 0.011;
    if (on) {
      const double idt = rates ? 1.0 / dt : 0.0;
      for (int k = 0; k < ne; ++k) {
        if (!rates) {
          U_dot.row(k).setZero();
          Y_dot.row(k).setZero();
          continue;
        }
        int j = -1;
        if (k < count_prev && key_prev[k] == basis.key[k]) j = k;
        for (int i = 0; i < count_prev && j < 0; ++i)
          if (key_prev[i] == basis.key[k]) j = i;
        if (j >= 0) {
          mu_x = U_prev.row(j).transpose();
          mu_t = Y_prev.row(j).transpose();
        } else {
          mu_x = basis.Uraw.row(k).transpose();
          mu_t = basis.Yraw.row(k).transpose();
        }
        gramSchmidtKernel(U_b.data(), Y_b.data(), basis.act.data(), 0, k, n, mu_x.data(), mu_t.data());
        const double n2 = mu_x.dot(mu_t);
        if (n2 > 1e-18) {
          const double inv = 1.0 / std::sqrt(n2);
          U_b.row(k) = inv * mu_x.transpose();
          Y_b.row(k) = inv * mu_t.transpose();
        } else {
          U_b.row(k) = basis.U.row(k);
          Y_b.row(k) = basis.Y.row(k);
        }
        U_dot.row(k) = idt * (basis.U.row(k) - U_b.row(k));
        Y_dot.row(k) = idt * (basis.Y.row(k) - Y_b.row(k));
      }
      auto cbar = [&](const VectorX& x) {  // mu_cx = Cbar x = [0; C_qq(q, ydot) x_q]
        mu_b.setZero();
        mu_b.tail(nu) = x.tail(nu);
        coriolisTimesAfterCrba(model, data, yd, mu_b, mu_cx);
        mu_cx.head(nb).setZero();
      };
      mu_w.setZero();
      mu_yE.setZero();
      for (int l = 1; l < lc; ++l) {
        const int b = l >= 2 ? row_end[l - 1] : 0, e = row_end[l];
        if (b == e) continue;
        mu_yi.setZero();
        for (int k = b; k < e; ++k) {
          const double av = basis.act[k] * basis.U.row(k).dot(yd);
          mu_yi.noalias() += av * basis.Y.row(k).transpose();
          mu_w.noalias() += av * Y_dot.row(k).transpose();
        }
        mu_yE += mu_yi;
        mu_x = yd - mu_yi;
        cbar(mu_x);
        for (int k = b; k < e; ++k)
          tau_mu.noalias() += (basis.act[k] * (basis.Y.row(k).dot(mu_cx) - U_dot.row(k).dot(mu_x))) * basis.U.row(k).transpose();
      }
      if (lc <= n_levels) {  // the level with the remaining null space
        cbar(mu_yE);
        basis.project(mu_cx, 0, ne);
        tau_mu += mu_cx;
        for (int i = 0; i < nb; ++i) mu_t[i] = c.adm_mass[i] * mu_w[i];
        mu_t.tail(nu).noalias() = Mqq * mu_w.tail(nu);
        for (int k = 0; k < ne; ++k) mu_t.noalias() -= (basis.act[k] * basis.U.row(k).dot(mu_w)) * basis.U.row(k).transpose();
        tau_mu += mu_t;
      }
      if (!c.base_active || nb != 3) tau_mu.head(nb).setZero();
      // Partly active rows: the rows are orthonormal only with every activation 0 or 1; in
      // between mu is not skew and tau_mu not power-conserving (it fed up to 1.7 kW into
      // sca-throw's fast throw). What power it has (that, and the rates' discretization) is
      // taken out along Mbar ydot: tau_mu^T ydot = 0 exactly, tau_mu never feeds energy in, and
      // it stays continuous in the activations (a row of activation 0 adds nothing).
      for (int i = 0; i < nb; ++i) mu_t[i] = c.adm_mass[i] * yd[i];
      mu_t.tail(nu).noalias() = Mqq * yd.tail(nu);
      if (!c.base_active || nb != 3) mu_t.head(nb).setZero();
      const double e2 = mu_t.dot(yd);
      if (e2 > 1e-12) tau_mu -= (tau_mu.dot(yd) / e2) * mu_t;
      tau_mu *= fade;  // a reconfiguration's fade (see update())
      // A collision pair's row turns at v_rel / d as the volumes pass close and fast, and its
      // direction is only continuous where the closest points change feature: sca-throw's
      // undamped throw asked for 4 kNm. Scaled down to tau_mu_max (the power stays zero).
      const double nm = tau_mu.norm();
      if (nm > c.tau_mu_max) tau_mu *= c.tau_mu_max / nm;
      out.tau_mu_norm = tau_mu.norm();
      out.P_mu = tau_mu.dot(yd);
    }
    // this cycle's rows for the next one's rates
    const int keep = std::min<int>(basis.count, static_cast<int>(U_prev.rows()));
    if (applies && c.tau_mu && keep > 0) {
      U_prev.topRows(keep) = basis.Uraw.topRows(keep);
      Y_prev.topRows(keep) = basis.Yraw.topRows(keep);
      for (int k = 0; k < keep; ++k) key_prev[k] = basis.key[k];
      count_prev = keep;
      t_basis_prev = t;
    } else {
      count_prev = 0;
      t_basis_prev = -1;
    }
  }

  wb::Ctx ctx(double t, const VectorX& q) {
    wb::Ctx c;
    c.m = &model, c.d = &data, c.t = t, c.q = &q, c.yd = &yd, c.nb = nb, c.nu = nu;
    c.base = configured && cfg.base_active && nb == 3;
    c.llt_qq = &llt_qq;
    c.minv_qq = &Minv_qq;
    c.adm_mass = cfg.adm_mass;
    c.damping_floor = cfg.damping_floor;
    c.obstacles = &cfg.obstacles;
    c.wrench = have_wrench ? &wrench : nullptr;
    c.dt = have_prev && t > t_prev ? std::min(t - t_prev, 0.1) : 1e-3;
    return c;
  }
};

const std::array<const char*, 7>& controllerStageNames() {
  static const std::array<const char*, 7> n = {"dynamics (CRBA, Mbar)", "Cartesian impedance", "self-collision",
                                               "environment collision", "other tasks", "hierarchy (projectors, S_i)",
                                               "admittance, compensation, gravity"};
  return n;
}

WholeBodyController::WholeBodyController(const Model& model) : impl_(std::make_unique<Impl>(model)) {}
void WholeBodyController::setProfiling(bool on) { impl_->profiling = on; }
WholeBodyController::~WholeBodyController() = default;
bool WholeBodyController::configured() const { return impl_->configured; }
const ControllerConfig& WholeBodyController::config() const { return impl_->cfg; }
const ControllerOutput& WholeBodyController::output() const { return impl_->out; }
const Model& WholeBodyController::model() const { return impl_->model; }
const VectorX& WholeBodyController::gravityEstimate() const { return impl_->gid.dpi; }
void WholeBodyController::setMeasuredWrench(int side, const Vector6d& w) {
  if (side < 0 || side > 1 || !w.allFinite()) return;
  impl_->wrench[side] = w;
  impl_->have_wrench = true;
}

bool WholeBodyController::configure(const ControllerConfig& cfg, double t, const VectorX& q, std::string* why) {
  Impl& I = *impl_;
  const std::string err = validateConfig(cfg, I.base_model);
  if (!err.empty()) {
    if (why) *why = err;
    return false;
  }
  if (q.size() != I.base_model.nq || !q.allFinite()) {
    if (why) *why = "configure: state has the wrong size or is not finite";
    return false;
  }
  const bool first = !I.configured;
  // current references of the Cartesian tasks that run now, to start trajectories from
  std::vector<std::pair<int, std::pair<Eigen::Vector3d, Eigen::Quaterniond>>> current;
  std::array<Vector6d, 2> twist_prev = {Vector6d::Zero(), Vector6d::Zero()};
  std::array<bool, 2> streamed_prev = {false, false};
  std::array<Eigen::Vector3d, 2> f_int_prev = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<double, 2> tank_prev = {NAN, NAN};
  for (const auto* ct : I.cart) {
    Eigen::Vector3d p;
    Eigen::Quaterniond qq;
    ct->reference(t, p, qq);
    current.push_back({ct->cfg.side, {p, qq}});
    streamed_prev[ct->cfg.side] = ct->streamedTwist(t, twist_prev[ct->cfg.side]);
    f_int_prev[ct->cfg.side] = ct->f_int;  // the force-limit feedback goes on where it was
    if (!ct->fading_out) tank_prev[ct->cfg.side] = ct->tank;  // and so does its energy tank
  }
  std::vector<std::unique_ptr<wb::Task>> old = std::move(I.tasks);
  I.tasks.clear();
  I.cart.clear();
  const bool tools_changed = first || cfg.tool_mass != I.cfg.tool_mass || cfg.tool_com != I.cfg.tool_com ||
                             cfg.tool_tip != I.cfg.tool_tip || cfg.tool_rot[0].coeffs() != I.cfg.tool_rot[0].coeffs() ||
                             cfg.tool_rot[1].coeffs() != I.cfg.tool_rot[1].coeffs();
  if (tools_changed) {
    I.t_basis_prev = -1;  // the rows' frames and inertias change: no rates across the change
    I.model = I.base_model;
    for (int s = 0; s < 2; ++s) {
      const int tcp = I.model.frameId(std::string(sideName(s)) + "_tcp");
      if (tcp < 0) continue;
      if (cfg.tool_mass[s] > 0) attachPayload(I.model, tcp, cfg.tool_mass[s], cfg.tool_com[s]);
      Frame tool = I.model.frames[tcp];
      tool.name = std::string(sideName(s)) + "_tool";
      tool.placement.r += tool.placement.E.transpose() * cfg.tool_tip[s];
      // R_tcp_tool = tool_rot: world R = oR E^T tool_rot
      tool.placement.E = cfg.tool_rot[s].normalized().toRotationMatrix().transpose() * tool.placement.E;
      I.model.frames.push_back(tool);
    }
    I.data = Data(I.model);
    I.resize();
  }
  forwardKinematics(I.model, I.data, q);
  const double T = cfg.transition_time;
  auto find_old = [&](const std::string& name) -> wb::Task* {
    for (auto& o : old)
      if (o && o->name == name && !o->fading_out) return o.get();
    return nullptr;
  };
  std::vector<std::unique_ptr<wb::Task>> fresh;
  for (const auto& tc : cfg.cartesian) {
    auto ct = std::make_unique<wb::CartesianTask>(tc, I.model.frameId(std::string(sideName(tc.side)) + "_tool"), I.model.nq);
    bool found = false;
    for (const auto& c : current)
      if (c.first == tc.side) ct->start(t, c.second.first, c.second.second, streamed_prev[tc.side], twist_prev[tc.side]), found = true;
    if (!found) {
      Eigen::Matrix3d R;
      Eigen::Vector3d p;
      framePose(I.model, I.data, ct->frame, R, p);
      ct->start(t, p, Eigen::Quaterniond(R));
    }
    if (tc.force_feedback_i > 0) ct->f_int = f_int_prev[tc.side];
    if (std::isfinite(tank_prev[tc.side])) ct->tank = std::min(tank_prev[tc.side], tc.force_feedback_tank);
    fresh.push_back(std::move(ct));
  }
  for (const auto& ts : cfg.tasks) fresh.push_back(wb::makeTask(ts, I.model, q, I.sca.get()));
  // activation continuity: same name and level carries the state, a new level or a new task
  // fades in, removed tasks fade out
  for (size_t k = 0; k < fresh.size(); ++k) {
    wb::Task& nt = *fresh[k];
    const bool want = k < cfg.cartesian.size() ? cfg.cartesian[k].active : cfg.tasks[k - cfg.cartesian.size()].active;
    wb::Task* o = find_old(nt.name);
    if (o && o->level == nt.level && o->type == nt.type) {
      nt.inherit(*o);
      if (want != (o->a1 > 0.5)) nt.rampTo(want ? 1.0 : 0.0, t, T);
      o->name.clear();  // consumed
    } else {
      if (o) {  // moved to another level (or changed type): the old one fades out
        o->rampTo(0.0, t, T);
        o->fading_out = true;
        nt.inherit(*o);
      }
      nt.a = first || T <= 0 ? (want ? 1.0 : 0.0) : 0.0;
      nt.a0 = nt.a;
      nt.a1 = nt.a;
      nt.T = 0;
      if (!first) nt.rampTo(want ? 1.0 : 0.0, t, T);
    }
  }
  for (auto& o : old) {
    if (!o || o->name.empty()) continue;
    if (o->fading_out && o->a <= 0) continue;
    // after a tool change the old tasks refer to the previous model: they end with it
    if (T <= 0 || first || tools_changed) continue;
    if (o->type == "cartesian") {  // a side's new Cartesian task takes over from its reference
      bool replaced = false;
      for (const auto& tc : cfg.cartesian) replaced |= tc.side == static_cast<wb::CartesianTask&>(*o).cfg.side;
      if (replaced) continue;
    }
    if (!o->fading_out) o->rampTo(0.0, t, T), o->fading_out = true;
    fresh.push_back(std::move(o));
  }
  std::stable_sort(fresh.begin(), fresh.end(), [](const auto& a, const auto& b) {
    if (a->level != b->level) return a->level < b->level;
    return !a->unilateral() && b->unilateral();
  });
  I.tasks = std::move(fresh);
  int r = 0;
  I.sap_task = -1;
  int total_rows = 0;
  for (size_t k = 0; k < I.tasks.size(); ++k) {
    auto& tk = I.tasks[k];
    tk->stage = tk->type == "cartesian" ? 1 : tk->type == "self_collision" ? 2 : tk->type == "env_collision" ? 3 : 4;
    if (tk->type == "platform_singularity") {
      I.sap_task = static_cast<int>(k);
      for (const auto& ts : cfg.tasks)
        if (ts.name == tk->name) {
          I.sap_params = taskParamDefaults(ts.type);
          for (const auto& [kk, v] : ts.params) I.sap_params[kk] = v;
        }
      continue;
    }
    r = std::max(r, tk->level);
    total_rows += tk->max_rows;
    if (tk->type == "cartesian") I.cart.push_back(static_cast<wb::CartesianTask*>(tk.get()));
  }
  I.n_levels = r;
  I.level_first.assign(r + 2, static_cast<int>(I.tasks.size()));
  for (int l = r; l >= 1; --l)
    for (size_t k = 0; k < I.tasks.size(); ++k)
      if (I.tasks[k]->level == l && I.tasks[k]->type != "platform_singularity") {
        I.level_first[l] = static_cast<int>(k);
        break;
      }
  for (int l = r; l >= 1; --l) I.level_first[l] = std::min(I.level_first[l], I.level_first[l + 1]);
  projectorFromName(cfg.projector, &I.proj);
  I.basis.resize(total_rows, I.model.nq);
  // the previous cycle's rows stay (matched by key, a reconfiguration keeps the rows' rates)
  if (I.U_prev.rows() < std::max(total_rows, 1) || I.U_prev.cols() != I.model.nq) {
    const int keep = I.U_prev.cols() == I.model.nq ? std::min<int>(I.count_prev, I.U_prev.rows()) : 0;
    RowBasis::RowMajor Up = RowBasis::RowMajor::Zero(std::max(total_rows, 1), I.model.nq), Yp = Up;
    if (keep > 0) Up.topRows(keep) = I.U_prev.topRows(keep), Yp.topRows(keep) = I.Y_prev.topRows(keep);
    I.U_prev = std::move(Up), I.Y_prev = std::move(Yp);
    I.key_prev.resize(std::max(total_rows, 1), 0);
    I.count_prev = keep;
  }
  I.U_dot = RowBasis::RowMajor::Zero(std::max(total_rows, 1), I.model.nq);
  I.Y_dot = I.U_b = I.Y_b = I.U_dot;
  I.ebasis.resize(I.proj == ProjectorKind::AugmentedDynamic ? 0 : total_rows, I.model.nq);
  I.row_end.assign(r + 1, 0);
  I.erow_end.assign(r + 1, 0);
  I.out.tasks.assign(I.tasks.size(), TaskStatus{});
  for (size_t k = 0; k < I.tasks.size(); ++k) {
    I.out.tasks[k].name = &I.tasks[k]->name;
    I.out.tasks[k].level = I.tasks[k]->level;
  }
  I.out.n_levels = r;
  I.have_S_prev = false;
  if (!cfg.base_active) I.rdot_des.setZero(), I.rddot_prev.setZero();
  I.cfg = cfg;
  I.configured = true;
  return true;
}

const ControllerOutput& WholeBodyController::update(double t, const VectorX& q, const VectorX& qd) {
  Impl& I = *impl_;
  const Model& m = I.model;
  Data& d = I.data;
  ControllerOutput& o = I.out;
  const int nb = I.nb, nu = I.nu;
  const ControllerConfig& c = I.cfg;
  const bool base = I.configured && c.base_active && nb == 3;

  double dt = I.have_prev ? t - I.t_prev : 1e-3;
  if (!(dt > 0)) dt = 1e-3;
  if (dt > 0.01) dt = 0.01;
  // admittance (5.1), integrated with the acceleration of the previous cycle over the real period
  if (base && I.have_prev) I.rdot_des += dt * I.rddot_prev;
  if (!base) I.rdot_des.setZero();

  using clk = std::chrono::steady_clock;
  auto tp = I.profiling ? clk::now() : clk::time_point();
  auto lap = [&](int stage) {
    if (!I.profiling) return;
    const auto now = clk::now();
    o.stage_us[stage] += std::chrono::duration<double, std::micro>(now - tp).count();
    tp = now;
  };
  o.stage_us.fill(0.0);
  crba(m, d, q);  // also forward kinematics
  // gravity and the coupling's Coriolis term C(y, ydot) [rdot; 0] (5.14) from the CRBA's
  // world-frame quantities, before anything else uses data
  if (c.gravity_compensation) I.g_cur = computeGravityAfterCrba(m, d);
  o.gravity_id_correction = 0;
  if (c.gravity_compensation && c.gravity_identification) {
    I.gravityIdentification(dt, q, qd);
    if (I.gid.samples > 0) o.gravity_id_correction = I.gid.corr.tail(nu).cwiseAbs().maxCoeff();
  }
  o.gravity_id_samples = I.gid.samples;
  if (base && c.coupling_compensation) {
    I.yb.setZero();
    I.yb.head(nb) = qd.head(nb);
    coriolisTimesAfterCrba(m, d, qd, I.yb, I.cvec);
  }
  I.Mqq = d.M.bottomRightCorner(nu, nu);
  I.llt_qq.compute(I.Mqq);
  inverseFromCholesky(I.llt_qq.matrixLLT(), I.Linv_qq, I.Minv_qq);
  I.tau.setZero();
  lap(0);
  // closed-loop velocity: the admittance state for the base, the measured joint velocities
  I.yd.head(nb) = I.rdot_des.head(nb);
  I.yd.tail(nu) = qd.tail(nu);
  const wb::Ctx cx = I.ctx(t, q);
  double P_diss = 0, V_pot = 0;

  for (int s = 0; s < 2; ++s) {
    o.pos_err[s] = o.rot_err[s] = 0;
    o.wrench_spring[s].setZero();
  }
  o.d_min_self = o.d_min_env = INFINITY;
  o.self_pair[0] = o.self_pair[1] = -1;
  o.manipulability = {0, 0};
  // ---- tasks
  for (size_t k = 0; k < I.tasks.size(); ++k) {
    wb::Task& tk = *I.tasks[k];
    tk.stepActivation(t);
    tk.P_diss = 0;
    tk.update(cx);
    lap(tk.stage);
    V_pot += tk.a * tk.V;
    P_diss += tk.a * tk.P_diss;
    TaskStatus& ts = o.tasks[k];
    ts.activation = tk.a;
    ts.err = tk.err;
    ts.V = tk.a * tk.V;
    ts.tau_norm = tk.a * tk.tau.norm();
    ts.rows = tk.rows;
    if (tk.stage == 2 && tk.d_min < o.d_min_self) {
      o.d_min_self = tk.d_min;
      o.self_pair[0] = tk.d_min_pair[0], o.self_pair[1] = tk.d_min_pair[1];
    }
    if (tk.stage == 3) o.d_min_env = std::min(o.d_min_env, tk.d_min);
    if (tk.max_rows == 1 && tk.type == "singularity") {
      const double mm = wb::taskManipulability(tk);
      for (const auto& spec : c.tasks)
        if (spec.name == tk.name) o.manipulability[spec.side] = mm;
    }
  }
  bool has_task[2] = {false, false};
  o.ff_tank = {NAN, NAN};
  bool limited = false;
  for (const auto* ct : I.cart) {
    const int s = ct->cfg.side;
    limited = limited || ct->tank_limited;
    if (ct->fading_out && has_task[s]) continue;
    has_task[s] = true;
    o.ff_tank[s] = ct->tank;
    o.tcp_pose[s] << ct->p, Eigen::Quaterniond(ct->R).w(), Eigen::Quaterniond(ct->R).vec();
    o.tcp_ref[s] << ct->pd, ct->qdes.w(), ct->qdes.vec();
    o.pos_err[s] = (ct->p - ct->pd).norm();
    o.rot_err[s] = ct->sw.angle;
    o.wrench_spring[s] << ct->sw.force_ref, ct->sw.torque_tool;
  }
  if (limited) ++o.ff_tank_limited;
  // TCP poses of sides without a task, for the status
  for (int s = 0; s < 2; ++s) {
    const int f = I.tcp_frame[s];
    if (has_task[s] || f < 0) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    framePose(m, d, f, R, p);
    const Eigen::Quaterniond qq(R);
    o.tcp_pose[s] << p, qq.w(), qq.vec();
    o.tcp_ref[s] = o.tcp_pose[s];
  }
  // ---- hierarchy: bases of the levels' rows, projection (4.7) with (4.6) or (4.9)
  const int r = I.n_levels;
  const bool dyn = I.proj == ProjectorKind::SuccessiveDynamic || I.proj == ProjectorKind::AugmentedDynamic;
  const bool successive = I.proj == ProjectorKind::SuccessiveStatic || I.proj == ProjectorKind::SuccessiveDynamic;
  const bool none = I.proj == ProjectorKind::None;
  const bool sep_energy = I.proj != ProjectorKind::AugmentedDynamic;
  I.basis.clear();
  I.ebasis.clear();
  // the level whose unit rows (a joint impedance on every remaining coordinate, as while
  // driving) complete the span of the rows above: its rows need no basis (no level below gets
  // anything, and its kinetic energy is what the levels above leave), 0: none
  int full_level = 0;
  // the lowest level with an active task: the levels below it put no torque through, so its rows
  // (and theirs) project nothing and need no basis, and it takes the kinetic energy the levels
  // above leave (as the last level does). With the sweep's joint impedance on every upper-body
  // coordinate above inactive end stops and singularity avoidance, that is 19 rows of
  // Gram-Schmidt a cycle saved; the torque is the same to the bit (the levels below add zeros)
  int last = 0;
  for (int l = r; l >= 1 && !last; --l)
    for (int k = I.level_first[l]; k < I.level_first[l + 1]; ++k)
      if (I.tasks[k]->a > 0 && (I.tasks[k]->rows > 0 || I.tasks[k]->tau.squaredNorm() > 0)) {
        last = l;
        break;
      }
  if (last == 0) last = r;
  for (int l = 1; l <= r; ++l) {
    const int lb = successive ? I.basis.count : 0;
    if (l < last && I.proj == ProjectorKind::AugmentedDynamic && !full_level &&
        I.basis.unitRowsComplete(I.tasks, I.level_first[l], I.level_first[l + 1]))
      full_level = l;
    if (l < last && !none && !full_level)
      for (int k = I.level_first[l]; k < I.level_first[l + 1]; ++k) {
        const wb::Task& tk = *I.tasks[k];
        const MatrixX* Y = tk.minvRows();
        for (int row = 0; row < tk.rows; ++row)
          I.basis.append(tk.J.row(row), tk.a * tk.row_act[row], lb, dyn, cx, Y ? Y->col(row).data() : nullptr,
                         rowKey(tk, row));
      }
    I.row_end[l] = I.basis.count;
    if (sep_energy && l < last)
      for (int k = I.level_first[l]; k < I.level_first[l + 1]; ++k) {
        const wb::Task& tk = *I.tasks[k];
        const MatrixX* Y = tk.minvRows();
        for (int row = 0; row < tk.rows; ++row)
          I.ebasis.append(tk.J.row(row), tk.a * tk.row_act[row], 0, true, cx, Y ? Y->col(row).data() : nullptr);
      }
    I.erow_end[l] = I.ebasis.count;
  }
  const RowBasis& EB = sep_energy ? I.ebasis : I.basis;
  const std::vector<int>& EE = sep_energy ? I.erow_end : I.row_end;
  // kinetic energy of the closed loop: 1/2 ydot^T Mbar ydot
  const auto qd_u = qd.tail(nu);
  auto kinetic = [&](const VectorX& y) {
    double e = 0;
    for (int i = 0; i < nb; ++i) e += c.adm_mass[i] * y[i] * y[i];
    I.tmp_u.noalias() = I.Mqq * y.tail(nu);
    return 0.5 * (e + y.tail(nu).dot(I.tmp_u));
  };
  const double E_kin = kinetic(I.yd);
  // The levels' kinetic parts (5.64) partition E_kin: the velocity is taken apart row by row in
  // priority order. Row k (U_k Mbar^-1 U_k^T = 1, Y_k = U_k Mbar^-1) with activation a_k takes
  // a_k of its component v_k = U_k y_rem off y_rem (y_rem -= a_k v_k Y_k^T), which lowers
  // 1/2 y_rem^T Mbar y_rem by exactly 1/2 a_k (2 - a_k) v_k^2: that is the row's share. With
  // every activation 1 the rows are orthonormal, v_k = U_k ydot, and a level's share is
  // 1/2 v_i^T Lambda_i v_i of (5.64); in between, every share is >= 0 and they and the rest
  // (the kinetic energy of what y_rem keeps, which the level that takes the remaining null space
  // gets) add up to E_kin without a remainder taken by subtraction.
  I.yrem = I.yd;
  for (int l = 1; l <= r; ++l) {
    I.tau_lvl.setZero();
    double Vl = 0, errl = 0, actl = 0;
    for (int k = I.level_first[l]; k < I.level_first[l + 1]; ++k) {
      const wb::Task& tk = *I.tasks[k];
      if (tk.a <= 0) continue;
      I.tau_lvl.noalias() += tk.a * tk.tau;
      Vl += tk.a * tk.V;
      errl = std::max(errl, tk.err);
      actl = std::max(actl, tk.a);
    }
    const double n_raw = I.tau_lvl.norm();
    if ((full_level && l > full_level) || l > last) {
      I.tau_lvl.setZero();  // the null space of rows that span everything; below the last active level: nothing
    } else if (!none && l > 1) {
      if (successive) {
        for (int j = l - 1; j >= 1; --j) I.basis.project(I.tau_lvl, j >= 2 ? I.row_end[j - 1] : 0, I.row_end[j]);
      } else {
        I.basis.project(I.tau_lvl, 0, I.row_end[l - 1]);
      }
    }
    I.tau.noalias() += I.tau_lvl;
    LevelStatus& ls = o.levels[l - 1];
    ls.tau_norm = I.tau_lvl.norm();
    ls.r = n_raw > 1e-9 ? ls.tau_norm / n_raw : 1.0;
    ls.V = Vl;
    ls.err = errl;
    ls.activation = actl;
    // kinetic part (5.64): energy of the level's rows in the hierarchy coordinates; the last
    // level takes the rest (the remaining null space)
    double Tl = 0;
    if (full_level && l >= full_level) {
      Tl = l == full_level ? kinetic(I.yrem) : 0.0;  // the rest, then nothing
    } else if (l < last) {
      for (int k = (l >= 2 ? EE[l - 1] : 0); k < EE[l]; ++k) {
        const double v = EB.U.row(k).dot(I.yrem), a = EB.act[k];
        I.yrem.noalias() -= (a * v) * EB.Y.row(k).transpose();
        Tl += 0.5 * a * (2 - a) * v * v;
      }
    } else if (l == last) {
      Tl = kinetic(I.yrem);
    }
    ls.T = Tl;
    ls.S = Tl + Vl;
    ls.Sdot = I.have_S_prev ? (ls.S - I.S_prev[l - 1]) / dt : 0.0;
    I.S_prev[l - 1] = ls.S;
  }
  I.have_S_prev = r > 0;
  o.n_levels = r;
  // ---- tau_mu (5.60): cancels the Coriolis coupling between the levels, power-conserving
  // a reconfiguration's fade (tasks added, removed or moved over transition_time) passes
  // between two hierarchies: tau_mu goes from the one's to the other's through zero, times
  // prod (2 a - 1)^2 over the fading tasks (1 at both ends: continuous). In a mission's fade
  // every task is partly active and tau_mu, not derived for that, reached its 10 Nm bound.
  double fade = 1.0;
  for (const auto& tk : I.tasks)
    if (tk->a > 0 && tk->a < 1 && tk->max_rows > 0) fade *= (2 * tk->a - 1) * (2 * tk->a - 1);
  I.levelCoupling(c, dt, t, full_level ? full_level : last, dyn && !successive && r > 1, fade);
  I.tau += I.tau_mu;
  lap(5);

  // upper-body joint damping (5.11)
  I.tau.tail(nu).noalias() -= c.joint_damping * qd_u;
  P_diss += c.joint_damping * qd_u.squaredNorm();

  // platform admittance (5.1): tau_r,vir drives the simulated base, tau_r,ext = 0 (no sensors)
  Eigen::Vector3d rddot = Eigen::Vector3d::Zero();
  o.d_icr = INFINITY;
  o.icr.setZero();
  if (base) {
    const Eigen::Vector3d tau_r = I.tau.head(3);
    rddot = (tau_r - c.adm_damping.cwiseProduct(I.rdot_des)).cwiseQuotient(c.adm_mass);
    P_diss += I.rdot_des.dot(c.adm_damping.cwiseProduct(I.rdot_des));
    if (I.sap_task >= 0 && !I.wheels.empty()) {
      const wb::Task& st = *I.tasks[I.sap_task];
      const SapResult sr = platformSingularityAvoidance(I.rdot_des, q[2], I.wheels, I.sap_params["f_max"],
                                                        I.sap_params["d0"], I.sap_params["gain"]);
      rddot += st.a * sr.rddot;
      o.d_icr = sr.d;
      o.icr = sr.icr;
      o.tasks[I.sap_task].err = std::isfinite(sr.d) ? std::max(0.0, I.sap_params["d0"] - sr.d) : 0.0;
    }
    // coupling compensation (5.14) with the admittance acceleration (5.15)
    if (c.coupling_compensation) {
      I.tau.tail(nu).noalias() += d.M.bottomLeftCorner(nu, nb) * rddot;
      I.tau.tail(nu) += I.cvec.tail(nu);  // C(y, ydot) [rdot; 0]
    }
  }
  if (c.gravity_compensation) I.tau.tail(nu) += I.g_cur.tail(nu);
  I.tau.head(nb).setZero();
  lap(6);

  // (5.21) with the admittance inertia for the base, or the levels' sum (see ControllerOutput)
  o.E_kin = E_kin;
  o.V_imp = V_pot;
  o.V = E_kin + V_pot;
  o.V_is_level_sum = !none && r > 1;
  o.Vdot = I.have_prev ? (o.V - I.V_prev) / dt : 0.0;
  o.P_diss = P_diss;
  o.base_vel = I.rdot_des;
  o.base_acc = rddot;
  o.base_vel_des = I.rdot_des;
  o.finite = I.tau.allFinite() && rddot.allFinite();
  if (o.finite) {
    o.tau = I.tau;
  } else {  // hold: gravity compensation only, base stopped
    computeGravity(m, d, q);
    o.tau.setZero();
    if (d.g.allFinite()) o.tau.tail(nu) = d.g.tail(nu);
    o.base_vel.setZero();
    o.base_acc.setZero();
    I.rdot_des.setZero();
    rddot.setZero();
  }
  I.rddot_prev = rddot;
  I.V_prev = o.V;
  I.t_prev = t;
  I.have_prev = true;
  I.gid.tau_last = o.tau;  // what holds the robot, if it rests
  I.gid.have_tau = o.finite;
  return o;
}

}  // namespace chore
