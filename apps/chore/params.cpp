#include "params.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace chore::cli {

namespace {

template <typename T>
std::function<void*(SimParams&)> F(T SimParams::*m) {
  return [m](SimParams& p) -> void* { return &(p.*m); };
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// A number, "inf"/"-inf" where allowed, optionally followed by the parameter's unit.
double parseNumber(const ParamInfo& info, std::string s) {
  s = trim(s);
  if (!info.unit.empty() && info.unit != "-" && s.size() > info.unit.size() &&
      s.compare(s.size() - info.unit.size(), info.unit.size(), info.unit) == 0)
    s = trim(s.substr(0, s.size() - info.unit.size()));
  double v;
  if (s == "inf" || s == "+inf")
    v = INFINITY;
  else if (s == "-inf")
    v = -INFINITY;
  else {
    char* end = nullptr;
    v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0')
      throw UsageError("--set " + info.key + ": '" + s + "' is not a number" +
                       (info.unit.empty() || info.unit == "-" ? "" : " (unit " + info.unit + ")"));
    if (std::isnan(v)) throw UsageError("--set " + info.key + ": NaN is not a valid value");
  }
  if (std::isinf(v) && !info.allow_inf) throw UsageError("--set " + info.key + ": must be finite");
  if (info.nonneg && v < 0) throw UsageError("--set " + info.key + ": must be >= 0, got " + s);
  if (info.integer && v != std::floor(v)) throw UsageError("--set " + info.key + ": must be a whole number, got " + s);
  if (v > info.max) {
    char b[32];
    std::snprintf(b, sizeof b, "%.10g", info.max);
    throw UsageError("--set " + info.key + ": must be <= " + b + ", got " + s);
  }
  return v;
}

}  // namespace

const std::vector<ParamInfo>& paramRegistry() {
  using P = ParamInfo;
  static const std::vector<ParamInfo> reg = {
      {"controller.coupling_compensation", "-", "tau_comp (5.14): M_qr rddot + C_qr rdot on the upper body", P::Bool, F(&SimParams::coupling_compensation)},
      {"controller.gravity_compensation", "-", "gravity compensation of the upper body", P::Bool, F(&SimParams::gravity_compensation)},
      {"controller.gravity_identification", "-", "the gravity model's masses fitted where the robot rests (the missions' gravity.identify; off in the thesis's scenarios)", P::Bool, F(&SimParams::gravity_identification)},
      {"controller.base_active", "-", "platform admittance (5.1) on; off holds the base still", P::Bool, F(&SimParams::base_active)},
      {"controller.k_tra", "N/m", "translational stiffness, tool frame x y z (1 or 3 values)", P::Vec3, F(&SimParams::k_tra), true},
      {"controller.k_rot", "Nm/rad", "rotational stiffness, tool frame x y z", P::Vec3, F(&SimParams::k_rot), true},
      {"controller.damping_ratio", "-", "Cartesian damping ratio xi (Double Diagonalization), in [0, 2]", P::Scalar, F(&SimParams::damping_ratio), true},
      {"controller.joint_damping", "Nm s/rad", "upper-body joint damping (5.11)", P::Scalar, F(&SimParams::joint_damping), true},
      {"controller.damping_floor", "1/s^2", "minimum modal stiffness used for the damping design", P::Scalar, F(&SimParams::damping_floor), true},
      {"controller.force_lower", "N", "lower spring force limits, tool frame (-inf allowed)", P::Vec3, F(&SimParams::force_lower), false, true},
      {"controller.force_upper", "N", "upper spring force limits, tool frame (inf allowed)", P::Vec3, F(&SimParams::force_upper), false, true},
      {"controller.torque_lower", "Nm", "lower spring torque limits, tool frame", P::Vec3, F(&SimParams::torque_lower), false, true},
      {"controller.torque_upper", "Nm", "upper spring torque limits, tool frame", P::Vec3, F(&SimParams::torque_upper), false, true},
      {"controller.status_rate", "Hz", "status message rate, 1 .. 1000", P::Scalar, F(&SimParams::status_rate), true},
      {"admittance.mass", "kg", "M_adm diagonal (x, y, theta [kg m^2])", P::Vec3, F(&SimParams::adm_mass), true},
      {"admittance.damping", "kg/s", "D_adm diagonal (x, y, theta [kg m^2/s])", P::Vec3, F(&SimParams::adm_damping), true},
      {"plant.base_lag", "s", "time constant of the base velocity loop (0: ideal tracking)", P::Scalar, F(&SimParams::base_lag), true},
      {"plant.contact_stiffness", "N/m", "normal contact stiffness", P::Scalar, F(&SimParams::contact_stiffness), true},
      {"plant.contact_damping", "N s/m", "normal contact damping", P::Scalar, F(&SimParams::contact_damping), true},
      {"plant.friction", "-", "Coulomb friction coefficient", P::Scalar, F(&SimParams::friction), true},
      {"plant.torque_limits", "-", "saturate joint torques at the URDF effort limits", P::Bool, F(&SimParams::torque_limits)},
      {"plant.perturb_seed", "-", "if > 0: the plant gets a perturbed model (robustness run); a whole number up to 2^32 - 1", P::Scalar,
       F(&SimParams::perturb_seed), true, false, true, 4294967295.0},
      {"plant.mass_error", "-", "relative link mass error of the perturbed plant, in [0, 0.9] (1 and more: masses of zero or less)", P::Scalar,
       F(&SimParams::mass_error), true, false, false, 0.9},
      {"plant.com_shift", "m", "centre-of-mass shift of the perturbed plant, per axis", P::Scalar, F(&SimParams::com_shift), true},
      {"scenario.step", "m", "step: reference jump along world x", P::Scalar, F(&SimParams::step)},
      {"scenario.traj_duration", "s", "step: 0 jumps, > 0 moves along a quintic in this time", P::Scalar, F(&SimParams::traj_duration), true},
      {"scenario.event_time", "s", "time of the step / push / approach", P::Scalar, F(&SimParams::event_time), true},
      {"scenario.push_force", "N", "phri, admittance-critical: push on the right hand, world x", P::Scalar, F(&SimParams::push_force)},
      {"scenario.push_duration", "s", "duration of the push", P::Scalar, F(&SimParams::push_duration), true},
      {"scenario.wall_offset", "m", "wall-contact: reference behind the wall surface", P::Scalar, F(&SimParams::wall_offset)},
      {"scenario.wall_gap", "m", "wall-contact: initial gap between tool tip and wall", P::Scalar, F(&SimParams::wall_gap), true},
      {"tool.mass", "kg", "tool at the right TCP", P::Scalar, F(&SimParams::tool_mass), true},
      {"tool.length", "m", "tool tip distance along TCP x", P::Scalar, F(&SimParams::tool_length), true},
      {"tool.radius", "m", "tool tip contact sphere radius", P::Scalar, F(&SimParams::tool_radius), true},
  };
  return reg;
}

void applySet(SimParams& p, const std::string& a) {
  const auto eq = a.find('=');
  if (eq == std::string::npos) throw UsageError("--set expects key=value, got '" + a + "'");
  const std::string key = trim(a.substr(0, eq)), val = trim(a.substr(eq + 1));
  for (const auto& info : paramRegistry()) {
    if (info.key != key) continue;
    void* f = info.field(p);
    switch (info.kind) {
      case ParamInfo::Bool:
        if (val == "true" || val == "1" || val == "on")
          *static_cast<bool*>(f) = true;
        else if (val == "false" || val == "0" || val == "off")
          *static_cast<bool*>(f) = false;
        else
          throw UsageError("--set " + key + ": expects true or false, got '" + val + "'");
        return;
      case ParamInfo::Scalar:
        if (val.find(',') != std::string::npos) throw UsageError("--set " + key + ": expects one value, got '" + val + "'");
        *static_cast<double*>(f) = parseNumber(info, val);
        return;
      case ParamInfo::Vec3: {
        std::vector<double> vs;
        std::stringstream ss(val);
        std::string item;
        while (std::getline(ss, item, ',')) vs.push_back(parseNumber(info, item));
        auto* v = static_cast<Eigen::Vector3d*>(f);
        if (vs.size() == 1)
          v->setConstant(vs[0]);
        else if (vs.size() == 3)
          *v = Eigen::Vector3d(vs[0], vs[1], vs[2]);
        else
          throw UsageError("--set " + key + ": expects 1 or 3 comma-separated values, got " + std::to_string(vs.size()));
        return;
      }
    }
  }
  throw UsageError("--set: unknown key '" + key + "' (see chore sim --list-params)");
}

std::string formatValue(const SimParams& p0, const ParamInfo& info) {
  SimParams p = p0;
  void* f = info.field(p);
  std::ostringstream o;
  switch (info.kind) {
    case ParamInfo::Bool:
      o << (*static_cast<bool*>(f) ? "true" : "false");
      break;
    case ParamInfo::Scalar:
      o << *static_cast<double*>(f);
      break;
    case ParamInfo::Vec3: {
      const auto& v = *static_cast<Eigen::Vector3d*>(f);
      o << v[0] << "," << v[1] << "," << v[2];
      break;
    }
  }
  return o.str();
}

}  // namespace chore::cli
