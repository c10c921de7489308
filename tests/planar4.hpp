// The planar 4-DOF arm of Fig. 4.1: links of 0.5 m in the x-y plane, revolute about z, pointing up
// (+y) at q = 0 as in the thesis's Table 5.4, 1 kg point masses at mid-link (tiny rotational
// inertia), gravity along -y.
#pragma once

#include <sstream>

#include "chore/model.hpp"

inline chore::Model planar4() {
  std::ostringstream u;
  u << "<robot name='planar4'><link name='world'/>";
  std::string parent = "world";
  for (int i = 1; i <= 4; ++i) {
    u << "<link name='l" << i << "'><inertial><origin xyz='0 0.25 0'/><mass value='1'/>"
      << "<inertia ixx='1e-6' iyy='1e-6' izz='1e-6' ixy='0' ixz='0' iyz='0'/></inertial></link>";
    u << "<joint name='j" << i << "' type='revolute'><parent link='" << parent << "'/><child link='l" << i << "'/>"
      << "<origin xyz='0 " << (i == 1 ? 0.0 : 0.5) << " 0'/><axis xyz='0 0 1'/>"
      << "<limit lower='-10' upper='10' effort='1000' velocity='10'/></joint>";
    parent = "l" + std::to_string(i);
  }
  u << "<link name='tcp'/><joint name='tcp_joint' type='fixed'><parent link='l4'/><child link='tcp'/>"
    << "<origin xyz='0 0.5 0'/></joint></robot>";
  chore::Model m = chore::loadUrdfString(u.str(), "planar4");
  m.gravity = Eigen::Vector3d(0, -9.81, 0);
  return m;
}
