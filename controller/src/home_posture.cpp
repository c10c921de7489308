#include "chore/model.hpp"

namespace chore {

VectorX homePosture(const Model& m) {
  VectorX q = VectorX::Zero(m.nq);
  auto set = [&](const char* name, double v) {
    const int i = m.coordId(name);
    if (i >= 0) q[i] = v;
  };
  set("torso_2", 0.15);
  set("torso_3", 0.30);
  const double arm[7] = {-0.5203, 1.4253, -0.8111, 1.2768, -0.2249, -1.5844, -0.2236};
  const double mirror[7] = {-1, 1, -1, 1, -1, 1, -1};
  for (int i = 0; i < 7; ++i) {
    set(("right_arm_" + std::to_string(i + 1)).c_str(), arm[i]);
    set(("left_arm_" + std::to_string(i + 1)).c_str(), arm[i] * mirror[i]);
  }
  return q;
}

}  // namespace chore
