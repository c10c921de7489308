// Self-collision avoidance on the robot's swept-sphere volumes (thesis Sec. 3.1): exact distances
// between volume pairs (segment to segment minus the radii; FCL's GJK only approximates them,
// to micrometres, which spoils the gradient), the potential (3.8) with its force (3.10) along the shortest distance,
// and damping set by a damping ratio on each pair's reflected inertia (the one-dimensional
// reduction of (3.11)-(3.23)). Reference implementation; allocates.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "chore/model.hpp"

namespace chore {

struct PairDistance {
  int a, b;                  // indices into model.volumes; a = -1: the floor (z = 0)
  double d;                  // surface distance [m] (negative: penetration depth)
  Eigen::Vector3d pa, pb;    // closest points on the surfaces, world
  Eigen::Vector3d e;         // unit normal from a's core toward b's (also when they overlap)
  bool bound = false;        // d is only a lower bound (the bounding spheres'; beyond the cutoff)
  int index = -1;            // the pair's place in distances(): the volume pairs, then the floor's
};

class SelfCollision {
 public:
  // Pairs: all volume pairs except those on the same body or on bodies at most two joints apart
  // along a chain (they touch or overlap by construction: forearm and hand, neighbours).
  explicit SelfCollision(const Model& model);
  ~SelfCollision();
  size_t pairCount() const;
  // distances of every pair (forwardKinematics must have run on data); a pair whose bounding
  // spheres are farther apart than cutoff gets that lower bound instead (bound = true, the
  // points are the volumes' centres): no allocation
  const std::vector<PairDistance>& distances(const Data& data, double cutoff = INFINITY);
  // The same, without the pairs beyond the cutoff: their smallest bound goes to *far_min
  // (INFINITY if none). The pairs left and their distances are those of distances(), bit for
  // bit; the controller's cycle has no use for the rest (most of them). With a field below the
  // cutoff, a pair whose bound lies beyond the field is left out too where that bound is not
  // below the smallest distance listed (it can lower neither that minimum nor enter the field):
  // every pair nearer than the field is listed, and the smallest distance listed (or far_min)
  // is the same; those pairs come first, in order, then the floor's, then the rest.
  const std::vector<PairDistance>& nearDistances(const Data& data, double cutoff, double* far_min,
                                                 double field = INFINITY);
  double minDistance(const Data& data);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chore
