#include "chore/self_collision.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace chore {

using Eigen::Vector3d;

namespace {

// Closest points of segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection, 5.1.9).
void closestSegments(const Vector3d& p1, const Vector3d& q1, const Vector3d& p2, const Vector3d& q2, Vector3d& c1,
                     Vector3d& c2) {
  const Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r), eps = 1e-15;
  double s, t;
  if (a <= eps && e <= eps) {
    s = t = 0;
  } else if (a <= eps) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > eps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  c1 = p1 + s * d1;
  c2 = p2 + t * d2;
}

}  // namespace

struct SelfCollision::Impl {
  const Model& model;
  std::vector<std::pair<int, int>> pairs;
  std::vector<int> floor_pairs;  // volumes that can reach the floor (all but the platform's)
  std::vector<PairDistance> dist;
  std::vector<Vector3d> w0, w1, mid;  // per volume: core segment ends, centre (world)
  std::vector<double> reach;         // half length + radius: the bounding sphere
  std::vector<std::pair<int, double>> later;  // nearDistances with a field: pairs beyond it, their bound
  explicit Impl(const Model& m)
      : model(m), w0(m.volumes.size(), Vector3d::Zero()), w1(w0), mid(w0), reach(m.volumes.size(), 0.0) {
    for (size_t v = 0; v < m.volumes.size(); ++v) {
      const int b = m.volumes[v].body;
      if (b >= 0 && m.body_name[b] != "base_link") floor_pairs.push_back(static_cast<int>(v));
    }
    const int nv = static_cast<int>(m.volumes.size());
    for (int i = 0; i < nv; ++i)
      for (int j = i + 1; j < nv; ++j) {
        const int bi = m.volumes[i].body, bj = m.volumes[j].body;
        if (bi == bj) continue;
        auto near = [&](int x, int y) {  // y is x's parent or grandparent
          const int p1 = x >= 0 ? m.parent[x] : -1;
          return p1 == y || (p1 >= 0 && m.parent[p1] == y);
        };
        if (near(bi, bj) || near(bj, bi)) continue;
        pairs.emplace_back(i, j);
      }
    dist.reserve(pairs.size() + floor_pairs.size());
    later.reserve(pairs.size());
  }
  // the pair distances of distances() and nearDistances(): with far_min, the pairs beyond the
  // cutoff only lower *far_min; without, they are listed with their bound
  void compute(const Data& data, double cutoff, double* far_min, double field = INFINITY);
  void exact(int index);  // pair index's exact distance, listed
};

SelfCollision::SelfCollision(const Model& model) : impl_(std::make_unique<Impl>(model)) {}
SelfCollision::~SelfCollision() = default;
size_t SelfCollision::pairCount() const { return impl_->pairs.size() + impl_->floor_pairs.size(); }

const std::vector<PairDistance>& SelfCollision::distances(const Data& data, double cutoff) {
  impl_->compute(data, cutoff, nullptr);
  return impl_->dist;
}

const std::vector<PairDistance>& SelfCollision::nearDistances(const Data& data, double cutoff, double* far_min, double field) {
  *far_min = INFINITY;
  impl_->compute(data, cutoff, far_min, field);
  return impl_->dist;
}

// swept-sphere volumes: the distance of the core segments minus the radii, exact
void SelfCollision::Impl::exact(int index) {
  const auto& [i, j] = pairs[index];
  const Volume& va = model.volumes[i];
  const Volume& vb = model.volumes[j];
  Vector3d ca, cb;
  closestSegments(w0[i], w1[i], w0[j], w1[j], ca, cb);
  const double dc = (cb - ca).norm();
  const Vector3d e = dc > 1e-12 ? Vector3d((cb - ca) / dc) : Vector3d::UnitZ();
  dist.push_back({i, j, dc - va.radius - vb.radius, ca + va.radius * e, cb - vb.radius * e, e, false, index});
}

void SelfCollision::Impl::compute(const Data& data, double cutoff, double* far_min, double field) {
  Impl& I = *this;
  I.dist.clear();
  I.later.clear();
  // a margin far above the rounding of the bound against the exact distance (1e-16 m): a pair
  // left for later is certainly beyond the field, and one skipped certainly not nearer than the
  // smallest listed
  constexpr double kMargin = 1e-9;
  const bool prune = far_min && field < cutoff;
  // every volume's core segment in the world once, with its bounding sphere
  for (size_t v = 0; v < I.model.volumes.size(); ++v) {
    const Volume& vo = I.model.volumes[v];
    if (vo.body < 0) continue;
    I.w0[v] = data.op[vo.body] + data.oR[vo.body] * vo.a;
    I.w1[v] = data.op[vo.body] + data.oR[vo.body] * vo.b;
    I.mid[v] = 0.5 * (I.w0[v] + I.w1[v]);
    I.reach[v] = 0.5 * (I.w1[v] - I.w0[v]).norm() + vo.radius;
  }
  int index = 0;
  for (const auto& [i, j] : I.pairs) {
    const Vector3d dm = I.mid[j] - I.mid[i];
    const double d2 = dm.squaredNorm(), rr = I.reach[i] + I.reach[j];
    // most pairs are far and only lower *far_min: without the square root where the centres lie
    // beyond both the cutoff and the smallest bound so far (by a margin over the rounding, so
    // that *far_min and the list come out as with every root taken)
    if (far_min) {
      const double beyond = std::max(cutoff, std::min(*far_min, 1e3)) + rr;
      if (beyond > 0 && d2 > beyond * beyond * (1 + 1e-12)) {
        ++index;
        continue;
      }
    }
    const double dn = std::sqrt(d2);
    const double lb = dn - I.reach[i] - I.reach[j];
    if (lb > cutoff) {  // the bounding spheres' distance, a lower bound of the pair's
      if (far_min) {
        *far_min = std::min(*far_min, lb);
      } else {
        const Vector3d e = lb > 0 ? Vector3d(dm / dn) : Vector3d::UnitZ();  // normalized(), its norm once
        I.dist.push_back({i, j, lb, I.mid[i], I.mid[j], e, true, index});
      }
      ++index;
      continue;
    }
    if (prune && lb > field + kMargin) {
      I.later.emplace_back(index++, lb);
      continue;
    }
    I.exact(index++);
  }
  // the floor (z = 0), the 28th volume of Fig. 3.2: a = -1
  for (int j : I.floor_pairs) {
    const Volume& vb = I.model.volumes[j];
    const Vector3d& b0 = I.w0[j];
    const Vector3d& b1 = I.w1[j];
    const Vector3d c = b0.z() <= b1.z() ? b0 : b1;
    I.dist.push_back({-1, j, c.z() - vb.radius, Vector3d(c.x(), c.y(), 0.0), c - vb.radius * Vector3d::UnitZ(),
                      Vector3d::UnitZ(), false, index++});
  }
  if (I.later.empty()) return;
  // the pairs beyond the field, by branch and bound on the smallest distance listed
  double best = far_min ? *far_min : INFINITY;
  for (const auto& pd : I.dist) best = std::min(best, pd.d);
  for (const auto& [k, lb] : I.later) {
    if (lb >= best + kMargin) continue;
    I.exact(k);
    best = std::min(best, I.dist.back().d);
  }
}

double SelfCollision::minDistance(const Data& data) {
  double m = INFINITY;
  for (const auto& p : distances(data)) m = std::min(m, p.d);
  return m;
}

}  // namespace chore
