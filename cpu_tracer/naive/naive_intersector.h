// Brute-force intersector for the shared integrator: every triangle, Moeller-Trumbore
// ("Fast, Minimum Storage Ray/Triangle Intersection", 1997), closest hit; shadow queries test only
// shadow casters and stop at the first hit.
#pragma once

#include <cstdint>
#include <vector>

#include "integrator.h"

namespace rtb {

template <class Real>
class NaiveIntersector {
 public:
  using vec3r = typename Shading<Real>::vec3r;

  explicit NaiveIntersector(const FlatScene& scene) {
    const std::size_t n = scene.triangleCount();
    m_tris.reserve(n);
    for (std::uint32_t t = 0; t < n; ++t) {
      Tri tri{vec3r(scene.p[3 * t]), vec3r(scene.p[3 * t + 1]) - vec3r(scene.p[3 * t]),
              vec3r(scene.p[3 * t + 2]) - vec3r(scene.p[3 * t]), t};
      m_tris.push_back(tri);
      if (scene.castsShadow(t)) m_casters.push_back(tri);
    }
  }

  // Moeller-Trumbore: t in (0, tMax), barycentrics u, v of vertices 1 and 2.
  static bool hitTriangle(const vec3r& v0, const vec3r& e1, const vec3r& e2, const vec3r& o,
                          const vec3r& d, Real tMax, Real& t, Real& u, Real& v) {
    const vec3r pv = glm::cross(d, e2);
    const Real det = glm::dot(e1, pv);
    if (det == Real(0) || !(det == det)) return false;  // parallel, or degenerate triangle
    const Real inv = Real(1) / det;
    const vec3r tv = o - v0;
    u = glm::dot(tv, pv) * inv;
    if (u < Real(0) || u > Real(1)) return false;
    const vec3r qv = glm::cross(tv, e1);
    v = glm::dot(d, qv) * inv;
    if (v < Real(0) || u + v > Real(1)) return false;
    t = glm::dot(e2, qv) * inv;
    return t > Real(0) && t < tMax;
  }

  bool intersect(const vec3r& o, const vec3r& d, Hit<Real>& hit) const {
    bool found = false;
    Real t, u, v;
    for (const Tri& tri : m_tris) {
      if (hitTriangle(tri.v0, tri.e1, tri.e2, o, d, hit.t, t, u, v)) {
        hit.t = t, hit.b1 = u, hit.b2 = v, hit.tri = tri.index;
        found = true;
      }
    }
    return found;
  }

  bool occluded(const vec3r& o, const vec3r& d, Real tMax) const {
    Real t, u, v;
    for (const Tri& tri : m_casters)
      if (hitTriangle(tri.v0, tri.e1, tri.e2, o, d, tMax, t, u, v)) return true;
    return false;
  }

 private:
  struct Tri {
    vec3r v0, e1, e2;
    std::uint32_t index;
  };
  std::vector<Tri> m_tris, m_casters;
};

}  // namespace rtb
