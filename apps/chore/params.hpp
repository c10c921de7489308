// Parameters of `chore sim`: one registry that --set, --list-params and the JSON share.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "chore/error.hpp"
#include "chore/plant.hpp"

namespace chore::cli {

using chore::UsageError;  // (chore/error.hpp)

struct SimParams {
  // controller (Table 5.2 defaults unless a scenario says otherwise)
  bool coupling_compensation = true;
  bool gravity_compensation = true;
  bool gravity_identification = false;
  bool base_active = true;
  Eigen::Vector3d k_tra{500, 500, 500};
  Eigen::Vector3d k_rot{100, 100, 100};
  double damping_ratio = 0.7;
  double joint_damping = 2.0;
  double damping_floor = 1.0;
  Eigen::Vector3d force_lower = Eigen::Vector3d::Constant(-INFINITY);
  Eigen::Vector3d force_upper = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d torque_lower = Eigen::Vector3d::Constant(-INFINITY);
  Eigen::Vector3d torque_upper = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d adm_mass{7.5, 7.5, 2.5};
  Eigen::Vector3d adm_damping{24, 24, 8};
  double status_rate = 100;
  // plant
  double base_lag = PlantParams().base_lag;
  double contact_stiffness = 2e4;
  double contact_damping = 150;
  double friction = 0.3;
  bool torque_limits = true;
  double perturb_seed = 0;  // 0: controller and plant share the model
  double mass_error = 0.1;
  double com_shift = 0.05;
  // scenario
  double step = 0.2;
  double traj_duration = 0.0;
  double event_time = 1.0;
  double push_force = 40;
  double push_duration = 1.0;
  double wall_offset = 0.05;
  double wall_gap = 0.05;
  // tool at the right TCP
  double tool_mass = 0.3;
  double tool_length = 0.12;
  double tool_radius = 0.03;
};

struct ParamInfo {
  std::string key, unit, help;
  enum Kind { Bool, Scalar, Vec3 } kind;
  std::function<void*(SimParams&)> field;
  bool nonneg = false;  // values must be >= 0
  bool allow_inf = false;
  bool integer = false;   // whole numbers only
  double max = INFINITY;  // values must be <= max
};

const std::vector<ParamInfo>& paramRegistry();
// Apply "key=value"; throws UsageError naming the key and the rule.
void applySet(SimParams& p, const std::string& assignment);
std::string formatValue(const SimParams& p, const ParamInfo& info);

}  // namespace chore::cli
