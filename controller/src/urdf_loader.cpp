// Build a chore::Model from a URDF with urdfdom.
#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "chore/model.hpp"
#include "spatial.hpp"

#ifndef CHORE_SOURCE_DIR
#define CHORE_SOURCE_DIR "."
#endif

namespace chore {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Transform fromPose(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  Transform T;
  const Eigen::Quaterniond qt(w, x, y, z);
  T.E = qt.normalized().toRotationMatrix().transpose();
  T.r = Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

// A -> C from A -> B and B -> C
Transform compose(const Transform& AB, const Transform& BC) {
  Transform AC;
  AC.E = BC.E * AB.E;
  AC.r = AB.r + AB.E.transpose() * BC.r;
  return AC;
}

Vector3d toBody(const Transform& body_to_link, const Vector3d& x_link) {
  return body_to_link.r + body_to_link.E.transpose() * x_link;
}

struct Builder {
  const urdf::ModelInterface& urdf;
  std::map<std::string, int> file_order;
  Model m;
  std::vector<std::string> urdf_joint_of_body;

  void addLinkContents(const urdf::Link& link, int body, const Transform& T) {
    m.frames.push_back({link.name, body, T});
    if (link.inertial && body >= 0) {
      const auto& in = *link.inertial;
      if (!std::isfinite(in.mass) || in.mass < 0)
        throw ModelError("link '" + link.name + "': mass must be finite and >= 0");
      Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      if (!I.allFinite() || in.ixx < 0 || in.iyy < 0 || in.izz < 0)
        throw ModelError("link '" + link.name + "': inertia must be finite with a non-negative diagonal");
      const Transform Ti = fromPose(in.origin);  // link -> inertial frame
      const Matrix3d R = Ti.E.transpose();
      const Inertia Il = Inertia::fromCom(in.mass, Ti.r, R * I * R.transpose());
      spatial::addInertiaToParent(T, Il, m.inertia[body]);  // body -> link transform T
    }
    for (const auto& col : link.collision_array) {
      if (!col || !col->geometry) continue;
      const Transform Tc = fromPose(col->origin);
      const Matrix3d Rc = Tc.E.transpose();
      Volume v;
      v.name = col->name.empty() ? link.name : col->name;
      v.body = body;
      if (col->geometry->type == urdf::Geometry::SPHERE) {
        v.type = VolumeType::Sphere;
        v.radius = static_cast<const urdf::Sphere&>(*col->geometry).radius;
        v.a = v.b = toBody(T, Tc.r);
      } else if (col->geometry->type == urdf::Geometry::CYLINDER && col->name.rfind("capsule", 0) == 0) {
        const auto& cy = static_cast<const urdf::Cylinder&>(*col->geometry);
        v.type = VolumeType::Capsule;
        v.radius = cy.radius;
        v.a = toBody(T, Tc.r + Rc * Vector3d(0, 0, -cy.length / 2));
        v.b = toBody(T, Tc.r + Rc * Vector3d(0, 0, cy.length / 2));
      } else {
        throw ModelError("link '" + link.name + "': collision '" + col->name +
                         "' must be a sphere or a cylinder named capsule* (swept-sphere volumes)");
      }
      if (!(v.radius > 0) || !std::isfinite(v.radius))
        throw ModelError("link '" + link.name + "': collision radius must be > 0");
      m.volumes.push_back(v);
    }
  }

  void visit(const urdf::Link& link, int body, const Transform& T) {
    addLinkContents(link, body, T);
    std::vector<urdf::JointSharedPtr> kids(link.child_joints.begin(), link.child_joints.end());
    std::stable_sort(kids.begin(), kids.end(), [&](const auto& a, const auto& b) {
      return file_order[a->name] < file_order[b->name];
    });
    for (const auto& j : kids) {
      auto child = urdf.getLink(j->child_link_name);
      if (!child) throw ModelError("joint '" + j->name + "': missing child link");
      const Transform Tj = compose(T, fromPose(j->parent_to_joint_origin_transform));
      switch (j->type) {
        case urdf::Joint::FIXED:
          visit(*child, body, Tj);
          break;
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC: {
          Vector3d ax(j->axis.x, j->axis.y, j->axis.z);
          if (!(ax.norm() > 1e-9) || !ax.allFinite())
            throw ModelError("joint '" + j->name + "': axis must be a non-zero vector");
          ax.normalize();
          const int id = m.nu++;
          m.parent.push_back(body);
          m.X_tree.push_back(Tj);
          m.joint_type.push_back(j->type == urdf::Joint::PRISMATIC ? JointType::Prismatic : JointType::Revolute);
          m.axis.push_back(ax);
          m.inertia.push_back(Inertia{});
          m.joint_name.push_back(j->name);
          m.body_name.push_back(child->name);
          double lo = -INFINITY, hi = INFINITY, eff = INFINITY, vel = INFINITY;
          if (j->limits) {
            if (j->type != urdf::Joint::CONTINUOUS) {
              lo = j->limits->lower;
              hi = j->limits->upper;
            }
            if (j->limits->effort > 0) eff = j->limits->effort;
            if (j->limits->velocity > 0) vel = j->limits->velocity;
          }
          if (!(lo <= hi)) throw ModelError("joint '" + j->name + "': lower limit above upper limit");
          m.urdf_lower.push_back(lo);
          m.urdf_upper.push_back(hi);
          lim_effort.push_back(eff);
          lim_vel.push_back(vel);
          visit(*child, id, Transform{});
          break;
        }
        default:
          throw ModelError("joint '" + j->name + "': only fixed, revolute, continuous and prismatic joints are supported");
      }
    }
  }
  std::vector<double> lim_effort, lim_vel;
};

}  // namespace

std::string defaultUrdfPath() { return std::string(CHORE_SOURCE_DIR) + "/controller/models/justin.urdf"; }

Model loadUrdfString(const std::string& xml, const std::string& label) {
  // urdfdom prints its own diagnostics through console_bridge; ours is the one line.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  urdf::ModelInterfaceSharedPtr u = urdf::parseURDF(xml);
  if (!u) throw ModelError("invalid URDF '" + label + "': urdfdom could not parse it");
  if (!u->getRoot()) throw ModelError("invalid URDF '" + label + "': no root link");
  Builder b{*u, {}, {}, {}, {}, {}};
  {
    std::regex jr("<joint\\s+name\\s*=\\s*\"([^\"]+)\"");
    int k = 0;
    for (auto it = std::sregex_iterator(xml.begin(), xml.end(), jr); it != std::sregex_iterator(); ++it)
      b.file_order[(*it)[1]] = k++;
  }
  b.m.urdf_path = label;
  b.m.robot_name = u->getName();
  b.visit(*u->getRoot(), -1, Transform{});
  Model& m = b.m;
  if (m.nu == 0) throw ModelError("invalid URDF '" + label + "': no moving joints");

  // couplings: <chore_coupling joint="J" terms="A:c B:d"/>
  std::map<std::string, std::vector<std::pair<std::string, double>>> coupled;
  std::regex cr("<chore_coupling\\s+joint\\s*=\\s*\"([^\"]+)\"\\s+terms\\s*=\\s*\"([^\"]+)\"\\s*/>");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), cr); it != std::sregex_iterator(); ++it) {
    std::istringstream ts((*it)[2]);
    std::string term;
    auto& list = coupled[(*it)[1]];
    while (ts >> term) {
      const auto colon = term.find(':');
      if (colon == std::string::npos) throw ModelError("chore_coupling of '" + std::string((*it)[1]) + "': term '" + term + "' is not NAME:COEFF");
      char* end = nullptr;
      const std::string cs = term.substr(colon + 1);
      const double c = std::strtod(cs.c_str(), &end);
      if (end == cs.c_str() || *end != '\0' || !std::isfinite(c))
        throw ModelError("chore_coupling: bad coefficient in '" + term + "'");
      list.emplace_back(term.substr(0, colon), c);
    }
  }
  std::vector<int> coord_of_joint(m.nu, -1);
  for (int i = 0; i < m.nu; ++i)
    if (!coupled.count(m.joint_name[i])) {
      coord_of_joint[i] = m.nq++;
      m.coord_name.push_back(m.joint_name[i]);
    }
  for (const auto& [jn, _] : coupled)
    if (std::find(m.joint_name.begin(), m.joint_name.end(), jn) == m.joint_name.end())
      throw ModelError("chore_coupling: '" + jn + "' is not a moving joint");
  m.terms.resize(m.nu);
  m.A = MatrixX::Zero(m.nu, m.nq);
  m.lower.resize(m.nq);
  m.upper.resize(m.nq);
  m.effort.resize(m.nq);
  m.velocity.resize(m.nq);
  for (int i = 0; i < m.nu; ++i) {
    if (coord_of_joint[i] >= 0) {
      const int k = coord_of_joint[i];
      m.terms[i].push_back({k, 1.0});
      m.lower[k] = m.urdf_lower[i];
      m.upper[k] = m.urdf_upper[i];
      m.effort[k] = b.lim_effort[i];
      m.velocity[k] = b.lim_vel[i];
    } else {
      for (const auto& [name, c] : coupled[m.joint_name[i]]) {
        const auto it = std::find(m.joint_name.begin(), m.joint_name.end(), name);
        if (it == m.joint_name.end() || coord_of_joint[it - m.joint_name.begin()] < 0)
          throw ModelError("chore_coupling of '" + m.joint_name[i] + "': '" + name + "' is not an independent joint");
        m.terms[i].push_back({coord_of_joint[it - m.joint_name.begin()], c});
      }
    }
    for (const auto& t : m.terms[i]) m.A(i, t.coord) += t.coeff;
  }
  m.urdf_of_coord.assign(m.nq, {});
  for (int i = 0; i < m.nu; ++i)
    for (const auto& t : m.terms[i]) m.urdf_of_coord[t.coord].push_back({i, t.coeff});
  m.axis_index.assign(m.nu, -1);
  for (int i = 0; i < m.nu; ++i)
    for (int k = 0; k < 3; ++k)
      if (m.axis[i] == Eigen::Vector3d::Unit(k)) m.axis_index[i] = k;
  m.armature = VectorX::Zero(m.nq);
  std::regex ar("<chore_armature\\s+joint\\s*=\\s*\"([^\"]+)\"\\s+value\\s*=\\s*\"([^\"]+)\"\\s*/>");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), ar); it != std::sregex_iterator(); ++it) {
    const int k = m.coordId((*it)[1]);
    if (k < 0) throw ModelError("chore_armature: '" + std::string((*it)[1]) + "' is not an independent joint");
    char* end = nullptr;
    const std::string vs = (*it)[2];
    const double b = std::strtod(vs.c_str(), &end);
    if (end == vs.c_str() || *end != '\0' || !std::isfinite(b) || b < 0)
      throw ModelError("chore_armature of '" + std::string((*it)[1]) + "': value must be a finite number >= 0");
    m.armature[k] = b;
  }
  if (m.nq >= 3 && m.coord_name[0] == "base_x" && m.coord_name[1] == "base_y" && m.coord_name[2] == "base_theta")
    m.n_base = 3;
  // The joint-space inertia must be positive definite (no massless end of a chain).
  Data d(m);
  VectorX q = VectorX::Zero(m.nq);
  crba(m, d, q);
  Eigen::LLT<MatrixX> llt(d.M);
  if (llt.info() != Eigen::Success)
    throw ModelError("invalid URDF '" + label + "': joint-space inertia is singular (a moving body without mass?)");
  return m;
}

Model loadUrdf(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ModelError("cannot read URDF '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return loadUrdfString(ss.str(), path);
}

}  // namespace chore
